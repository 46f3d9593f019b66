"""The strategy in the headless simulator, each robot's commands through the gateway's own core
(tests/strategy/headless.py): a short match, the chaser on an empty goal, the grab, the Venus
1.0 planner, the stale-world stop, and the calibration the behaviours rely on."""
from __future__ import annotations

import dataclasses
import math

import pytest

from schemas.messages import MotionCommand
from services.sim.physics import HOLD_X
from venus.strategy.config import StrategyConfig
from tests.strategy.headless import Match, new_sim, players, robots_for, sim_calibration, strategy_inputs

ALL = ("yellow-green", "yellow-pink", "blue-green", "blue-pink")


def solo(rid: str, seed: int = 3, **cfg):
    """A match with one robot on the pitch (the others lifted), in play."""
    sim = new_sim(seed=seed)
    sim.start_match()
    sim.referee.phase = "play"
    for other in ALL:
        if other != rid:
            sim.lift(other)
    team = rid.split("-")[0]
    pl = players("venus", "chaser", yellow_set=cfg if team == "yellow" else None,
                 blue_set=cfg if team == "blue" else None)
    return sim, Match(sim, {rid: pl[rid]}, strategy_inputs)


def goal(m: Match) -> bool:
    return m.sim.referee.phase == "goal"


@pytest.mark.timeout(400)  # 150 simulated seconds at most: a minute of a loaded host's time, or more
def test_a_short_match_our_pair_scores_against_the_chasers():
    sim = new_sim(seed=0, match_s=150.0)
    sim.start_match()
    ref = sim.referee
    res = Match(sim, players("venus", "chaser"), strategy_inputs).run(
        150.0, until=lambda m: ref.score_yellow >= 2 and ref.score_yellow > ref.score_blue)
    assert res.goals["yellow"] >= 2 and res.goals["yellow"] > res.goals["blue"], res.goals


@pytest.mark.parametrize("robot,ball", [("blue-green", (0.3, 0.5)), ("blue-pink", (1.0, -0.7)),
                                        ("blue-green", (-0.2, -0.2))])
def test_the_chaser_scores_against_an_empty_goal(robot, ball):
    sim, m = solo(robot)
    sim.place_robot(robot, 1.0, 0.3, math.pi)
    sim.place_ball(*ball)
    m.run(25.0, until=goal)
    assert sim.referee.phase == "goal" and sim.referee.last_goal_team == "blue"


def test_the_quantised_grab_uses_rotate_move_and_grabber():
    sim, m = solo("yellow-green", grab="quantised")
    sim.place_robot("yellow-green", -0.3, 0.0, 0.6)  # the ball 30 cm off, 35 degrees to its right
    sim.place_ball(-0.3 + 0.3 * math.cos(0.0), 0.0)
    sent: list[MotionCommand] = []
    gw = m.robots["yellow-green"].gateway
    offer = gw.offer
    gw.offer = lambda cmd, now, *a: (sent.append(cmd), offer(cmd, now, *a))[1]
    m.run(4.0, until=lambda mm: sim.world.ball.held_by == "yellow-green")
    assert sim.world.ball.held_by == "yellow-green"
    assert any(c.rotate_deg for c in sent) and any(c.move_cm for c in sent)
    assert [c.grabber for c in sent if c.grabber != "none"][-1] == "close"
    assert all(c.rotate_deg % 5 == 0 and float(c.move_cm).is_integer() for c in sent)


def test_the_venus1_planner_moves_square_to_square_by_calibrated_moves():
    sim, m = solo("yellow-green", planner="venus1", grab="quantised")
    sim.place_robot("yellow-green", -1.0, -0.6, 0.0)
    sim.place_ball(0.2, 0.3)
    sent: list[MotionCommand] = []
    gw = m.robots["yellow-green"].gateway
    offer = gw.offer
    gw.offer = lambda cmd, now, *a: (sent.append(cmd), offer(cmd, now, *a))[1]
    m.run(25.0, until=lambda mm: sim.world.ball.held_by == "yellow-green")
    assert sim.world.ball.held_by == "yellow-green"
    moves = [c for c in sent if c.move_cm or c.rotate_deg]
    assert len(moves) >= 4
    travel = [c for c in sent if c.speed > 0]
    assert not travel or all(c.grabber != "none" or c.speed < 0.1 for c in travel)  # no field-velocity driving


def test_a_stale_world_lets_the_lease_lapse_and_the_gateway_stop_the_motors_then_play_resumes():
    sim, m = solo("yellow-green")
    sim.place_robot("yellow-green", -1.0, 0.0, 0.0)
    sim.place_ball(0.8, 0.5)
    m.run(1.0)
    robot = sim.robot("yellow-green")
    assert math.hypot(robot.vx, robot.vy) > 0.2  # on its way to the ball
    player = m.players["yellow-green"]
    tick = player.tick
    frozen = {}

    def stale(inputs):  # the world stops arriving: the same old one, older every update
        frozen.setdefault("world", inputs.world)
        return tick(dataclasses.replace(inputs, world=frozen["world"]))

    player.tick = stale
    m.run(0.6)
    assert m.statuses["yellow-green"].state == "STOPPED" and "old" in m.statuses["yellow-green"].action
    assert math.hypot(robot.vx, robot.vy) < 0.02 and not any(sim.robot("yellow-green").drive.power[:4])
    assert "lease lapsed" in m.robots["yellow-green"].gateway.reason
    player.tick = tick
    m.run(0.5)
    assert m.statuses["yellow-green"].state == "FREE_BALL_YOURS" and math.hypot(robot.vx, robot.vy) > 0.2


def test_the_sim_calibration_moves_and_turns_what_is_asked():
    """services/arduino_gateway/robots/sim.yaml, through the gateway's core and the firmware
    stand-in: move_cm and rotate_deg within a few percent on the simulated robots."""
    for cmd, check in ((MotionCommand(source="t", move_cm=20.0, lease_ms=3000, seq=1), ("x", 0.20, 0.025)),
                       (MotionCommand(source="t", move_cm=8.0, lease_ms=3000, seq=1), ("x", 0.08, 0.02)),
                       (MotionCommand(source="t", rotate_deg=90.0, lease_ms=3000, seq=1), ("h", 90.0, 8.0)),
                       (MotionCommand(source="t", rotate_deg=-30.0, lease_ms=3000, seq=1), ("h", -30.0, 5.0))):
        sim = new_sim(seed=1)
        robots = robots_for(sim)
        sim.place_robot("yellow-green", 0.0, 0.0, 0.0)
        robots["yellow-green"].gateway.offer(cmd, 0.0)
        for _ in range(300):
            t = sim.time_s
            for r in robots.values():
                r.gateway.step(t)
                r.link.pump(t)
                r.firmware.step(t)
            sim.step()
        r = sim.robot("yellow-green")
        what, want, tol = check
        got = r.x if what == "x" else math.degrees(r.heading)
        assert got == pytest.approx(want, abs=tol), (cmd, got)


def test_the_spin_kick_leaves_at_the_configured_release_angle():
    """StrategyConfig.kick_release_deg and kick_speed_mps are what the simulated robot does
    with the gateway's `kick` (sim calibration): the ball leaves that far round from the
    heading the spin starts at, at about that speed."""
    cfg = StrategyConfig()
    for kick, sign in (("anticlockwise", 1.0), ("clockwise", -1.0)):
        sim = new_sim(seed=2)
        robots = robots_for(sim, sim_calibration())
        h = 0.4
        sim.place_robot("yellow-green", 0.0, 0.0, h)
        sim.place_ball(HOLD_X * math.cos(h), HOLD_X * math.sin(h))
        sim.world.ball.held_by = "yellow-green"
        robots["yellow-green"].gateway.offer(MotionCommand(source="t", kick=kick, lease_ms=3000, seq=1), 0.0)
        released = None
        for _ in range(200):
            t = sim.time_s
            for r in robots.values():
                r.gateway.step(t)
                r.link.pump(t)
                r.firmware.step(t)
            sim.step()
            b = sim.world.ball
            if released is None and b.held_by is None:
                released = 0
            elif released is not None:
                released += 1
                if released == 3:
                    break
        b = sim.world.ball
        angle = math.degrees(math.atan2(b.vy, b.vx) - h)
        angle = (angle + 180) % 360 - 180
        assert angle == pytest.approx(sign * cfg.kick_release_deg, abs=6.0)
        assert math.hypot(b.vx, b.vy) == pytest.approx(cfg.kick_speed_mps, rel=0.15)


def late_inputs(every: int, late_ms: float):
    """strategy_inputs with every `every`-th world reaching each strategy `late_ms` after its
    capture (past the 100 ms stale limit): a busy machine's late worlds, scattered."""
    n = [0]

    def inputs(rid, world, referee, status, statuses, now_ns):
        inp = strategy_inputs(rid, world, referee, status, statuses, now_ns)
        n[0] += 1
        if n[0] % (every * 4) < 4:  # the same world late for all four strategies
            inp.now_ns = now_ns + int(late_ms * 1e6)
        return inp
    return inputs


@pytest.mark.timeout(400)
def test_scattered_late_worlds_do_not_stop_play():
    """Issue #17's goalless stretches: bench/match.py on a loaded machine (capture -> world p99
    157 ms) went 6 minutes without a goal in both runs. A world older than the stale limit stops
    the commands, and each one also made every strategy forget the grab or kick in hand, so with
    one world in ten late nobody finished one (0-0 in 4 simulated minutes, 11-0 with none late).
    A blip is now only a tick without commands: the pair scores as before."""
    sim = new_sim(seed=2, match_s=120.0)
    sim.start_match()
    ref = sim.referee
    res = Match(sim, players("venus", "chaser"), late_inputs(10, 150.0)).run(
        120.0, until=lambda m: ref.score_yellow >= 2)
    assert res.goals["yellow"] >= 2, (res.goals, res.events)

"""The strategy core fed synthetic worlds: stale and invalid input, the referee's phases, the
status, the local-minimum timer, and what the commands carry."""
from __future__ import annotations

import dataclasses
import math

import pytest

from schemas.messages import MotionCommand
from venus.strategy import plans as P
from venus.strategy.config import StrategyConfig
from services.strategy.core import Strategy
from tests.strategy.worlds import GEOMETRY, STAMP, facts_of, in_mouth, inputs, world

MS = 1_000_000


def core(**kw) -> Strategy:
    return Strategy(StrategyConfig(**kw), GEOMETRY)


def play(c: Strategy, w, **kw):
    return c.tick(inputs(w, **kw))


def moving(cmds: list[MotionCommand]) -> bool:
    return any(c.speed > 0 or c.turn_rate != 0 or c.move_cm or c.rotate_deg for c in cmds)


FETCH = dict(ball=(0.6, 0.3), yellow_green=(0.0, 0.0, 0.0))  # a free ball for us to fetch


def test_commands_carry_the_worlds_stamp_source_priority_and_a_short_lease():
    out = play(core(), world(**FETCH, stamp_ns=STAMP + 123))
    assert out.status.state == "FREE_BALL_YOURS" and out.status.valid
    assert out.commands and moving(out.commands)
    for cmd in out.commands:
        assert cmd.stamp_ns == STAMP + 123 and cmd.source == "strategy-yellow-green" and cmd.priority == 10
        assert 0 < cmd.lease_ms <= 300
    c = core()
    seqs = [cmd.seq for k in range(3) for cmd in play(c, world(**FETCH, stamp_ns=STAMP + k * 33 * MS)).commands]
    assert seqs == sorted(set(seqs))  # a fresh seq on every command


def test_a_stale_world_stops_commanding_and_says_why_then_play_resumes():
    c = core()
    assert moving(play(c, world(**FETCH)).commands)
    old = world(**FETCH, stamp_ns=STAMP)
    out = c.tick(inputs(old, now_ns=STAMP + 150 * MS))  # 150 ms > 3 frames at 30 Hz
    assert out.commands == [] and out.status.state == "STOPPED" and not out.status.valid
    assert "150 ms old" in out.status.action and out.changed and out.publish_status
    out = c.tick(inputs(world(**FETCH, stamp_ns=STAMP + 200 * MS)))  # good data again
    assert out.status.state == "FREE_BALL_YOURS" and moving(out.commands) and out.changed


def test_a_late_arrival_counts_as_stale_even_with_a_recent_stamp():
    c = core()
    w = world(**FETCH)
    out = c.tick(inputs(w, now_ns=STAMP + 20 * MS, world_recv_ns=STAMP - 400 * MS))
    assert out.commands == [] and "old" in out.status.action


@pytest.mark.parametrize("w,why", [
    (world(**FETCH, valid=False), "not valid"),
    (world(**FETCH, hidden=("yellow-green",)), "not visible"),
    (world(**FETCH, ghosts=("yellow-green",)), "not visible"),
    (None, "no world state yet"),
])
def test_invalid_input_or_our_robot_out_of_sight_stops_commanding(w, why):
    out = core().tick(inputs(w))
    assert out.commands == [] and out.status.state == "STOPPED" and why in out.status.action


@pytest.mark.parametrize("phase", ["pre_game", "goal", "paused", "ended"])
def test_the_referee_stops_the_robot(phase):
    out = play(core(), world(**FETCH), phase=phase)
    assert out.status.state == "WAITING" and phase in out.status.action
    assert out.commands and all(c.stop for c in out.commands)


def test_kickoff_takes_the_kickoff_place_then_play_plays():
    c = core()
    out = play(c, world(ball=(0.0, 0.0), yellow_green=(-0.8, 0.5, 1.0)), phase="kickoff")
    assert out.status.state == "KICKOFF" and (out.status.target_x, out.status.target_y) == pytest.approx((-0.22, 0.0))
    assert moving(out.commands)
    at_place = world(ball=(0.0, 0.0), yellow_green=(-0.22, 0.0, 0.0))
    out = play(c, at_place, phase="kickoff")
    assert not moving(out.commands)  # there: only the grabber opens, ready for the ball
    out = play(c, at_place, phase="play")
    assert out.status.state in ("FREE_BALL_YOURS", "ATTACK_GOAL") and out.changed


def test_the_sides_and_the_pitch_come_from_the_referee():
    from schemas.messages import Pitch, Referee

    c = core(robot="yellow-green")
    ref = Referee(stamp_ns=STAMP, phase="play", yellow_attacks="left", blue_attacks="right",
                  pitch=Pitch(length_m=3.0, width_m=2.0, goal_width_m=0.6, defence_depth_m=0.7, defence_width_m=1.0))
    w = world(**FETCH)
    c.tick(dataclasses.replace(inputs(w), referee=ref))
    assert c.side == 1.0  # yellow attacks the left goal: it defends the right one
    assert (c.geometry.half_length, c.geometry.half_width, c.geometry.goal_half) == (1.5, 1.0, 0.3)
    fixed = core(defend="left")
    fixed.tick(dataclasses.replace(inputs(w), referee=ref))
    assert fixed.side == -1.0


def test_with_no_referee_the_side_is_where_the_team_stands_when_first_seen():
    c = core(robot="yellow-green")
    assert c.side == -1.0  # yellow left until seen
    w = world(ball=(0.0, 0.0), yellow_green=(0.3, 0.1, math.pi), yellow_pink=(0.9, 0.4, math.pi),
              blue_green=(-0.5, 0, 0), blue_pink=(-1.0, 0.3, 0))
    out = c.tick(dataclasses.replace(inputs(w), referee=None))
    assert c.side == 1.0 and out.status.state != "WAITING"  # no referee: it plays
    c.tick(dataclasses.replace(inputs(world(yellow_green=(-0.3, 0.1, 0.0), yellow_pink=(-0.9, 0.4, 0.0))),
                               referee=None))
    assert c.side == 1.0  # learnt once: a team crossing the half-way line does not swap ends


def test_status_at_10_hz_and_at_every_state_change():
    c = core()
    published = []
    for k in range(12):  # 12 world updates, 33 ms apart
        t = STAMP + k * 33 * MS
        out = c.tick(inputs(world(**FETCH, stamp_ns=t), now_ns=t + MS))
        published.append(out.publish_status)
    assert published[0] and sum(published) == 4  # t = 0, 0.1, 0.2, 0.3 s
    out = c.tick(inputs(world(**FETCH, stamp_ns=STAMP + 400 * MS), phase="paused", now_ns=STAMP + 401 * MS))
    assert out.changed and out.publish_status


def test_the_light_sensor_overrides_the_distance_unless_it_sees_a_line():
    from tests.strategy.worlds import sensor

    c = core()
    hidden = world(ball=(0.5, 0.5), yellow_green=(0.0, 0.0, 0.0))
    hidden.ball.visible = False  # the camera lost the ball: the sensor knows it is in the mouth
    play(c, hidden, status=sensor(True))
    assert c.brain.state in ("ATTACK_GOAL", "ATTACK_PASS") or c.brain.state.startswith("FREE_BALL_")
    assert c.brain.state != "FREE_BALL_YOURS"
    seen_far = world(ball=(0.6, 0.3), yellow_green=(0.0, 0.0, 0.0))
    play(c, seen_far, status=sensor(True))  # "ball" with the ball seen 60 cm away: a white line
    assert c.brain.state == "FREE_BALL_YOURS"
    stale = sensor(True, stamp_ns=STAMP - 2_000 * MS)  # an old reading does not count
    assert c._sensor(stale, STAMP * 1e-9, hidden) is None


def test_local_minimum_timer_drops_the_furthest_robot_blocking_the_goal():
    """Positioning to receive (row 11, both enemies goal-side), stuck above the satisfactory
    potential: after local_minimum_s the goal shadow of the furthest enemy goes, then the other."""
    poses = dict(ball=(-0.2, 0.3), yellow_green=(0.8, 0.0, 0.0), yellow_pink=(-0.4, 0.0, 0.0),
                 blue_green=(1.0, 0.25, math.pi), blue_pink=(0.95, -0.35, math.pi))
    cfg = StrategyConfig(receive_potential=-50.0, local_minimum_s=1.0, defend="right")  # never satisfied here
    scene, facts = facts_of(world(**poses), cfg, side=1.0)  # attacking the left goal: both enemies goal-side
    assert facts.goalside == (True, True)
    memory = P.PlanMemory()
    plan = P.plan_for("FREE_BALL_BOTH_GOALSIDE", scene, facts, cfg, memory)
    names = [t.name for t in plan.terms]
    assert "goal_shadow1" in names and "goal_shadow2" in names
    d1 = math.dist(scene.me.xy, scene.enemies[0].xy)
    d2 = math.dist(scene.me.xy, scene.enemies[1].xy)
    furthest = "goal_shadow1" if d1 > d2 else "goal_shadow2"
    assert plan.droppable[0] == furthest
    c = Strategy(cfg, GEOMETRY)
    c.cmd.grabber = "open"
    actions, dropped = [], []
    for k in range(80):  # 2.6 s of world updates, nothing moves
        t = STAMP + k * 33 * MS
        out = c.tick(inputs(world(**poses, stamp_ns=t), now_ns=t + MS))
        actions.append(out.status.action)
        dropped.append(out.status.dropped)
    assert out.status.state == "FREE_BALL_BOTH_GOALSIDE"
    first = next(k for k, a in enumerate(actions) if "dropped" in a)
    assert 28 <= first <= 33 and f"dropped {furthest}" in actions[first]  # after ~1 s
    assert dropped[first - 1] == [] and dropped[first] == [furthest]  # the status names them (for the fieldmap)
    assert sorted(dropped[-1]) == ["goal_shadow1", "goal_shadow2"]
    assert "goal_shadow1, goal_shadow2" in actions[-1] or "goal_shadow2, goal_shadow1" in actions[-1]


def test_asks_vision_for_undistortion_when_a_precise_behaviour_starts():
    c = core()
    w = world(ball=(0.25, 0.0), yellow_green=(0.0, 0.0, 0.0))
    w.undistorted = False
    c.cmd.grabber, c.cmd.grabber_t = "open", -100.0  # ready: the grab starts at once
    out = play(c, w)
    assert out.status.action.startswith("grab")
    assert out.vision_control is not None and out.vision_control.undistort is True
    assert play(c, w).vision_control is None  # not again at once


def test_the_chaser_drives_at_the_ball_with_its_grabber_opening():
    c = core(robot="blue-green", behaviour="chaser")
    out = play(c, world(ball=(0.0, 0.3), blue_green=(0.5, 0.3, math.pi)))
    assert out.status.state == "CHASE"
    cmd = out.commands[0]
    assert cmd.speed > 0 and abs(cmd.direction) < 0.1 and cmd.grabber == "open"


def test_a_held_ball_in_range_and_in_front_is_shot():
    c = core()
    c.cmd.grabber = "close"
    w = world(ball=in_mouth(0.7, 0.0), yellow_green=(0.7, 0.0, 0.0))
    out = play(c, w)
    assert out.status.state == "ATTACK_GOAL" and out.status.action.startswith("shot")


def test_a_stuck_ball_carrier_drops_goal_shadows_though_the_goal_side_set_flickers():
    """Self-play (issue #17): holding the ball by their end wall, a goal shadow pinned the
    carrier there, driving into the wall, until its 20 s kick timer fired; the goal-side set
    flickering between rows 8-11 reset the plan's memory every few frames besides. The carry
    plan (rows 8-11 holding the ball: one plan) gets the local-minimum timer too: no headway in
    local_minimum_s, and its least important field goes, whichever of rows 8-11 it is in."""
    cfg = StrategyConfig(local_minimum_s=1.0, defend="left")
    c = Strategy(cfg, GEOMETRY)
    c.cmd.grabber = "close"
    me = (1.25, 0.91, 2.95)
    states, actions = set(), []
    for k in range(75):  # 2.5 s of world updates, nothing moves; an enemy steps in and out of the channel
        t = STAMP + k * 33 * MS
        blue_pink = (1.35, -0.3, 1.1) if (k // 3) % 2 else (1.1, -0.3, 1.1)  # goal-side, then not
        w = world(ball=in_mouth(*me), yellow_green=me, blue_green=(1.24, 0.61, 1.92), blue_pink=blue_pink,
                  stamp_ns=t)
        out = c.tick(inputs(w, now_ns=t + MS))
        states.add(out.status.state)
        actions.append(out.status.action)
    assert len(states) > 1 and states <= set(P.POSITION_STATES), states  # it flickered, and it held the ball
    first = next((k for k, a in enumerate(actions) if "dropped" in a), None)
    assert first is not None and 28 <= first <= 34, actions[-1]  # after ~1 s without headway
    assert "dropped goal_shadow" in actions[-1]


def test_the_shield_never_turns_the_ball_into_a_wall():
    """Self-play: shielding the ball in our own corner from enemies at its front, the holder
    faced the side wall with the ball against it (which holds a holder where it is) until its
    kick timer fired. The shield heading keeps the ball inside the pitch, wherever the enemies are."""
    cfg = StrategyConfig(defend="left")
    for me, enemies in [((-1.2, 0.9), ((-1.0, 0.55), (-0.8, 0.75))), ((-1.23, -0.92), ((-0.9, -0.7), (-1.1, -0.5))),
                        ((-0.9, 0.93), ((-0.9, 0.6), (-0.6, 0.8)))]:
        w = world(ball=in_mouth(*me, 0.0), yellow_green=(*me, 0.0), blue_green=(*enemies[0], 0.0),
                  blue_pink=(*enemies[1], 0.0))
        scene, _ = facts_of(w, cfg, side=-1.0)
        h = P.shield_heading(scene)
        mouth = (me[0] + 0.25 * math.cos(h), me[1] + 0.25 * math.sin(h))
        assert abs(mouth[0]) < GEOMETRY.half_length - 0.05 and abs(mouth[1]) < GEOMETRY.half_width - 0.05, (me, h)


def test_a_late_world_skips_a_tick_but_keeps_the_behaviour_in_hand_and_an_outage_drops_it():
    """One world past the stale limit: no command and STOPPED in the status, but the grab the
    robot was in the middle of goes on with the next good world; bad input for FORGET_AFTER_S
    (an outage) drops it, as before."""
    from services.strategy.core import FORGET_AFTER_S
    c = core(grab="drive")
    near = dict(ball=(0.3, 0.0), yellow_green=(0.0, 0.0, 0.0))  # the ball 30 cm ahead: a drive-grab
    t = STAMP
    play(c, world(**near, stamp_ns=t), now_ns=t)
    behaviour = c.brain.behaviour
    assert behaviour is not None and behaviour.name == "drive_grab"
    out = c.tick(inputs(world(**near, stamp_ns=t + 33 * MS), now_ns=t + 183 * MS))  # 150 ms late
    assert out.commands == [] and out.status.state == "STOPPED" and "old" in out.status.action
    out = play(c, world(**near, stamp_ns=t + 200 * MS), now_ns=t + 210 * MS)
    assert c.brain.behaviour is behaviour and out.commands  # the same grab, going on
    late_for = int((FORGET_AFTER_S + 0.1) * 1e9)
    for k in range(0, late_for, 33 * MS):  # every world late for longer than FORGET_AFTER_S
        c.tick(inputs(world(**near, stamp_ns=t + 210 * MS + k), now_ns=t + 360 * MS + k))
    assert c.brain.behaviour is None

"""examples/teammate (issue #17 item 4): another group's strategy, a goalkeeper written only
against schemas/json/ and the key layout with plain zenoh and msgpack, plugged in as our
teammate by compose/teammate.yaml; its decisions without a bus, its clears in the headless
simulator (the physics and the gateway's own core: tests/strategy/headless.py), and the keeper
in the match."""
from __future__ import annotations

import ast
import importlib.util
import math
import sys

import msgspec
import pytest

from schemas import keys
from schemas.messages import MotionCommand
from tests.conftest import ROOT, wait_for
from tests.match.deploy import Launched
from tests.strategy.headless import Match

EXAMPLE = ROOT / "examples" / "teammate" / "keeper.py"
PITCH = {"length_m": 2.741, "width_m": 2.07, "goal_width_m": 0.54}


def load_example():
    spec = importlib.util.spec_from_file_location("teammate_keeper", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # (dataclasses look their module up)
    spec.loader.exec_module(module)
    return module


def test_the_example_imports_nothing_from_venus():
    found = set()
    for node in ast.walk(ast.parse(EXAMPLE.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            found.add((node.module or "").split(".")[0])
    third_party = found - set(sys.stdlib_module_names) - {"__future__"}
    assert third_party == {"zenoh", "msgpack"}, found


def world(ball=(0.0, 0.0), me=(-1.1, 0.0, 0.0), mate=(0.3, 0.2, 0.0), vball=(0.0, 0.0)):
    def robot(team, marker, pose):
        return {"team": team, "marker": marker, "x": pose[0], "y": pose[1], "heading": pose[2], "visible": True,
                "ghost": False}
    return {"stamp_ns": 1, "valid": True, "ball": {"x": ball[0], "y": ball[1], "vx": vball[0], "vy": vball[1],
                                                   "visible": True},
            "robots": [robot("yellow", "pink", me), robot("yellow", "green", mate),
                       robot("blue", "green", (0.8, 0.3, math.pi)), robot("blue", "pink", (0.9, -0.3, math.pi))]}


def referee(phase="play", yellow_attacks="right"):
    return {"stamp_ns": 1, "phase": phase, "yellow_attacks": yellow_attacks,
            "blue_attacks": "left" if yellow_attacks == "right" else "right", "pitch": PITCH}


@pytest.mark.parametrize("attacks", ["right", "left"])
def test_the_keeper_guards_clears_and_holds(attacks):
    k = load_example().Keeper("yellow-pink")
    side = -1.0 if attacks == "right" else 1.0  # the end we defend
    goal_x = side * PITCH["length_m"] / 2
    mirror = lambda x: x if side < 0 else -x  # noqa: E731 (the scene seen from the other end)
    # the ball far upfield: on the arc in front of our goal, between the ball and the goal, facing it
    move = k.decide(world(ball=(mirror(0.8), 0.5), me=(mirror(-1.1), 0.0, 0.0)), referee(yellow_attacks=attacks))
    assert move.state == "GUARD" and not move.stop
    assert 0.1 < side * (goal_x - move.x) < 0.35 and 0 < move.y < PITCH["goal_width_m"] / 2 + 0.06
    assert abs(math.remainder(move.face - math.atan2(0.5 - move.y, mirror(0.8) - move.x), math.tau)) < 1e-9
    # the ball in our end, the keeper nearer than its mate: clear it towards the other goal
    move = k.decide(world(ball=(mirror(-0.9), 0.3), me=(mirror(-1.15), 0.2, 0.0), mate=(mirror(0.6), 0.0, 0.0)),
                    referee(yellow_attacks=attacks))
    assert move.state == "CLEAR"
    assert side * (move.x - mirror(-0.9)) > 0  # behind the ball (our goal's side of it), seen from the other goal
    # facing the other goal, lined up behind the ball: drive through it at full speed
    aim = math.atan2(-0.3, -goal_x - mirror(-0.9))
    me = (mirror(-0.9) - 0.16 * math.cos(aim), 0.3 - 0.16 * math.sin(aim), aim)
    move = k.decide(world(ball=(mirror(-0.9), 0.3), me=me, mate=(mirror(0.6), 0.0, 0.0)),
                    referee(yellow_attacks=attacks))
    assert move.state == "CLEAR" and move.fast
    cmd = k.command(move, {"x": me[0], "y": me[1], "heading": me[2]})
    assert cmd["speed"] == pytest.approx(1.0) and abs(cmd["direction"]) < 0.3  # straight ahead, into the ball
    # the mate nearer to a ball just inside our end: leave it to the mate, keep guarding
    move = k.decide(world(ball=(mirror(-0.7), 0.0), me=(mirror(-1.2), 0.0, 0.0), mate=(mirror(-0.6), 0.0, 0.0)),
                    referee(yellow_attacks=attacks))
    assert move.state == "GUARD"
    # a kick-off: our place in front of our goal, facing the other end; the other phases: stop
    move = k.decide(world(), referee("kickoff", attacks))
    assert move.state == "KICKOFF" and side * move.x > 1.0 and move.y == 0.0
    for phase in ("pre_game", "goal", "paused", "ended"):
        assert k.decide(world(), referee(phase, attacks)).stop


def test_a_ball_against_our_end_wall_is_grabbed_turned_and_let_go():
    """No robot gets behind a ball against our end wall: the keeper faces it from the pitch's
    side with the grabber open, creeps in, closes on it, carries it out turning towards the
    other goal and opens (each grabber move sent once)."""
    m = load_example()
    k = m.Keeper("yellow-pink")
    ref, goal_x = referee(), -PITCH["length_m"] / 2
    ball = (goal_x + 0.03, 0.5)
    t = [1.0]

    def at(me, b=ball):
        w = world(ball=b, me=me, mate=(0.6, 0.0, 0.0))
        w["stamp_ns"] = int(t[0] * 1e9)
        move = k.decide(w, ref)
        return move, k.command(move, {"x": me[0], "y": me[1], "heading": me[2]})

    move, cmd = at((-1.0, 0.0, 0.0))
    assert move.state == "CLEAR" and cmd["grabber"] == "open"
    assert move.x == pytest.approx(ball[0] + m.APPROACH_M) and move.y == pytest.approx(ball[1])
    assert abs(abs(move.face) - math.pi) < 1e-9  # facing our end wall, the ball between
    move, cmd = at((-1.0, 0.1, 0.0))
    assert "grabber" not in cmd  # sent once
    start = (ball[0] + m.APPROACH_M, ball[1], math.pi)
    t[0] += 0.2  # the grabber still opening: it waits at the start
    move, cmd = at(start)
    assert "creeping" not in move.action
    t[0] += m.GRABBER_S + 0.01
    move, cmd = at(start)
    assert "creeping" in move.action and cmd["speed"] <= 0.25 and abs(abs(cmd["direction"])) < 0.1
    inside = (ball[0] + m.MOUTH_M, ball[1], math.pi)
    move, cmd = at(inside)
    assert cmd["grabber"] == "close" and cmd["speed"] == 0.0
    t[0] += m.GRABBER_S + 0.01
    held = lambda me: (me[0] + m.MOUTH_M * math.cos(me[2]), me[1] + m.MOUTH_M * math.sin(me[2]))  # noqa: E731
    move, cmd = at(inside, held(inside))
    assert "carrying" in move.action and move.x > -0.5 and 0 < cmd["speed"] <= m.CARRY_SPEED and cmd["turn_rate"] != 0
    out = (goal_x + 0.6, 0.3, 0.0)  # out of our end, facing the other goal: let it go
    move, cmd = at(out, held(out))
    assert cmd["grabber"] == "open" and move.fast
    t[0] += 0.1  # ... still at speed while the arms let go
    move, cmd = at(out, held(out))
    assert "letting" in move.action and cmd["speed"] == pytest.approx(1.0)


def test_a_command_is_relative_to_the_robot_front():
    m = load_example()
    k = m.Keeper("yellow-pink")
    # the target straight up the pitch (+y), the robot facing +x: drive at +90 degrees, turn to face
    cmd = k.command(m.Move("GUARD", "", x=0.0, y=1.0, face=math.pi / 2), {"x": 0.0, "y": 0.0, "heading": 0.0})
    assert cmd["direction"] == pytest.approx(math.pi / 2) and cmd["speed"] == pytest.approx(1.0)
    assert cmd["turn_rate"] > 0
    assert k.command(m.Move("HOLD", "", stop=True), {"x": 0, "y": 0, "heading": 0}) == {"stop": True}


class KeeperPlayer:
    """The example's Keeper as a headless player: its commands, as keeper.py puts them on the bus."""

    def __init__(self, robot: str) -> None:
        self.keeper, self.robot, self.seq = load_example().Keeper(robot), robot, 0
        self.states: list[str] = []

    def tick(self, inputs):
        w, ref = msgspec.to_builtins(inputs.world), msgspec.to_builtins(inputs.referee)
        move = self.keeper.decide(w, ref)
        self.states.append(f"{move.state}: {move.action}")
        self.seq += 1
        cmd = MotionCommand(stamp_ns=inputs.now_ns, source=f"teammate-{self.robot}", priority=10, lease_ms=300,
                            seq=self.seq, **self.keeper.command(move, self.keeper.find(w, self.robot)))
        return type("Out", (), {"commands": [cmd], "status": None})()


@pytest.mark.parametrize("left_team", ["yellow", "blue"])
@pytest.mark.parametrize("depth,y,keeper", [
    (0.5, 0.35, (0.22, 0.0, 0.0)),  # the match test's ball: room behind it, pushed out
    (0.13, 0.5, (0.22, 0.0, 0.0)),  # against our end wall beside the goal: since the squeeze physics
    (0.03, -0.6, (0.22, 0.0, 0.0)),  # ... the old keeper pinned these against the wall
    (0.03, 0.0, (0.5, 0.4, 1.5)),  # on our goal line, in the goal's mouth
    (0.027, 1.008, (0.22, 0.0, 0.0)),  # in a corner
    (0.3, -1.008, (0.7, 0.3, 2.5)),  # along a side wall deep in our end
    (0.2, -0.3, (0.8, 0.6, 3.0)),  # no room behind it, the keeper coming from upfield
])
def test_the_keeper_clears_a_ball_from_anywhere_in_our_end(left_team, depth, y, keeper):
    """The keeper alone on the pitch (the headless simulator: its physics, each command through
    the gateway's own core) takes the ball out of our end, beyond a metre from our goal line
    and let go, within 10 s of simulated time, wherever it lies: against our end wall, in the
    goal's mouth, in a corner, along a side wall, and in the open."""
    from services.sim.engine import SimConfig, Simulation

    sim = Simulation(SimConfig(seed=3, left_team=left_team))
    sim.start_match()
    sim.referee.phase = "play"
    for other in ("yellow-green", "blue-green", "blue-pink"):
        sim.lift(other)
    side = -1.0 if sim.referee.defending("yellow") == "left" else 1.0
    goal_x = side * sim.world.field.half_length
    heading = keeper[2] if side < 0 else math.pi - keeper[2]
    sim.place_robot("yellow-pink", goal_x - side * keeper[0], keeper[1], heading)
    sim.place_ball(goal_x - side * depth, y)
    player = KeeperPlayer("yellow-pink")
    ball = sim.world.ball
    cleared = lambda m: side * (goal_x - ball.x) > 1.0 and ball.held_by is None  # noqa: E731
    Match(sim, {"yellow-pink": player}, lambda rid, w, ref, *_: type("In", (), {"world": w, "referee": ref,
                                                                                "now_ns": _[-1]})()
          ).run(10.0, until=cleared)
    assert sim.referee.phase == "play" and side * (goal_x - ball.x) > 1.0 and ball.held_by is None, \
        (f"ball at ({ball.x:.3f}, {ball.y:.3f}) after {sim.time_s:.1f} s; the keeper's last states: "
         + "; ".join(dict.fromkeys(player.states[-60:])))


@pytest.mark.timeout(300)
def test_the_teammate_example_plays_in_the_match(tmp_path):
    """compose/teammate.yaml as shipped (simavr boards, vision on the camera): the gateway obeys the
    keeper; alone with the ball in our end (the other three lifted off the pitch), it clears the
    ball out of our end, from the open and from against our end wall (the grab, the grabber run
    by the firmware in simavr), and goes back in front of our goal."""
    with Launched(ROOT / "compose" / "teammate.yaml", "teammate", tmp_path) as d:
        d.wait_control("yellow-pink", "teammate-yellow-pink", 150)
        ref = d.wait_referee(lambda m: m.phase == "play", 60)
        side = -1.0 if ref.yellow_attacks == "right" else 1.0
        goal_x = side * ref.pitch.length_m / 2
        status = d.node.latest(keys.STRATEGY_STATUS, robot="yellow-pink")
        for robot in ("yellow-green", "blue-green", "blue-pink"):
            d.order("lift", robot=robot)
        # cleared at the first try, pushed (room behind it) or grabbed (against our end wall,
        # beside the goal): the ball well out of our end, let go, and the keeper back in front of
        # our goal
        for x, y in ((goal_x - side * 0.5, 0.35), (goal_x - side * 0.03, -0.6)):
            d.order("place_ball", x=x, y=y)
            wait_for(lambda: (m := status.poll()) is not None and m.state == "CLEAR", 20, 0.05)
            wait_for(lambda: side * (goal_x - d.now().ball.x) > 0.95, 30, 0.1)
            wait_for(lambda: (m := status.poll()) is not None and m.state == "GUARD", 20, 0.05)
            assert side * (goal_x - d.now().ball.x) > 0.75, d.now().ball  # (let go out of our end)
            wait_for(lambda: (r := d.robot("yellow-pink")) and side * (goal_x - r.x) < 0.45 and abs(r.y) < 0.4,
                     30, 0.2)
        assert d.status("yellow-pink").source_in_control == "teammate-yellow-pink"
        assert d.stop() == 0
        assert "Traceback" not in d.output()

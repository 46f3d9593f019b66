"""examples/teammate (issue #17 item 4): another group's strategy, a goalkeeper written only
against schemas/json/ and the key layout with plain zenoh and msgpack, plugged in as our
teammate by compose/teammate.yaml; its decisions without a bus, and the keeper in the match."""
from __future__ import annotations

import ast
import importlib.util
import math
import sys

import pytest

from schemas import keys
from tests.conftest import ROOT, wait_for
from tests.match.deploy import Launched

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


def test_a_command_is_relative_to_the_robot_front():
    m = load_example()
    k = m.Keeper("yellow-pink")
    # the target straight up the pitch (+y), the robot facing +x: drive at +90 degrees, turn to face
    cmd = k.command(m.Move("GUARD", "", x=0.0, y=1.0, face=math.pi / 2), {"x": 0.0, "y": 0.0, "heading": 0.0})
    assert cmd["direction"] == pytest.approx(math.pi / 2) and cmd["speed"] == pytest.approx(1.0)
    assert cmd["turn_rate"] > 0
    assert k.command(m.Move("HOLD", "", stop=True), {"x": 0, "y": 0, "heading": 0}) == {"stop": True}


@pytest.mark.timeout(300)
def test_the_teammate_example_plays_in_the_match(tmp_path):
    """compose/teammate.yaml as shipped (simavr boards, vision on the camera): the gateway obeys the
    keeper; alone with the ball in our end (the other three lifted off the pitch), it clears the
    ball out of our end and goes back in front of our goal."""
    with Launched(ROOT / "compose" / "teammate.yaml", "teammate", tmp_path) as d:
        d.wait_control("yellow-pink", "teammate-yellow-pink", 150)
        ref = d.wait_referee(lambda m: m.phase == "play", 60)
        side = -1.0 if ref.yellow_attacks == "right" else 1.0
        goal_x = side * ref.pitch.length_m / 2
        status = d.node.latest(keys.STRATEGY_STATUS, robot="yellow-pink")
        for robot in ("yellow-green", "blue-green", "blue-pink"):
            d.order("lift", robot=robot)
        # cleared: the ball well out of our end. A ball that goes against our end wall on the way
        # (the simulator's squeeze physics of issue #18 holds it there) cannot be pushed out by
        # this keeper, which has no grab: it is placed again, up to three times, and each pinned
        # try is reported; a keeper that never clears fails.
        pinned = []
        for attempt in range(3):
            d.order("place_ball", x=goal_x - side * 0.5, y=0.35)
            wait_for(lambda: (m := status.poll()) is not None and m.state == "CLEAR", 20, 0.05)
            try:
                wait_for(lambda: side * (goal_x - d.now().ball.x) > 0.95, 30, 0.1)
                break
            except TimeoutError:
                pinned.append(f"try {attempt}: {d.now().ball}, keeper {status.msg}")
        else:
            raise AssertionError("the ball stayed in our end in every try:\n" + "\n".join(pinned))
        if pinned:
            print("pinned tries before the clear:", *pinned, sep="\n")
        # and back to guard the goal
        wait_for(lambda: (m := status.poll()) is not None and m.state == "GUARD", 20, 0.05)
        wait_for(lambda: (r := d.robot("yellow-pink")) and side * (goal_x - r.x) < 0.45 and abs(r.y) < 0.4, 30, 0.2)
        assert d.status("yellow-pink").source_in_control == "teammate-yellow-pink"
        assert d.stop() == 0
        assert "Traceback" not in d.output()

"""Issue #18, 3: the kick was documented two ways (the gateway README: open, then spin; the
simulator README: spin, then open) and in practice the ball left at about 1.08 m/s, backwards-
sideways, while the robot turned a lot. What it does is now in the schema (MotionCommand.kick,
the KICK_* figures); here the simulated kick, through the real gateway core, link and serial
driver and the AVR firmware in simavr, is held to them, both ways round and from any heading."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from schemas.messages import (KICK_BALL_ANGLE_RAD, KICK_BALL_SPEED_MPS, KICK_RELEASE_S, KICK_RELEASE_TURN_RAD,
                              KICK_TURN_RAD)
from services.sim.motors import GRABBER_RATE
from services.sim.physics import HOLD_X

sys.path.insert(0, str(Path(__file__).resolve().parent))
from simrig import SimRig  # noqa: E402


@pytest.fixture(scope="module")
def rig():
    r = SimRig("simavr", pose=(0.0, 0.0, 0.0))
    try:
        r.wait_link()
        yield r
    finally:
        r.close()


def kick_once(rig, way: str, heading: float) -> dict:
    """One kick from `heading`, the ball held: what the schema's figures describe."""
    r = rig.robot
    rig.sim.place_robot(r.robot_id, 0.0, 0.0, heading)
    r.drive.grabber = 0.0
    rig.sim.place_ball(*r.to_world(HOLD_X, 0.0))
    rig.run(0.3)
    assert rig.sim.world.ball.held_by == r.robot_id
    t0, h0, seen = rig.sim.time_s, r.heading, {}
    turned, last = [0.0], [r.heading]

    def watch():
        b = rig.sim.world.ball
        turned[0] += math.remainder(r.heading - last[0], math.tau)
        last[0] = r.heading
        if "release" not in seen and b.held_by is None:
            seen["release"] = (rig.sim.time_s - t0, turned[0], math.remainder(math.atan2(b.y, b.x) - h0, math.tau))
        elif "release" in seen and "ball" not in seen and rig.sim.time_s > t0 + seen["release"][0] + 0.02:
            seen["ball"] = (b.speed, math.remainder(math.atan2(b.vy, b.vx) - h0, math.tau))

    rig.behind_s, dropped0 = 0.0, rig.runner.dropped_s
    seen["seq"] = rig.command(kick=way).seq
    rig.run(1.2, every=watch)
    seen["turned"], seen["lag_s"], seen["dropped_s"] = turned[0], rig.behind_s, rig.runner.dropped_s - dropped0
    return seen


@pytest.mark.parametrize("way,heading", [("anticlockwise", 0.3), ("clockwise", -2.0)])
def test_the_simulated_kick_does_what_the_schema_says(rig, way, heading):
    sense = 1.0 if way == "anticlockwise" else -1.0
    for _ in range(4):  # a host too loaded to keep the physics at the firmware's real time: again
        seen = kick_once(rig, way, heading)
        if seen["lag_s"] < 0.02 and seen["dropped_s"] == 0.0:
            break
    release_s, release_turn, from_angle = seen["release"]
    speed, angle = seen["ball"]
    assert release_s == pytest.approx(KICK_RELEASE_S, abs=0.03)
    assert sense * release_turn == pytest.approx(KICK_RELEASE_TURN_RAD, abs=math.radians(6))
    assert speed == pytest.approx(KICK_BALL_SPEED_MPS, rel=0.1)
    assert sense * angle == pytest.approx(KICK_BALL_ANGLE_RAD, abs=math.radians(6))
    assert sense * from_angle == pytest.approx(KICK_RELEASE_TURN_RAD, abs=0.15)  # from the mouth, turned so far
    assert sense * seen["turned"] == pytest.approx(KICK_TURN_RAD, abs=math.radians(10))
    # still, the grabber open: it had its 600 ms of the board's time for a 400 ms travel; only the
    # simulated time a loaded host gave up (Runner: a lag over MAX_CATCH_UP_S) can be missing
    assert rig.robot.drive.power[:4] == [0, 0, 0, 0]
    assert rig.robot.drive.grabber >= 1.0 - GRABBER_RATE * seen["dropped_s"] - 1e-9, seen
    assert rig.gw.status().grabber == "open"
    parts = {e.part: e for e in rig.gw.status().primitives if e.seq == seen["seq"]}
    assert {p: e.state for p, e in parts.items()} == {"drive": "done", "grabber": "done"}
    assert parts["drive"].kind == parts["grabber"].kind == "kick"

"""Issue #18, 4: small turn_rate values did not move the robot at all (the motors' dead band).

Through the real gateway core, link and serial driver and the AVR firmware image in simavr, on
the simulator's default robot model (dead band, per-motor spread, lag): the smallest documented
turn rate (MIN_TURN_RATE_RPS) turns the robot at that rate, a smaller one at that rate too, and
a small turn beside a speed still turns it its way."""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import pytest

from schemas.messages import MIN_TURN_RATE_RPS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from simrig import SimRig  # noqa: E402


def rates(rig: SimRig, settle_s: float = 0.5, measure_s: float = 1.5, **cmd) -> tuple[float, float]:
    """Send `cmd` at 30 Hz; the robot's turn rate [rad/s] and speed [m/s] over `measure_s` after
    `settle_s` (simulated time)."""
    r, last, sent = rig.robot, [rig.robot.heading], [0.0]
    turned = [0.0]

    def send() -> None:
        now = time.monotonic()
        if now - sent[0] >= 1 / 30:
            sent[0] = now
            rig.command(**cmd)
        turned[0] += math.remainder(r.heading - last[0], math.tau)
        last[0] = r.heading

    rig.run(settle_s, every=send)
    turned[0], t0, x0, y0 = 0.0, rig.sim.time_s, r.x, r.y
    rig.run(measure_s, every=send)
    dt = rig.sim.time_s - t0
    return turned[0] / dt, math.hypot(r.x - x0, r.y - y0) / dt


@pytest.fixture(scope="module")
def rig():
    r = SimRig("simavr", pose=(0.0, 0.0, 0.3))
    try:
        r.wait_link()
        yield r
    finally:
        r.close()


@pytest.mark.parametrize("turn_rate", [MIN_TURN_RATE_RPS, -MIN_TURN_RATE_RPS, MIN_TURN_RATE_RPS / 8])
def test_the_smallest_documented_turn_rate_turns_the_robot(rig, turn_rate):
    turn, speed = rates(rig, turn_rate=turn_rate)
    assert turn == pytest.approx(math.copysign(MIN_TURN_RATE_RPS, turn_rate), rel=0.2)
    assert speed < 0.01  # on the spot


def test_a_small_turn_beside_a_speed_still_turns_the_robot(rig):
    """0.02 rad/s beside 0.3 m/s straight ahead: four whole powers that did not turn. Open loop,
    the motors' 2 % spread of gains curves a straight path by about as much, so the test compares
    +0.02 with -0.02 rad/s: the two differ by the two power steps the mixer adds (~0.043 rad/s)."""
    turns = []
    for turn_rate in (0.02, -0.02):
        rig.sim.place_robot(rig.robot.robot_id, -0.6, 0.0, 0.0)
        turn, speed = rates(rig, settle_s=0.4, measure_s=0.8, speed=0.3, turn_rate=turn_rate)
        assert speed == pytest.approx(0.3, rel=0.1)
        turns.append(turn)
    rig.command(stop=True)
    assert turns[0] - turns[1] == pytest.approx(0.043, abs=0.02), turns

"""Holonomic mixing against hand-computed powers, arbitration, primitives and calibration."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, strategies as st

from schemas.messages import PRIORITY_ESTOP, PRIORITY_STRATEGY, PRIORITY_TELEOP, MotionCommand
from services.arduino_gateway import primitives as prim
from venus import holonomic as mixing
from services.arduino_gateway.arbiter import Arbiter

# x (the specification's angle, degrees clockwise) -> powers of motors 0..3 (back-right,
# back-left, front-left, front-right), by hand:
# (cos(45-x), -sin(45-x), -cos(45-x), sin(45-x)) scaled to max |p| = 100.
HAND = {
    0: (100, -100, -100, 100),      # cos45 = sin45 = 0.7071
    45: (100, 0, -100, 0),          # cos0 = 1, sin0 = 0
    90: (100, 100, -100, -100),     # cos(-45) = .7071, sin(-45) = -.7071
    180: (-100, 100, 100, -100),    # cos(-135) = sin(-135) = -.7071
    30: (100, -27, -100, 27),       # cos15 = .9659, sin15 = .2588 -> .2588/.9659 = .268
    -60: (-27, -100, 27, 100),      # cos105 = -.2588, sin105 = .9659
}


@pytest.mark.parametrize("angle", sorted(HAND))
def test_mixing_matrix_against_hand_computed_powers(angle):
    # a Venus direction is anticlockwise, the matrix's x clockwise: direction = -x
    assert mixing.mix(math.radians(-angle), 1.0, 0.0) == list(HAND[angle])
    assert [round(p) for p in mixing.direction_powers(angle)] == list(HAND[angle])


def test_left_is_left():
    """Strafing to the robot's left (+90 degrees, anticlockwise): the front wheels (2, 3) push
    left-forward/left-back and the back ones the mirror, so the lateral components add up to +y."""
    assert mixing.mix(math.pi / 2, 1.0, 0.0) == [-100, -100, 100, 100]
    assert mixing.mix(-math.pi / 2, 1.0, 0.0) == [100, 100, -100, -100]
    assert mixing.spec_powers(math.pi / 2) == [-100, -100, 100, 100]


def test_half_speed_halves_and_turn_adds_the_same_to_every_wheel():
    assert mixing.mix(0.0, 0.5, 0.0) == [50, -50, -50, 50]
    assert mixing.mix(0.0, 0.0, 0.4) == [40, 40, 40, 40]
    assert mixing.mix(0.0, 0.5, 0.2) == [70, -30, -30, 70]
    assert mixing.mix(0.0, 1.0, 0.5) == [100, -33, -33, 100]  # 150,-50 scaled by 100/150


@given(d=st.floats(-10, 10), s=st.floats(0, 2), t=st.floats(-2, 2))
def test_powers_stay_in_range(d, s, t):
    p = mixing.mix(d, s, t)
    assert len(p) == 4 and all(-100 <= x <= 100 for x in p)


def cmd(source, priority=PRIORITY_STRATEGY, lease_ms=300, **kw):
    return MotionCommand(source=source, priority=priority, lease_ms=lease_ms, **kw)


def test_teleop_outranks_strategy_and_hands_back_when_its_lease_lapses():
    a = Arbiter(deadman_s=0.25)
    a.offer(cmd("strategy", speed=0.2), 0.0)
    a.offer(cmd("teleop", PRIORITY_TELEOP, speed=0.1), 0.01)
    assert a.decide(0.05).source.name == "teleop"
    a.offer(cmd("strategy", speed=0.2), 0.2)
    d = a.decide(0.3)  # teleop's lease (0.25 s) lapsed at 0.26
    assert d.source.name == "strategy" and "lapsed" in d.reason
    assert a.decide(0.46).source is None


def test_estop_outranks_everyone_and_the_deadman_caps_velocity_leases():
    a = Arbiter(deadman_s=0.25)
    a.offer(cmd("teleop", PRIORITY_TELEOP, lease_ms=5000, speed=0.3), 0.0)
    assert a.decide(0.3).source is None  # a 5 s lease on a velocity counts for 0.25 s
    a.offer(cmd("teleop", PRIORITY_TELEOP, speed=0.3), 1.0)
    a.offer(cmd("panic", PRIORITY_ESTOP, lease_ms=2000, stop=True), 1.0)
    d = a.decide(1.1)
    assert d.source.name == "panic" and "e-stop" in d.reason
    a.offer(cmd("strategy", move_cm=50, lease_ms=3000), 1.2)  # primitives keep their lease
    assert a.decide(3.5).source.name == "strategy"


def test_calibration_files_and_primitive_lines(tmp_path):
    cal, path = prim.Calibration.for_robot("no-such-robot")
    assert path.name == "default.yaml" and cal == prim.Calibration()
    f = tmp_path / "r.yaml"
    f.write_text("units_per_cm: 10\nunits_offset_cm: 5\nunits_per_deg: 2\nmove_power: 50\n")
    cal = prim.Calibration.load(f)
    assert prim.move_cm(cal, 30) == [("R", (305, 0, 50, 1, -50, 2, -50, 3, 50))]
    assert prim.move_cm(cal, -30) == [("R", (305, 0, -50, 1, 50, 2, 50, 3, -50))]
    assert prim.rotate_deg(cal, 90) == [("R", (180, 0, 60, 1, 60, 2, 60, 3, 60))]
    assert prim.rotate_deg(cal, -45) == [("R", (90, 0, -60, 1, -60, 2, -60, 3, -60))]
    assert prim.grabber(cal, "open") == [("M", (600, 4, 100))]
    assert prim.grabber(cal, "close") == [("M", (600, 4, -100))]
    assert prim.kick(cal, "clockwise") == [("M", (600, 4, 100)), ("R", (200, 0, -100, 1, -100, 2, -100, 3, -100))]
    f.write_text("units_per_inch: 3\n")
    with pytest.raises(ValueError):
        prim.Calibration.load(f)

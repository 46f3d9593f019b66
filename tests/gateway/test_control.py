"""Holonomic mixing against hand-computed powers, arbitration, primitives and calibration."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, strategies as st

from schemas.messages import MIN_TURN_RATE_RPS, PRIORITY_ESTOP, PRIORITY_STRATEGY, PRIORITY_TELEOP, MotionCommand
from services.arduino_gateway import primitives as prim
from venus import holonomic as mixing
from venus.drive import DriveSpec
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


D = DriveSpec()  # the default drive: 0.70 m/s wheels, 5 % dead band, wheels at the corners


def top(powers):
    """Powers scaled so that max |p| = 100 (the matrix's normalisation), to compare directions."""
    peak = max(abs(p) for p in powers)
    return [round(100 * p / peak) for p in powers]


@pytest.mark.parametrize("angle", sorted(HAND))
def test_mixing_matrix_against_hand_computed_powers(angle):
    # a Venus direction is anticlockwise, the matrix's x clockwise: direction = -x
    assert [round(p) for p in mixing.direction_powers(angle)] == list(HAND[angle])
    # the mixer gives the same powers for motors without a dead band, at full power
    fast = mixing.velocity(DriveSpec(dead_band_pct=0.0), math.radians(-angle), 5.0, 0.0)
    assert fast.saturated and fast.powers == list(HAND[angle])


def test_left_is_left():
    """Strafing to the robot's left (+90 degrees, anticlockwise): the front wheels (2, 3) push
    left-forward/left-back and the back ones the mirror, so the lateral components add up to +y."""
    assert mixing.velocity(D, math.pi / 2, 5.0, 0.0).powers == [-100, -100, 100, 100]
    assert mixing.velocity(D, -math.pi / 2, 5.0, 0.0).powers == [100, 100, -100, -100]
    assert mixing.spec_powers(math.pi / 2) == [-100, -100, 100, 100]


def test_speeds_are_metres_per_second_in_every_direction():
    """Issue #11: 0.30 m/s ahead did 0.44-0.47 m/s (axes 1.57x, diagonals 1.10x): the mixing is
    now normalised by direction. Wheel speed 0.3 * cos 45 = 0.2121 m/s ahead -> power
    5 + 95 * 0.2121 / 0.7 = 33.8; on the diagonal only two wheels, at 0.3 m/s -> 45.7."""
    assert mixing.velocity(D, 0.0, 0.3, 0.0) == mixing.Mix([34, -34, -34, 34], False, 1.0)
    assert mixing.velocity(D, math.pi / 4, 0.3, 0.0).powers == [0, -46, 0, 46]
    for direction in (0.0, 0.4, math.pi / 4, 2.0, -2.9):
        mix = mixing.velocity(D, direction, 0.3, 0.0)
        vx, vy, w = D.twist([D.speed_of(p) for p in mix.powers])
        assert math.hypot(vx, vy) == pytest.approx(0.3, rel=0.03) and abs(w) < 0.02
        assert math.atan2(vy, vx) == pytest.approx(direction, abs=math.radians(2))
    # 1 rad/s on the spot: 0.085 m/s at each wheel -> 5 + 95 * 0.085 / 0.7 = 16.5: two opposite
    # wheels at 17 and the other two at 16 turn at 0.997 rad/s, with no drift (issue #18: the
    # powers whose motion is nearest the one asked; each wheel rounded alone gave 1.03 rad/s)
    assert mixing.velocity(D, 0.0, 0.0, 1.0).powers == [17, 16, 17, 16]
    assert mixing.velocity(D, 0.0, 0.0, -1.0).powers == [-17, -16, -17, -16]
    assert twist(mixing.velocity(D, 0.0, 0.0, 1.0).powers) == pytest.approx((0.0, 0.0, 1.0), abs=0.004)


def test_commands_beyond_the_robot_keep_their_direction_and_say_saturated():
    assert D.top_speed(0.0) == pytest.approx(0.99, abs=0.005) and D.top_speed(math.pi / 4) == pytest.approx(0.70)
    ok = mixing.velocity(D, 0.0, 0.98, 0.0)
    assert not ok.saturated and ok.scale == 1.0
    over = mixing.velocity(D, 0.5, 2.0, 3.0)
    assert over.saturated and 0 < over.scale < 1 and max(abs(p) for p in over.powers) == 100
    vx, vy, w = D.twist([D.speed_of(p) for p in over.powers])
    assert math.atan2(vy, vx) == pytest.approx(0.5, abs=math.radians(2))  # the direction is kept
    assert w / math.hypot(vx, vy) == pytest.approx(3.0 / 2.0, rel=0.05)  # and the turn-to-speed ratio


def test_small_commands_are_lifted_above_the_dead_band():
    """A wanted speed never rounds to a still wheel: 1 cm/s and 0.05 rad/s still move."""
    assert mixing.velocity(D, 0.0, 0.01, 0.0).powers == [6, -6, -6, 6]
    assert mixing.velocity(D, 0.0, 0.0, 0.05).powers == [6, 6, 6, 6]
    assert D.power_for(0.0) == 0 and D.speed_of(D.min_power) > 0 and D.speed_of(D.min_power - 1) == 0


def twist(powers):
    return D.twist([D.speed_of(p) for p in powers])


@given(d=st.floats(-math.pi, math.pi), s=st.floats(0.0, 1.0).filter(lambda s: s == 0 or s >= mixing.NOISE),
       t=st.floats(-3.0, 3.0).filter(lambda t: t == 0 or abs(t) >= mixing.NOISE))
def test_the_powers_make_the_motion_nearest_the_one_asked(d, s, t):
    """Issue #18: whole powers rounded each wheel on its own, and 0.02 rad/s beside 0.3 m/s gave
    four powers that did not turn. The mixer now picks, among each wheel's two roundings, the
    powers whose motion is nearest the one asked: never farther than the wheels rounded alone."""
    mix = mixing.velocity(D, d, s, t)
    want = (s * math.cos(d) * mix.scale, s * math.sin(d) * mix.scale, t * mix.scale)
    alone = [D.power_for(w * mix.scale) for w in D.wheel_speeds(s * math.cos(d), s * math.sin(d), t)]

    def err(powers):
        vx, vy, w = twist(powers)
        return (vx - want[0]) ** 2 + (vy - want[1]) ** 2 + ((w - want[2]) * D.wheel_base_m) ** 2
    assert err(mix.powers) <= err(alone) + 1e-12
    assert all(abs(p - q) <= 1 for p, q in zip(mix.powers, alone))  # one step at most from the plain rounding
    assert all((p == 0) == (q == 0) for p, q in zip(mix.powers, alone))  # never into the dead band, nor out


def test_a_small_turn_beside_a_speed_is_not_rounded_away():
    assert twist(mixing.velocity(D, 0.0, 0.3, 0.0).powers)[2] == 0.0
    for t in (0.02, -0.02, 0.05):  # the wheels' nearest turns beside 0.3 m/s: 0.022 and 0.043 rad/s
        vx, vy, w = twist(mixing.velocity(D, 0.0, 0.3, t).powers)
        assert w * t > 0 and abs(w - t) < 0.011 and vx == pytest.approx(0.3, abs=0.01) and abs(vy) < 0.01


def test_the_smallest_documented_turn_rate_is_the_default_drives():
    assert D.speed_of(D.min_power) / D.wheel_base_m == pytest.approx(MIN_TURN_RATE_RPS, abs=5e-4)
    assert mixing.velocity(D, 0.0, 0.0, MIN_TURN_RATE_RPS).powers == [D.min_power] * 4
    assert mixing.velocity(D, 0.0, 0.0, -MIN_TURN_RATE_RPS / 10).powers == [-D.min_power] * 4


@given(d=st.floats(-math.pi, math.pi), s=st.floats(0, 5), t=st.floats(-50, 50))
def test_powers_stay_in_range(d, s, t):
    mix = mixing.velocity(D, d, s, t)
    assert len(mix.powers) == 4 and all(-100 <= x <= 100 for x in mix.powers) and 0 < mix.scale <= 1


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
    # 2 * 90 - 23.5 (the default offset: the simulated robot's run-on after the stop)
    assert prim.rotate_deg(cal, 90) == [("R", (156, 0, 60, 1, 60, 2, 60, 3, 60))]
    assert prim.rotate_deg(cal, -45) == [("R", (66, 0, -60, 1, -60, 2, -60, 3, -60))]
    assert prim.grabber(cal, "open") == [("M", (600, 4, 100))]
    assert prim.grabber(cal, "close") == [("M", (600, 4, -100))]
    assert prim.kick(cal, "clockwise") == [("M", (600, 4, 100)), ("R", (200, 0, -100, 1, -100, 2, -100, 3, -100))]
    # left out, the units per cm and per degree come from the drive's geometry
    derived = prim.Calibration().for_drive(DriveSpec())
    assert derived.units_per_cm == pytest.approx(8.44, abs=0.01) and derived.units_per_deg == pytest.approx(1.771, abs=0.001)
    assert cal.for_drive(DriveSpec()).units_per_cm == 10
    f.write_text("max_speed_mps: 0.6\n")
    with pytest.raises(ValueError, match="drive description"):
        prim.Calibration.load(f)
    f.write_text("units_per_inch: 3\n")
    with pytest.raises(ValueError):
        prim.Calibration.load(f)

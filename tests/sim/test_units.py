"""True units in the simulator: the gateway's mixer (venus/holonomic.py through the gateway's
primitives.velocity, with the robot's drive description) drives the simulator's default robot
model (dead band, per-motor spread, lag, acceleration limit), headless.

Issue #11: asked for 0.30 m/s straight ahead, a simulated robot did 0.44-0.47 m/s (1.57x along
its axes, 1.10x on the diagonals), and 1.0 rad/s gave 1.74-1.9 rad/s.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from services.arduino_gateway import primitives as prim
from services.sim.engine import SimConfig, Simulation
from services.sim.motors import MotorParams
from venus.drive import DriveSpec

RID = "yellow-green"
DRIVE = DriveSpec.for_robot(RID)  # what the gateway of this robot mixes with
SETTLE_S = 0.35  # the wheels reach their speed (lag 0.08 s, acceleration limit 5 m/s^2)
MEASURE_S = 0.5


def wrap(a: float) -> float:
    return math.remainder(a, math.tau)


def measure(seed: int, direction: float, speed: float, turn_rate: float):
    """Command through the gateway's mixer; returns (pitch speed, direction of travel relative to
    the robot's mean heading, turn rate) over MEASURE_S after SETTLE_S, and the mix."""
    sim = Simulation(SimConfig(motors=MotorParams(), seed=seed))
    for other in sim.robot_ids:
        if other != RID:
            sim.lift(other)
    sim.place_ball(1.2, 0.9)
    sim.place_robot(RID, 0.0, 0.0, 0.3 * seed)  # any heading: the direction is relative to the robot's front
    mix = prim.velocity(DRIVE, direction, speed, turn_rate)
    sim.set_powers(RID, mix.powers)
    sim.run(SETTLE_S)
    r = sim.robot(RID)
    x0, y0, t0 = r.x, r.y, sim.time_s
    turned, last, headings = 0.0, r.heading, []
    for _ in range(int(round(MEASURE_S / 0.02))):  # small steps: the heading is unwrapped
        sim.run(0.02)
        turned += wrap(r.heading - last)
        last = r.heading
        headings.append(r.heading)
    dt = sim.time_s - t0
    moved = math.atan2(r.y - y0, r.x - x0)
    mean_heading = math.atan2(np.mean(np.sin(headings)), np.mean(np.cos(headings)))
    return math.hypot(r.x - x0, r.y - y0) / dt, wrap(moved - mean_heading), turned / dt, mix


DIRECTIONS = [math.radians(a) for a in range(-180, 180, 30)] + [math.radians(a) for a in (45, -135, 10, 100)]


@pytest.mark.parametrize("direction", DIRECTIONS, ids=lambda d: f"{math.degrees(d):.0f}deg")
def test_speed_and_direction_are_true_from_a_slow_crawl_to_the_top_speed(direction):
    top = DRIVE.top_speed(direction)
    for i, speed in enumerate(np.linspace(0.1, top, 5)):
        got, moved, turn, mix = measure(i, direction, float(speed), 0.0)
        assert not mix.saturated
        assert got == pytest.approx(speed, rel=0.10), (math.degrees(direction), speed, got)
        assert abs(math.degrees(wrap(moved - direction))) < 5.0, (math.degrees(direction), speed, math.degrees(moved))
        assert abs(turn) < 0.25  # open loop: the motors' 2 % spread of gains curves the path a little


@pytest.mark.parametrize("turn_rate", [0.5, 1.0, -1.0, 3.0, -6.0, 0.9 * DRIVE.top_turn_rate])
def test_turn_rate_is_true(turn_rate):
    _, _, turn, mix = measure(3, 0.0, 0.0, turn_rate)
    assert not mix.saturated and turn == pytest.approx(turn_rate, rel=0.10)


@pytest.mark.parametrize("turn_rate", [0.05, 0.2, -0.3])
def test_slow_turns_are_within_one_power_step(turn_rate):
    """Powers are whole percent: one step is 0.7 / 95 = 7.4 mm/s of wheel speed, 0.087 rad/s of
    turn. Below about 0.45 rad/s the rounding is more than 10 %, never more than half a step."""
    _, _, turn, mix = measure(4, 0.0, 0.0, turn_rate)
    assert all(mix.powers) and turn == pytest.approx(turn_rate, abs=0.05)


def test_turning_while_driving_keeps_both_rates():
    """0.4 m/s with 1 rad/s: the path curves, its speed and the turn rate stay what was asked."""
    got, _, turn, _ = measure(5, 0.7, 0.4, 1.0)
    assert got == pytest.approx(0.4, rel=0.10) and turn == pytest.approx(1.0, rel=0.10)


@pytest.mark.parametrize("direction", [0.0, math.pi / 4, 2.0])
def test_beyond_the_top_speed_the_direction_is_kept_and_saturated_said(direction):
    got, moved, _, mix = measure(7, direction, 3.0, 0.0)
    assert mix.saturated and mix.scale == pytest.approx(DRIVE.top_speed(direction) / 3.0)
    assert got == pytest.approx(DRIVE.top_speed(direction), rel=0.10)
    assert abs(math.degrees(wrap(moved - direction))) < 5.0

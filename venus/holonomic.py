"""Holonomic drive: a wanted direction, speed and turn rate -> four drive motor powers.

The specification's section 2.1, with x the angle between the wanted direction and the robot's
heading:

    (m0, m1, m2, m3) = [[1, 0], [0, -1], [-1, 0], [0, 1]] . (cos(45 - x), sin(45 - x))

each power then scaled by 100 / max |power|. Motors as in the facts file: back-right 0,
back-left 1, front-left 2, front-right 3, labelled clockwise from the back right. Straight ahead
(x = 0) is (100, -100, -100, 100): the right-hand wheels drive forward at positive power, the
left-hand ones at negative power.

The sign of x: because the wheels are numbered clockwise, the matrix's x is measured clockwise
(the original team measured angles in image coordinates, y down). Venus's directions are
anticlockwise (pitch frame, y up), so x = -direction: a wanted direction of +90 degrees (left)
gives (-100, -100, 100, 100), and the robot strafes to its left. The simulator's physics and the
gateway both use this one module, so they cannot disagree.

Rotation adds the same power to all four wheels: +t on every wheel turns the robot anticlockwise.

`velocity(drive, direction, speed, turn_rate)` is the one mixer for commands in true units (m/s,
rad/s): the same directions as the matrix, each wheel's speed from the robot's drive description
(venus/drive.py), so a speed is a speed whatever the direction. Shared by
services/arduino_gateway (commands -> powers) and services/sim (headless controllers).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from venus.drive import DriveSpec

NOISE = 1e-6  # a speed [m/s] or turn rate [rad/s] below this is rounding noise of a zero, not a wish

# Rows of the specification's matrix, one per motor 0..3.
MATRIX = ((1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0))


def direction_powers(x_deg: float) -> list[float]:
    """The specification's matrix product for its angle x (degrees, clockwise from the robot's
    front), scaled so that max |power| = 100."""
    c = math.cos(math.radians(45.0 - x_deg))
    s = math.sin(math.radians(45.0 - x_deg))
    raw = [a * c + b * s for a, b in MATRIX]
    peak = max(abs(p) for p in raw)
    return [100.0 * p / peak for p in raw]


def spec_powers(direction_rad: float, scale: float = 100.0) -> list[int]:
    """Whole powers for a direction relative to the robot's front [rad, anticlockwise], the
    largest |power| being `scale` (the original: 100)."""
    return [int(round(p * scale / 100.0)) for p in direction_powers(-math.degrees(direction_rad))]


@dataclass(frozen=True)
class Mix:
    """Drive motor powers for a velocity command, and whether it had to be scaled down."""

    powers: list[int]  # motors 0..3, -100..100
    saturated: bool  # the command asked more than the robot can do
    scale: float  # the factor the command was scaled by (1: as asked)


def velocity(drive: DriveSpec, direction_rad: float, speed_mps: float, turn_rate_rps: float) -> Mix:
    """The one mixer: a velocity in true units -> powers (-100..100) for motors 0..3.

    direction_rad: direction of travel relative to the robot's front, anticlockwise [rad];
    speed_mps: speed over the pitch [m/s], the same in every direction; turn_rate_rps:
    anticlockwise [rad/s]. Each wheel's surface speed comes from the drive's geometry (the
    specification's matrix, normalised by direction: a diagonal takes two wheels, an axis all
    four), then its power from the motor model (lifted above the dead band). A command beyond
    what the wheels can do is scaled down as a whole, so it keeps its direction and its
    turn-to-speed ratio, and says `saturated`. A non-zero turn_rate always turns the robot, and
    a non-zero speed always moves it, in the sense asked: at least one power step of the wheels,
    whatever else the command asks (the smallest turn: 0.087 rad/s on the spot, ~0.02-0.04
    rad/s beside a speed, with the default drive); below NOISE a value is taken as 0.
    """
    speed_mps = speed_mps if speed_mps >= NOISE else 0.0
    turn_rate_rps = turn_rate_rps if abs(turn_rate_rps) >= NOISE else 0.0
    c, s = math.cos(direction_rad), math.sin(direction_rad)
    wheels = drive.wheel_speeds(speed_mps * c, speed_mps * s, turn_rate_rps)
    peak = max(abs(w) for w in wheels)
    scale = 1.0
    if peak > drive.max_wheel_speed_mps * (1 + 1e-9):
        scale = drive.max_wheel_speed_mps / peak
    wanted = [w * scale for w in wheels]
    powers = [drive.power_for(w) for w in wanted]
    # Whole powers round each wheel on its own: a small turn (or speed) beside a larger motion
    # can round away (0.02 rad/s at 0.3 m/s straight ahead gave four powers that do not turn).
    # A motion asked keeps its sense: the fewest, least costly one-step changes that restore it.
    dirs = drive.wheel_dirs
    sxx, syy = sum(ux * ux for ux, _ in dirs), sum(uy * uy for _, uy in dirs)
    if turn_rate_rps:
        _keep_sense(drive, wanted, powers, [1.0] * len(dirs), math.copysign(1.0, turn_rate_rps))
    if speed_mps > 0:
        _keep_sense(drive, wanted, powers, [ux * c / sxx + uy * s / syy for ux, uy in dirs], 1.0)
    return Mix(powers, scale < 1.0, scale)


def _keep_sense(drive: DriveSpec, wanted: list[float], powers: list[int], grad: list[float], sense: float) -> None:
    """Step wheels one power at a time (over the dead band) until the component of the motion
    whose gradient over the wheel speeds is `grad` has the sign `sense`; each step is the one
    adding the least rounding error for what it gains. Changes `powers` in place."""
    def component() -> float:
        return sense * sum(g * drive.speed_of(p) for g, p in zip(grad, powers))

    for _ in range(2 * len(powers)):
        if component() > 1e-12:
            return
        best, best_cost = None, math.inf
        for i, (g, p) in enumerate(zip(grad, powers)):
            step = 1 if g * sense > 0 else -1
            if abs(g) < 1e-9 or abs(p + step) > 100:
                continue
            q = p + step
            if abs(q) <= drive.dead_band_pct:  # across the dead band: to the first power that turns
                q = 0 if abs(p) > drive.dead_band_pct else int(math.copysign(drive.min_power, step))
            gain = abs(g) * abs(drive.speed_of(q) - drive.speed_of(p))
            if gain <= 0:
                continue
            target = wanted[i]
            cost = (abs(drive.speed_of(q) - target) - abs(drive.speed_of(p) - target)) / gain
            if cost < best_cost:
                best, best_cost = (i, q), cost
        if best is None:
            return
        powers[best[0]] = best[1]

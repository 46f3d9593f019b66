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

import itertools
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
    turn-to-speed ratio, and says `saturated`. The whole powers are those whose motion is nearest
    the one asked (a small turn beside a speed is not rounded away): the smallest turn is
    0.087 rad/s on the spot (every wheel one step over the dead band), and beside a speed the
    turn goes in steps of ~0.022 rad/s (one wheel's power step), with the default drive. Below
    NOISE a speed or turn rate is taken as 0.
    """
    speed_mps = speed_mps if speed_mps >= NOISE else 0.0
    turn_rate_rps = turn_rate_rps if abs(turn_rate_rps) >= NOISE else 0.0
    c, s = math.cos(direction_rad), math.sin(direction_rad)
    wheels = drive.wheel_speeds(speed_mps * c, speed_mps * s, turn_rate_rps)
    peak = max(abs(w) for w in wheels)
    scale = 1.0
    if peak > drive.max_wheel_speed_mps * (1 + 1e-9):
        scale = drive.max_wheel_speed_mps / peak
    return Mix(_nearest_powers(drive, [w * scale for w in wheels]), scale < 1.0, scale)


def _nearest_powers(drive: DriveSpec, wanted: list[float]) -> list[int]:
    """Whole powers for the wanted wheel speeds [m/s] whose motion (drive.twist) is nearest the
    wanted one: each wheel rounds down or up (never into the dead band: a wheel asked to turn
    turns, drive.power_for), the 16 combinations compared by the error of the robot's velocity
    and of its turn (as the wheels' surface speed, x wheel_base_m).

    Rounding each wheel on its own can round a small part of the motion away: 0.02 rad/s beside
    0.3 m/s straight ahead gave four powers that do not turn (the nearest turn the wheels can
    make there is 0.022 rad/s, which this picks)."""
    options = []
    for w in wanted:
        p = drive.power_for(w)
        if p == 0:
            options.append((0,))
            continue
        frac = min(abs(w) / drive.max_wheel_speed_mps, 1.0)
        exact = drive.dead_band_pct + frac * (100.0 - drive.dead_band_pct)
        lo = max(int(math.floor(exact)), drive.min_power)
        hi = min(max(int(math.ceil(exact)), drive.min_power), 100)
        options.append(tuple(sorted({int(math.copysign(lo, w)), int(math.copysign(hi, w))}, key=lambda q: q != p)))
    vx, vy, om = drive.twist(wanted)
    b = drive.wheel_base_m
    best, best_err = None, math.inf
    speeds = [{q: drive.speed_of(q) for q in opts} for opts in options]  # (each power's speed once)
    for combo in itertools.product(*options):
        tx, ty, tw = drive.twist([s[q] for s, q in zip(speeds, combo)])
        err = (tx - vx) ** 2 + (ty - vy) ** 2 + ((tw - om) * b) ** 2
        if err < best_err - 1e-15:  # ties: the first, each wheel's own rounding
            best, best_err = combo, err
    return list(best)

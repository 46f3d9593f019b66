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
Shared by services/arduino_gateway (commands -> powers) and services/sim (headless controllers).
"""
from __future__ import annotations

import math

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


def mix(direction_rad: float, speed_frac: float, turn_frac: float) -> list[int]:
    """Powers (-100..100) for motors 0..3.

    direction_rad: wanted direction relative to the robot's front, anticlockwise [rad];
    speed_frac: translation as a fraction of full speed, 0..1 (clipped);
    turn_frac: rotation as a fraction of full turn power, -1..1, anticlockwise positive (clipped).
    If translation and turn together ask for more than 100 somewhere, all four are scaled down
    together, so the direction of travel is kept.
    """
    speed_frac = min(max(speed_frac, 0.0), 1.0)
    turn_frac = min(max(turn_frac, -1.0), 1.0)
    if speed_frac > 0.0:
        base = [p * speed_frac for p in direction_powers(-math.degrees(direction_rad))]
    else:
        base = [0.0] * 4
    powers = [p + 100.0 * turn_frac for p in base]
    peak = max(abs(p) for p in powers)
    if peak > 100.0:
        powers = [p * 100.0 / peak for p in powers]
    return [int(round(p)) for p in powers]

"""The mixer (venus.holonomic.velocity) picks the same powers as its plain definition: for each
wheel the power rounded down or up, the combination whose motion (the least-squares twist of
the four wheel speeds) is nearest the one asked, the first of a tie. The mixer computes each
power's speed once and the drive's geometry once (it runs on every command, between its
arrival and its write to the serial port); this test computes everything afresh, the way the
definition reads, over a sweep of commands and two drives."""
from __future__ import annotations

import itertools
import math

import numpy as np

from venus import holonomic
from venus.drive import DriveSpec


def plain_twist(drive: DriveSpec, speeds) -> tuple[float, float, float]:
    dirs = [(-math.sin(math.radians(a)), math.cos(math.radians(a))) for a in drive.wheel_angles_deg]
    sxx = sum(ux * ux for ux, _ in dirs)
    syy = sum(uy * uy for _, uy in dirs)
    vx = sum(s * ux for s, (ux, _) in zip(speeds, dirs)) / sxx
    vy = sum(s * uy for s, (_, uy) in zip(speeds, dirs)) / syy
    return vx, vy, sum(speeds) / (len(dirs) * drive.wheel_base_m)


def plain_powers(drive: DriveSpec, direction: float, speed: float, turn: float) -> list[int]:
    speed = speed if speed >= holonomic.NOISE else 0.0
    turn = turn if abs(turn) >= holonomic.NOISE else 0.0
    wanted = drive.wheel_speeds(speed * math.cos(direction), speed * math.sin(direction), turn)
    peak = max(abs(w) for w in wanted)
    if peak > drive.max_wheel_speed_mps * (1 + 1e-9):
        scale = drive.max_wheel_speed_mps / peak
        wanted = [w * scale for w in wanted]
    options = []
    for w in wanted:
        p = drive.power_for(w)
        if p == 0:
            options.append((0,))
            continue
        exact = drive.dead_band_pct + min(abs(w) / drive.max_wheel_speed_mps, 1.0) * (100.0 - drive.dead_band_pct)
        lo = max(int(math.floor(exact)), drive.min_power)
        hi = min(max(int(math.ceil(exact)), drive.min_power), 100)
        options.append(tuple(sorted({int(math.copysign(lo, w)), int(math.copysign(hi, w))}, key=lambda q: q != p)))
    vx, vy, om = plain_twist(drive, wanted)
    best, best_err = None, math.inf
    for combo in itertools.product(*options):
        tx, ty, tw = plain_twist(drive, [drive.speed_of(q) for q in combo])
        err = (tx - vx) ** 2 + (ty - vy) ** 2 + ((tw - om) * drive.wheel_base_m) ** 2
        if err < best_err - 1e-15:
            best, best_err = combo, err
    return list(best)


def test_the_mixer_picks_the_powers_its_definition_picks():
    rng = np.random.default_rng(13)
    drives = [DriveSpec(), DriveSpec(wheel_angles_deg=(-120.0, 130.0, 50.0, -60.0), dead_band_pct=8.0,
                                     max_wheel_speed_mps=0.9, wheel_base_m=0.07)]
    cases = [(float(d), float(s), float(t)) for d, s, t in zip(rng.uniform(-math.pi, math.pi, 1500),
                                                               rng.uniform(0.0, 1.2, 1500),
                                                               rng.uniform(-3.0, 3.0, 1500))]
    cases += [(0.0, 0.3, 0.02), (math.pi / 4, 0.3, 0.0), (0.0, 0.0, 0.087), (0.0, 0.0, 0.0), (1.0, 1e-6, 0.0)]
    for drive in drives:
        for d, s, t in cases:
            assert holonomic.velocity(drive, d, s, t).powers == plain_powers(drive, d, s, t), (drive, d, s, t)

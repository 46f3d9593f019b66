"""Per-robot calibration and the primitive motions (the Milestone Venus layer) as protocol lines.

Every function returns the (letter, params) commands to send, in order; nothing here talks to a
port. Signs: a positive move_cm goes forward, a positive rotate_deg turns anticlockwise (the
original prompt's `c DEG` turned clockwise: send a negative angle for that).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path

import yaml

from venus import holonomic
from venus.drive import DriveSpec
from services.arduino_gateway.protocol import load_spec

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"

Cmd = tuple[str, tuple[int, ...]]


@dataclass(frozen=True)
class Calibration:
    """See robots/default.yaml for what each value means and its unit."""

    refresh_s: float = 0.08
    watchdog_ms: int = 200
    units_per_cm: float | None = None  # None: from the drive description (for_drive)
    units_offset_cm: float = -38.0
    units_per_deg: float | None = None
    units_offset_deg: float = -23.5
    move_power: int = 80
    rotate_power: int = 60
    grabber_open_power: int = 100
    grabber_close_power: int = -100
    grabber_ms: int = 600
    kick_spin_units: int = 200
    kick_spin_power: int = 100
    ball_threshold: int = 100
    ball_poll_hz: float = 5.0

    def __post_init__(self) -> None:
        for name in ("units_per_cm", "units_per_deg", "refresh_s"):
            if getattr(self, name) is not None and not getattr(self, name) > 0:
                raise ValueError(f"calibration: {name} must be > 0, not {getattr(self, name)}")
        for name in ("move_power", "rotate_power", "grabber_open_power", "grabber_close_power", "kick_spin_power"):
            if not -100 <= getattr(self, name) <= 100:
                raise ValueError(f"calibration: {name} must be in -100..100")

    def for_drive(self, drive: DriveSpec) -> "Calibration":
        """The encoder units per cm and per degree that the file leaves out, from the robot's
        geometry: a wheel travels cos 45 of a forward move (all four alike), and wheel_base_m x
        the angle of a rotation on the spot."""
        per_cm = 0.01 * sum(abs(ux) for ux, _ in drive.wheel_dirs) / len(drive.wheel_dirs) * drive.counts_per_m
        per_deg = math.radians(1.0) * drive.wheel_base_m * drive.counts_per_m
        return replace(self, units_per_cm=self.units_per_cm or per_cm, units_per_deg=self.units_per_deg or per_deg)

    @classmethod
    def load(cls, path: str | Path) -> "Calibration":
        data = yaml.safe_load(Path(path).read_text()) or {}
        known = {f.name: f.type for f in fields(cls)}
        moved = set(data) & {"max_speed_mps", "max_turn_rps"}
        if moved:
            raise ValueError(f"{path}: {sorted(moved)} are gone: speeds are true m/s and rad/s now, from the "
                             f"robot's drive description (venus/robots/<robot>.yaml: max_wheel_speed_mps, "
                             f"dead_band_pct, wheel geometry)")
        unknown = set(data) - set(known)
        if unknown:
            raise ValueError(f"{path}: unknown calibration keys {sorted(unknown)}")
        return cls(**{k: (int(v) if known[k] in ("int", int) else float(v)) for k, v in data.items()})

    @classmethod
    def for_robot(cls, robot: str, path: str | None = None) -> tuple["Calibration", Path]:
        """The --calibration file, else robots/<robot>.yaml, else robots/default.yaml."""
        candidates = [Path(path)] if path else [ROBOTS_DIR / f"{robot}.yaml", ROBOTS_DIR / "default.yaml"]
        for p in candidates:
            if p.exists() or path:
                return cls.load(p), p
        return cls(), Path("<defaults>")


def _units(amount: float, per: float | None, offset: float) -> int:
    if per is None:
        raise ValueError("calibration: units per cm/degree not known (Calibration.for_drive fills them in)")
    limit = load_spec().values["units"][1]
    return int(min(max(round(per * abs(amount) + offset), 0), limit))


def _drive(powers: list[int]) -> tuple[int, ...]:
    return tuple(v for m, p in zip(load_spec().drive_motors, powers) for v in (m, p))


def velocity(drive: DriveSpec, direction: float, speed: float, turn_rate: float) -> holonomic.Mix:
    """Motor powers 0..3 for a velocity command (rad, m/s, rad/s), through the robot's drive."""
    return holonomic.velocity(drive, direction, speed, turn_rate)


def move_cm(cal: Calibration, cm: float) -> list[Cmd]:
    """Forward (cm > 0) or back by R on the encoders."""
    units = _units(cm, cal.units_per_cm, cal.units_offset_cm)
    if units == 0:
        return []
    powers = holonomic.direction_powers(0.0 if cm > 0 else 180.0)
    return [("R", (units, *_drive([int(round(p * cal.move_power / 100.0)) for p in powers])))]


def rotate_deg(cal: Calibration, deg: float) -> list[Cmd]:
    """Rotate on the spot by R; anticlockwise for deg > 0."""
    units = _units(deg, cal.units_per_deg, cal.units_offset_deg)
    if units == 0:
        return []
    p = int(math.copysign(abs(cal.rotate_power), deg))
    return [("R", (units, *_drive([p] * 4)))]


def grabber(cal: Calibration, action: str) -> list[Cmd]:
    """Open or close: a timed M on the grabber motor (it has no encoder)."""
    if action == "none":
        return []
    power = cal.grabber_open_power if action == "open" else cal.grabber_close_power
    return [("M", (cal.grabber_ms, load_spec().grabber_motor, power))]


def kick_spin(cal: Calibration, direction: str) -> list[Cmd]:
    """The kick's spin: an R of kick_spin_units on the four wheels, clockwise or anticlockwise."""
    if direction == "none":
        return []
    p = abs(cal.kick_spin_power) * (1 if direction == "anticlockwise" else -1)
    return [("R", (cal.kick_spin_units, *_drive([p] * 4)))]


def kick(cal: Calibration, direction: str) -> list[Cmd]:
    """The spin kick (MotionCommand.kick): the grabber opens and the robot spins at once, so the
    ball leaves the mouth with the spin's speed (the core sends the two as separate parts)."""
    if direction == "none":
        return []
    return grabber(cal, "open") + kick_spin(cal, direction)


def stop() -> list[Cmd]:
    return [("S", ())]


def run_forever(powers: list[int]) -> list[Cmd]:
    return [("V", _drive(powers))]

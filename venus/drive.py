"""The drive of one robot: wheel geometry, motor top speed, dead band. One description per robot,
read by the gateway (speeds -> powers, venus/holonomic.py) and by the simulator (its motor model),
so the two cannot disagree about what 0.3 m/s is.

    drive = DriveSpec.for_robot("yellow-green")   # venus/robots/yellow-green.yaml, else default.yaml
    drive.top_speed(0.0)                          # fastest straight ahead [m/s]
    drive.power_for(0.2)                          # the power that turns a wheel at 0.2 m/s

Motor model (the simulator's, and what the gateway inverts): a wheel's surface speed is 0 for
|power| <= dead_band_pct, then linear up to max_wheel_speed_mps at power 100.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property
from pathlib import Path

import yaml

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"


@dataclass(frozen=True)
class DriveSpec:
    """See venus/robots/default.yaml for each value's meaning and unit."""

    wheel_radius_m: float = 0.024
    wheel_base_m: float = 0.085
    wheel_angles_deg: tuple[float, ...] = (-135.0, 135.0, 45.0, -45.0)
    max_wheel_speed_mps: float = 0.70
    dead_band_pct: float = 5.0
    encoder_counts_per_rev: float = 180.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "wheel_angles_deg", tuple(float(a) for a in self.wheel_angles_deg))
        for name in ("wheel_radius_m", "wheel_base_m", "max_wheel_speed_mps", "encoder_counts_per_rev"):
            if not getattr(self, name) > 0:
                raise ValueError(f"drive: {name} must be > 0, not {getattr(self, name)}")
        if not 0 <= self.dead_band_pct < 100:
            raise ValueError(f"drive: dead_band_pct must be in 0..100, not {self.dead_band_pct}")
        if len(self.wheel_angles_deg) != 4:
            raise ValueError("drive: wheel_angles_deg needs the four drive wheels' positions")

    # -- files
    @classmethod
    def load(cls, path: str | Path) -> "DriveSpec":
        data = yaml.safe_load(Path(path).read_text()) or {}
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"{path}: unknown drive keys {sorted(unknown)} (known: {sorted(known)})")
        return cls(**{k: (tuple(v) if k == "wheel_angles_deg" else float(v)) for k, v in data.items()})

    @classmethod
    def for_robot(cls, robot: str | None = None, path: str | Path | None = None) -> "DriveSpec":
        """`path`, else venus/robots/<robot>.yaml, else venus/robots/default.yaml."""
        if path:
            return cls.load(path)
        for p in ([ROBOTS_DIR / f"{robot}.yaml"] if robot else []) + [ROBOTS_DIR / "default.yaml"]:
            if p.exists():
                return cls.load(p)
        return cls()

    # -- geometry
    @cached_property
    def wheel_dirs(self) -> tuple[tuple[float, float], ...]:
        """Unit vectors (forward, left) along which each wheel pushes the robot at positive power
        (computed once: the gateway's mixer asks for them about twenty times a command)."""
        return tuple((-math.sin(math.radians(a)), math.cos(math.radians(a))) for a in self.wheel_angles_deg)

    @cached_property
    def _twist_norms(self) -> tuple[float, float]:
        dirs = self.wheel_dirs
        return sum(ux * ux for ux, _ in dirs), sum(uy * uy for _, uy in dirs)

    @property
    def counts_per_m(self) -> float:
        """Encoder counts per metre of a wheel's own travel."""
        return self.encoder_counts_per_rev / (2 * math.pi * self.wheel_radius_m)

    def wheel_speeds(self, vx: float, vy: float, omega: float) -> list[float]:
        """Wheel surface speeds [m/s] for a robot-frame twist: vx forward, vy left [m/s], omega [rad/s]."""
        return [ux * vx + uy * vy + self.wheel_base_m * omega for ux, uy in self.wheel_dirs]

    def twist(self, wheel_speeds) -> tuple[float, float, float]:
        """Robot-frame (vx, vy, omega) from four wheel surface speeds: the least-squares inverse of
        wheel_speeds (exact when the four agree; omni wheels slip when they do not)."""
        dirs = self.wheel_dirs
        sxx, syy = self._twist_norms
        vx = sum(s * ux for s, (ux, _) in zip(wheel_speeds, dirs)) / sxx
        vy = sum(s * uy for s, (_, uy) in zip(wheel_speeds, dirs)) / syy
        return vx, vy, sum(wheel_speeds) / (len(dirs) * self.wheel_base_m)

    def top_speed(self, direction: float) -> float:
        """The fastest the robot goes in `direction` (rad from its front, anticlockwise) without
        turning [m/s]: about 0.99 m/s along its axes, 0.70 m/s on the diagonals (default drive)."""
        peak = max(abs(s) for s in self.wheel_speeds(math.cos(direction), math.sin(direction), 0.0))
        return self.max_wheel_speed_mps / peak

    @property
    def top_turn_rate(self) -> float:
        """The fastest turn on the spot [rad/s]."""
        return self.max_wheel_speed_mps / self.wheel_base_m

    # -- the motors
    @property
    def min_power(self) -> int:
        """The smallest whole power that turns a wheel (just above the dead band)."""
        return int(math.floor(self.dead_band_pct)) + 1

    def power_for(self, wheel_speed: float) -> int:
        """The whole power (-100..100) for a wheel surface speed [m/s]: the motor model inverted,
        lifted above the dead band (a wanted non-zero speed never rounds to a still wheel)."""
        if abs(wheel_speed) < 1e-9:  # nothing asked (or only rounding noise of a zero)
            return 0
        frac = min(abs(wheel_speed) / self.max_wheel_speed_mps, 1.0)
        p = int(round(self.dead_band_pct + frac * (100.0 - self.dead_band_pct)))
        return int(math.copysign(min(100, max(p, self.min_power)), wheel_speed))

    def speed_of(self, power: float) -> float:
        """The wheel surface speed [m/s] a power gives (the model power_for inverts)."""
        mag = abs(power) - self.dead_band_pct
        if mag <= 0:
            return 0.0
        return math.copysign(min(mag, 100.0 - self.dead_band_pct) / (100.0 - self.dead_band_pct), power) \
            * self.max_wheel_speed_mps


DEFAULT = DriveSpec.for_robot()

"""The drive of one robot: four NXT motors on omni wheels, the grabber motor, the encoders.

Wheel layout (hardware facts): motors 0..3 clockwise from the back right: back-right 0,
back-left 1, front-left 2, front-right 3, each at a corner, rolling along the tangent of the
circle through the four wheels. Positive power turns a wheel so that, alone, it would spin the
robot anticlockwise (seen from above). With that sign the specification's matrix

    (m0, m1, m2, m3) = (cos(45° - x), -sin(45° - x), -cos(45° - x), sin(45° - x))

drives the robot at angle -x from its front in the pitch frame (y up). The original team
measured x in image coordinates (y down), where that is the angle x itself: `spec_powers`
(venus/holonomic.py, shared with the gateway) therefore takes the direction in the pitch frame,
anticlockwise from the robot's front, and uses x = -direction. Motor 4 is the grabber (positive power opens it), motor 5 is unused.

Motor model: power -> target wheel surface speed, linear above a dead band, scaled by a per-motor
gain (spread between motors) and the battery; the wheel follows the target under an acceleration
limit. Encoders count the wheel's own travel (they slip with the wheel against a wall).

The geometry, the top speed and the dead band are the robot's drive description
(venus/robots/default.yaml through venus/drive.py), the same the gateway mixes speeds with: the
default robot model is that file, and a robot with a file of its own (venus/robots/<id>.yaml)
gets its top speed and dead band from it (`MotorParams.for_robot`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from venus.drive import DEFAULT as DRIVE, DriveSpec
from venus.holonomic import spec_powers  # noqa: F401  (the one copy of the matrix, shared with the gateway)

N_MOTORS = 6
N_DRIVE = 4
GRABBER = 4

WHEEL_RADIUS_M = DRIVE.wheel_radius_m  # omni wheel, 48 mm [m]
WHEEL_BASE_M = DRIVE.wheel_base_m  # centre of robot to each wheel's contact point [m]
WHEEL_ANGLES = tuple(math.radians(a) for a in DRIVE.wheel_angles_deg)  # wheel positions
# unit vectors along which each wheel pushes for positive power (anticlockwise tangent)
WHEEL_DIRS = DRIVE.wheel_dirs

ENCODER_COUNTS_PER_REV = DRIVE.encoder_counts_per_rev  # NXT motor: 360 per motor turn, 2:1 gear up to the wheel
COUNTS_PER_M = DRIVE.counts_per_m  # about 1194 counts/m

MAX_WHEEL_SPEED = DRIVE.max_wheel_speed_mps  # wheel surface speed at power 100, fresh battery [m/s]
DEAD_BAND_PCT = DRIVE.dead_band_pct  # below this |power| an NXT motor does not turn
ACCEL = 5.0  # wheel surface acceleration limit [m/s^2]
TAU = 0.08  # time constant of a wheel speeding up [s]
TAU_BRAKE = 0.03  # ... slowing down under power or told to stop (the motor board brakes) [s]
TAU_COAST = 0.25  # ... of a floating motor [s]
GRABBER_RATE = 2.5  # grabber travel per second at power 100 (0 closed .. 1 open) [1/s]


def spin_powers(power: float) -> list[int]:
    """All four drive motors at `power`: positive spins the robot anticlockwise."""
    return [int(round(power))] * 4


def body_twist(wheel_speeds) -> tuple[float, float, float]:
    """Robot-frame velocity (forward, left) [m/s] and turn rate [rad/s] from four wheel surface
    speeds [m/s], the least-squares fit (omni wheels slip when the four disagree)."""
    vx = vy = 0.0
    for s, (ux, uy) in zip(wheel_speeds, WHEEL_DIRS):
        vx += s * ux
        vy += s * uy
    return 0.5 * vx, 0.5 * vy, sum(wheel_speeds) / (4 * WHEEL_BASE_M)


def wheel_speeds_for(vx: float, vy: float, omega: float) -> list[float]:
    """Wheel surface speeds [m/s] that give a robot-frame twist (the exact inverse of body_twist)."""
    return [ux * vx + uy * vy + WHEEL_BASE_M * omega for ux, uy in WHEEL_DIRS]


@dataclass
class MotorParams:
    max_speed: float = MAX_WHEEL_SPEED
    dead_band: float = DEAD_BAND_PCT
    accel: float = ACCEL
    spread: float = 0.02  # standard deviation of the per-motor gain
    battery_drain_per_s: float = 0.0  # fraction of speed lost per second of running (0: off)
    ideal: bool = False  # no dead band, no spread, no acceleration limit

    @classmethod
    def ideal_motors(cls) -> "MotorParams":
        return cls(spread=0.0, dead_band=0.0, ideal=True)

    def for_robot(self, robot: str) -> "MotorParams":
        """These motors with the top speed and dead band of `robot`'s drive description (the
        simulator models one wheel geometry, the default's: a robot whose file changes it is refused)."""
        drive = DriveSpec.for_robot(robot)
        if (drive.wheel_radius_m, drive.wheel_base_m, drive.wheel_angles_deg) != \
                (DRIVE.wheel_radius_m, DRIVE.wheel_base_m, DRIVE.wheel_angles_deg):
            raise ValueError(f"{robot}: the simulator models the default wheel geometry only")
        if drive == DRIVE:
            return self
        return replace(self, max_speed=drive.max_wheel_speed_mps,
                       dead_band=self.dead_band and drive.dead_band_pct)


class Drive:
    """The motors of one robot: powers in, wheel speeds, grabber position and encoder counts out."""

    def __init__(self, params: MotorParams | None = None, rng: np.random.Generator | None = None) -> None:
        self.p = params or MotorParams()
        rng = rng or np.random.default_rng(0)
        self.gain = [1.0 + (0.0 if self.p.ideal else float(rng.normal(0.0, self.p.spread))) for _ in range(N_DRIVE)]
        self.power = [0] * N_MOTORS
        self.floating = [False] * N_MOTORS
        self.speed = [0.0] * N_DRIVE  # wheel surface speeds [m/s]
        self.grabber = 0.0  # 0 closed .. 1 open
        self.battery = 1.0
        self._enc = [0.0] * N_MOTORS  # counts moved and not yet taken
        self._tkey: tuple | None = None  # powers and battery the cached targets are for
        self._tcache: list[float] = []
        self._lag_dt = -1.0
        self._lag = (0.0, 0.0, 0.0)

    def set_power(self, motor: int, power: float) -> None:
        if 0 <= motor < N_MOTORS:
            self.power[motor] = int(max(-100, min(100, round(power))))
            self.floating[motor] = False

    def set_powers(self, powers) -> None:
        for m, p in enumerate(powers):
            self.set_power(m, p)

    def float_motor(self, motor: int) -> None:
        if 0 <= motor < N_MOTORS:
            self.power[motor] = 0
            self.floating[motor] = True

    def stop_all(self) -> None:
        self.power = [0] * N_MOTORS
        self.floating = [False] * N_MOTORS

    def target(self, m: int) -> float:
        p = self.power[m]
        mag = abs(p) - self.p.dead_band
        if mag <= 0:
            return 0.0
        return math.copysign(mag / (100.0 - self.p.dead_band), p) * self.p.max_speed * self.gain[m] * self.battery

    def step(self, dt: float) -> None:
        """Advance the wheels by dt [s]: each follows its target with a first-order lag (TAU),
        and the four changes are scaled together so that none exceeds the acceleration limit
        (the battery's current limit is shared): the wheels keep their proportions while they
        speed up, so the robot heads the way the powers say from the first moment.

        (Called four times a physics step: the targets are cached until a power or the battery
        changes, the lag factors per dt.)"""
        p, power = self.p, self.power
        key = (power[0], power[1], power[2], power[3], self.battery)
        if key != self._tkey:
            self._tkey = key
            self._tcache = [self.target(m) for m in range(N_DRIVE)]
        targets, speed = self._tcache, self.speed
        if p.ideal:
            speed = self.speed = targets[:]
        elif speed != targets:  # (every wheel at its target already: nothing changes)
            if dt != self._lag_dt:
                self._lag_dt = dt
                self._lag = tuple(1.0 - math.exp(-dt / tau) for tau in (TAU, TAU_BRAKE, TAU_COAST))
            up, brake, coast = self._lag
            # per wheel: coast or brake to a stop, speed up (or reverse) with TAU, slow with TAU_BRAKE
            (t0, t1, t2, t3), (s0, s1, s2, s3), fl = targets, speed, self.floating
            d0 = (t0 - s0) * ((coast if fl[0] else brake) if t0 == 0.0 else
                              (up if t0 * s0 < 0 or abs(t0) > abs(s0) else brake))
            d1 = (t1 - s1) * ((coast if fl[1] else brake) if t1 == 0.0 else
                              (up if t1 * s1 < 0 or abs(t1) > abs(s1) else brake))
            d2 = (t2 - s2) * ((coast if fl[2] else brake) if t2 == 0.0 else
                              (up if t2 * s2 < 0 or abs(t2) > abs(s2) else brake))
            d3 = (t3 - s3) * ((coast if fl[3] else brake) if t3 == 0.0 else
                              (up if t3 * s3 < 0 or abs(t3) > abs(s3) else brake))
            peak = max(abs(d0), abs(d1), abs(d2), abs(d3))
            lim = p.accel * dt
            k = lim / peak if peak > lim else 1.0
            s0, s1, s2, s3 = s0 + d0 * k, s1 + d1 * k, s2 + d2 * k, s3 + d3 * k
            speed = self.speed = [0.0 if t0 == 0.0 and abs(s0) < 1e-4 else s0,
                                  0.0 if t1 == 0.0 and abs(s1) < 1e-4 else s1,
                                  0.0 if t2 == 0.0 and abs(s2) < 1e-4 else s2,
                                  0.0 if t3 == 0.0 and abs(s3) < 1e-4 else s3]
        enc = self._enc
        s0, s1, s2, s3 = speed
        running = False
        if s0 != 0.0:
            enc[0] += s0 * dt * COUNTS_PER_M
            running = True
        if s1 != 0.0:
            enc[1] += s1 * dt * COUNTS_PER_M
            running = True
        if s2 != 0.0:
            enc[2] += s2 * dt * COUNTS_PER_M
            running = True
        if s3 != 0.0:
            enc[3] += s3 * dt * COUNTS_PER_M
            running = True
        g = power[GRABBER]
        if g:
            self.grabber = max(0.0, min(1.0, self.grabber + g / 100.0 * GRABBER_RATE * dt))
        if running and p.battery_drain_per_s:
            self.battery = max(0.3, self.battery - p.battery_drain_per_s * dt)

    def take_encoder_counts(self) -> list[int]:
        """Whole counts moved since the last call, per motor (0..4); the fractions stay pending."""
        out = []
        for m in range(5):
            whole = int(self._enc[m])  # toward zero
            self._enc[m] -= whole
            out.append(whole)
        return out

    def stop_wheels(self) -> None:
        self.speed = [0.0] * N_DRIVE

"""A small tracking filter: position and velocity of one object from noisy fixes.

An alpha-beta filter (a steady-state constant-velocity Kalman filter) on x, y and, for
robots, the unwrapped heading. Times in seconds, positions in metres, angles in radians.
"""
from __future__ import annotations

import math


class AlphaBeta:
    """One coordinate. `alpha` weighs the position innovation, `beta` the velocity one."""

    def __init__(self, alpha: float = 0.6, beta: float = 0.25, wrap: bool = False) -> None:
        self.alpha, self.beta, self.wrap = alpha, beta, wrap
        self.x: float | None = None
        self.v = 0.0

    def update(self, z: float, dt: float) -> tuple[float, float]:
        if self.x is None or dt <= 0 or dt > 0.5:
            if self.x is None or dt > 0.5:
                self.v = 0.0
            self.x = z
            return z, self.v
        pred = self.x + self.v * dt
        r = z - pred
        if self.wrap:
            r = math.atan2(math.sin(r), math.cos(r))
        self.x = pred + self.alpha * r
        self.v += self.beta * r / dt
        if self.wrap:
            self.x = math.atan2(math.sin(self.x), math.cos(self.x))
        return self.x, self.v

    def coast(self) -> None:
        """No fix this frame: the velocity decays so a lost object does not fly away."""
        self.v *= 0.5


class Track:
    """x, y (and heading) of one object, with velocities, stamped by capture time (ns)."""

    def __init__(self, with_heading: bool = False) -> None:
        self.fx, self.fy = AlphaBeta(), AlphaBeta()
        self.fh = AlphaBeta(0.7, 0.3, wrap=True) if with_heading else None
        self.stamp_ns: int | None = None
        self.vx = self.vy = self.omega = 0.0

    def update(self, stamp_ns: int, x: float, y: float, heading: float | None = None) -> None:
        dt = 0.0 if self.stamp_ns is None else (stamp_ns - self.stamp_ns) * 1e-9
        self.stamp_ns = stamp_ns
        _, self.vx = self.fx.update(x, dt)
        _, self.vy = self.fy.update(y, dt)
        if self.fh is not None and heading is not None:
            _, self.omega = self.fh.update(heading, dt)

    def coast(self) -> None:
        for f in (self.fx, self.fy, self.fh):
            if f is not None:
                f.coast()
        self.vx, self.vy, self.omega = self.fx.v, self.fy.v, (self.fh.v if self.fh else 0.0)

"""Tracking filters: position, velocity (and heading) of the ball and of each robot across frames.

`Kalman1` is a constant-velocity Kalman filter on one coordinate, stepped by the frames' own
capture times (so velocities are per second whatever the frame rate, or when frames are
dropped), its velocity bounded by what the pitch allows. `Track` is one object's x, y (and,
for robots, unwrapped heading). `RobotTrack` adds what the pipeline needs to carry a robot's
identity across frames: the prediction (where it should be now), how long it has been unseen,
whether it is standing still, and the colours its spots had when last seen well (so it can be
looked for in a dim or washed-out part of the pitch). `BallTrack` adds gating: a ball found
far from where it can have got to is held as pending until the next frame confirms it, and is
not taken where a red thing lay still while the ball was seen elsewhere (a decoy); a ball at
rest stays where it is while it is not seen.
Times in nanoseconds in, seconds inside; metres, radians.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

ROBOT_MAX_SPEED = 2.0  # m/s: faster than any robot on the pitch drives (wheels 0.7 m/s, diagonal ~1)
ROBOT_MAX_OMEGA = 15.0  # rad/s: a spin kick
BALL_MAX_SPEED = 6.0  # m/s: the hardest kick
LONG_GAP_S = 0.5  # a gap this long restarts a filter's velocity
FOLLOW_GAP_S = 0.1  # fixes this soon after each other follow each other (a frame or two dropped between)
# Decoys: red things off the plates that lie still while the ball is seen elsewhere (a patch of
# a wall the white balance turned orange, a sticker, a shoe at the edge). A fix there is not
# taken unless it follows the ball's last, near it: a ball that rolls there is tracked there.
DECOY_M = 0.03  # a red spot this close to a decoy is that decoy
DECOY_FRAMES = 3  # seen this often while the ball was elsewhere: a decoy
DECOY_KEEP_S = 10.0  # forgotten when not seen this long beside the ball
DECOYS_KEPT = 16


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class Kalman1:
    """One coordinate: state (x, v), white-acceleration process noise `q` (units^2/s^3), position
    measurement noise `r` (units^2), |v| bounded by `v_max`."""

    def __init__(self, q: float, r: float, v_max: float) -> None:
        self.q, self.r, self.v_max = q, r, v_max
        self.x: float | None = None
        self.v = 0.0
        self.p = (1.0, 0.0, 1e2)  # covariance (xx, xv, vv)

    def reset(self, z: float) -> None:
        self.x, self.v = z, 0.0
        self.p = (self.r, 0.0, (0.5 * self.v_max) ** 2)

    def predict(self, dt: float) -> float:
        return self.x + self.v * dt if self.x is not None else 0.0

    def update(self, z: float, dt: float) -> None:
        if self.x is None or dt > LONG_GAP_S or dt < 0:
            self.reset(z)
            return
        if dt == 0:
            return
        pxx, pxv, pvv = self.p
        q = self.q
        # predict
        x = self.x + self.v * dt
        pxx = pxx + 2 * dt * pxv + dt * dt * pvv + q * dt ** 3 / 3
        pxv = pxv + dt * pvv + q * dt * dt / 2
        pvv = pvv + q * dt
        # update
        s = pxx + self.r
        kx, kv = pxx / s, pxv / s
        inn = z - x
        self.x = x + kx * inn
        self.v = max(-self.v_max, min(self.v_max, self.v + kv * inn))
        self.p = ((1 - kx) * pxx, (1 - kx) * pxv, pvv - kv * pxv)

    def damp(self, k: float) -> None:
        self.v *= k


class Track:
    """x, y (and unwrapped heading) of one object with velocities, stamped by capture time (ns)."""

    def __init__(self, with_heading: bool = False, q: float = 4.0, r: float = 2.5e-5,
                 v_max: float = ROBOT_MAX_SPEED) -> None:
        self.fx, self.fy = Kalman1(q, r, v_max), Kalman1(q, r, v_max)
        self.fh = Kalman1(400.0, 4e-3, ROBOT_MAX_OMEGA) if with_heading else None
        self.v_max = v_max
        self.stamp_ns: int | None = None
        self.vx = self.vy = self.omega = 0.0
        self._h_unwrapped: float | None = None

    def update(self, stamp_ns: int, x: float, y: float, heading: float | None = None) -> None:
        dt = 0.0 if self.stamp_ns is None else (stamp_ns - self.stamp_ns) * 1e-9
        self.stamp_ns = stamp_ns
        self.fx.update(x, dt)
        self.fy.update(y, dt)
        # the speed, not each axis, is what the pitch bounds
        sp = math.hypot(self.fx.v, self.fy.v)
        if sp > self.v_max:
            self.fx.v *= self.v_max / sp
            self.fy.v *= self.v_max / sp
        self.vx, self.vy = self.fx.v, self.fy.v
        if self.fh is not None and heading is not None:
            if self._h_unwrapped is None or self.fh.x is None:
                self._h_unwrapped = heading
            else:  # unwrapped against the filter, so a turn through +-pi is no jump
                self._h_unwrapped = self.fh.x + _wrap(heading - self.fh.x)
            self.fh.update(self._h_unwrapped, dt)
            self.omega = self.fh.v

    def coast(self) -> None:
        """No fix this frame: the velocities decay, so a lost object does not fly away."""
        for f in (self.fx, self.fy, self.fh):
            if f is not None:
                f.damp(0.5)
        self.vx, self.vy, self.omega = self.fx.v, self.fy.v, (self.fh.v if self.fh else 0.0)

    def predict(self, stamp_ns: int) -> tuple[float, float] | None:
        if self.stamp_ns is None or self.fx.x is None:
            return None
        dt = min(LONG_GAP_S, max(0.0, (stamp_ns - self.stamp_ns) * 1e-9))
        return self.fx.predict(dt), self.fy.predict(dt)

    def since_s(self, stamp_ns: int) -> float:
        return math.inf if self.stamp_ns is None else (stamp_ns - self.stamp_ns) * 1e-9


@dataclass
class SpotLook:
    """How one of a robot's spots looked when last seen well: circular-mean hue, S and V."""

    h: float
    s: float
    v: float

    def blend(self, h: float, s: float, v: float, rate: float) -> None:
        """A new sample into the running average, weight `rate` (the hue the short way round)."""
        dh = ((h - self.h + 90.0) % 180.0) - 90.0
        self.h = (self.h + rate * dh) % 180.0
        self.s += rate * (s - self.s)
        self.v += rate * (v - self.v)


@dataclass
class RobotTrack:
    """One robot across frames (its identity is the key it is kept under)."""

    filt: Track = field(default_factory=lambda: Track(with_heading=True))
    x: float = 0.0  # last reported pose
    y: float = 0.0
    heading: float = 0.0
    seen_ns: int | None = None  # last frame whose spots placed it
    frames_seen: int = 0
    looks: dict[str, SpotLook] = field(default_factory=dict)  # by spot colour
    absent_ns: int | None = None  # since when nothing of it has been where it was

    @property
    def known(self) -> bool:
        return self.seen_ns is not None

    def since_s(self, stamp_ns: int) -> float:
        return math.inf if self.seen_ns is None else (stamp_ns - self.seen_ns) * 1e-9

    def predict(self, stamp_ns: int) -> tuple[float, float, float]:
        """Pose expected at stamp_ns (the last pose moved on by the velocities, at most 0.5 s)."""
        dt = min(LONG_GAP_S, max(0.0, self.since_s(stamp_ns)))
        return (self.x + self.filt.vx * dt, self.y + self.filt.vy * dt, _wrap(self.heading + self.filt.omega * dt))

    def still(self) -> bool:
        """Standing still (as far as the filter knows)."""
        return math.hypot(self.filt.vx, self.filt.vy) < 0.05 and abs(self.filt.omega) < 0.3

    def gate_m(self, stamp_ns: int) -> float:
        """How far from the prediction a fix of this robot may be, metres."""
        dt = min(1.0, self.since_s(stamp_ns))
        return 0.05 + ROBOT_MAX_SPEED * 0.5 * dt + 1.5 * dt * dt

    def seen(self, stamp_ns: int, x: float, y: float, heading: float | None) -> None:
        """A fix; heading None when the spots did not tell it (it is then kept, not turned on)."""
        self.filt.update(stamp_ns, x, y, heading)
        if heading is None and self.filt.fh is not None:
            self.filt.fh.damp(0.5)
            self.filt.omega = self.filt.fh.v
        self.x, self.y = x, y
        if heading is not None:
            self.heading = heading
        self.seen_ns = stamp_ns
        self.frames_seen += 1


@dataclass
class BallTrack:
    """The ball across frames: a filter, gating against jumps, and rest."""

    filt: Track = field(default_factory=lambda: Track(q=3.0, r=4e-5, v_max=BALL_MAX_SPEED))
    x: float = 0.0  # the ball as reported: the last fix, or where it lies at rest
    y: float = 0.0
    seen_ns: int | None = None
    fix: tuple[float, float] = (0.0, 0.0)  # the last fix taken
    still_frames: int = 0  # frames in a row its fixes have stayed within REST_SPREAD_M
    pending: tuple[int, float, float] | None = None  # a far fix waiting for a second frame
    recent: list[tuple[float, float]] = field(default_factory=list)  # the last REST_FRAMES fixes
    decoys: list[list] = field(default_factory=list)  # [x, y, last seen ns, frames seen]
    look: SpotLook | None = None  # its colour when last found by the frame's own pass

    REST_SPREAD_M = 0.012  # fixes this close together are a ball at rest (noise, not motion)
    REST_FRAMES = 6

    @property
    def vx(self) -> float:
        return 0.0 if self.at_rest else self.filt.vx

    @property
    def vy(self) -> float:
        return 0.0 if self.at_rest else self.filt.vy

    def since_s(self, stamp_ns: int) -> float:
        return math.inf if self.seen_ns is None else (stamp_ns - self.seen_ns) * 1e-9

    @property
    def at_rest(self) -> bool:
        return self.seen_ns is not None and self.still_frames >= 1

    def gate_m(self, stamp_ns: int) -> float:
        dt = min(1.0, self.since_s(stamp_ns))
        speed = math.hypot(self.vx, self.vy)
        return 0.05 + (speed + 1.0) * dt + 0.5 * 8.0 * dt * dt

    def predict(self, stamp_ns: int) -> tuple[float, float]:
        dt = min(LONG_GAP_S, max(0.0, self.since_s(stamp_ns)))
        return self.x + self.vx * dt, self.y + self.vy * dt

    def far(self, stamp_ns: int, x: float, y: float) -> bool:
        """Farther than the ball can have got to since it was last seen (under LONG_GAP_S ago)."""
        if self.since_s(stamp_ns) > LONG_GAP_S:
            return False
        px, py = self.predict(stamp_ns)
        return math.hypot(x - px, y - py) > self.gate_m(stamp_ns)

    def decoy(self, stamp_ns: int, x: float, y: float) -> bool:
        """A fix not to be offered: at a decoy, and not following the ball's last fix near it."""
        return ((self.since_s(stamp_ns) > FOLLOW_GAP_S or self.far(stamp_ns, x, y))
                and any(d[3] >= DECOY_FRAMES and stamp_ns - d[2] <= DECOY_KEEP_S * 1e9
                        and math.hypot(x - d[0], y - d[1]) <= DECOY_M for d in self.decoys))

    def others(self, stamp_ns: int, spots: list[tuple[float, float]]) -> None:
        """The other red spots off the plates in a frame whose ball was just taken (`offer`),
        those farther than 0.1 m from it: each is remembered where it lies (a decoy once seen in
        DECOY_FRAMES frames); a decoy the ball itself is at now is forgotten."""
        keep = [d for d in self.decoys if stamp_ns - d[2] <= DECOY_KEEP_S * 1e9
                and math.hypot(d[0] - self.fix[0], d[1] - self.fix[1]) > DECOY_M]
        for x, y in spots:
            if math.hypot(x - self.fix[0], y - self.fix[1]) <= 0.1:
                continue
            d = min(keep, key=lambda d: math.hypot(x - d[0], y - d[1]), default=None)
            if d is not None and math.hypot(x - d[0], y - d[1]) <= DECOY_M:
                if d[2] != stamp_ns:
                    d[0], d[1], d[2], d[3] = d[0] + 0.3 * (x - d[0]), d[1] + 0.3 * (y - d[1]), stamp_ns, d[3] + 1
            else:
                keep.append([x, y, stamp_ns, 1])
        self.decoys = sorted(keep, key=lambda d: -d[2])[:DECOYS_KEPT]

    def offer(self, stamp_ns: int, x: float, y: float) -> bool:
        """A fix of the ball: True if taken, False if held back as pending. A fix farther than
        the ball can have got to since it was last seen (under LONG_GAP_S ago) must be
        confirmed by a second frame first (a red blob somewhere else for a frame is no ball,
        and a ball at rest stays where it is unless it is seen to have gone); then it is no
        velocity: the filter starts afresh from the two fixes (FOLLOW_GAP_S apart at most).
        (Fixes at a decoy are not offered: `decoy`.)"""
        if self.far(stamp_ns, x, y):
            p = self.pending
            gap = (stamp_ns - p[0]) * 1e-9 if p is not None else math.inf
            if not (0 < gap <= FOLLOW_GAP_S and math.hypot(x - p[1], y - p[2]) <= 0.05 + BALL_MAX_SPEED * gap):
                self.pending = (stamp_ns, x, y)
                return False
            # a kick, or the ball was put elsewhere: the velocity starts from the fixes
            self.filt = Track(q=self.filt.fx.q, r=self.filt.fx.r, v_max=BALL_MAX_SPEED)
            self.filt.update(p[0], p[1], p[2])
            self.still_frames = -1  # (moved: not at rest, whatever the new filter says)
        self.pending = None
        self.fix = (x, y)
        self.filt.update(stamp_ns, x, y)
        self.seen_ns = stamp_ns
        if self.still_frames < 0:  # it jumped
            self.recent.clear()
        self.recent = (self.recent + [(x, y)])[-self.REST_FRAMES:]
        mx = sum(p[0] for p in self.recent) / len(self.recent)
        my = sum(p[1] for p in self.recent) / len(self.recent)
        still = len(self.recent) == self.REST_FRAMES and all(
            math.hypot(p[0] - mx, p[1] - my) < self.REST_SPREAD_M for p in self.recent)
        self.still_frames = self.still_frames + 1 if still and self.still_frames >= 0 else (1 if still else 0)
        self.x, self.y = (mx, my) if still else (x, y)  # at rest: the mean of its last fixes
        return True

    def missed(self) -> None:
        self.filt.coast()
        if not self.at_rest:
            self.still_frames = 0

"""The whole per-frame pipeline: a decoded BGR frame in, a WorldState out (pure, no I/O).

    vision = Vision(VisionConfig.from_pitch(load_pitch(0)))
    world = vision.process(frame_bgr, stamp_ns)

Positions are pitch metres, always from undistorted spot centres cut with the plane of the
plate (robots) or of the ball's centre; `px`/`py` are the raw image's pixels. Velocities come
from a small tracking filter; `latency_ns` is capture -> end of processing.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from schemas.messages import Ball, Robot, WorldState, now_ns
from services.vision.plates import IDENTITIES, PlateLayout, PlateSpot, group_spots, identify
from services.vision.spots import COLOURS, SpotFinder, Spots, Thresholds
from services.vision.track import Track
from venus.pitch import BALL_CENTRE_HEIGHT_M, PLATE_HEIGHT_M, Pitch

BALL_CANDIDATES = 10  # red spots tried, in descending area
BALL_NEAR_ROBOT_M = 0.08  # a red spot this close to a robot's centre is a pink, not the ball
BALL_IN_RANGE_M = 0.25  # a robot this close to the ball may hide it (arms reach 0.17, the ball 0.025 more)
BALL_AHEAD_M = 0.13  # the imaginary ball: this far along the heading of the robot hiding it
GHOST_AFTER_S = 1.0  # a robot unseen this long is taken as lifted off the pitch
LIFTED_SPACING = 1.25  # a plate this much bigger than its layout is closer to the camera


@dataclass
class VisionConfig:
    pitch: Pitch
    thresholds: Thresholds
    min_area: dict[str, int] = field(default_factory=dict)
    layout: PlateLayout = field(default_factory=PlateLayout)
    plate_height_m: float = PLATE_HEIGHT_M
    our_robot: str = "yellow-green"  # the robot whose light sensor tells if it holds the ball
    camera_id: str = "cam0"

    @classmethod
    def from_pitch(cls, pitch: Pitch, **kw) -> "VisionConfig":
        colors = pitch.files.colors if pitch.files is not None and "thresholds" not in kw else {}
        kw.setdefault("thresholds", colors)
        return cls(pitch=pitch, **kw)


@dataclass
class FrameResult:
    """What the annotated feed and the calibration need besides the world state."""

    spots: Spots
    fits: list
    world: WorldState


class Vision:
    def __init__(self, config: VisionConfig) -> None:
        self.config = config
        self.finder = SpotFinder(config.thresholds, config.min_area)
        self.undistort = True  # the VisionControl flag; see `set_undistort`
        self.seq = 0
        self.robots: dict[tuple[str, str], Robot] = {ident: Robot(team=ident[0], marker=ident[1]) for ident in IDENTITIES}
        self.seen_ns: dict[tuple[str, str], int] = {}
        self.tracks = {ident: Track(with_heading=True) for ident in IDENTITIES}
        self.ball = Ball()
        self.ball_track = Track()
        self.holder: tuple[str, str] | None = None
        self.ball_sensor = False  # our robot's light sensor: it holds the ball
        self.last: FrameResult | None = None
        self._pitch_for: tuple[int, int] = tuple(config.pitch.camera.size)
        self._pitch = config.pitch

    # -- settings
    def set_thresholds(self, thresholds: Thresholds) -> None:
        self.config.thresholds = thresholds
        self.finder.set_thresholds(thresholds)

    def set_undistort(self, on: bool) -> None:
        """The original's world.undistort. Centroid undistortion costs microseconds, so positions
        are always undistorted; the flag now only says whether the feed is shown undistorted."""
        self.undistort = bool(on)

    def set_pitch(self, pitch: Pitch) -> None:
        """Another pitch model (new geometry: a new camera pose), from the next frame on. The
        tracking filters start afresh, so the jump in metres is no velocity."""
        self.config.pitch = pitch
        self._pitch, self._pitch_for = pitch, tuple(pitch.camera.size)
        self.tracks = {ident: Track(with_heading=True) for ident in IDENTITIES}
        self.ball_track = Track()

    def pitch_for(self, frame: np.ndarray) -> Pitch:
        h, w = frame.shape[:2]
        if (w, h) != self._pitch_for:
            self._pitch = self.config.pitch.for_resolution(w, h)
            self._pitch_for = (w, h)
        return self._pitch

    # -- the pipeline
    def process(self, frame: np.ndarray, stamp_ns: int | None = None) -> WorldState:
        stamp_ns = now_ns() if stamp_ns is None else stamp_ns
        pitch = self.pitch_for(frame)
        spots = self.finder.find(frame)
        # every spot undistorted at once, each cut with its own plane (plates, or the ball's centre)
        red = spots.colour == COLOURS.index("red")
        metres = pitch.pixel_to_pitch(spots.xy(), np.where(red, BALL_CENTRE_HEIGHT_M, self.config.plate_height_m)) \
            if len(spots) else np.empty((0, 2))
        fits = self._robots(spots, metres, pitch, stamp_ns)
        self._ball(spots, metres, pitch, fits, stamp_ns)
        self.seq += 1
        world = WorldState(stamp_ns=stamp_ns, frame_seq=self.seq, camera_id=self.config.camera_id,
                           undistorted=True, ball=Ball(**{f: getattr(self.ball, f) for f in Ball.__struct_fields__}),
                           robots=[Robot(**{f: getattr(r, f) for f in Robot.__struct_fields__}) for r in self.robots.values()])
        world.latency_ns = max(0, now_ns() - stamp_ns)
        self.last = FrameResult(spots, fits, world)
        return world

    def _robots(self, spots: Spots, metres: np.ndarray, pitch: Pitch, stamp_ns: int) -> list:
        cfg = self.config
        red = COLOURS.index("red")
        colour, area = spots.colour.tolist(), spots.area.tolist()
        plate_spots = [PlateSpot(COLOURS[c], x, y, a, i)
                       for i, (c, (x, y), a) in enumerate(zip(colour, metres.tolist(), area)) if c != red]
        last = {ident: (r.x, r.y) for ident, r in self.robots.items() if ident in self.seen_ns}
        fits = identify(group_spots(plate_spots, cfg.layout), cfg.layout, last)
        found = set()
        if fits:
            pix = pitch.pitch_to_pixel([[f.x, f.y] for f in fits], cfg.plate_height_m)
        half_l, half_w = pitch.length_m / 2 + 0.15, pitch.width_m / 2 + 0.15
        for k, f in enumerate(fits):
            ident = (f.team, f.marker)
            found.add(ident)
            r = self.robots[ident]
            tr = self.tracks[ident]
            tr.update(stamp_ns, f.x, f.y, f.heading)
            lifted = f.spacing > LIFTED_SPACING and len(f.spots) >= 3
            lifted = lifted or not (abs(f.x) <= half_l and abs(f.y) <= half_w)  # off the pitch
            r.x, r.y, r.heading = f.x, f.y, f.heading
            r.vx, r.vy, r.omega = tr.vx, tr.vy, tr.omega
            r.px, r.py = float(pix[k, 0]), float(pix[k, 1])
            r.visible, r.ghost = True, lifted
            self.seen_ns[ident] = stamp_ns
        for ident, r in self.robots.items():
            if ident in found:
                continue
            self.tracks[ident].coast()
            r.visible = False
            r.vx = r.vy = r.omega = 0.0
            seen = self.seen_ns.get(ident)
            r.ghost = seen is None or (stamp_ns - seen) * 1e-9 > GHOST_AFTER_S
        return fits

    def _ball(self, spots: Spots, metres: np.ndarray, pitch: Pitch, fits: list, stamp_ns: int) -> None:
        red = spots.of("red")[:BALL_CANDIDATES]
        b = self.ball
        if len(red):
            m = metres[red]
            for k, i in enumerate(red):
                x, y = float(m[k, 0]), float(m[k, 1])
                if any(math.hypot(x - f.x, y - f.y) < BALL_NEAR_ROBOT_M for f in fits):
                    continue
                self.ball_track.update(stamp_ns, x, y)
                b.x, b.y, b.vx, b.vy = x, y, self.ball_track.vx, self.ball_track.vy
                b.px, b.py = float(spots.x[i]), float(spots.y[i])
                b.visible, b.imaginary = True, False
                self.holder = self._nearest_robot(x, y)
                return
        self.ball_track.coast()
        b.visible, b.vx, b.vy = False, 0.0, 0.0
        holder = self.holder
        if holder is not None and "-".join(holder) == self.config.our_robot and not self.ball_sensor:
            holder = None  # our own robot: the light sensor decides
        if holder is None and self.ball_sensor:
            holder = tuple(self.config.our_robot.split("-"))  # type: ignore[assignment]
        r = self.robots.get(holder) if holder else None
        if r is None or r.ghost:
            b.imaginary = False
            return
        b.x = r.x + BALL_AHEAD_M * math.cos(r.heading)
        b.y = r.y + BALL_AHEAD_M * math.sin(r.heading)
        px = pitch.pitch_to_pixel([[b.x, b.y]], BALL_CENTRE_HEIGHT_M)[0]
        b.px, b.py = float(px[0]), float(px[1])
        b.imaginary = True

    def _nearest_robot(self, x: float, y: float) -> tuple[str, str] | None:
        best, best_d = None, BALL_IN_RANGE_M
        for ident, r in self.robots.items():
            if r.visible and not r.ghost:
                d = math.hypot(r.x - x, r.y - y)
                if d < best_d:
                    best, best_d = ident, d
        return best


def process_timed(vision: Vision, frame: np.ndarray) -> tuple[WorldState, float]:
    """Process one frame; returns the world and the wall time it took, milliseconds."""
    t = time.perf_counter()
    w = vision.process(frame)
    return w, (time.perf_counter() - t) * 1e3

"""The whole per-frame pipeline: a decoded BGR frame in, a WorldState out (pure, no I/O).

    vision = Vision(VisionConfig.from_pitch(load_pitch(0)))
    world = vision.process(frame_bgr, stamp_ns)
    vision.settle()   # optional: the bookkeeping for later frames, after the world is out

Positions are pitch metres, always from undistorted spot centres cut with the plane of the
plate (robots) or of the ball's centre; `px`/`py` are the raw image's pixels. Velocities come
from a small tracking filter; `latency_ns` is capture -> end of processing.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from schemas.messages import Ball, Robot, WorldState, now_ns
from services.vision.plates import (IDENTITIES, OTHER, PlateFit, PlateLayout, PlateSpot, contradicted, fit_identity,
                                    group_spots, identify)
from services.vision.spots import COLOURS, Region, SpotFinder, Spots, Thresholds, find_in
from services.vision.track import BALL_MAX_SPEED, FOLLOW_GAP_S, BallTrack, RobotTrack, SpotLook
from venus.pitch import BALL_CENTRE_HEIGHT_M, BALL_RADIUS_M, PLATE_HEIGHT_M, Pitch, rescale_px

BALL_CANDIDATES = 10  # red spots tried, in descending area
PLATE_FOOTPRINT_M = 0.08  # half a plate's side and a margin: a red spot on it is a pink corner, not the ball
BALL_REST_KEEP_S = 5.0  # a ball at rest and not seen is kept where it lay this long
BALL_IN_RANGE_M = 0.25  # a robot this close to the ball may hide it (arms reach 0.17, the ball 0.025 more)
BALL_AHEAD_M = 0.13  # the imaginary ball: this far along the heading of the robot hiding it
GHOST_AFTER_S = 1.0  # a robot unseen this long (and not standing still) is taken as lifted off the pitch
TRACK_LOST_S = 1.0  # a robot unseen longer is looked for afresh, not from its track
LOOK_EVERY = 3  # frames between samples of a well-seen robot's spot colours
LOOK_RATE = 0.3  # their running average's weight for the new sample
LOOK_FRACTION = 0.5  # a robot looked for by its own colours: S and V at least this of theirs
LOOK_HUE = 10.0  # and hue within this (OpenCV units)
LOOK_S_FLOOR, LOOK_V_FLOOR = 12, 35
PLATE_MARGIN_M = 0.0  # plates' spots are looked for up to the pitch outline (a spot is >= 4 cm from a wall)
# The ball's centre within the outline (it is 2.5 cm inside a wall, and a ball half hidden under
# a robot against a wall is seen up to 1.2 cm nearer it): not beyond, where at ball height lie the
# wall's top and inner face, whose wood the drifting white balance turns orange ...
BALL_MARGIN_M = 0.0
GOAL_DEPTH_M = 0.12  # ... and in the goals (0.10 deep)
LIFTED_SPACING = 1.25  # a plate this much bigger than its layout is closer to the camera
# The ball missed by the frame's pass (dim, against a brighter wall) is looked for around where
# its track puts it, with boxes around the colour it had when last seen (as a robot's spots):
BALL_LOOK_S = 0.5  # around its track's prediction this soon after its last fix (later: only by its hider)
BALL_LOOK_MAX_M = 0.15  # within its track's gate, and never farther than this from the prediction
BALL_AREA_MIN, BALL_AREA_MAX = 0.3, 2.5  # a blob's area, of the ball's whole disc
# Tracking windows (`Vision._windows`): the spots looked for only around where the tracks put
# the targets seen in the last frame, the whole frame every FULL_EVERY frames and whenever a
# target seen a moment ago was not (lost, hidden, lifted: found again by the whole frame's
# search, as a tracker does).
FULL_EVERY = 10
WINDOW_MARGIN_M = 0.03


_REGIONS: dict[tuple, "Region"] = {}  # by camera and pitch geometry: every Vision of one pitch shares them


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
    ball_px: tuple[float, float] | None = None  # the ball's spot in this frame's pixels, if seen


class Vision:
    def __init__(self, config: VisionConfig) -> None:
        self.config = config
        self.finder = SpotFinder(config.thresholds, config.min_area)
        self.undistort = True  # the VisionControl flag; see `set_undistort`
        self.seq = 0
        self.robots: dict[tuple[str, str], Robot] = {ident: Robot(team=ident[0], marker=ident[1]) for ident in IDENTITIES}
        self.tracks = {ident: RobotTrack() for ident in IDENTITIES}
        self.ball = Ball()
        self.ball_track = BallTrack()
        self.holder: tuple[str, str] | None = None
        self.ball_sensor = False  # our robot's light sensor: it holds the ball
        self.last: FrameResult | None = None
        self._pitch_for: tuple[int, int] = tuple(config.pitch.camera.size)
        self._pitch = config.pitch
        self._region: tuple | None = None
        self._later: list[tuple] = []  # work for later frames only (`settle`)
        self._beside: tuple[int, float, float] | None = None  # the last fix found beside a hider, unconfirmed
        self.track_windows = True  # look in windows around the tracks between whole-frame searches
        self._since_full = FULL_EVERY  # frames since the last whole-frame search
        self.windowed = False  # the last frame was searched in windows only
        self.window_refused = False  # ... or its windows were tried and sent it to the whole search

    # -- settings
    def set_thresholds(self, thresholds: Thresholds) -> None:
        self.config.thresholds = thresholds
        self.finder.set_thresholds(thresholds)
        self._since_full = FULL_EVERY  # new colours: the next frame searched whole

    def set_undistort(self, on: bool) -> None:
        """The original's world.undistort. Centroid undistortion costs microseconds, so positions
        are always undistorted; the flag now only says whether the feed is shown undistorted."""
        self.undistort = bool(on)

    def set_pitch(self, pitch: Pitch) -> None:
        """Another pitch model (new geometry: a new camera pose), from the next frame on. The
        tracking filters start afresh, so the jump in metres is no velocity."""
        self.config.pitch = pitch
        self._pitch, self._pitch_for = pitch, tuple(pitch.camera.size)
        self.tracks = {ident: RobotTrack() for ident in IDENTITIES}
        self.ball_track = BallTrack()
        self._since_full = FULL_EVERY  # (and the next frame read whole)

    def pitch_for(self, frame: np.ndarray) -> Pitch:
        h, w = frame.shape[:2]
        if (w, h) != self._pitch_for:
            self._pitch = self.config.pitch.for_resolution(w, h)
            self._pitch_for = (w, h)
        return self._pitch

    def _region_for(self, pitch: Pitch) -> Region:
        """Where spots can be: plates over the pitch (at plate height, up to the outline), the
        ball's centre over the pitch and in the goals (at its height, `ball_boxes`): not on the
        walls and the floor around, whose wood and shadows can take a spot's colour."""
        key = (id(pitch), tuple(pitch.camera.size))
        if self._region is not None and self._region[0] == key:
            return self._region[1]
        cam = pitch.camera
        geo = (tuple(cam.size), cam.matrix.tobytes(), cam.distortion.tobytes(), cam.rvec.tobytes(), cam.tvec.tobytes(),
               pitch.length_m, pitch.width_m, pitch.left_goal_m.tobytes(), pitch.right_goal_m.tobytes(),
               self.config.plate_height_m)
        ball = ball_boxes(pitch)
        cached = _REGIONS.get(geo)
        if cached is None:
            w, h = pitch.camera.size
            hl, hw = pitch.length_m / 2, pitch.width_m / 2
            plate = [(-hl - PLATE_MARGIN_M, hl + PLATE_MARGIN_M, -hw - PLATE_MARGIN_M, hw + PLATE_MARGIN_M)]
            masks = []
            for height, boxes in ((self.config.plate_height_m, plate), (BALL_CENTRE_HEIGHT_M, ball)):
                m = np.zeros((h, w), np.uint8)
                for x0, x1, y0, y1 in boxes:
                    corners = np.array([[x0, y1], [x1, y1], [x1, y0], [x0, y0]])
                    edge = np.concatenate([corners[k] + np.linspace(0, 1, 16)[:, None] * (corners[(k + 1) % 4] - corners[k])
                                           for k in range(4)])
                    cv2.fillPoly(m, [np.round(pitch.pitch_to_pixel(edge, height)).astype(np.int32)], 255)
                masks.append(m)
            if len(_REGIONS) >= 8:
                _REGIONS.pop(next(iter(_REGIONS)))
            cached = _REGIONS.setdefault(geo, Region(*masks))
        self._region = (key, cached, ball)
        return cached

    # -- the pipeline
    def process(self, frame: np.ndarray, stamp_ns: int | None = None, pixel_scale: float = 1.0) -> WorldState:
        """One frame's world state. `pixel_scale`: the frame is the camera's image shrunk by this
        (a JPEG decoded at half size: 2), so `px`/`py` are given in the camera's own pixels."""
        stamp_ns = now_ns() if stamp_ns is None else stamp_ns
        self.settle()
        pitch = self.pitch_for(frame)
        windows = self._windows(pitch, stamp_ns) if self.track_windows and self.finder.one_pass(frame) else None
        region = self._region_for(pitch)
        spots = self.finder.find(frame, region, windows) if windows is not None else None
        self.windowed = spots is not None
        self.window_refused = windows is not None and spots is None
        if spots is None:  # (windows not wanted, or not enough: a blob cut by one)
            spots = self.finder.find(frame, region)
        self._since_full = self._since_full + 1 if self.windowed else 1
        # every spot undistorted at once, each cut with its own plane (plates, or the ball's centre)
        red = spots.colour == COLOURS.index("red")
        metres = pitch.pixel_to_pitch(spots.xy(), np.where(red, BALL_CENTRE_HEIGHT_M, self.config.plate_height_m)) \
            if len(spots) else np.empty((0, 2))
        fits, spots, metres = self._robots(frame, spots, metres, pitch, stamp_ns)
        self._ball(frame, spots, metres, pitch, fits, stamp_ns)
        self.seq += 1
        world = WorldState(stamp_ns=stamp_ns, frame_seq=self.seq, camera_id=self.config.camera_id,
                           undistorted=True, ball=Ball(**{f: getattr(self.ball, f) for f in Ball.__struct_fields__}),
                           robots=[Robot(**{f: getattr(r, f) for f in Robot.__struct_fields__}) for r in self.robots.values()])
        if pixel_scale != 1.0:
            for o in (world.ball, *world.robots):
                if o.px or o.py:  # (0, 0): not known
                    o.px, o.py = rescale_px(o.px, pixel_scale), rescale_px(o.py, pixel_scale)
        world.latency_ns = max(0, now_ns() - stamp_ns)
        b = self.ball
        self.last = FrameResult(spots, fits, world, (b.px, b.py) if b.visible and not b.imaginary else None)
        return world

    def _windows(self, pitch: Pitch, stamp_ns: int) -> list[tuple[int, int, int, int]] | None:
        """The rectangles (frame pixels) to look for this frame's spots in, or None: the whole
        frame. Each target seen in the last frame has a window: the box, in metres, of what its
        spots can reach from its track's prediction (plate and gate, or the ball's gate, and
        WINDOW_MARGIN_M), through the camera model. The whole frame every FULL_EVERY frames, and
        whenever a target seen within TRACK_LOST_S was not seen in the last frame (lost, hidden,
        lifted); one gone longer is left to those searches (a robot put back on the pitch, a
        ball no one has seen for a second, are found within FULL_EVERY frames)."""
        if self._since_full >= FULL_EVERY or self.last is None or self.last.world.stamp_ns >= stamp_ns:
            return None
        cfg = self.config
        centres, reach, heights = [], [], []
        for ident, tr in self.tracks.items():
            if not (self.robots[ident].visible and tr.known):
                if tr.known and tr.since_s(stamp_ns) < TRACK_LOST_S:
                    return None  # just lost: looked for everywhere
                continue
            x, y, _ = tr.predict(stamp_ns)
            centres.append((x, y))
            reach.append(cfg.layout.corner_m * 1.3 + tr.gate_m(stamp_ns) + WINDOW_MARGIN_M)
            heights.append(cfg.plate_height_m)
        bt = self.ball_track
        if self.ball.visible and not self.ball.imaginary and bt.seen_ns is not None:
            centres.append(bt.predict(stamp_ns))
            reach.append(bt.gate_m(stamp_ns) + BALL_RADIUS_M + WINDOW_MARGIN_M)
            heights.append(BALL_CENTRE_HEIGHT_M)
        elif bt.seen_ns is not None and bt.since_s(stamp_ns) < TRACK_LOST_S:
            return None  # the ball just lost (or hidden by a robot): looked for everywhere
        if not centres:
            return None
        c, d = np.array(centres), np.array(reach)[:, None]
        box = np.concatenate([c + d * corner for corner in ((-1, -1), (1, -1), (1, 1), (-1, 1))])  # (4n, 2)
        px = pitch.pitch_to_pixel(box, np.tile(heights, 4)).reshape(4, len(c), 2)
        lo, hi = np.floor(px.min(axis=0)).astype(int), np.ceil(px.max(axis=0)).astype(int) + 1
        return [(int(a), int(b), int(e), int(f)) for (a, b), (e, f) in zip(lo.tolist(), hi.tolist())]

    def settle(self) -> None:
        """What the last frame left for later frames only (how each well-seen robot's spots looked,
        for finding it when it is seen badly), done now if not yet: the service calls this once
        the world state is published, so it is off the frame's latency; otherwise the next
        `process` does it first. Either way every frame's world state is the same."""
        later, self._later = self._later, []
        for work, *args in later:
            work(*args)

    def _robots(self, frame: np.ndarray, spots: Spots, metres: np.ndarray, pitch: Pitch, stamp_ns: int):
        """Robots from the frame's spots: first each recently seen robot from the spots around
        where its track says it is (its identity carried, its heading kept unless the spots
        tell another), then the spots left over through grouping and the specification's
        filters (robots not tracked, or lost; a far-off fix of a tracked robot only when its
        spots alone tell who it is); last, a robot still missing is looked for where its track
        says it is with the colours its own spots had (a dim corner, a washed-out plate).
        Returns (fits, spots, metres): the spots with those found by that last search."""
        cfg = self.config
        red = COLOURS.index("red")
        colour, area = spots.colour.tolist(), spots.area.tolist()
        a_full = self._spot_area(pitch, spots)
        plate_spots = [PlateSpot(COLOURS[c], x, y, a, i)
                       for i, (c, (x, y), a) in enumerate(zip(colour, metres.tolist(), area)) if c != red]
        fits: dict[tuple[str, str], PlateFit] = {}
        used: set[int] = set()
        self._from_tracks(plate_spots, a_full, stamp_ns, fits, used)
        rest = [p for p in plate_spots if p.index not in used]
        todo = [ident for ident in IDENTITIES if ident not in fits]
        if rest and todo:
            last = {ident: (t.x, t.y) for ident, t in self.tracks.items() if t.known}
            for f in identify(group_spots(rest, cfg.layout), cfg.layout, last):
                ident = (f.team, f.marker)
                if ident in fits or any(math.hypot(f.x - g.x, f.y - g.y) < cfg.layout.block_m for g in fits.values()):
                    continue
                tr = self.tracks[ident]
                prior = tr.predict(stamp_ns) if tr.known else None
                near = prior is not None and math.hypot(f.x - prior[0], f.y - prior[1]) <= tr.gate_m(stamp_ns)
                # weighted, from the track's prediction when it is near, else from the filters' pose
                refit = fit_identity(f.spots, *ident, cfg.layout, prior if near else (f.x, f.y, f.heading),
                                     [min(1.0, p.area / a_full) for p in f.spots]) or f
                recent = tr.since_s(stamp_ns) < TRACK_LOST_S
                if recent and not near and not (refit.strong and f.filter <= 2):
                    continue  # a far-off plate named after a robot seen here a moment ago: not without proof
                refit.filter = f.filter
                fits[ident] = refit
        present: set[tuple[str, str]] = set()
        for ident, tr in self.tracks.items():
            weak = ident in fits and len(fits[ident].spots) < 3
            if (ident in fits and not weak) or not tr.known or self.robots[ident].ghost:
                continue
            others = {k: g for k, g in fits.items() if k != ident}
            mine = fits[ident].spots if weak else []
            f, spots, metres, seen_any = self._look_for(frame, pitch, ident, tr, stamp_ns, others, spots, metres,
                                                        a_full, mine)
            if f is not None and (not weak or len(f.spots) > len(fits[ident].spots)):
                fits[ident] = f
            elif seen_any:
                present.add(ident)
        if fits:
            order = list(fits)
            pix = pitch.pitch_to_pixel([[fits[k].x, fits[k].y] for k in order], cfg.plate_height_m)
            pix_of = {k: pix[j] for j, k in enumerate(order)}
        half_l, half_w = pitch.length_m / 2 + 0.15, pitch.width_m / 2 + 0.15
        for ident, f in fits.items():
            sample = (self.seq + IDENTITIES.index(ident)) % LOOK_EVERY == 0  # (one robot or two a frame)
            r = self.robots[ident]
            tr = self.tracks[ident]
            if not f.told and len(f.spots) < 2:  # one spot: the heading it had
                f.heading = tr.heading if tr.known else f.heading
                tr.seen(stamp_ns, f.x, f.y, None)
            else:
                tr.seen(stamp_ns, f.x, f.y, f.heading)
            tr.absent_ns = None
            lifted = f.spacing > LIFTED_SPACING and len(f.spots) >= 3
            lifted = lifted or not (abs(f.x) <= half_l and abs(f.y) <= half_w)  # off the pitch
            r.x, r.y, r.heading = f.x, f.y, f.heading
            r.vx, r.vy, r.omega = tr.filt.vx, tr.filt.vy, tr.filt.omega
            r.px, r.py = float(pix_of[ident][0]), float(pix_of[ident][1])
            r.visible, r.ghost = True, lifted
            if sample and len(f.spots) >= 3 and f.cost < 4.0 * len(f.spots) and 0.8 < f.spacing < 1.25:
                self._later.append((self._remember_looks, frame, spots, f, tr))  # (for later frames: `settle`)
        for ident, r in self.robots.items():
            if ident in fits:
                continue
            tr = self.tracks[ident]
            tr.filt.coast()
            r.visible = False
            r.vx = r.vy = r.omega = 0.0
            if ident in present:  # something of it is there: not gone, only not seen well enough
                tr.absent_ns = None
            elif tr.absent_ns is None:
                tr.absent_ns = stamp_ns
            gone = tr.absent_ns is not None and (stamp_ns - tr.absent_ns) * 1e-9 > GHOST_AFTER_S
            r.ghost = not tr.known or gone
        return list(fits.values()), spots, metres

    def _look_for(self, frame, pitch: Pitch, ident, tr: RobotTrack, stamp_ns: int, fits: dict, spots: Spots,
                  metres: np.ndarray, a_full: float, mine: list[PlateSpot]):
        """A robot not found among the frame's spots, looked for where its track puts it, with
        boxes around the colours its spots had when last seen well (or the calibration's,
        loosened). Returns (fit or None, spots, metres, whether any spot of its colours is
        there)."""
        cfg = self.config
        prior = tr.predict(stamp_ns)
        gate = tr.gate_m(stamp_ns) if tr.since_s(stamp_ns) < TRACK_LOST_S else 0.05
        reach = cfg.layout.corner_m * 1.3 + gate
        mpp = pitch.camera.metres_per_pixel(cfg.plate_height_m)
        (cx, cy), = pitch.pitch_to_pixel([[prior[0], prior[1]]], cfg.plate_height_m)
        r_px = reach / mpp + 3
        rect = (int(cx - r_px), int(cy - r_px), int(cx + r_px) + 1, int(cy + r_px) + 1)
        team, marker = ident
        boxes = {c: self._look_boxes(tr, c) for c in (team, marker, OTHER[marker])}
        boxes = {c: b for c, b in boxes.items() if b}
        if not boxes:
            return None, spots, metres, False
        local = find_in(frame, rect, boxes, {c: 0.35 * a_full for c in boxes})
        if not len(local):
            return None, spots, metres, bool(mine)
        m = pitch.pixel_to_pitch(local.xy(), cfg.plate_height_m)
        ok = np.hypot(m[:, 0] - prior[0], m[:, 1] - prior[1]) < reach
        for g in fits.values():  # not another robot's
            ok &= np.hypot(m[:, 0] - g.x, m[:, 1] - g.y) > cfg.layout.block_m * 0.6
        if len(spots):  # nor found by the frame's own pass already
            same = ((spots.colour[None, :] == local.colour[:, None]) & (np.abs(spots.x[None, :] - local.x[:, None]) < 2.0)
                    & (np.abs(spots.y[None, :] - local.y[:, None]) < 2.0))
            ok &= ~same.any(axis=1)
        keep = np.flatnonzero(ok).tolist()
        if not keep:
            return None, spots, metres, bool(mine)
        base = len(spots)
        pts = list(mine) + [PlateSpot(COLOURS[int(local.colour[k])], float(m[k, 0]), float(m[k, 1]),
                                      float(local.area[k]), base + j) for j, k in enumerate(keep)]
        f = fit_identity(pts, team, marker, cfg.layout, prior, [min(1.0, p.area / a_full) for p in pts])
        ok = f is not None and math.hypot(f.x - prior[0], f.y - prior[1]) <= gate and not contradicted(f, pts, cfg.layout) and (
            len(f.spots) >= 2 or (f.spots[0].colour == team and math.hypot(f.x - prior[0], f.y - prior[1]) < 0.015))
        if not ok:
            return None, spots, metres, True
        k = np.array(keep)
        spots = Spots(np.concatenate([spots.colour, local.colour[k]]), np.concatenate([spots.x, local.x[k]]),
                      np.concatenate([spots.y, local.y[k]]), np.concatenate([spots.area, local.area[k]]))
        metres = np.concatenate([metres.reshape(-1, 2), m[k]])
        f.filter = 3
        return f, spots, metres, True

    def _look_boxes(self, tr: RobotTrack, colour: str) -> list:
        """HSV boxes for one of a robot's spot colours: around how its spots looked when last
        seen well, or the calibration's boxes with their S and V minima halved."""
        look = tr.looks.get(colour)
        if look is None:
            boxes = self.config.thresholds.get(colour, [])
            return [((lo[0], max(LOOK_S_FLOOR, lo[1] // 2), max(LOOK_V_FLOOR, lo[2] // 2)), tuple(hi)) for lo, hi in boxes]
        return _boxes_around(look)

    def _remember_looks(self, frame: np.ndarray, spots: Spots, f: PlateFit, tr: RobotTrack) -> None:
        """Each fitted spot's core into the robot's looks (a running average)."""
        got = [(p.colour, spots.x[p.index], spots.y[p.index]) for p in f.spots]
        for (colour, _, _), look in zip(got, _looks_at(frame, [(x, y) for _, x, y in got])):
            if look is None:
                continue
            hue, sat, val = look
            old = tr.looks.get(colour)
            if old is None:
                tr.looks[colour] = SpotLook(hue, sat, val)
            else:
                old.blend(hue, sat, val, LOOK_RATE)

    def _remember_ball_look(self, frame: np.ndarray, x: float, y: float) -> None:
        """The ball's core where the frame's own pass found it, into its look."""
        for hue, sat, val in [k for k in _looks_at(frame, [(x, y)]) if k is not None]:
            bt = self.ball_track
            if bt.look is None:
                bt.look = SpotLook(hue, sat, val)
            else:
                bt.look.blend(hue, sat, val, LOOK_RATE)

    def _look_for_ball(self, frame: np.ndarray, pitch: Pitch, plates: list, stamp_ns: int):
        """The ball not found among the frame's spots, looked for within its track's gate
        (at most BALL_LOOK_MAX_M) of where the track puts it, or, when it was last seen long
        ago and is taken as hidden by a robot (imaginary), within BALL_IN_RANGE_M of that
        robot (pushed along a wall, it comes out beside it); with boxes around the colour it
        had when the frame's own pass last found it: a blob of the ball's size whose centre is
        inside the ball's region, off every plate, not at a decoy. Returns (x, y, px, py) of
        the one nearest the prediction, or None. A fix far from the track's waits for a second
        frame (`BallTrack.offer`), and so does one beside a hider (the track being too old
        to gate it): taken only when the last frame's was within reach of it."""
        bt = self.ball_track
        if bt.look is None:
            return None
        holder = self.robots.get(self.holder) if self.holder is not None and self.ball.imaginary else None
        if bt.since_s(stamp_ns) <= BALL_LOOK_S:
            px, py = bt.predict(stamp_ns)
            reach = min(bt.gate_m(stamp_ns), BALL_LOOK_MAX_M)
        elif holder is not None and holder.visible and not holder.ghost:
            px, py, reach = holder.x, holder.y, BALL_IN_RANGE_M
        else:
            self._beside = None
            return None
        beside = bt.since_s(stamp_ns) > BALL_LOOK_S
        mpp = pitch.camera.metres_per_pixel(BALL_CENTRE_HEIGHT_M)
        (cx, cy), = pitch.pitch_to_pixel([[px, py]], BALL_CENTRE_HEIGHT_M)
        r_px = (reach + BALL_RADIUS_M) / mpp + 2
        rect = (int(cx - r_px), int(cy - r_px), int(cx + r_px) + 1, int(cy + r_px) + 1)
        disc = math.pi * (BALL_RADIUS_M / mpp) ** 2
        local = find_in(frame, rect, {"red": _boxes_around(bt.look)}, {"red": BALL_AREA_MIN * disc})
        small = local.area <= BALL_AREA_MAX * disc
        local = Spots(local.colour[small], local.x[small], local.y[small], local.area[small])
        if not len(local):
            self._beside = None
            return None
        region = self._region_for(pitch)
        h, w = region.ball.shape
        m = pitch.pixel_to_pitch(local.xy(), BALL_CENTRE_HEIGHT_M)
        ok = (np.hypot(m[:, 0] - px, m[:, 1] - py) <= reach) & _in_boxes(m, self._region[2])
        xi, yi = np.clip(np.round(local.x).astype(int), 0, w - 1), np.clip(np.round(local.y).astype(int), 0, h - 1)
        ok &= region.ball[yi, xi] > 0
        if plates and ok.any():
            at_plate = pitch.pixel_to_pitch(local.xy(), self.config.plate_height_m)
            ok &= np.array([not any(_on_plate(float(a), float(b), p) for p in plates) for a, b in at_plate.tolist()])
        best = None
        for k in np.flatnonzero(ok).tolist():
            x, y = float(m[k, 0]), float(m[k, 1])
            d = math.hypot(x - px, y - py)
            if not bt.decoy(stamp_ns, x, y) and (best is None or d < best[0]):
                best = (d, x, y, float(local.x[k]), float(local.y[k]))
        if beside:
            last, self._beside = self._beside, (stamp_ns, best[1], best[2]) if best is not None else None
            gap = (stamp_ns - last[0]) * 1e-9 if last is not None else math.inf
            if best is None or not (0 < gap <= FOLLOW_GAP_S
                                    and math.hypot(best[1] - last[1], best[2] - last[2]) <= 0.05 + BALL_MAX_SPEED * gap):
                return None
        self._beside = None
        return best[1:] if best is not None else None

    def _spot_area(self, pitch: Pitch, spots: Spots) -> float:
        """A whole spot's area in pixels, for the weights: the median of this frame's, or the
        pitch model's when there are few."""
        if len(spots) >= 6:
            a = sorted(spots.area.tolist())
            return max(4.0, 0.8 * a[len(a) // 2])
        r = 0.017 / pitch.camera.metres_per_pixel(self.config.plate_height_m)
        return math.pi * r * r

    def _from_tracks(self, plate_spots: list[PlateSpot], a_full: float, stamp_ns: int,
                     fits: dict, used: set[int]) -> None:
        """Each robot seen in the last TRACK_LOST_S, fitted to the spots around its prediction;
        where two want the same spots, the better fit keeps them and the other tries again."""
        cfg = self.config
        reach = cfg.layout.corner_m * 1.3
        cands = {}
        for ident, tr in self.tracks.items():
            if not tr.known or tr.since_s(stamp_ns) > TRACK_LOST_S:
                continue
            px, py, ph = tr.predict(stamp_ns)
            gate = tr.gate_m(stamp_ns)
            near = [p for p in plate_spots if abs(p.x - px) < reach + gate and abs(p.y - py) < reach + gate
                    and math.hypot(p.x - px, p.y - py) < reach + gate]
            cands[ident] = ((px, py, ph), gate, near)
        for _ in range(3):
            changed = False
            trial = {}
            for ident, (prior, gate, near) in cands.items():
                if ident in fits:
                    continue
                pts = [p for p in near if p.index not in used]
                f = fit_identity(pts, *ident, cfg.layout, prior, [min(1.0, p.area / a_full) for p in pts]) if pts else None
                if f is None or math.hypot(f.x - prior[0], f.y - prior[1]) > gate or contradicted(f, pts, cfg.layout):
                    continue
                if len(f.spots) < 2 and not (f.spots[0].colour == ident[0]
                                             and math.hypot(f.x - prior[0], f.y - prior[1]) < 0.015):
                    continue  # one spot: only the robot's own centre, where it stood
                if len(f.spots) >= 3 and not 0.7 < f.spacing < 1.4:
                    continue
                trial[ident] = f
            # conflicts: a spot wanted by two robots goes to the better-seen one
            for ident, f in sorted(trial.items(), key=lambda kv: (-len(kv[1].spots), kv[1].cost)):
                idx = {p.index for p in f.spots}
                if idx & used or any(math.hypot(f.x - g.x, f.y - g.y) < cfg.layout.block_m for g in fits.values()):
                    changed = True
                    continue
                f.filter = 1 if f.strong and len(f.spots) >= 4 else (2 if f.strong else 3)
                fits[ident] = f
                used.update(idx)
            if not changed:
                return

    def _ball(self, frame: np.ndarray, spots: Spots, metres: np.ndarray, pitch: Pitch, fits: list,
              stamp_ns: int) -> None:
        """The ball: the red spot off every plate's footprint (tested at plate height, where a
        plate's pink corners are, so parallax cannot move a corner off its plate) nearest where
        the ball track expects it, or the largest, and not at a decoy (a red thing that lay
        still while the ball was elsewhere); missed there, it is looked for around where its
        track puts it with its own recent colour (`_look_for_ball`); a far jump waits for a
        second frame; a ball at rest and not seen stays where it was; hidden by a robot, it is imaginary."""
        red = spots.of("red")
        if len(red):  # (the region's mask tested each spot's pixel; this, its centre in metres)
            red = red[_in_boxes(metres[red], self._region[2])][:BALL_CANDIDATES]
        b = self.ball
        bt = self.ball_track
        cands = []
        plates = [(f.x, f.y, f.heading) for f in fits]
        plates += [(r.x, r.y, r.heading) for ident, r in self.robots.items()
                   if not r.visible and not r.ghost and self.tracks[ident].known]
        if len(red):
            at_plate = pitch.pixel_to_pitch(spots.xy()[red], self.config.plate_height_m) if plates else None
            for k, i in enumerate(red):
                if plates and any(_on_plate(float(at_plate[k, 0]), float(at_plate[k, 1]), p) for p in plates):
                    continue  # a pink corner, or something else on a plate
                cands.append((int(i), float(metres[i, 0]), float(metres[i, 1])))
        if cands and bt.seen_ns is not None and bt.since_s(stamp_ns) < 1.0:
            px, py = bt.predict(stamp_ns)
            cands.sort(key=lambda c: math.hypot(c[1] - px, c[2] - py))
        for i, x, y in [c for c in cands if not bt.decoy(stamp_ns, c[1], c[2])][:1]:
            if bt.offer(stamp_ns, x, y):
                bt.others(stamp_ns, [(c[1], c[2]) for c in cands if c[0] != i])  # (red things the ball is not)
                b.x, b.y, b.vx, b.vy = bt.x, bt.y, bt.vx, bt.vy
                b.px, b.py = float(spots.x[i]), float(spots.y[i])
                b.visible, b.imaginary = True, False
                self.holder = self._nearest_robot(x, y)
                self._later.append((self._remember_ball_look, frame, b.px, b.py))
                return
        found = self._look_for_ball(frame, pitch, plates, stamp_ns)
        if found is not None and bt.offer(stamp_ns, found[0], found[1]):
            b.x, b.y, b.vx, b.vy = bt.x, bt.y, bt.vx, bt.vy
            b.px, b.py = found[2], found[3]
            b.visible, b.imaginary = True, False
            self.holder = self._nearest_robot(found[0], found[1])
            return
        bt.missed()
        b.visible, b.vx, b.vy = False, 0.0, 0.0
        if bt.at_rest and bt.since_s(stamp_ns) < BALL_REST_KEEP_S:
            b.x, b.y, b.imaginary = bt.x, bt.y, False  # it stays where it lay
            return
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


def ball_boxes(pitch: Pitch) -> list[tuple[float, float, float, float]]:
    """Where the ball's centre can be, as boxes (x0, x1, y0, y1) in pitch metres at its height:
    over the pitch up to BALL_MARGIN_M past the outline, and in each goal (as wide as its posts
    and 2 cm more, GOAL_DEPTH_M deep behind its goal line)."""
    hl, hw = pitch.length_m / 2, pitch.width_m / 2
    boxes = [(-hl - BALL_MARGIN_M, hl + BALL_MARGIN_M, -hw - BALL_MARGIN_M, hw + BALL_MARGIN_M)]
    posts = [float(np.max(np.abs(g[:, 1]))) for g in (pitch.left_goal_m, pitch.right_goal_m) if len(g)]
    gh = max(posts) + 0.02 if posts else 0.0
    if gh > 0:
        boxes += [(-hl - GOAL_DEPTH_M, -hl, -gh, gh), (hl, hl + GOAL_DEPTH_M, -gh, gh)]
    return boxes


def _in_boxes(xy: np.ndarray, boxes: list[tuple[float, float, float, float]]) -> np.ndarray:
    """True for the points (N, 2) inside any of the boxes (x0, x1, y0, y1)."""
    x, y = xy[:, 0], xy[:, 1]
    inside = np.zeros(len(xy), bool)
    for x0, x1, y0, y1 in boxes:
        inside |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return inside


def _boxes_around(look: SpotLook) -> list:
    """HSV boxes around how a spot looked: hue within LOOK_HUE, S and V at least LOOK_FRACTION
    of its own (not under the floors)."""
    s_lo = int(max(LOOK_S_FLOOR, LOOK_FRACTION * look.s))
    v_lo = int(max(LOOK_V_FLOOR, LOOK_FRACTION * look.v))
    lo, hi = look.h - LOOK_HUE, look.h + LOOK_HUE
    if lo < 0:
        return [((0, s_lo, v_lo), (int(hi), 255, 255)), (((int(lo) + 180), s_lo, v_lo), (180, 255, 255))]
    if hi > 180:
        return [((int(lo), s_lo, v_lo), (180, 255, 255)), ((0, s_lo, v_lo), (int(hi) - 180, 255, 255))]
    return [((int(lo), s_lo, v_lo), (int(hi), 255, 255))]


def _looks_at(frame: np.ndarray, points: list[tuple[float, float]]) -> list[tuple[float, float, float] | None]:
    """How the frame looks at each point's core (3x3 pixels): (circular-mean hue, median S,
    median V), or None for a point at the frame's border."""
    h, w = frame.shape[:2]
    at = [(int(round(x)), int(round(y))) for x, y in points]
    inside = [1 <= x < w - 1 and 1 <= y < h - 1 for x, y in at]
    got = [p for p, ok in zip(at, inside) if ok]
    if not got:
        return [None] * len(points)
    patches = np.concatenate([frame[y - 1:y + 2, x - 1:x + 2] for x, y in got], axis=0)
    hsv = cv2.cvtColor(patches, cv2.COLOR_BGR2HSV).reshape(len(got), 9, 3)
    ang = hsv[..., 0].astype(np.float64) * (math.pi / 90.0)
    hues = (np.degrees(np.arctan2(np.sin(ang).sum(axis=1), np.cos(ang).sum(axis=1))) / 2.0) % 180.0
    sv = np.sort(hsv[..., 1:], axis=1)[:, 4].astype(float)  # the medians of 9
    looks = iter([(hue, sat, val) for hue, (sat, val) in zip(hues.tolist(), sv.tolist())])
    return [next(looks) if ok else None for ok in inside]


def _on_plate(x: float, y: float, plate: tuple[float, float, float]) -> bool:
    """Whether (x, y) (metres at plate height) lies on the plate at pose `plate`."""
    c, s = math.cos(plate[2]), math.sin(plate[2])
    dx, dy = x - plate[0], y - plate[1]
    return abs(c * dx + s * dy) <= PLATE_FOOTPRINT_M and abs(-s * dx + c * dy) <= PLATE_FOOTPRINT_M


def process_timed(vision: Vision, frame: np.ndarray) -> tuple[WorldState, float]:
    """Process one frame; returns the world and the wall time it took, milliseconds."""
    t = time.perf_counter()
    w = vision.process(frame)
    return w, (time.perf_counter() - t) * 1e3

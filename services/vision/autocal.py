"""Automatic colour calibration: the colour classes found from what a plate and the ball are.

No thresholds are needed to start. From one frame with plates on the pitch:
1. Candidate spots by local colour contrast: a difference of Gaussians at the spot's scale (its
   radius in pixels from the pitch model) on CIE Lab (lightness weighted down) responds to any
   small disc that differs in colour from what is around it. Local maxima inside the pitch
   outline (seen at plate height) are kept if they are disc-like (along a line or an edge the
   response stays high on both sides of the peak: white lines, walls), coloured (their chroma
   differs from the carpet's, the frame's median) and not much weaker than the strongest.
2. Plate hypotheses in pitch metres at plate height: a centre with three or four corners at
   right angles and at one distance from it (0.5-1.35 times the nominal: the image scale is only
   "about" known, and real plates are smaller than the layout), or three or four corners of a
   square whose centre spot is hidden; scored by spots, strength and geometry, each candidate
   used once. Squares of one hue (where lines cross) are no plates; the plates kept are those
   whose corners two marker hues explain, 3:1 (or 2:1, 3:0) on each plate.
3. Classes: the corner hues split in two, the centre hues into one or two (a hidden or washed
   out centre is left out). The names come from the one common hue shift that best maps every
   class onto its nominal hue (green/pink for corners, yellow/blue for centres), so a camera
   with shifted hues is named right. The ball is the saturated disc off every plate whose hue
   is nearest the (shifted) red.
4. Boxes: for each class, the hue range of its spots' cores (circular; a range through 0 gives
   two boxes), never past the midpoint to another class; S and V minima walk down from the
   spots' medians as long as each spot stays a blob of its own size (a plate's background or a
   neighbour would join it) and few pixels elsewhere in its hue range come in, then stop 60 %
   of the way for a margin both ways.

The search (steps 1-3) lives in autocal_search.py; the boxes (step 4) here.
`Adapter` keeps the boxes adapted while running (slow averages of each class's S, V and hue,
sampled on confidently identified spots; guarded), and `AutoCalibration` is what the service
runs: calibrate from no thresholds, look again for colours still missing, then adapt.
Units: pixels, OpenCV HSV (H 0..180).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from services.vision.autocal_search import (  # noqa: F401  (the search, re-exported)
    Candidate, Found, S_FLOOR, V_FLOOR, _circ_mean, _hue_diff, candidates, find_classes, find_plates, spot_radius_px,
)
from services.vision.spots import COLOURS, Thresholds
from venus.pitch import Pitch


def _disc_pixels(hsv: np.ndarray, spots: list[tuple[float, float, float]], r0: float, r1: float) -> np.ndarray:
    """HSV pixels whose distance from a spot's centre is in [r0, r1) spot radii."""
    out = []
    h, w = hsv.shape[:2]
    for x, y, r in spots:
        R = int(math.ceil(r * r1)) + 1
        x0, y0, x1, y1 = max(0, int(x) - R), max(0, int(y) - R), min(w, int(x) + R + 1), min(h, int(y) + R + 1)
        if x1 <= x0 or y1 <= y0:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        dd = np.hypot(xx - x, yy - y) / r
        out.append(hsv[y0:y1, x0:x1][(dd >= r0) & (dd < r1)])
    return np.concatenate(out) if out else np.empty((0, 3), np.uint8)


@dataclass
class ClassStats:
    """One colour class: hue centre and range (offsets from the centre), S and V minima."""

    hue: float
    lo: float  # offset below the centre (negative)
    hi: float  # offset above the centre
    s_lo: float
    v_lo: float
    n: int = 0  # pixels in the last fit
    # the spots' cores: median S and V and mean hue when the box was fitted (ref_*), and now (an
    # exponential average, cur_*); the box follows cur/ref. None: not measured yet.
    ref_s: float | None = None
    ref_v: float | None = None
    ref_h: float | None = None
    cur_s: float | None = None
    cur_v: float | None = None
    cur_h: float | None = None

    def boxes(self) -> list:
        return _hue_boxes(self.hue + self.lo, self.hue + self.hi, int(round(self.s_lo)), int(round(self.v_lo)))

    def measured(self, s: float, v: float, h: float) -> None:
        self.ref_s, self.ref_v, self.ref_h = s, v, h
        self.cur_s, self.cur_v, self.cur_h = s, v, h


def fit_stats(hsv: np.ndarray, classes: dict[str, list[tuple[float, float, float]]],
              rng: np.random.Generator | None = None, negatives: np.ndarray | None = None,
              protect: list[tuple[float, float, float]] = (),
              sample_xy: np.ndarray | None = None) -> dict[str, ClassStats]:
    """Statistics per class with spots: hue range of its pixels, S and V minima chosen against
    the ring around every spot and a sample of the whole frame. `protect`: more places (x, y,
    radius px) that are no negatives (where a plate's unseen spots must be)."""
    rng = rng or np.random.default_rng(0)
    every = [s for v in classes.values() for s in v]
    h, w = hsv.shape[:2]
    near = np.zeros((h, w), np.uint8)
    spot = np.zeros((h, w), np.uint8)
    for x, y, r in every:
        c = (int(round(x)), int(round(y)))
        cv2.circle(near, c, int(round(2.8 * r)), 1, -1)
        cv2.circle(spot, c, int(round(1.8 * r)), 1, -1)
    for x, y, r in protect:
        cv2.circle(spot, (int(round(x)), int(round(y))), int(round(1.8 * r)), 1, -1)
    ring = hsv[(near > 0) & (spot == 0)]  # around the spots, not on any of them
    if negatives is None:
        idx = rng.integers(0, h * w, 20000)
        negatives = hsv.reshape(-1, 3)[idx[spot.reshape(-1)[idx] == 0]]
    elif sample_xy is not None:  # pixels sampled at these places: leave out those on spots
        negatives = negatives[spot[sample_xy[:, 1], sample_xy[:, 0]] == 0]
    neg_all = np.concatenate([ring, negatives])
    weights = np.concatenate([np.ones(len(ring)), np.full(len(negatives), (h * w) / max(1, len(negatives)))])
    mus = {}
    for name, spots in classes.items():
        if spots:
            pos = _disc_pixels(hsv, spots, 0.0, 0.6)
            pos = pos[pos[:, 1] >= 20]
            if len(pos) >= 5:
                mus[name] = (_circ_mean(pos[:, 0], pos[:, 1].astype(float)), pos)
    out: dict[str, ClassStats] = {}
    for name, (mu, pos) in mus.items():
        dpos = _hue_diff(pos[:, 0].astype(float), mu)
        lo_d, hi_d = np.percentile(dpos, 2) - 5.0, np.percentile(dpos, 98) + 5.0
        lo_d, hi_d = _cap(name, mu, lo_d, hi_d, {k: v[0] for k, v in mus.items()})
        s_lo, v_lo = _sv_path(hsv, classes[name], mu + lo_d, mu + hi_d, pos, neg_all, weights)
        out[name] = ClassStats(mu, float(lo_d), float(hi_d), float(s_lo), float(v_lo), len(pos))
        out[name].measured(float(np.median(pos[:, 1])), float(np.median(pos[:, 2])), mu)
    return out


def _cap(name: str, mu: float, lo_d: float, hi_d: float, others: dict[str, float]) -> tuple[float, float]:
    """Never reach past the midpoint to another class's hue."""
    for other, mo in others.items():
        if other == name:
            continue
        dd = float(_hue_diff(mo, mu))
        if dd > 0:
            hi_d = min(hi_d, dd / 2.0 - 0.5)
        else:
            lo_d = max(lo_d, dd / 2.0 + 0.5)
    return min(lo_d, -1.0), max(hi_d, 1.0)


def _hue_mask(hue: np.ndarray, lo: float, hi: float) -> np.ndarray:
    d = _hue_diff(hue.astype(np.float32), (lo + hi) / 2.0)
    return np.abs(d) <= (hi - lo) / 2.0


def _sv_path(hsv: np.ndarray, spots: list[tuple[float, float, float]], h_lo: float, h_hi: float,
             core: np.ndarray, neg: np.ndarray, weights: np.ndarray, steps: int = 20) -> tuple[int, int]:
    """S and V minima: from the spots' median (strict) down towards the floors (loose), as far
    as each spot stays a blob of its own size (a plate's background, or a neighbour, would join
    it) and the pixels elsewhere in its hue range stay few; then back off part of the way for a
    margin both ways."""
    s_hi = float(np.percentile(core[:, 1], 40))
    v_hi = float(np.percentile(core[:, 2], 40))
    patches = []
    h, w = hsv.shape[:2]
    for x, y, r in spots:
        R = int(math.ceil(3.0 * r))
        x0, y0, x1, y1 = max(0, int(x) - R), max(0, int(y) - R), min(w, int(x) + R + 1), min(h, int(y) + R + 1)
        if x1 - x0 < 3 or y1 - y0 < 3:
            continue
        p = hsv[y0:y1, x0:x1]
        yy, xx = np.mgrid[y0:y1, x0:x1]
        centre = np.hypot(xx - x, yy - y) <= max(1.0, 0.5 * r)
        patches.append((p[..., 1], p[..., 2], _hue_mask(p[..., 0], h_lo, h_hi), centre, math.pi * r * r))
    in_hue = _hue_mask(neg[:, 0], h_lo, h_hi)
    neg_h, w_h = neg[in_hue], weights[in_hue]
    t_ok = 0.0
    for t in np.linspace(0.0, 1.0, steps + 1)[1:]:
        s_min = s_hi - t * (s_hi - S_FLOOR)
        v_min = v_hi - t * (v_hi - V_FLOOR)
        bad = 0
        for ps, pv, ph, centre, area in patches:
            m = (ph & (ps >= s_min) & (pv >= v_min)).astype(np.uint8)
            n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
            ids = np.unique(lab[centre & (m > 0)])
            ids = ids[ids > 0]
            if len(ids) == 0:
                continue
            blob = stats[ids]
            touches = ((blob[:, 0] == 0) | (blob[:, 1] == 0) | (blob[:, 0] + blob[:, 2] >= m.shape[1])
                       | (blob[:, 1] + blob[:, 3] >= m.shape[0])).any()
            if touches or blob[:, 4].sum() > 1.8 * area:
                bad += 1
        stray = float(w_h[(neg_h[:, 1] >= s_min) & (neg_h[:, 2] >= v_min)].sum())
        if not patches or bad > 0.2 * len(patches) or stray > 2.0 * max(p[4] for p in patches):
            break
        t_ok = t
    t_fin = 0.6 * t_ok
    return int(round(s_hi - t_fin * (s_hi - S_FLOOR))), int(round(v_hi - t_fin * (v_hi - V_FLOOR)))


def _hue_boxes(lo: float, hi: float, s_lo: int, v_lo: int) -> list:
    lo_i, hi_i = int(math.floor(lo)), int(math.ceil(hi))
    if lo_i < 0:
        return [((0, s_lo, v_lo), (hi_i, 255, 255)), ((180 + lo_i, s_lo, v_lo), (180, 255, 255))]
    if hi_i > 180:
        return [((lo_i, s_lo, v_lo), (180, 255, 255)), ((0, s_lo, v_lo), (hi_i - 180, 255, 255))]
    return [((lo_i, s_lo, v_lo), (hi_i, 255, 255))]


def to_thresholds(stats: dict[str, ClassStats]) -> Thresholds:
    return {name: st.boxes() for name, st in stats.items()}


def calibrate_stats(frame: np.ndarray, pitch: Pitch) -> tuple[dict[str, ClassStats], Found]:
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame, (3, 3), 0), cv2.COLOR_BGR2HSV)
    found = find_classes(frame, pitch, hsv)
    return fit_stats(hsv, found.classes, protect=plate_slots(found, spot_radius_px(pitch))), found


def plate_slots(found: Found, r: float) -> list[tuple[float, float, float]]:
    """Every place a spot of a found plate may be (its corners turned by right angles, and the
    centre), in pixels, with radius r."""
    out = []
    c = found.candidates
    for p in found.plates:
        cx, cy = p["x"], p["y"]
        out.append((cx, cy, r))
        for j in p["corners"]:
            dx, dy = c[j].x - cx, c[j].y - cy
            out.extend([(cx - dy, cy + dx, r), (cx - dx, cy - dy, r), (cx + dy, cy - dx, r)])
    return out


def calibrate(frame: np.ndarray, pitch: Pitch, start: Thresholds | None = None) -> Thresholds:
    """Thresholds for every colour found in `frame`; colours not found keep `start`'s boxes."""
    stats, _ = calibrate_stats(frame, pitch)
    out = {k: list(v) for k, v in (start or {}).items()}
    out.update(to_thresholds(stats))
    return out


class Adapter:
    """Keeps thresholds adapted while running, from the spots of confidently identified robots.

        adapter = Adapter()
        th = adapter.calibrate(frame, pitch)          # from no thresholds at all
        vision.set_thresholds(th)
        ...every frame, after vision.process(frame):
        th = adapter.observe(frame, vision.last)      # new thresholds, or None

    Every `every` frames, the cores of the spots of robots found through filter 1 or 2 with 4 or
    5 spots at the plate's own scale are sampled (a few pixels each, so it costs tens of
    microseconds): per class, median S and V and mean hue. Slow exponential averages (`rate`)
    of these follow the light; each class's box keeps its fitted shape, its S and V minima scaled
    by now/then and its hue range turned by the hue's drift. Guards: a class's sample is
    ignored when it has too few pixels or jumps (hue by more than `max_hue_jump`, S or V by more
    than a factor `max_jump`) from the running average; the averages stay within a factor
    `max_drift` of the calibration's and the hue within `max_hue_drift`; minima never fall
    below the floors; hue ranges never cross. Classes not sampled this time (the ball hidden)
    follow the common change of those that were, if at least two were."""

    def __init__(self, rate: float = 0.3, every: int = 4, max_hue_jump: float = 10.0, max_jump: float = 1.5,
                 max_drift: float = 3.0, max_hue_drift: float = 20.0, max_step: float = 12.0) -> None:
        self.rate, self.every, self.max_hue_jump, self.max_jump = rate, every, max_hue_jump, max_jump
        self.max_drift, self.max_hue_drift, self.max_step = max_drift, max_hue_drift, max_step
        self.stats: dict[str, ClassStats] = {}
        self.base: dict[str, ClassStats] = {}  # the boxes as fitted, which the adapted ones scale
        self.frames = 0
        self.updates = 0
        self.rejected = 0
        self.r_px, self.width_px = 4.4, 640

    @property
    def calibrated(self) -> bool:
        return len(self.stats) >= 4

    def set_stats(self, stats: dict[str, ClassStats]) -> None:
        self.stats = {k: replace(v) for k, v in stats.items()}
        self.base = {k: replace(v) for k, v in stats.items()}

    def calibrate(self, frame: np.ndarray, pitch: Pitch) -> Thresholds:
        stats, _ = calibrate_stats(frame, pitch)
        self.r_px, self.width_px = spot_radius_px(pitch), frame.shape[1]
        merged = dict(self.stats)
        merged.update(stats)
        self.set_stats(merged)
        return to_thresholds(self.stats)

    def sample(self, frame: np.ndarray, result) -> dict[str, np.ndarray]:
        """HSV of the cores of the confidently identified spots (and of the ball), per class."""
        spots = result.spots
        good = [f for f in result.fits if f.filter <= 2 and len(f.spots) >= 4 and 0.85 < f.spacing < 1.15]
        h, w = frame.shape[:2]
        k = max(1, int(round(0.45 * self.r_px * w / self.width_px)))
        offs = np.array([(dx, dy) for dy in range(-k, k + 1) for dx in range(-k, k + 1) if dx * dx + dy * dy <= k * k])
        where: dict[str, list[tuple[float, float]]] = {}
        for f in good:
            for sp in f.spots:
                where.setdefault(sp.colour, []).append((float(spots.x[sp.index]), float(spots.y[sp.index])))
        if result.ball_px is not None:  # (the world's px are the camera's; this is the frame's)
            where.setdefault("red", []).append(result.ball_px)
        out = {}
        for name, pts in where.items():
            xy = (np.round(np.array(pts))[:, None, :] + offs[None, :, :]).reshape(-1, 2).astype(int)
            xy[:, 0] = np.clip(xy[:, 0], 0, w - 1)
            xy[:, 1] = np.clip(xy[:, 1], 0, h - 1)
            bgr = frame[xy[:, 1], xy[:, 0]].reshape(1, -1, 3)
            out[name] = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV).reshape(-1, 3)
        return out

    def observe(self, frame: np.ndarray, result) -> Thresholds | None:
        """Given a frame and its FrameResult (vision.last), maybe adapt; new thresholds or None."""
        self.frames += 1
        if result is None or self.frames % self.every:
            return None
        samples = self.sample(frame, result)
        a = self.rate
        ratios = []
        seen = set()
        for name, px in samples.items():
            st = self.stats.get(name)
            if st is None or len(px) < 5:  # (one ball at half size: 5 pixels)
                continue
            s_now, v_now = float(np.median(px[:, 1])), float(np.median(px[:, 2]))
            h_now = _circ_mean(px[:, 0], px[:, 1].astype(float) + 1)
            if st.ref_s is None:  # thresholds from outside: what their spots look like now
                st.measured(s_now, v_now, h_now)
                self.base[name] = replace(st)
                continue
            if (abs(float(_hue_diff(h_now, st.cur_h))) > self.max_hue_jump
                    or not 1 / self.max_jump < s_now / max(1.0, st.cur_s) < self.max_jump
                    or not 1 / self.max_jump < v_now / max(1.0, st.cur_v) < self.max_jump):
                self.rejected += 1
                continue
            st.cur_s += a * (s_now - st.cur_s)
            st.cur_v += a * (v_now - st.cur_v)
            st.cur_h = (st.cur_h + a * float(_hue_diff(h_now, st.cur_h))) % 180.0
            seen.add(name)
            ratios.append((st.cur_s / st.ref_s, st.cur_v / st.ref_v))
        if not seen:
            return None
        if len(ratios) >= 2:  # e.g. the ball, hidden or lost while the light changed
            rs, rv = np.median(np.array(ratios), axis=0)
            for name, st in self.stats.items():
                if name not in seen and st.ref_s is not None:
                    st.cur_s = st.cur_s + a * (st.ref_s * float(rs) - st.cur_s)
                    st.cur_v = st.cur_v + a * (st.ref_v * float(rv) - st.cur_v)
        for name, st in self.stats.items():
            base = self.base.get(name)
            if base is None or st.ref_s is None:
                continue
            lo_k, hi_k = 1.0 / self.max_drift, self.max_drift
            st.cur_s = min(max(st.cur_s, st.ref_s * lo_k), st.ref_s * hi_k)
            st.cur_v = min(max(st.cur_v, st.ref_v * lo_k), st.ref_v * hi_k)
            dh = max(-self.max_hue_drift, min(self.max_hue_drift, float(_hue_diff(st.cur_h, st.ref_h))))
            st.hue = (base.hue + dh) % 180.0
            st.lo, st.hi = base.lo, base.hi
            st.s_lo = min(250.0, max(S_FLOOR, base.s_lo * st.cur_s / st.ref_s))
            st.v_lo = min(250.0, max(V_FLOOR, base.v_lo * st.cur_v / st.ref_v))
        others = {k: v.hue for k, v in self.stats.items()}
        for name, st in self.stats.items():
            st.lo, st.hi = _cap(name, st.hue, st.lo, st.hi, others)
        self.updates += 1
        return to_thresholds(self.stats)


def stats_from_thresholds(thresholds: Thresholds) -> dict[str, ClassStats]:
    """Each colour's boxes as statistics (one hue range, its lowest S and V minima), so that
    thresholds from files or an operator can be adapted too."""
    out = {}
    for name, boxes in thresholds.items():
        if not boxes:
            continue
        (lo0, hi0) = boxes[0]
        h_lo, h_hi = float(lo0[0]), float(hi0[0])
        if len(boxes) == 2:  # a range through 0: (0..a) and (b..180)
            (lo1, hi1) = boxes[1]
            a, b = (h_hi, float(lo1[0])) if h_lo == 0 else (float(hi1[0]), h_lo)
            h_lo, h_hi = b - 180.0, a
        mu = ((h_lo + h_hi) / 2.0) % 180.0
        half = (h_hi - h_lo) / 2.0
        out[name] = ClassStats(mu, -half, half, float(min(b[0][1] for b in boxes)), float(min(b[0][2] for b in boxes)))
    return out


class AutoCalibration:
    """The service's automatic calibration, around a `Vision`:

        auto = AutoCalibration()
        changed = auto.before(vision, frame)   # calibrate (first frames, or missing colours)
        world = vision.process(frame, stamp)
        changed = auto.after(vision, frame)    # adapt

    It starts from no thresholds: the first frame whose plates give the marker colours and a
    team colour sets them (colours it does not find keep what the vision had); colours still
    missing (no ball in view, one team only) are looked for again every `retry` frames (a
    search takes 0.1-0.3 s).

    `before` searches in the caller's thread. To search elsewhere (the service does, off its
    frame loop), split it: `wanted()` once a frame says whether a search is due (and counts the
    frames to the next), `search(frame, pitch)` is the search itself (pure, any thread or
    process), and `apply(vision, result)` takes its result between frames; a result from before
    `reset` or `adopt` (an older `generation`) is dropped."""

    def __init__(self, adapter: Adapter | None = None, retry: int = 90) -> None:
        self.adapter = adapter or Adapter()
        self.retry = retry
        self.done = False
        self._wait = 0
        self.generation = 0  # bumped by reset and adopt: a search started before is stale
        self.searches = 0

    def reset(self) -> None:
        self.done = False
        self._wait = 0
        self.generation += 1
        self.adapter.set_stats({})

    def adopt(self, thresholds: Thresholds) -> None:
        """Thresholds set from outside (an operator): adapt from them from now on."""
        self.adapter.set_stats(stats_from_thresholds(thresholds))
        self.done = True
        self.generation += 1

    def missing(self) -> list[str]:
        return [c for c in COLOURS if c not in self.adapter.stats]

    def wanted(self) -> bool:
        """Once a frame: is a search due now? (Then the next is `retry` frames away.)"""
        if self.done and not self.missing():
            return False
        if self._wait > 0:
            self._wait -= 1
            return False
        self._wait = self.retry
        self.searches += 1
        return True

    @staticmethod
    def search(frame: np.ndarray, pitch: Pitch) -> dict:
        """The expensive part: the classes found in `frame` (pure; 0.1-0.3 s)."""
        stats, _ = calibrate_stats(frame, pitch)
        return {"stats": stats, "r_px": spot_radius_px(pitch), "width_px": int(frame.shape[1])}

    def apply(self, vision, result: dict, generation: int | None = None) -> bool:
        """A search's result into the adapter and `vision`'s thresholds; True if they changed."""
        if generation is not None and generation != self.generation:
            return False
        stats = result["stats"]
        self.adapter.r_px, self.adapter.width_px = result["r_px"], result["width_px"]
        if not self.done:
            if not ({"green", "pink"} <= set(stats) and {"yellow", "blue"} & set(stats)):
                return False
            self.adapter.set_stats(stats)
            self.done = True
        else:
            missing = self.missing()
            new = {k: v for k, v in stats.items() if k in missing}
            if not new:
                return False
            self.adapter.set_stats({**self.adapter.stats, **new})
        th = {k: list(v) for k, v in vision.config.thresholds.items()}
        th.update(to_thresholds(self.adapter.stats))
        vision.set_thresholds(th)
        return True

    def before(self, vision, frame: np.ndarray) -> bool:
        """`wanted`, `search` and `apply` at once, in the caller's thread."""
        if not self.wanted():
            return False
        return self.apply(vision, self.search(frame, vision.pitch_for(frame)))

    def after(self, vision, frame: np.ndarray) -> bool:
        if not self.done:
            return False
        th = self.adapter.observe(frame, vision.last)
        if th is None:
            return False
        merged = {k: list(v) for k, v in vision.config.thresholds.items()}
        merged.update(th)
        vision.set_thresholds(merged)
        return True

"""Automatic colour calibration: the colour classes found from what a plate and the ball are.

No thresholds are needed to start. From one frame with plates on the pitch:
1. Candidate spots: small, bright, saturated discs. A white top-hat of S*V/255 with a kernel
   wider than a spot keeps features smaller than it (spots, the ball) and drops large coloured
   areas (a plate's background, walls); connected components of spot size remain.
2. Plates: candidates linked within a plate's reach (metres at plate height) form groups; a
   group of four or five is a plate. The spot nearest the group's middle is its team centre; with
   only four corners the centre spot (faint ones are missed) is sampled at the corners' middle.
3. Classes: corner hues split in two (three of one colour and one of the other on each plate),
   named green and pink by the nearer prior hue; centre hues split into yellow and blue likewise;
   the ball is the reddest saturated candidate outside every plate.
4. Boxes: for each class, the hue range of its pixels (circular, wrapped ranges become two
   boxes) and the saturation and value minima that best separate its pixels from the pixels
   around every spot and across the frame (2-D histograms over S and V, cumulated).
`adapt` refits from the spots of robots identified while running and moves the boxes a little.
Units: pixels, OpenCV HSV (H 0..180).
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from services.vision.spots import COLOURS, Thresholds
from venus.pitch import PLATE_HEIGHT_M, Pitch

PRIOR_HUE = {"red": 0.0, "yellow": 30.0, "green": 60.0, "blue": 105.0, "pink": 162.0}
SPOT_RADIUS_M = 0.017


def _hue_dist(a: np.ndarray | float, b: float) -> np.ndarray:
    d = np.abs(np.asarray(a, dtype=np.float64) - b) % 180.0
    return np.minimum(d, 180.0 - d)


def _circ_mean(h: np.ndarray) -> float:
    ang = np.asarray(h, dtype=np.float64) * (2 * np.pi / 180.0)
    return float(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()) * 180.0 / (2 * np.pi)) % 180.0


def candidates(frame: np.ndarray, pitch: Pitch) -> tuple[np.ndarray, list[dict]]:
    """Spot-like peaks: (hsv image, list of {x, y, area, h, s, v}), strongest first.

    Spots are small discs brighter than what is around them (a plate's background may be as
    saturated as its spots, but it is darker) and clearly coloured: a white top-hat of V over
    the coloured pixels, smoothed at the spot's scale; its local maxima are the candidates, so
    spots that touch still give one peak each.
    """
    mpp = pitch.camera.metres_per_pixel(PLATE_HEIGHT_M)
    r_px = SPOT_RADIUS_M / mpp
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame, (3, 3), 0), cv2.COLOR_BGR2HSV)
    s_ch, v_ch = hsv[..., 1], hsv[..., 2]
    score = np.where(s_ch >= 45, v_ch, 0).astype(np.uint8)
    k = int(2 * 2.6 * r_px) | 1
    top = cv2.morphologyEx(score, cv2.MORPH_TOPHAT, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    smooth = cv2.GaussianBlur(top.astype(np.float32), (0, 0), max(1.0, r_px / 1.5))
    nms = int(1.6 * r_px) | 1
    peaks = (smooth >= cv2.dilate(smooth, np.ones((nms, nms), np.uint8))) & (smooth > 8.0)
    ys, xs = np.nonzero(peaks)
    vals = smooth[ys, xs]
    if len(vals) == 0:
        return hsv, []
    level = 0.3 * float(np.median(np.sort(vals)[-8:]))
    order = np.argsort(-vals)
    out = []
    h, w = hsv.shape[:2]
    rr = max(1, int(round(0.6 * r_px)))
    for i in order:
        if vals[i] < level:
            break
        x, y = int(xs[i]), int(ys[i])
        if any(abs(c["x"] - x) < 0.8 * r_px and abs(c["y"] - y) < 0.8 * r_px for c in out):
            continue
        patch = hsv[max(0, y - rr):y + rr + 1, max(0, x - rr):x + rr + 1].reshape(-1, 3)
        if np.median(patch[:, 1]) < 45:
            continue
        out.append({"x": float(x), "y": float(y), "area": float(vals[i]),
                    "h": _circ_mean(patch[:, 0]), "s": float(np.median(patch[:, 1])),
                    "v": float(np.median(patch[:, 2]))})
    return hsv, out


_RING = np.exp(1j * np.linspace(0, 2 * np.pi, 24, endpoint=False))


def _isolated(img: np.ndarray, x: int, y: int, radius: float, peak: float) -> bool:
    """A disc-like peak: the ring around it is low all the way round (a line's edge is not)."""
    h, w = img.shape
    xs = np.clip(np.round(x + radius * _RING.real).astype(int), 0, w - 1)
    ys = np.clip(np.round(y + radius * _RING.imag).astype(int), 0, h - 1)
    ring = img[ys, xs]
    return float(np.sort(ring)[-3]) < 0.6 * peak


def _two_means(h: np.ndarray, a: float, b: float) -> np.ndarray:
    """Split hues into the classes nearest two centres, refined a few times; 0 -> a, 1 -> b."""
    for _ in range(5):
        lab = (_hue_dist(h, b) < _hue_dist(h, a)).astype(int)
        if lab.min() == lab.max():
            break
        a, b = _circ_mean(h[lab == 0]), _circ_mean(h[lab == 1])
    return lab


def find_classes(frame: np.ndarray, pitch: Pitch) -> tuple[np.ndarray, dict[str, list[tuple[float, float, float]]]]:
    """Spots per colour class as (x px, y px, radius px), from the frame alone."""
    hsv, cands = candidates(frame, pitch)
    mpp = pitch.camera.metres_per_pixel(PLATE_HEIGHT_M)
    r_px = SPOT_RADIUS_M / mpp
    classes: dict[str, list[tuple[float, float, float]]] = {c: [] for c in COLOURS}
    if not cands:
        return hsv, classes
    xy = np.array([[c["x"], c["y"]] for c in cands])
    m = pitch.pixel_to_pitch(xy, PLATE_HEIGHT_M)
    link = 0.105  # centre-corner and side distances of a plate are below this, metres
    n = len(cands)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    d = np.hypot(m[:, None, 0] - m[None, :, 0], m[:, None, 1] - m[None, :, 1])
    for i in range(n):
        for j in range(i + 1, n):
            if d[i, j] < link:
                parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(root(i), []).append(i)
    plates, singles = [], []
    for g in groups.values():
        (plates if 4 <= len(g) <= 5 else singles if len(g) == 1 else []).append(g)
    corners, centres = [], []  # (x, y, hue)
    for g in plates:
        mid = xy[g].mean(axis=0)
        if len(g) == 5:
            ci = min(g, key=lambda i: np.hypot(*(xy[i] - mid)))
            centres.append((xy[ci, 0], xy[ci, 1], cands[ci]["h"]))
            corner = [i for i in g if i != ci]
        else:
            corner = list(g)
            mid = xy[corner].mean(axis=0)
            x, y, rr = int(round(mid[0])), int(round(mid[1])), max(1, int(r_px * 0.5))
            patch = hsv[max(0, y - rr):y + rr + 1, max(0, x - rr):x + rr + 1].reshape(-1, 3)
            if len(patch) and np.median(patch[:, 1]) > 25:
                centres.append((mid[0], mid[1], _circ_mean(patch[:, 0])))
        corners.extend((xy[i, 0], xy[i, 1], cands[i]["h"]) for i in corner)
    if corners:
        h = np.array([c[2] for c in corners])
        lab = _two_means(h, PRIOR_HUE["green"], PRIOR_HUE["pink"])
        names = _name_pair(h, lab, "green", "pink")
        for c, l in zip(corners, lab):
            classes[names[l]].append((c[0], c[1], r_px))
    if centres:
        h = np.array([c[2] for c in centres])
        lab = _two_means(h, PRIOR_HUE["yellow"], PRIOR_HUE["blue"])
        names = _name_pair(h, lab, "yellow", "blue")
        for c, l in zip(centres, lab):
            classes[names[l]].append((c[0], c[1], r_px))
    reds = [cands[g[0]] for g in singles if _hue_dist(cands[g[0]]["h"], 0.0) < 14 and cands[g[0]]["s"] > 60]
    if reds:
        ball = max(reds, key=lambda c: c["s"] * c["area"])
        classes["red"].append((ball["x"], ball["y"], math.sqrt(ball["area"] / math.pi)))
    return hsv, classes


def _name_pair(h: np.ndarray, lab: np.ndarray, a: str, b: str) -> dict[int, str]:
    """Name the two clusters by the nearer prior hue (one cluster: by its own nearer prior)."""
    means = {l: _circ_mean(h[lab == l]) for l in set(lab.tolist())}
    if len(means) == 1:
        (l, mu), = means.items()
        return {l: a if _hue_dist(mu, PRIOR_HUE[a]) <= _hue_dist(mu, PRIOR_HUE[b]) else b}
    cost_ab = _hue_dist(means[0], PRIOR_HUE[a]) + _hue_dist(means[1], PRIOR_HUE[b])
    cost_ba = _hue_dist(means[0], PRIOR_HUE[b]) + _hue_dist(means[1], PRIOR_HUE[a])
    return {0: a, 1: b} if cost_ab <= cost_ba else {0: b, 1: a}


def _disc_pixels(hsv: np.ndarray, spots: list[tuple[float, float, float]], r0: float, r1: float) -> np.ndarray:
    """HSV pixels whose distance from a spot's centre is in [r0, r1) spot radii."""
    out = []
    h, w = hsv.shape[:2]
    for x, y, r in spots:
        R = int(math.ceil(r * r1)) + 1
        x0, y0, x1, y1 = max(0, int(x) - R), max(0, int(y) - R), min(w, int(x) + R + 1), min(h, int(y) + R + 1)
        yy, xx = np.mgrid[y0:y1, x0:x1]
        dd = np.hypot(xx - x, yy - y) / r
        out.append(hsv[y0:y1, x0:x1][(dd >= r0) & (dd < r1)])
    return np.concatenate(out) if out else np.empty((0, 3), np.uint8)


def fit_boxes(hsv: np.ndarray, classes: dict[str, list[tuple[float, float, float]]],
              rng: np.random.Generator | None = None) -> Thresholds:
    """HSV boxes per class with spots: hue range of its pixels, S and V minima chosen against
    the ring around every spot and a sample of the whole frame."""
    rng = rng or np.random.default_rng(0)
    every = [s for v in classes.values() for s in v]
    ring = _disc_pixels(hsv, every, 1.5, 2.6)
    flat = hsv.reshape(-1, 3)
    neg_all = np.concatenate([ring, flat[rng.integers(0, len(flat), 20000)]])
    boxes: Thresholds = {}
    mus = {}
    for name, spots in classes.items():
        if spots:
            pos = _disc_pixels(hsv, spots, 0.0, 0.7)
            if len(pos) >= 5:
                mus[name] = (_circ_mean(pos[:, 0]), pos)
    for name, (mu, pos) in mus.items():
        dpos = ((pos[:, 0].astype(float) - mu + 90.0) % 180.0) - 90.0
        lo_d, hi_d = np.percentile(dpos, 1) - 4.0, np.percentile(dpos, 99) + 4.0
        for other, (mo, _) in mus.items():  # never reach past the midpoint to another class
            if other == name:
                continue
            dd = ((mo - mu + 90.0) % 180.0) - 90.0
            if dd > 0:
                hi_d = min(hi_d, dd / 2.0 - 0.5)
            else:
                lo_d = max(lo_d, dd / 2.0 + 0.5)
        dneg = ((neg_all[:, 0].astype(float) - mu + 90.0) % 180.0) - 90.0
        neg = neg_all[(dneg >= lo_d) & (dneg <= hi_d)]
        s_lo, v_lo = _sv_minima(pos, neg)
        boxes[name] = _hue_boxes(mu + lo_d, mu + hi_d, s_lo, v_lo)
    return boxes


def _sv_minima(pos: np.ndarray, neg: np.ndarray) -> tuple[int, int]:
    bins = np.arange(0, 257, 8)
    hp, _, _ = np.histogram2d(pos[:, 1], pos[:, 2], bins=(bins, bins))
    hn, _, _ = np.histogram2d(neg[:, 1], neg[:, 2], bins=(bins, bins))
    cp = hp[::-1, ::-1].cumsum(0).cumsum(1)[::-1, ::-1] / max(1, len(pos))  # fraction with S>=s, V>=v
    cn = hn[::-1, ::-1].cumsum(0).cumsum(1)[::-1, ::-1] / max(1, len(pos))
    score = cp - 3.0 * cn
    i, j = np.unravel_index(int(np.argmax(score)), score.shape)
    return int(bins[i]), int(bins[j])


def _hue_boxes(lo: float, hi: float, s_lo: int, v_lo: int) -> list:
    lo_i, hi_i = int(math.floor(lo)), int(math.ceil(hi))
    if lo_i < 0:
        return [((0, s_lo, v_lo), (hi_i, 255, 255)), ((180 + lo_i, s_lo, v_lo), (180, 255, 255))]
    if hi_i > 180:
        return [((lo_i, s_lo, v_lo), (180, 255, 255)), ((0, s_lo, v_lo), (hi_i - 180, 255, 255))]
    return [((lo_i, s_lo, v_lo), (hi_i, 255, 255))]


def calibrate(frame: np.ndarray, pitch: Pitch, start: Thresholds | None = None) -> Thresholds:
    """Thresholds for every colour found in `frame`; colours not found keep `start`'s boxes."""
    hsv, classes = find_classes(frame, pitch)
    out = {k: list(v) for k, v in (start or {}).items()}
    out.update(fit_boxes(hsv, classes))
    return out


def adapt(thresholds: Thresholds, frame: np.ndarray, spots_by_colour: dict[str, list[tuple[float, float, float]]],
          rate: float = 0.2) -> Thresholds:
    """Move each colour's boxes a step `rate` towards a refit on the spots identified in `frame`."""
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame, (3, 3), 0), cv2.COLOR_BGR2HSV)
    fresh = fit_boxes(hsv, spots_by_colour)
    out = {k: list(v) for k, v in thresholds.items()}
    for name, boxes in fresh.items():
        old = out.get(name)
        if not old or len(old) != len(boxes):
            out[name] = boxes
            continue
        out[name] = [(tuple(int(round((1 - rate) * a + rate * b)) for a, b in zip(lo0, lo1)),
                      tuple(int(round((1 - rate) * a + rate * b)) for a, b in zip(hi0, hi1)))
                     for (lo0, hi0), (lo1, hi1) in zip(old, boxes)]
    return out

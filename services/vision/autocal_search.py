"""Automatic colour calibration, the search: candidate spots, plate hypotheses, colour names.

Steps 1-3 of services/vision/autocal.py's description: candidate spots by local colour contrast
(a difference of Gaussians on CIE Lab at the spot's scale, lines and edges dropped by shape),
plate hypotheses at the known geometry in pitch metres, and the classes named by the one hue
shift that maps them best onto green/pink/yellow/blue (and the ball onto red).
Units: pixels, OpenCV HSV (H 0..180).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from services.vision.spots import COLOURS
from venus.pitch import BALL_CENTRE_HEIGHT_M, BALL_RADIUS_M, PLATE_HEIGHT_M, Pitch

PRIOR_HUE = {"red": 178.0, "yellow": 30.0, "green": 60.0, "blue": 105.0, "pink": 162.0}
SPOT_RADIUS_M = 0.017
SIGMA = [0.5, 2.0]  # the difference of Gaussians: inner sigma in spot radii, outer / inner
CORNER_M = 0.045 * math.sqrt(2.0)  # plate centre to a corner spot
SIDE_M = 0.09  # between neighbouring corner spots
S_FLOOR, V_FLOOR = 40, 40  # no box reaches below these (grey carpet, shadows)


def _hue_dist(a, b) -> np.ndarray:
    d = np.abs(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)) % 180.0
    return np.minimum(d, 180.0 - d)


def _hue_diff(a, b) -> np.ndarray:
    """a - b on the hue circle, in (-90, 90]."""
    return ((np.asarray(a, dtype=np.float64) - b + 90.0) % 180.0) - 90.0


def _circ_mean(h, w=None) -> float:
    ang = np.asarray(h, dtype=np.float64) * (2 * np.pi / 180.0)
    w = np.ones_like(ang) if w is None else np.asarray(w, dtype=np.float64)
    return float(np.arctan2((np.sin(ang) * w).sum(), (np.cos(ang) * w).sum()) * 180.0 / (2 * np.pi)) % 180.0


@dataclass
class Candidate:
    x: float  # px
    y: float
    strength: float
    h: float  # circular mean hue of the disc, saturation-weighted
    s: float  # median saturation
    v: float
    mx: float = 0.0  # pitch metres at plate height
    my: float = 0.0


@dataclass
class Found:
    """What `find_classes` saw: spots per class (x, y, radius px), plates, the ball, the shift."""

    classes: dict[str, list[tuple[float, float, float]]]
    plates: list[dict]
    ball: Candidate | None
    hue_shift: float
    candidates: list[Candidate] = field(default_factory=list)


def spot_radius_px(pitch: Pitch) -> float:
    return SPOT_RADIUS_M / pitch.camera.metres_per_pixel(PLATE_HEIGHT_M)


def candidates(frame: np.ndarray, pitch: Pitch, hsv: np.ndarray | None = None, min_s: float = 28.0,
               max_candidates: int = 120, rel_strength: float = 0.4,
               min_chroma: float = 18.0) -> list[Candidate]:
    """Disc-like local colour-contrast peaks inside the pitch, strongest first."""
    r = spot_radius_px(pitch)
    lab = cv2.cvtColor(frame.astype(np.float32) * (1.0 / 255.0), cv2.COLOR_BGR2Lab)
    ab = cv2.GaussianBlur(lab[..., 1:], (3, 3), 0)
    ab_pitch = np.median(ab[::4, ::4].reshape(-1, 2), axis=0)  # the carpet's colour: most of the frame
    lab[..., 0] *= 0.4  # lightness counts, but less than colour (lines, tiles are grey)
    s1 = max(0.8, SIGMA[0] * r)
    dog = cv2.GaussianBlur(lab, (0, 0), s1) - cv2.GaussianBlur(lab, (0, 0), SIGMA[1] * s1)
    resp = np.sqrt((dog * dog).sum(axis=2))
    h, w = resp.shape
    inside = np.zeros((h, w), np.uint8)
    for height, grow in ((PLATE_HEIGHT_M, 0.04), (BALL_CENTRE_HEIGHT_M, 0.0)):
        half = np.array([pitch.length_m / 2 + grow, pitch.width_m / 2 + grow])
        corners = np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]]) * half
        edge = np.concatenate([corners[k] + np.linspace(0, 1, 12)[:, None] * (corners[(k + 1) % 4] - corners[k])
                               for k in range(4)])
        poly = pitch.pitch_to_pixel(edge, height)
        cv2.fillPoly(inside, [np.round(poly).astype(np.int32)], 1)
    nms = int(2 * r) | 1
    peak = (resp >= cv2.dilate(resp, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (nms, nms)))) & (inside > 0)
    ys, xs = np.nonzero(peak & (resp > 4.0))
    vals = resp[ys, xs]
    order = np.argsort(-vals)
    if hsv is None:
        hsv = cv2.cvtColor(cv2.GaussianBlur(frame, (3, 3), 0), cv2.COLOR_BGR2HSV)
    rr = max(1, int(round(0.55 * r)))
    step = 1.0 * r
    dirs = np.exp(1j * np.linspace(0, np.pi, 8, endpoint=False))
    out: list[Candidate] = []
    for i in order:
        x, y = int(xs[i]), int(ys[i])
        # a line or an edge: along it, the response stays high on both sides of the peak
        ax = np.clip(np.round(x + step * dirs.real).astype(int), 0, w - 1)
        ay = np.clip(np.round(y + step * dirs.imag).astype(int), 0, h - 1)
        bx = np.clip(np.round(x - step * dirs.real).astype(int), 0, w - 1)
        by = np.clip(np.round(y - step * dirs.imag).astype(int), 0, h - 1)
        if float(np.minimum(resp[ay, ax], resp[by, bx]).max()) > 0.75 * float(vals[i]):
            continue
        if float(np.hypot(*(ab[y, x] - ab_pitch))) < min_chroma:  # white, grey: a line or the carpet
            continue
        patch = hsv[max(0, y - rr):y + rr + 1, max(0, x - rr):x + rr + 1].reshape(-1, 3)
        s_med = float(np.median(patch[:, 1]))
        if s_med < min_s:
            continue
        out.append(Candidate(float(x), float(y), float(vals[i]), _circ_mean(patch[:, 0], patch[:, 1].astype(float) + 1),
                             s_med, float(np.median(patch[:, 2]))))
        if len(out) >= max_candidates:
            break
    if out:  # weak ones are texture, line crossings and fringes: spots stand out
        top = np.sort([c.strength for c in out])[-12:]
        out = [c for c in out if c.strength >= rel_strength * float(np.median(top))]
        m = pitch.pixel_to_pitch([[c.x, c.y] for c in out], PLATE_HEIGHT_M)
        for c, (mx, my) in zip(out, m):
            c.mx, c.my = float(mx), float(my)
    return out


def _angle_error(vecs: np.ndarray) -> float:
    """RMS deviation (degrees) of the corner directions from a common right-angle grid."""
    a = np.arctan2(vecs[:, 1], vecs[:, 0]) * 4.0  # right angles fold onto one direction
    mean = math.atan2(float(np.sin(a).mean()), float(np.cos(a).mean()))
    d = np.angle(np.exp(1j * (a - mean))) / 4.0
    return float(np.degrees(np.sqrt((d * d).mean())))


def find_plates(cands: list[Candidate], lo: float = 0.5, hi: float = 1.35, tol_deg: float = 20.0,
                tol_r: float = 0.15) -> list[dict]:
    """Plates as {'centre': index or None, 'corners': [indices], 'x', 'y' (px)}: best first.

    The plate's size is only roughly known (the image scale is "about" known): corners are
    taken between `lo` and `hi` times the nominal centre-corner distance, at consistent
    distances from their centre and at right angles. Hypotheses: a centre candidate with 3 or
    4 corners, or 3-4 corners of a square whose centre spot is hidden. Each scores its spots,
    its strength and its geometry; candidates are used by one plate at most."""
    n = len(cands)
    if n == 0:
        return []
    m = np.array([[c.mx, c.my] for c in cands])
    strength = np.array([c.strength for c in cands])
    hue = np.array([c.h for c in cands])
    s_max = float(strength.max())
    d = np.hypot(m[:, None, 0] - m[None, :, 0], m[:, None, 1] - m[None, :, 1])
    hyps = []

    def consider(centre_xy: np.ndarray, pts: list[int], centre: int | None) -> None:
        vecs = m[pts] - centre_xy
        rad = np.hypot(vecs[:, 0], vecs[:, 1])
        if rad.min() < lo * CORNER_M or rad.max() > hi * CORNER_M:
            return
        rel = float(rad.std() / rad.mean())
        ang = _angle_error(vecs)
        if rel > tol_r or ang > tol_deg:
            return
        off = 0.0
        if centre is not None:  # the centre spot sits in the middle of its corners' square
            sq = _square_centre(m[pts], strict=False)
            off = float(np.hypot(*(sq - centre_xy))) / float(rad.mean())
            if off > 0.3:
                return
        # colours: a plate's corners are of two marker colours far apart on the hue circle (unless
        # its lone corner is unseen), and its centre differs from them; grey squares (where
        # lines cross) and wall edges do not
        hc = hue[pts]
        split = float(_hue_dist(hc[:, None], hc[None, :]).max()) >= 35.0
        if not split and (centre is None or float(_hue_dist(hc, hue[centre]).min()) < 8.0):
            return
        idx = pts + ([centre] if centre is not None else [])
        score = len(idx) + 0.6 * float(strength[idx].mean()) / s_max - 0.5 * (rel / tol_r + ang / tol_deg + off / 0.3)
        hyps.append((score, centre, pts))

    for i in range(n):  # i the centre
        near = np.flatnonzero((d[i] > lo * CORNER_M) & (d[i] < hi * CORNER_M))
        near = near[np.argsort(-strength[near])][:7].tolist()
        for k in (4, 3):
            for combo in _combos(near, k):
                consider(m[i], combo, i)
    for i in range(n):  # i a corner of a plate whose centre is hidden
        near = [j for j in range(i + 1, n) if d[i, j] < 2 * hi * CORNER_M]
        near = sorted(near, key=lambda j: -strength[j])[:7]
        for k in (3, 2):
            for combo in _combos(near, k):
                pts = [i, *combo]
                c = _square_centre(m[pts])
                if c is not None:
                    consider(c, pts, None)
    used: set[int] = set()
    plates = []
    for sc, centre, pts in sorted(hyps, key=lambda t: -t[0]):
        idx = pts + ([centre] if centre is not None else [])
        if any(j in used for j in idx):
            continue
        used.update(idx)
        plates.append({"centre": centre, "corners": list(pts), "score": sc})
    for p in plates:
        idx = [p["centre"]] if p["centre"] is not None else p["corners"]
        p["x"] = float(np.mean([cands[j].x for j in idx]))
        p["y"] = float(np.mean([cands[j].y for j in idx]))
    return plates


def _combos(items: list[int], k: int):
    from itertools import combinations
    return [list(c) for c in combinations(items, k)]


def _square_centre(pts: np.ndarray, strict: bool = True) -> np.ndarray | None:
    """The centre of the square whose corners include `pts` (3 or 4 of them), or None when
    they are no square's (`strict`; hand-placed spots are far from exact)."""
    d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    if not strict:
        if len(pts) == 4:
            return pts.mean(axis=0)
        i, j = np.unravel_index(int(np.argmax(d)), d.shape)
        return (pts[i] + pts[j]) / 2.0
    if len(pts) == 4:
        c = pts.mean(axis=0)
        e = np.sort(d[np.triu_indices(4, 1)])  # four sides, then two diagonals
        if e[5] > 1.3 * e[4] or e[3] > 1.4 * e[0] or abs(e[4:].mean() / e[:4].mean() - math.sqrt(2)) > 0.3:
            return None
        return c
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    k = 3 - i - j
    a, b = d[i, k], d[j, k]
    if max(a, b) > 1.25 * min(a, b) or abs(d[i, j] / ((a + b) / 2) - math.sqrt(2)) > 0.3:
        return None
    return (pts[i] + pts[j]) / 2.0


def _consistent_plates(plates: list[dict], cands: list[Candidate], near: float = 18.0) -> list[dict]:
    """The plates whose corners agree with two marker hues common to every plate.

    Every pair of corner hues is tried as the two marker colours (at least 30 apart); each
    corner goes to the nearer one if within `near`, and a plate counts when all its corners do
    and they split 3:1, 2:1 or 3:0 (its lone corner unseen). The pair that explains the most
    corners wins; plates it does not explain (wall edges, a sticker) are dropped."""
    hues = np.array([cands[j].h for p in plates for j in p["corners"]])
    if len(hues) < 3:
        return plates
    best, best_score = None, -1.0
    uniq = np.unique(np.round(hues))
    for i in range(len(uniq)):
        for k in range(i + 1, len(uniq)):
            a, b = float(uniq[i]), float(uniq[k])
            if _hue_dist(a, b) < 30:
                continue
            score, keep = 0.0, []
            for p in plates:
                h = np.array([cands[j].h for j in p["corners"]])
                da, db = _hue_dist(h, a), _hue_dist(h, b)
                if (np.minimum(da, db) > near).any():
                    continue
                na = int((da < db).sum())
                counts = sorted((na, len(h) - na))
                if counts not in ([1, 3], [1, 2], [0, 3]):
                    continue
                score += len(h) + (p["centre"] is not None)
                keep.append(p)
            if score > best_score:
                best, best_score = keep, score
    return best if best else plates


def _two_means(h: np.ndarray) -> np.ndarray:
    """Hues in two circular clusters (0/1), started from the two farthest apart."""
    if len(h) < 2:
        return np.zeros(len(h), int)
    dd = _hue_dist(h[:, None], h[None, :])
    i, j = np.unravel_index(int(np.argmax(dd)), dd.shape)
    a, b = float(h[i]), float(h[j])
    lab = np.zeros(len(h), int)
    for _ in range(8):
        lab = (_hue_dist(h, b) < _hue_dist(h, a)).astype(int)
        if lab.min() == lab.max():
            break
        a, b = _circ_mean(h[lab == 0]), _circ_mean(h[lab == 1])
    return lab


def _naming(groups: list[tuple[list[str], list[float]]]) -> tuple[list[dict[int, str]], float]:
    """For each group (candidate names, cluster mean hues), the naming and common hue shift that
    best map the clusters onto the names' nominal hues."""
    import itertools
    options = []
    for names, means in groups:
        opts = [dict(zip(range(len(means)), p)) for p in itertools.permutations(names, len(means))]
        options.append(opts)
    best = None
    for combo in itertools.product(*options):
        obs, pri = [], []
        for (names, means), naming in zip(groups, combo):
            for k, mu in enumerate(means):
                obs.append(mu)
                pri.append(PRIOR_HUE[naming[k]])
        diffs = _hue_diff(np.array(obs), np.array(pri))
        shift = _circ_mean(diffs * 1.0 % 180.0)
        shift = float(_hue_diff(shift, 0.0))
        res = float((_hue_diff(diffs, shift) ** 2).sum())
        if best is None or res < best[0]:
            best = (res, list(combo), shift)
    return best[1], best[2]


def find_classes(frame: np.ndarray, pitch: Pitch, hsv: np.ndarray | None = None) -> Found:
    """Spots per colour class as (x px, y px, radius px), from the frame alone."""
    if hsv is None:
        hsv = cv2.cvtColor(cv2.GaussianBlur(frame, (3, 3), 0), cv2.COLOR_BGR2HSV)
    cands = candidates(frame, pitch, hsv)
    r = spot_radius_px(pitch)
    classes: dict[str, list[tuple[float, float, float]]] = {c: [] for c in COLOURS}
    plates = find_plates(cands)
    if not plates:
        return Found(classes, [], None, 0.0, cands)
    plates = _consistent_plates(plates, cands)
    if not plates:
        return Found(classes, [], None, 0.0, cands)
    corners = [j for p in plates for j in p["corners"]]
    centres = [p["centre"] for p in plates if p["centre"] is not None]
    # a plate seen by its corners only: its centre spot sampled at the square's centre, unless
    # that is pale (hidden, or too washed out to learn from)
    s_corner = float(np.median([cands[j].s for j in corners]))
    rc = max(1, int(round(0.4 * r)))
    for p in plates:
        if p["centre"] is not None:
            continue
        x, y = int(round(p["x"])), int(round(p["y"]))
        patch = hsv[max(0, y - rc):y + rc + 1, max(0, x - rc):x + rc + 1].reshape(-1, 3)
        if len(patch) and np.median(patch[:, 1]) >= 0.4 * s_corner:
            cands.append(Candidate(p["x"], p["y"], 0.0, _circ_mean(patch[:, 0], patch[:, 1].astype(float) + 1),
                                   float(np.median(patch[:, 1])), float(np.median(patch[:, 2]))))
            p["centre"] = len(cands) - 1
            p["sampled"] = True
            centres.append(p["centre"])
    ch = np.array([cands[j].h for j in corners])
    clab = _two_means(ch)
    groups = [(["green", "pink"], [_circ_mean(ch[clab == k]) for k in sorted(set(clab.tolist()))])]
    c_ids = sorted(set(clab.tolist()))
    th = np.array([cands[j].h for j in centres])
    tlab = _two_means(th) if len(th) else np.zeros(0, int)
    if len(th) >= 2 and len(set(tlab.tolist())) == 2:
        m0, m1 = _circ_mean(th[tlab == 0]), _circ_mean(th[tlab == 1])
        if _hue_dist(m0, m1) < 20:  # one team only
            tlab[:] = 0
    t_ids = sorted(set(tlab.tolist()))
    if len(th):
        groups.append((["yellow", "blue"], [_circ_mean(th[tlab == k]) for k in t_ids]))
    namings, shift = _naming(groups)
    for j, l in zip(corners, clab):
        classes[namings[0][c_ids.index(l)]].append((cands[j].x, cands[j].y, r))
    if len(th):
        for j, l in zip(centres, tlab):
            classes[namings[1][t_ids.index(l)]].append((cands[j].x, cands[j].y, r))
    # the ball: a saturated disc off every plate, nearest the shifted red
    on_plate = set(corners) | set(centres)
    pm = [(p["x"], p["y"]) for p in plates]
    red = (PRIOR_HUE["red"] + shift) % 180.0
    mpp = pitch.camera.metres_per_pixel(BALL_CENTRE_HEIGHT_M)
    plate_px = 0.12 / mpp
    best, best_d = None, 22.0
    sats = [cands[j].s for j in on_plate]
    s_min = 0.5 * float(np.median(sats)) if sats else 60.0
    for j, c in enumerate(cands):
        if j in on_plate or c.s < s_min or any(math.hypot(c.x - x, c.y - y) < plate_px for x, y in pm):
            continue
        dh = float(_hue_dist(c.h, red))
        if dh < best_d:
            best, best_d = c, dh
    if best is not None:
        classes["red"].append((best.x, best.y, BALL_RADIUS_M / mpp))
    return Found(classes, plates, best, shift, cands)

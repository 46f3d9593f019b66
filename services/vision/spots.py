"""Coloured spots in a BGR frame: colour thresholds, blobs per colour, sub-pixel centres.

Two passes, after the measured notes (whole-frame full-resolution HSV and six `inRange` already
cost more than the frame budget):
1. Detection on every s-th pixel of every s-th row (s = 3 at 640x480, 4 above 800 px wide; a
   strided view, so only those rows are read: a spot is still 3x3 samples). Every HSV box of
   every colour is tested at once through per-channel lookup tables holding one bit per box;
   each colour's blobs come from `cv2.findContours`, and blobs within the colour's area range
   (lines and walls are too big) become regions of interest.
2. Measurement at full resolution inside the merged regions only: a 3x3 Gaussian blur (the
   blur step of the specification), HSV, the colour's boxes, `findContours`, and the centre
   from the moments of each blob. Spots that touch at low resolution (the corner spots of a
   plate) come apart here.

Units: pixels of the raw frame (x right, y down; a pixel's centre at integer coordinates);
areas in full-resolution pixels.
"""
from __future__ import annotations

import bisect

from dataclasses import dataclass

import cv2
import numpy as np

COLOURS = ("red", "yellow", "blue", "green", "pink")
COLOUR_INDEX = {c: i for i, c in enumerate(COLOURS)}
HsvBox = tuple[tuple[int, int, int], tuple[int, int, int]]
Thresholds = dict[str, list[HsvBox]]

PLATE_COLOURS = ("yellow", "blue", "green", "pink")
# A plate's spots are bright discs on a dark plate: a pixel CONTRAST_V grey levels brighter than
# every point of the ring CONTRAST_RING_PX around it (two spot radii at 640x480) counts for its
# colour with looser boxes: S minimum times RELAX_S (not under RELAX_S_FLOOR), V minimum RELAX_V_FLOOR.
CONTRAST_V = 30
CONTRAST_RING_PX = 9
RELAX_S, RELAX_S_FLOOR, RELAX_V_FLOOR = 0.35, 14, 40
# Smallest spot area per colour at 640x480, pixels (some colours are harder to see).
DEFAULT_MIN_AREA = {"red": 14, "yellow": 12, "blue": 12, "green": 12, "pink": 12}
MAX_AREA_FACTOR = 12.0  # a blob this many times the minimum is a line or a wall, not spots
# what a window of the one-pass search reads around itself: the reach of the 3x3 blur (1 px) and
# of the contrast ring (CONTRAST_RING_PX at 640x480: 4 px at half size), a pixel, and this more
WINDOW_PAD_PX = 3
WINDOW_GAP_PX = 3  # black between the windows searched together (its middle column stays black blurred)


@dataclass
class Spots:
    """Spots of one frame as parallel arrays (N,): colour index into COLOURS, centre, area."""

    colour: np.ndarray  # int
    x: np.ndarray  # px
    y: np.ndarray  # px
    area: np.ndarray  # full-resolution px

    def __len__(self) -> int:
        return len(self.colour)

    def of(self, name: str) -> np.ndarray:
        """Indices of the spots of one colour, largest first."""
        idx = np.flatnonzero(self.colour == COLOUR_INDEX[name])
        return idx[np.argsort(-self.area[idx], kind="stable")]

    def xy(self) -> np.ndarray:
        return np.column_stack((self.x, self.y))

    @staticmethod
    def empty() -> "Spots":
        z = np.zeros(0)
        return Spots(np.zeros(0, dtype=int), z, z.copy(), z.copy())


def threshold(hsv: np.ndarray, boxes: list[HsvBox]) -> np.ndarray:
    """The union of `cv2.inRange` over a colour's HSV boxes (OpenCV ranges, H 0..180)."""
    mask = np.zeros(hsv.shape[:2], np.uint8)
    for lo, hi in boxes:
        cv2.bitwise_or(mask, cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8)), dst=mask)
    return mask


def masks(frame_bgr: np.ndarray, thresholds: Thresholds) -> dict[str, np.ndarray]:
    """One full-resolution binary mask per colour (for the calibration page and tests)."""
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame_bgr, (3, 3), 0), cv2.COLOR_BGR2HSV)
    return {c: threshold(hsv, thresholds.get(c, [])) for c in COLOURS}


class BoxLut:
    """All HSV boxes of all colours as one lookup: bit j of the result = pixel inside box j."""

    def __init__(self, thresholds: Thresholds) -> None:
        self.lut = np.zeros((1, 256, 3), np.uint8)
        self.bits: dict[str, int] = {}
        self._planes: list[np.ndarray] | None = None
        j = 0
        for name in COLOURS:
            for lo, hi in thresholds.get(name, []):
                if j == 8:
                    raise ValueError("at most 8 HSV boxes in all")
                for ch in range(3):
                    self.lut[0, int(lo[ch]):int(hi[ch]) + 1, ch] |= np.uint8(1 << j)
                self.bits[name] = self.bits.get(name, 0) | (1 << j)
                j += 1

    def classify(self, hsv: np.ndarray) -> np.ndarray:
        return self.classify_planes(*cv2.split(hsv))

    def classify_planes(self, h: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The bits from the H, S and V planes (one LUT each: faster than the 3-channel LUT
        and the split of its result)."""
        if self._planes is None:
            self._planes = [np.ascontiguousarray(self.lut[0, :, ch]).reshape(1, 256) for ch in range(3)]
        lh, ls, lv = self._planes
        bits = cv2.LUT(h, lh)
        cv2.bitwise_and(bits, cv2.LUT(s, ls), dst=bits)
        return cv2.bitwise_and(bits, cv2.LUT(v, lv), dst=bits)


class SpotFinder:
    """Finds the spots of every colour; holds the thresholds and minimum areas.

    `min_area` is per colour at 640x480 and scales with the frame's area; `scale` is the
    decimation of the detection pass (0: 3 up to 800 px wide, else 4).
    """

    def __init__(self, thresholds: Thresholds, min_area: dict[str, int] | None = None,
                 scale: int = 0, max_per_colour: int = 12, contrast: bool = True) -> None:
        self.min_area = dict(DEFAULT_MIN_AREA, **(min_area or {}))
        self.scale = scale
        self.max_per_colour = max_per_colour
        self.contrast = contrast
        self._buffers: tuple | None = None  # (blurred, hsv, planes) of the last frame's size
        self.set_thresholds(thresholds)

    def set_thresholds(self, thresholds: Thresholds) -> None:
        self.thresholds = {k: [(tuple(lo), tuple(hi)) for lo, hi in v] for k, v in thresholds.items()}
        self.lut = BoxLut(self.thresholds)
        self._np_boxes = {k: [(np.array(lo, np.uint8), np.array(hi, np.uint8)) for lo, hi in v]
                          for k, v in self.thresholds.items()}
        # the plates' colours loosened, for pixels brighter than what is around them; their
        # lookup has the same bit for the same box (red's boxes empty), so the two OR together
        self.relaxed = {k: [((lo[0], max(RELAX_S_FLOOR, int(lo[1] * RELAX_S)), min(lo[2], RELAX_V_FLOOR)), hi)
                            for lo, hi in v] for k, v in self.thresholds.items() if k in PLATE_COLOURS}
        aligned = {k: self.relaxed.get(k, [((1, 1, 1), (0, 0, 0))] * len(v)) for k, v in self.thresholds.items()}
        self.lut_relaxed = BoxLut(aligned) if self.contrast and self.relaxed else None
        self._np_relaxed = {k: [(np.array(lo, np.uint8), np.array(hi, np.uint8)) for lo, hi in v]
                            for k, v in self.relaxed.items()}

    def one_pass(self, frame_bgr: np.ndarray) -> bool:
        """Whether this frame is searched in one pass at its own resolution (small frames: a
        JPEG decoded at half size), the pass `find`'s windows apply to."""
        return (self.scale or (1 if frame_bgr.shape[1] <= 400 else 3)) == 1

    def find(self, frame_bgr: np.ndarray, region: "Region | None" = None,
             windows: "list[tuple[int, int, int, int]] | None" = None) -> Spots | None:
        """The frame's spots; with a `region`, plate colours only where plates can be and the
        ball's only where the ball can be. `windows` (x0, y0, x1, y1): only the spots whose
        centres are inside these rectangles, looked for only there (a tracker's windows around
        where its targets are expected); for small frames (the one-pass path) only, a larger
        frame is searched whole. Inside a window the spots are the whole frame's, to the bit,
        when nothing of them is within the margin the pass's filters reach (`WINDOW_PAD_PX`)
        of the frame's part the window reads; None (search the whole frame) when a blob is
        where a window was cut out of the frame."""
        h, w = frame_bgr.shape[:2]
        s = self.scale or (1 if w <= 400 else 3 if w <= 800 else 4)
        area_k = (w * h) / (640.0 * 480.0)
        if s == 1:
            if windows is not None:
                return self._find_windows(frame_bgr, region, area_k, windows)
            return self._find_whole(frame_bgr, region, area_k)
        # every s-th row only (a strided view: half or a third of the frame is read), then every
        # s-th pixel of those: the blobs are found on this, their spots measured at full resolution
        small = cv2.resize(frame_bgr[::s], (w // s, h // s), interpolation=cv2.INTER_NEAREST)
        planes = cv2.split(cv2.cvtColor(small, cv2.COLOR_BGR2HSV))
        bits, loose = self._classify(planes, CONTRAST_RING_PX * np.sqrt(area_k) / s,
                                     None if region is None else region.small("plates", s, planes[0].shape))
        rois: list[list[int]] = []
        present: list[set[str]] = []
        pad = int(3 * np.sqrt(area_k)) + s
        for name in COLOURS:
            b = self.lut.bits.get(name)
            if not b:
                continue
            lo_a = self.min_area[name] * area_k / (s * s)
            hi_a = lo_a * MAX_AREA_FACTOR * 4
            mask = cv2.bitwise_and(bits, b)
            contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            for c in contours:
                if len(c) < 3 and lo_a > 2:
                    continue
                x, y, cw, ch = cv2.boundingRect(c)
                a = cv2.contourArea(c) + 0.5 * cv2.arcLength(c, True) + 1.0
                if a < lo_a * 0.5 or a > hi_a:
                    continue
                rois.append([x * s - pad, y * s - pad, (x + cw) * s + pad, (y + ch) * s + pad])
                present.append({name})
        rois, present = _merge(rois, present)
        cols, xs, ys, areas = [], [], [], []
        for (x0, y0, x1, y1), names in zip(rois, present):
            x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
            if x1 - x0 < 3 or y1 - y0 < 3:
                continue
            hsv = cv2.cvtColor(cv2.GaussianBlur(frame_bgr[y0:y1, x0:x1], (3, 3), 0), cv2.COLOR_BGR2HSV)
            # the looser boxes only where the detection pass needed them
            bright = (_brighter(hsv[..., 2], CONTRAST_RING_PX * np.sqrt(area_k))
                      if loose is not None and names & self.relaxed.keys()
                      and cv2.countNonZero(loose[y0 // s:-(-y1 // s), x0 // s:-(-x1 // s)]) else None)
            for name in names:
                self._measure(hsv, name, x0, y0, area_k, cols, xs, ys, areas, bright)
        return _found(cols, xs, ys, areas, region, self.max_per_colour)

    def _classify(self, planes, ring: float, plates: np.ndarray | None):
        """(each pixel's box bits, those only the looser boxes gave or None): inside a box,
        or inside a looser box of a plate colour and brighter than the ring around it; plate
        colours' bits cleared off the plates' region (`plates`: its mask over these pixels)."""
        bits = self.lut.classify_planes(*planes)
        loose = None
        if self.lut_relaxed is not None:
            loose = cv2.bitwise_and(self.lut_relaxed.classify_planes(*planes), _brighter(planes[2], ring))
            cv2.bitwise_and(loose, cv2.bitwise_not(bits), dst=loose)  # (what the boxes alone do not have)
            cv2.bitwise_or(bits, loose, dst=bits)
        if plates is not None:  # 255 on the plates' region; elsewhere only red's bits are kept
            keep = cv2.bitwise_or(plates, self.lut.bits.get("red", 0))
            cv2.bitwise_and(bits, keep, dst=bits)
        return bits, loose

    def _find_whole(self, frame_bgr: np.ndarray, region: "Region | None", area_k: float) -> Spots:
        """Small frames (a JPEG decoded at half size, say): one pass at full resolution, the
        blobs measured where they are found."""
        planes = self._hsv_planes(frame_bgr)
        bits, _ = self._classify(planes, CONTRAST_RING_PX * np.sqrt(area_k),
                                 None if region is None else region.small("plates", 1, planes[0].shape))
        cols: list = []
        xs: list = []
        ys: list = []
        areas: list = []
        self._blobs_of(bits, area_k, 0, 0, cols, xs, ys, areas)
        return _found(cols, xs, ys, areas, region, self.max_per_colour)

    def _find_windows(self, frame_bgr: np.ndarray, region: "Region | None", area_k: float,
                      windows: list[tuple[int, int, int, int]]) -> Spots | None:
        """The one-pass search over the windows only. Each window is read with a margin of
        WINDOW_PAD_PX for the blur and the contrast ring (windows whose reads would overlap are
        merged), and the reads are copied side by side into one small image, WINDOW_GAP_PX of
        black between them (no blob crosses it), searched in one pass (a pass per window cost
        as much as the whole frame's, in calls). A read touching the frame's left or right
        border goes first or last, one touching its bottom is aligned to the image's bottom, so
        the filters see the frame's own border there. A spot is kept by the window its centre
        is in, in the frame's pixels. None when a blob lies within the filters' reach of an
        edge where a read was cut out of the frame: what the windows saw may then not be the
        frame's, and the frame is searched whole."""
        h, w = frame_bgr.shape[:2]
        near = int(round(CONTRAST_RING_PX * np.sqrt(area_k))) + 2  # the filters' reach, and a pixel more
        pad = near + WINDOW_PAD_PX
        grown = [[max(0, x0) - pad, max(0, y0) - pad, min(w, x1) + pad, min(h, y1) + pad] for x0, y0, x1, y1 in windows
                 if x1 > 0 and y1 > 0 and x0 < w and y0 < h and x1 > x0 and y1 > y0]
        grown, _ = _merge(grown, [set() for _ in grown])
        if not grown:
            return Spots.empty()
        reads = [(max(0, x0), max(0, y0), min(w, x1), min(h, y1)) for x0, y0, x1, y1 in grown]
        keeps = [(x0 + pad, y0 + pad, x1 - pad, y1 - pad) for x0, y0, x1, y1 in grown]
        order = sorted(range(len(reads)), key=lambda k: (reads[k][0] > 0) + (reads[k][2] >= w) * 2)
        height = max(r[3] - r[1] for r in reads)
        parts = []  # (read rectangle, kept rectangle, its top-left in the mosaic, its cut edges)
        left = 0
        for n, k in enumerate(order):
            a0, b0, a1, b1 = reads[k]
            top = height - (b1 - b0) if b1 >= h else 0
            cut = (a0 > 0 or n > 0, b0 > 0 or top > 0, a1 < w or n < len(order) - 1,
                   b1 < h or top + b1 - b0 < height)  # left, top, right, bottom: not the frame's border as the filters see it
            parts.append((reads[k], keeps[k], (left, top), cut))
            left += a1 - a0 + WINDOW_GAP_PX
        mosaic = np.zeros((height, left - WINDOW_GAP_PX, 3), np.uint8)
        plates = None if region is None else np.zeros(mosaic.shape[:2], np.uint8)
        for (a0, b0, a1, b1), _, (ox, oy), _ in parts:
            mosaic[oy:oy + b1 - b0, ox:ox + a1 - a0] = frame_bgr[b0:b1, a0:a1]
            if plates is not None:
                plates[oy:oy + b1 - b0, ox:ox + a1 - a0] = region.plates[b0:b1, a0:a1]
        hsv = cv2.cvtColor(cv2.GaussianBlur(mosaic, (3, 3), 0), cv2.COLOR_BGR2HSV)
        bits, _ = self._classify(cv2.split(hsv), CONTRAST_RING_PX * np.sqrt(area_k), plates)
        c: list = []
        x: list = []
        y: list = []
        a: list = []
        seen: list = []
        self._blobs_of(bits, area_k, 0, 0, c, x, y, a, seen)
        starts = [p[2][0] for p in parts]
        # a blob (any colour, any size) reaching from a window into the filters' reach of a cut
        # edge may be cut by it, or shaped across it: the windows do not tell, search whole.
        # (One that does not reach into the window is not kept, and neither would the whole of
        # it be: what lies beyond the edge only moves its centre farther out.)
        for bx, by, bw, bh in seen:
            (a0, b0, a1, b1), (x0, y0, x1, y1), (ox, oy), (cl, ct, cr, cb) = \
                parts[bisect.bisect_right(starts, bx) - 1]
            fx0, fy0 = bx - ox + a0, by - oy + b0  # in the frame
            fx1, fy1 = fx0 + bw, fy0 + bh
            if fx1 <= x0 or fx0 >= x1 or fy1 <= y0 or fy0 >= y1:
                continue
            if ((cl and fx0 < a0 + near) or (ct and fy0 < b0 + near) or (cr and fx1 > a1 - near)
                    or (cb and fy1 > b1 - near)):
                return None
        cols: list = []
        xs: list = []
        ys: list = []
        areas: list = []
        for k in range(len(c)):
            (a0, b0, _, _), (x0, y0, x1, y1), (ox, oy), _ = parts[bisect.bisect_right(starts, x[k]) - 1]
            fx, fy = x[k] - ox + a0, y[k] - oy + b0
            if x0 - 0.5 <= fx < x1 - 0.5 and y0 - 0.5 <= fy < y1 - 0.5:  # (pixel centres at whole numbers)
                cols.append(c[k])
                xs.append(fx)
                ys.append(fy)
                areas.append(a[k])
        return _found(cols, xs, ys, areas, region, self.max_per_colour)

    def _blobs_of(self, bits: np.ndarray, area_k: float, x0: int, y0: int,
                  cols: list, xs: list, ys: list, areas: list, rects: list | None = None) -> None:
        """Every colour's blobs in a pass's box bits, whose top-left pixel is (x0, y0)."""
        for name in COLOURS:
            b = self.lut.bits.get(name)
            if not b:
                continue
            mask = cv2.bitwise_and(bits, b)
            lo_a = self.min_area[name] * area_k
            _contour_blobs(mask, lo_a, lo_a * MAX_AREA_FACTOR, COLOUR_INDEX[name], x0, y0, cols, xs, ys, areas, rects)

    def _hsv_planes(self, frame_bgr: np.ndarray) -> list[np.ndarray]:
        """The frame blurred (3x3), in HSV, split into its planes: into buffers kept from frame to
        frame (the same values; fresh arrays each frame cost a third more, in page faults).
        They are overwritten by the next frame: nothing found keeps them."""
        shape = frame_bgr.shape
        if self._buffers is None or self._buffers[0].shape != shape:
            self._buffers = (np.empty(shape, np.uint8), np.empty(shape, np.uint8),
                             [np.empty(shape[:2], np.uint8) for _ in range(shape[2])])
        blurred, hsv, planes = self._buffers
        cv2.GaussianBlur(frame_bgr, (3, 3), 0, dst=blurred)
        cv2.cvtColor(blurred, cv2.COLOR_BGR2HSV, dst=hsv)
        cv2.split(hsv, planes)
        return planes

    def _measure(self, hsv: np.ndarray, name: str, x0: int, y0: int, area_k: float,
                 cols: list, xs: list, ys: list, areas: list, bright: np.ndarray | None = None) -> None:
        lo_a = self.min_area[name] * area_k
        loose = (self._np_relaxed.get(name), bright) if bright is not None and name in self._np_relaxed else None
        _blobs(hsv, self._np_boxes[name], lo_a, lo_a * MAX_AREA_FACTOR, COLOUR_INDEX[name], x0, y0, cols, xs, ys, areas,
               loose)


def _found(cols: list, xs: list, ys: list, areas: list, region: "Region | None", max_per_colour: int) -> Spots:
    """The spots measured; red ones whose centre is outside the ball's region dropped (a ball
    half hidden against a wall keeps its visible half; the wall's own red-brown goes)."""
    if not cols:
        return Spots.empty()
    spots = Spots(np.array(cols), np.array(xs), np.array(ys), np.array(areas))
    if region is not None:
        red = spots.colour == COLOUR_INDEX["red"]
        if red.any():
            h, w = region.ball.shape
            xi = np.clip(np.round(spots.x).astype(int), 0, w - 1)
            yi = np.clip(np.round(spots.y).astype(int), 0, h - 1)
            keep = ~red | (region.ball[yi, xi] > 0)
            if not keep.all():
                spots = Spots(spots.colour[keep], spots.x[keep], spots.y[keep], spots.area[keep])
    return _dedupe(spots, max_per_colour)


class Region:
    """Where spots can be, as full-resolution masks (255 inside): `plates` for the plate colours,
    `ball` for red; decimated copies made once per detection scale."""

    def __init__(self, plates: np.ndarray, ball: np.ndarray) -> None:
        self.plates, self.ball = plates, ball
        self._small: dict[tuple[str, int], np.ndarray] = {}

    def small(self, colour: str, s: int, shape: tuple[int, int]) -> np.ndarray:
        which = "ball" if colour == "red" else "plates"
        m = self._small.get((which, s))
        if m is None or m.shape != shape:
            full = self.ball if which == "ball" else self.plates
            m = self._small[(which, s)] = np.ascontiguousarray(full[::s, ::s][:shape[0], :shape[1]])
        return m


def _brighter(v: np.ndarray, ring: float) -> np.ndarray:
    """255 where a pixel is CONTRAST_V brighter than every point of the ring of radius `ring`
    around it (a disc on a darker ground: a spot on its plate, however washed out or dim; not
    a line or an edge, which stay bright along themselves), else 0."""
    kernel = _ring(max(2, int(round(ring))))
    around = cv2.dilate(v, kernel, borderType=cv2.BORDER_REPLICATE)
    return cv2.threshold(cv2.subtract(v, around), CONTRAST_V, 255, cv2.THRESH_BINARY)[1]


_RINGS: dict[int, np.ndarray] = {}


def _ring(r: int) -> np.ndarray:
    k = _RINGS.get(r)
    if k is None:
        k = np.zeros((2 * r + 1, 2 * r + 1), np.uint8)
        for a in np.linspace(0, 2 * np.pi, 16, endpoint=False):
            k[int(round(r + r * np.sin(a))), int(round(r + r * np.cos(a)))] = 1
        _RINGS[r] = k
    return k


def _mask(hsv: np.ndarray, boxes: list) -> np.ndarray:
    mask = cv2.inRange(hsv, *boxes[0])
    for lo, hi in boxes[1:]:
        cv2.bitwise_or(mask, cv2.inRange(hsv, lo, hi), dst=mask)
    return mask


def _blobs(hsv: np.ndarray, boxes: list, lo_a: float, hi_a: float, ci: int, x0: int, y0: int,
           cols: list, xs: list, ys: list, areas: list, loose: tuple | None = None) -> None:
    """The blobs of one colour's boxes in an HSV patch whose top-left is (x0, y0): centres from
    the moments of each outer contour, areas as pixel counts, kept within [lo_a, hi_a].
    `loose`: (looser boxes, a mask): pixels inside those and the mask count too."""
    mask = _mask(hsv, boxes)
    if loose is not None:
        cv2.bitwise_or(mask, cv2.bitwise_and(_mask(hsv, loose[0]), loose[1]), dst=mask)
    _contour_blobs(mask, lo_a, hi_a, ci, x0, y0, cols, xs, ys, areas)


def _contour_blobs(mask: np.ndarray, lo_a: float, hi_a: float, ci: int, x0: int, y0: int,
                   cols: list, xs: list, ys: list, areas: list, rects: list | None = None) -> None:
    """`rects`, if given, gets every blob's bounding rectangle (x, y, w, h), kept or not."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    for c in contours:
        if rects is not None:
            rects.append(cv2.boundingRect(c))
        if len(c) < 4:
            continue
        m = cv2.moments(c)
        a = m["m00"] + 0.5 * len(c) + 1.0  # polygon through boundary centres -> pixel count
        if a < lo_a or a > hi_a or m["m00"] <= 0:
            continue
        cols.append(ci)
        xs.append(x0 + m["m10"] / m["m00"])
        ys.append(y0 + m["m01"] / m["m00"])
        areas.append(a)


def find_in(frame_bgr: np.ndarray, rect: tuple[int, int, int, int], boxes: dict[str, list[HsvBox]],
            min_area: dict[str, float]) -> Spots:
    """Spots inside one rectangle (x0, y0, x1, y1) with boxes of its own (a robot looked for
    where its track says it is, with the colours its spots had): blur, HSV, blobs, as the
    finder's measurement pass. `min_area` per colour in this frame's pixels."""
    h, w = frame_bgr.shape[:2]
    x0, y0, x1, y1 = max(0, rect[0]), max(0, rect[1]), min(w, rect[2]), min(h, rect[3])
    if x1 - x0 < 3 or y1 - y0 < 3:
        return Spots.empty()
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame_bgr[y0:y1, x0:x1], (3, 3), 0), cv2.COLOR_BGR2HSV)
    cols: list = []
    xs: list = []
    ys: list = []
    areas: list = []
    for name, bx in boxes.items():
        np_boxes = [(np.array(lo, np.uint8), np.array(hi, np.uint8)) for lo, hi in bx]
        lo_a = min_area[name]
        _blobs(hsv, np_boxes, lo_a, lo_a * MAX_AREA_FACTOR * 2, COLOUR_INDEX[name], x0, y0, cols, xs, ys, areas)
    if not cols:
        return Spots.empty()
    return Spots(np.array(cols), np.array(xs), np.array(ys), np.array(areas))


def _merge(rois: list[list[int]], present: list[set[str]]) -> tuple[list[list[int]], list[set[str]]]:
    """Merge overlapping rectangles (x0, y0, x1, y1) until none overlap; union their colours."""
    changed = True
    while changed and len(rois) > 1:
        changed = False
        out: list[list[int]] = []
        names: list[set[str]] = []
        for r, n in zip(rois, present):
            for k, o in enumerate(out):
                if r[0] < o[2] and o[0] < r[2] and r[1] < o[3] and o[1] < r[3]:
                    out[k] = [min(r[0], o[0]), min(r[1], o[1]), max(r[2], o[2]), max(r[3], o[3])]
                    names[k] = names[k] | n
                    changed = True
                    break
            else:
                out.append(list(r))
                names.append(set(n))
        rois, present = out, names
    return rois, present


def _dedupe(spots: Spots, max_per_colour: int) -> Spots:
    """Keep the `max_per_colour` largest of each colour (rectangles never overlap after merging)."""
    if np.bincount(spots.colour, minlength=len(COLOURS)).max() <= max_per_colour:
        return spots
    keep = []
    for name in COLOURS:
        keep.extend(spots.of(name)[:max_per_colour].tolist())
    k = np.array(sorted(keep), dtype=int)
    return Spots(spots.colour[k], spots.x[k], spots.y[k], spots.area[k])

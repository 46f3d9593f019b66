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

from dataclasses import dataclass

import cv2
import numpy as np

COLOURS = ("red", "yellow", "blue", "green", "pink")
COLOUR_INDEX = {c: i for i, c in enumerate(COLOURS)}
HsvBox = tuple[tuple[int, int, int], tuple[int, int, int]]
Thresholds = dict[str, list[HsvBox]]

# Smallest spot area per colour at 640x480, pixels (some colours are harder to see).
DEFAULT_MIN_AREA = {"red": 14, "yellow": 12, "blue": 12, "green": 12, "pink": 12}
MAX_AREA_FACTOR = 12.0  # a blob this many times the minimum is a line or a wall, not spots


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
        bits = cv2.LUT(hsv, self.lut)
        h, s, v = cv2.split(bits)
        cv2.bitwise_and(h, s, dst=h)
        return cv2.bitwise_and(h, v, dst=h)


class SpotFinder:
    """Finds the spots of every colour; holds the thresholds and minimum areas.

    `min_area` is per colour at 640x480 and scales with the frame's area; `scale` is the
    decimation of the detection pass (0: 3 up to 800 px wide, else 4).
    """

    def __init__(self, thresholds: Thresholds, min_area: dict[str, int] | None = None,
                 scale: int = 0, max_per_colour: int = 12) -> None:
        self.min_area = dict(DEFAULT_MIN_AREA, **(min_area or {}))
        self.scale = scale
        self.max_per_colour = max_per_colour
        self.set_thresholds(thresholds)

    def set_thresholds(self, thresholds: Thresholds) -> None:
        self.thresholds = {k: [(tuple(lo), tuple(hi)) for lo, hi in v] for k, v in thresholds.items()}
        self.lut = BoxLut(self.thresholds)
        self._np_boxes = {k: [(np.array(lo, np.uint8), np.array(hi, np.uint8)) for lo, hi in v]
                          for k, v in self.thresholds.items()}

    def find(self, frame_bgr: np.ndarray) -> Spots:
        h, w = frame_bgr.shape[:2]
        s = self.scale or (3 if w <= 800 else 4)
        area_k = (w * h) / (640.0 * 480.0)
        # every s-th row only (a strided view: half or a third of the frame is read), then every
        # s-th pixel of those: the blobs are found on this, their spots measured at full resolution
        small = cv2.resize(frame_bgr[::s], (w // s, h // s), interpolation=cv2.INTER_NEAREST)
        bits = self.lut.classify(cv2.cvtColor(small, cv2.COLOR_BGR2HSV))
        rois: list[list[int]] = []
        present: list[set[str]] = []
        pad = int(3 * np.sqrt(area_k)) + s
        for name in COLOURS:
            b = self.lut.bits.get(name)
            if not b:
                continue
            lo_a = self.min_area[name] * area_k / (s * s)
            hi_a = lo_a * MAX_AREA_FACTOR * 4
            contours, _ = cv2.findContours(cv2.bitwise_and(bits, b), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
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
            for name in names:
                self._measure(hsv, name, x0, y0, area_k, cols, xs, ys, areas)
        if not cols:
            return Spots.empty()
        return _dedupe(Spots(np.array(cols), np.array(xs), np.array(ys), np.array(areas)), self.max_per_colour)

    def _measure(self, hsv: np.ndarray, name: str, x0: int, y0: int, area_k: float,
                 cols: list, xs: list, ys: list, areas: list) -> None:
        boxes = self._np_boxes[name]
        mask = cv2.inRange(hsv, *boxes[0])
        for lo, hi in boxes[1:]:
            cv2.bitwise_or(mask, cv2.inRange(hsv, lo, hi), dst=mask)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        lo_a = self.min_area[name] * area_k
        hi_a = lo_a * MAX_AREA_FACTOR
        ci = COLOUR_INDEX[name]
        for c in contours:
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

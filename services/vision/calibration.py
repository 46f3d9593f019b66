"""Hand calibration, the pure core of the calibration page: no I/O but `read`/`save`.

    cal = read(BUNDLED, 0)                               # colorN.txt, pitchN.txt, ... (+ min_areaN.txt)
    boxes = sample(frame, 237, 314)                      # HSV around a click -> one or two boxes
    cal = set_boxes(cal, "yellow", merge(cal.thresholds["yellow"], boxes, "widen"))
    cal = move_point(cal, "pitch", 0, 40, 25)            # a pitch corner, in the files' pixels
    pitch = pitch_with_geometry(pitch, {"pitch": [...]}) # what the service does with VisionControl.geometry_px
    save(cal, folder)                                    # the original format, checked by reading it back

Units: HSV in OpenCV's ranges (H 0..180, S and V 0..255); geometry in raw pixels of the
original 640x480 frame (what pitchN.txt holds); `to_frame`/`from_frame` map those to the pixels
of a frame of another size the way `Camera.for_resolution` does (scaled to fit, then centred).
Minimum areas are per colour at 640x480, pixels. The original files have no minimum areas:
they are kept beside them in `min_areaN.txt` (a dict literal the original tools never read).

Every `set_*` / `move_point` validates its input and raises ValueError with a message fit to
show an operator; a Calibration is never changed in place.
"""
from __future__ import annotations

import ast
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from schemas.messages import HsvRange, VisionCalibration, VisionControl, now_ns
from services.vision.annotate import DRAW_BGR
from services.vision.spots import COLOURS, DEFAULT_MIN_AREA, BoxLut, HsvBox, Thresholds, masks
from venus.pitch import (ORIGINAL_SIZE, OriginalFiles, Pitch, pitch_from_files, read_original, rescale_px,
                         write_original)

HSV_MAX = (180, 255, 255)
GEOMETRY_NAMES = ("pitch", "leftgoal", "rightgoal", "leftdefend", "rightdefend")
MAX_BOXES_PER_COLOUR = 2  # red needs two (its hue wraps round 180 -> 0)
MIN_AREA_RANGE = (1, 5000)  # px at 640x480
SAMPLE_RADIUS_MAX = 10  # px
SAMPLE_MARGIN = (3, 20, 20)  # widened by this beyond what the sampled pixels span (H, S, V)
MIN_OUTLINE_AREA_PX = 20000  # a pitch outline smaller than this (px at 640x480) is a slip of the mouse
SAMPLE_HUE_SPREAD = 12  # sampled pixels whose hue is farther than this from the click's are not the spot's


@dataclass(frozen=True)
class Calibration:
    """What the operator edits: thresholds, minimum areas and geometry of one pitch's files."""

    number: int
    thresholds: Thresholds
    min_area: dict[str, int]
    geometry: dict[str, list[tuple[int, int]]]
    files: OriginalFiles | None = None  # room, intrinsics and distortion, written back unchanged
    source: str = "files"  # where the values came from: files, vision (the service), operator


# --------------------------------------------------------------------------- validation


def _int(v: object, lo: int, hi: int, what: str) -> int:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)) or v != v:
        raise ValueError(f"{what} must be a number, not {v!r}")
    if not float(v).is_integer():
        raise ValueError(f"{what} must be a whole number, not {v!r}")
    if not lo <= v <= hi:
        raise ValueError(f"{what} must be in {lo}..{hi}, not {v!r}")
    return int(v)


def check_number(v: object, what: str) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)) \
            or not np.isfinite(v):
        raise ValueError(f"{what} must be a number, not {v!r}")
    return float(v)


def check_colour(name: object) -> str:
    if name not in COLOURS:
        raise ValueError(f"colour must be one of {', '.join(COLOURS)}, not {name!r}")
    return str(name)


def check_box(box: object, what: str = "box") -> HsvBox:
    """[[h, s, v], [h, s, v]] (low, high) -> a validated box: in range, low <= high."""
    if not isinstance(box, (list, tuple)) or len(box) != 2:
        raise ValueError(f"{what} must be [low, high], each [h, s, v]")
    out = []
    for end, name in zip(box, ("low", "high")):
        if not isinstance(end, (list, tuple)) or len(end) != 3:
            raise ValueError(f"{what} {name} must be [h, s, v]")
        out.append(tuple(_int(v, 0, HSV_MAX[i], f"{what} {name} {'hsv'[i].upper()}") for i, v in enumerate(end)))
    lo, hi = out
    for i in range(3):
        if lo[i] > hi[i]:
            raise ValueError(f"{what}: low {'hsv'[i].upper()} {lo[i]} is above high {hi[i]}")
    return lo, hi


def check_boxes(boxes: object, colour: str) -> list[HsvBox]:
    if not isinstance(boxes, (list, tuple)) or len(boxes) > MAX_BOXES_PER_COLOUR:
        raise ValueError(f"{colour}: a list of at most {MAX_BOXES_PER_COLOUR} boxes")
    return [check_box(b, f"{colour} box {i}") for i, b in enumerate(boxes)]


def check_thresholds(thresholds: object) -> Thresholds:
    """A whole set of thresholds, as the spot finder will take it (it holds few boxes in all)."""
    if not isinstance(thresholds, dict):
        raise ValueError("thresholds must be an object: colour -> list of boxes")
    out = {check_colour(c): check_boxes(b, c) for c, b in thresholds.items()}
    try:
        BoxLut(out)
    except ValueError as exc:
        raise ValueError(f"thresholds: {exc}") from None
    return out


# --------------------------------------------------------------------------- colours


def hsv_image(frame_bgr: np.ndarray) -> np.ndarray:
    """The frame as the spot finder sees it: a 3x3 Gaussian blur, then HSV."""
    return cv2.cvtColor(cv2.GaussianBlur(frame_bgr, (3, 3), 0), cv2.COLOR_BGR2HSV)


def _hue_boxes(h_lo: int, h_hi: int, s_lo: int, v_lo: int) -> list[HsvBox]:
    """A hue range that may run past 0 or 180 -> one box, or two split at the wrap."""
    if h_lo < 0:
        return [((0, s_lo, v_lo), (h_hi, 255, 255)), ((180 + h_lo, s_lo, v_lo), (180, 255, 255))]
    if h_hi > 180:
        return [((0, s_lo, v_lo), (h_hi - 180, 255, 255)), ((h_lo, s_lo, v_lo), (180, 255, 255))]
    return [((h_lo, s_lo, v_lo), (h_hi, 255, 255))]


def sample(frame_bgr: np.ndarray, x: float, y: float, radius: int = 3,
           margin: tuple[int, int, int] = SAMPLE_MARGIN) -> list[HsvBox]:
    """The HSV box(es) of the colour at pixel (x, y): the (2r+1)^2 pixels around it.

    Pixels whose hue is far from the click's (the spot's rim, the pitch around it) are left out;
    the box spans the rest, widened by `margin`. Highs of S and V are 255: a spot more saturated
    or brighter than the sample is still that spot. A hue that wraps (red) gives two boxes.
    """
    h, w = frame_bgr.shape[:2]
    x = _int(round(check_number(x, "x")), 0, w - 1, "x")
    y = _int(round(check_number(y, "y")), 0, h - 1, "y")
    r = _int(radius, 0, SAMPLE_RADIUS_MAX, "radius")
    patch = hsv_image(frame_bgr[max(0, y - r - 2):y + r + 3, max(0, x - r - 2):x + r + 3])
    cy, cx = y - max(0, y - r - 2), x - max(0, x - r - 2)
    px = patch[max(0, cy - r):cy + r + 1, max(0, cx - r):cx + r + 1].reshape(-1, 3).astype(int)
    hc, sc, _ = patch[cy, cx].astype(int)
    dh = (px[:, 0] - hc + 90) % 180 - 90  # circular hue offset from the click's, -90..89
    keep = (np.abs(dh) <= SAMPLE_HUE_SPREAD) & (px[:, 1] >= sc // 2)
    px, dh = px[keep], dh[keep]
    h_lo, h_hi = int(hc + dh.min() - margin[0]), int(hc + dh.max() + margin[0])
    s_lo = max(0, int(px[:, 1].min()) - margin[1])
    v_lo = max(0, int(px[:, 2].min()) - margin[2])
    return _hue_boxes(h_lo, h_hi, s_lo, v_lo)


def _hue_gap(a: HsvBox, b: HsvBox) -> int:
    """Hue distance between two boxes' ranges (0 if they overlap)."""
    return max(0, max(a[0][0], b[0][0]) - min(a[1][0], b[1][0]))


def merge(boxes: list[HsvBox], new: list[HsvBox], mode: str = "widen") -> list[HsvBox]:
    """A colour's boxes with sampled ones: 'set' replaces them; 'widen' grows each existing box
    nearest in hue to a new one until it holds it (a new box far from all is added, room allowing)."""
    if mode == "set":
        return list(new)
    if mode != "widen":
        raise ValueError(f"mode must be set or widen, not {mode!r}")
    out = [tuple(map(tuple, b)) for b in boxes]
    for nb in new:
        if out:
            k = min(range(len(out)), key=lambda i: _hue_gap(out[i], nb))
            if _hue_gap(out[k], nb) <= 2 * SAMPLE_HUE_SPREAD or len(out) >= MAX_BOXES_PER_COLOUR:
                lo, hi = out[k]
                out[k] = (tuple(min(a, b) for a, b in zip(lo, nb[0])), tuple(max(a, b) for a, b in zip(hi, nb[1])))
                continue
        out.append(nb)
    return out


def set_boxes(cal: Calibration, colour: str, boxes: object) -> Calibration:
    th = dict(cal.thresholds)
    th[check_colour(colour)] = check_boxes(boxes, colour)
    return replace(cal, thresholds=check_thresholds(th), source="operator")


def set_min_area(cal: Calibration, colour: str, value: object) -> Calibration:
    area = dict(cal.min_area)
    area[check_colour(colour)] = _int(value, *MIN_AREA_RANGE, f"{colour} min area")
    return replace(cal, min_area=area, source="operator")


def mask_views(frame_bgr: np.ndarray, thresholds: Thresholds) -> dict[str, np.ndarray]:
    """One binary mask per colour, and 'all': every colour painted in its feed colour on a
    dimmed frame (BGR). The masks are the spot finder's full-resolution test of the boxes."""
    views: dict[str, np.ndarray] = dict(masks(frame_bgr, thresholds))
    allv = (frame_bgr // 4).astype(np.uint8)
    for c in COLOURS:
        allv[views[c] > 0] = DRAW_BGR[c]
    views["all"] = allv
    return views


# --------------------------------------------------------------------------- geometry


def _fit(size: tuple[int, int]) -> tuple[float, float, float]:
    """(scale, x offset, y offset) from the files' 640x480 pixels to a (w, h) frame's."""
    w0, h0 = ORIGINAL_SIZE
    s = min(size[0] / w0, size[1] / h0)
    return s, (size[0] - w0 * s) / 2.0, (size[1] - h0 * s) / 2.0


def to_frame(geometry: dict[str, list[tuple[int, int]]], size: tuple[int, int]) -> dict[str, list[list[float]]]:
    s, ox, oy = _fit(size)
    return {k: [[rescale_px(x, s, ox), rescale_px(y, s, oy)] for x, y in pts] for k, pts in geometry.items()}


def from_frame(x: float, y: float, size: tuple[int, int]) -> tuple[float, float]:
    s, ox, oy = _fit(size)
    return rescale_px(x - ox, 1.0 / s), rescale_px(y - oy, 1.0 / s)


def move_point(cal: Calibration, name: str, index: object, x: object, y: object) -> Calibration:
    """Point `index` of polygon `name` to (x, y), pixels of the 640x480 files (rounded)."""
    if name not in cal.geometry:
        raise ValueError(f"polygon must be one of {', '.join(cal.geometry)}, not {name!r}")
    pts = list(cal.geometry[name])
    i = _int(index, 0, len(pts) - 1, f"{name} point index")
    w0, h0 = ORIGINAL_SIZE
    pts[i] = (_int(round(check_number(x, "x")), 0, w0 - 1, "x"), _int(round(check_number(y, "y")), 0, h0 - 1, "y"))
    geo = dict(cal.geometry)
    geo[name] = pts
    return replace(cal, geometry=geo, source="operator")


# --------------------------------------------------------------------------- files and messages


def read(folder: str | Path, number: int) -> Calibration:
    files = read_original(folder, number)
    return Calibration(number, {k: list(v) for k, v in files.colors.items()}, read_min_area(folder, number),
                       {k: list(v) for k, v in files.geometry.items()}, files)


def read_min_area(folder: str | Path, number: int) -> dict[str, int]:
    """min_areaN.txt if it is there, over the spot finder's defaults."""
    path = Path(folder) / f"min_area{number}.txt"
    area = dict(DEFAULT_MIN_AREA)
    if path.exists():
        raw = ast.literal_eval(path.read_text())
        if not isinstance(raw, dict):
            raise ValueError(f"{path} must hold a dict")
        area.update({check_colour(k): _int(v, *MIN_AREA_RANGE, f"{k} min area") for k, v in raw.items()})
    return area


def check_outline(points: list[tuple[int, int]]) -> None:
    """The pitch outline must stay a convex quadrilateral in the files' order (top-left, top-right,
    bottom-right, bottom-left: clockwise on the image) and span a real part of the frame."""
    pts = np.array(points, np.float32).reshape(-1, 2)
    if len(pts) != 4:
        raise ValueError(f"the pitch outline needs 4 corners, not {len(pts)}")
    area = cv2.contourArea(pts, oriented=True)  # positive for the files' order (y down)
    if area < MIN_OUTLINE_AREA_PX or not cv2.isContourConvex(pts.reshape(-1, 1, 2)):
        raise ValueError("the pitch outline must be a convex quadrilateral, corners clockwise from the "
                         f"top-left, of at least {MIN_OUTLINE_AREA_PX} px (it is {abs(area):.0f} px)")


GEOMETRY_POINTS = {"pitch": 4, "leftgoal": 3, "rightgoal": 3}  # a polygon missing from the files; defence areas: 3+


def check_geometry(update: object, current: dict[str, list[tuple[int, int]]]) -> dict[str, list[tuple[int, int]]]:
    """The whole geometry after `update` (name -> [[x, y], ...], pixels of the 640x480 files;
    the names given replace theirs in `current`, the rest are kept), validated: known names, as
    many points as the polygon has now, whole pixels inside the frame, and the outline a convex
    quadrilateral in the files' order (`check_outline`)."""
    if not isinstance(update, dict):
        raise ValueError("geometry must be an object: polygon name -> list of [x, y] points")
    w0, h0 = ORIGINAL_SIZE
    geo = {k: list(v) for k, v in current.items()}
    for name, pts in update.items():
        if name not in GEOMETRY_NAMES:
            raise ValueError(f"polygon must be one of {', '.join(GEOMETRY_NAMES)}, not {name!r}")
        if not isinstance(pts, (list, tuple)):
            raise ValueError(f"{name} must be a list of [x, y] points")
        want = len(current[name]) if name in current else GEOMETRY_POINTS.get(name)
        if (want is not None and len(pts) != want) or len(pts) < 3:
            raise ValueError(f"{name} needs {want if want is not None else 'at least 3'} points, not {len(pts)}")
        out = []
        for i, p in enumerate(pts):
            if not isinstance(p, (list, tuple)) or len(p) != 2:
                raise ValueError(f"{name} point {i} must be [x, y]")
            out.append((_int(p[0], 0, w0 - 1, f"{name} point {i} x"), _int(p[1], 0, h0 - 1, f"{name} point {i} y")))
        geo[str(name)] = out
    check_outline(geo.get("pitch", []))
    return geo


def pitch_with_geometry(pitch: Pitch, update: object) -> Pitch:
    """`pitch` rebuilt from its files with the geometry `update` applied (`check_geometry`): the
    camera pose is fitted to the new outline, so the pixel -> metre mapping follows it. Raises
    ValueError for a malformed update or an outline no camera fits; `pitch` is left as it is."""
    if pitch.files is None:
        raise ValueError("this pitch has no original files to rebuild from")
    files = replace(pitch.files, geometry=check_geometry(update, pitch.files.geometry))
    try:
        new = pitch_from_files(files, tuple(pitch.camera.size))
    except (ValueError, KeyError, cv2.error) as exc:
        raise ValueError(f"the pitch outline no longer fits a camera: {exc}") from None
    if not (np.isfinite(new.camera.tvec).all() and new.camera.height_m > 0 and new.length_m > 0 and new.width_m > 0):
        raise ValueError("the pitch outline no longer fits a camera above the pitch")
    return new


def save(cal: Calibration, folder: str | Path) -> list[Path]:
    """Write colorN.txt and pitchN.txt (and the other three original files, unchanged, and
    min_areaN.txt) into `folder`; the pitch must still fit a camera, and what is written must
    read back equal. Returns the paths written."""
    if cal.files is None:
        raise ValueError("no original files to write back into (room, intrinsics, distortion)")
    files = replace(cal.files, number=cal.number, colors={k: list(v) for k, v in cal.thresholds.items()},
                    geometry={k: list(v) for k, v in cal.geometry.items()})
    check_outline(files.geometry.get("pitch", []))
    try:
        pitch_from_files(files)
    except (ValueError, KeyError, cv2.error) as exc:
        raise ValueError(f"the pitch outline no longer fits a camera: {exc}") from None
    folder = Path(folder)
    write_original(folder, files)
    n = cal.number
    (folder / f"min_area{n}.txt").write_text(repr({c: int(cal.min_area[c]) for c in COLOURS if c in cal.min_area}))
    back = read(folder, n)
    if back.thresholds != files.colors or back.geometry != files.geometry or back.min_area != dict(DEFAULT_MIN_AREA, **cal.min_area):
        raise OSError(f"the files written in {folder} do not read back as saved")
    return [folder / f"{stem}{n}.txt" for stem in ("color", "pitch", "room", "camera_matrix", "distortion", "min_area")]


def _ranges(thresholds: Thresholds) -> dict[str, list[HsvRange]]:
    return {k: [HsvRange(low=tuple(lo), high=tuple(hi)) for lo, hi in v] for k, v in thresholds.items()}


def control(cal: Calibration, colours: bool = True, geometry: bool = False) -> VisionControl:
    """The VisionControl that makes the vision service use these thresholds and minimum areas
    (`colours`) and this pitch geometry (`geometry`); what is not sent is left as it is."""
    return VisionControl(stamp_ns=now_ns(), thresholds=_ranges(cal.thresholds) if colours else None,
                         min_area_px=dict(cal.min_area) if colours else None,
                         geometry_px={k: list(v) for k, v in cal.geometry.items()} if geometry else None)


def message(cal: Calibration) -> VisionCalibration:
    return VisionCalibration(stamp_ns=now_ns(), pitch=cal.number, thresholds=_ranges(cal.thresholds),
                             min_area_px=dict(cal.min_area), geometry_px={k: list(v) for k, v in cal.geometry.items()},
                             capture=cal.files.capture if cal.files else {}, source=cal.source)


def from_message(cal: Calibration, msg: VisionCalibration) -> Calibration:
    """The service's calibration over ours (geometry only if it sent one); checked like any input."""
    th = check_thresholds({k: [[list(r.low), list(r.high)] for r in v] for k, v in msg.thresholds.items()})
    area = dict(cal.min_area)
    area.update({check_colour(k): _int(v, *MIN_AREA_RANGE, f"{k} min area") for k, v in msg.min_area_px.items()})
    geo = {k: [(int(x), int(y)) for x, y in v] for k, v in msg.geometry_px.items()} or cal.geometry
    return replace(cal, thresholds=th, min_area=area, geometry=geo, source="vision")


def agrees(cal: Calibration, msg: VisionCalibration | None) -> bool:
    """The service runs with these thresholds and minimum areas (and this geometry, if it says)."""
    if msg is None:
        return False
    th = {k: [(tuple(r.low), tuple(r.high)) for r in v] for k, v in msg.thresholds.items()}
    mine = {k: [(tuple(lo), tuple(hi)) for lo, hi in v] for k, v in cal.thresholds.items()}
    geo = {k: [tuple(p) for p in v] for k, v in msg.geometry_px.items()}
    return th == mine and all(msg.min_area_px.get(c) == a for c, a in cal.min_area.items()) and (
        not geo or geo == {k: [tuple(p) for p in v] for k, v in cal.geometry.items()})


def as_json(cal: Calibration, size: tuple[int, int]) -> dict:
    """The calibration for the page: thresholds as [[h,s,v],[h,s,v]] lists, geometry in both
    the files' pixels and the frame's (`size` = (w, h))."""
    return {"pitch": cal.number, "source": cal.source, "colours": list(COLOURS),
            "thresholds": {c: [[list(lo), list(hi)] for lo, hi in cal.thresholds.get(c, [])] for c in COLOURS},
            "min_area": {c: int(cal.min_area.get(c, DEFAULT_MIN_AREA[c])) for c in COLOURS},
            "geometry": {k: [list(p) for p in v] for k, v in cal.geometry.items()},
            "geometry_frame": to_frame(cal.geometry, size), "frame": {"width": size[0], "height": size[1]}}

"""Frame sources: a camera through OpenCV, a video file, a folder of images, or Zenoh frames.

Each source yields (frame_bgr or None, capture stamp_ns); None is a frame that could not be
read (counted by the caller). A camera that disappears is reopened by itself.
"""
from __future__ import annotations

import logging
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np

from schemas.messages import CameraFrame, now_ns

log = logging.getLogger("venus.vision.sources")
IMAGE_EXT = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}
CAPTURE_PROPS = {"brightness": cv2.CAP_PROP_BRIGHTNESS, "contrast": cv2.CAP_PROP_CONTRAST,
                 "hue": cv2.CAP_PROP_HUE, "saturation": cv2.CAP_PROP_SATURATION}


REDUCED = {1: cv2.IMREAD_COLOR, 2: cv2.IMREAD_REDUCED_COLOR_2, 4: cv2.IMREAD_REDUCED_COLOR_4,
           8: cv2.IMREAD_REDUCED_COLOR_8}


def decode_frame(msg: CameraFrame, reduce: int = 1) -> np.ndarray | None:
    """A CameraFrame's image as BGR, or None if it does not decode or has the wrong size.

    `reduce` (1, 2, 4 or 8) shrinks it by that much: a JPEG through libjpeg's DCT scaling (its
    colour is stored at half size anyway, so little is lost, and decoding is far quicker), raw
    frames by taking every n-th pixel."""
    if reduce not in REDUCED:
        raise ValueError(f"reduce must be one of {sorted(REDUCED)}, not {reduce!r}")
    try:
        if msg.encoding == "bgr8":
            img = np.frombuffer(msg.data, np.uint8).reshape(msg.height_px, msg.width_px, 3)
            if reduce > 1:
                img = np.ascontiguousarray(img[::reduce, ::reduce])
        else:
            img = cv2.imdecode(np.frombuffer(msg.data, np.uint8), REDUCED[reduce])
    except (ValueError, cv2.error):
        return None
    if img is None or img.ndim != 3 or img.shape[2] != 3:
        return None
    if msg.width_px and msg.height_px and img.shape[:2] != (-(-msg.height_px // reduce), -(-msg.width_px // reduce)):
        return None
    return img


@dataclass
class BatchFrame:
    """One frame of a recording: the image (None: unreadable), shrunk by `reduce`; the frame at
    full size when it was asked for (`full`, for the automatic calibration's search); its time
    (ns from the recording's start) and its name (a file name, or a video frame index)."""

    image: np.ndarray | None
    stamp_ns: int
    name: str | int
    full: np.ndarray | None = None
    error: str = ""


@dataclass
class Sequence:
    """The frames of a folder: the images named like most of them (natural order: frame2
    before frame10), and what was left out with why."""

    paths: list[Path]
    skipped: list[tuple[str, str]]  # (name, reason)
    pattern: str = ""


_DIGITS = re.compile(r"(\d+)")


def _natural(name: str) -> list:
    return [int(t) if t.isdigit() else t.lower() for t in _DIGITS.split(name)]


def folder_sequence(folder: str | Path) -> Sequence:
    """The frame sequence in a folder. Files that are no images, and images not named like the
    sequence (another stem or extension: a thumbnail, a calibration shot), are skipped and
    listed; the sequence is the largest group of images sharing a name with its numbers taken out."""
    folder = Path(folder)
    skipped: list[tuple[str, str]] = []
    groups: dict[str, list[Path]] = {}
    for q in sorted(folder.iterdir(), key=lambda q: _natural(q.name)):
        if q.is_dir():
            skipped.append((q.name, "a folder"))
        elif q.suffix.lower() not in IMAGE_EXT:
            skipped.append((q.name, "not an image"))
        else:
            groups.setdefault(_DIGITS.sub("#", q.stem) + q.suffix.lower(), []).append(q)
    if not groups:
        return Sequence([], skipped)
    pattern = min(groups, key=lambda k: (-len(groups[k]), _natural(groups[k][0].name)))
    if len(groups[pattern]) < 2 or "#" not in pattern:  # no numbered sequence: the images of one type
        by_ext: dict[str, list[Path]] = {}
        for ps in groups.values():
            for q in ps:
                by_ext.setdefault(q.suffix.lower(), []).append(q)
        ext = min(by_ext, key=lambda e: (-len(by_ext[e]), e))
        pattern = "*" + ext
        paths = sorted(by_ext[ext], key=lambda q: _natural(q.name))
    else:
        paths = groups[pattern]
    keep = set(paths)
    skipped.extend((q.name, f"not named like the sequence ({pattern})") for ps in groups.values() for q in ps
                   if q not in keep)
    return Sequence(paths, sorted(skipped, key=lambda t: _natural(t[0])), pattern)


def folder_frames(seq: Sequence, fps: float, reduce: int = 1,
                  want_full: Callable[[], bool] | None = None) -> Iterator[BatchFrame]:
    """The images of a folder sequence, frame i at i / fps seconds. An image of another size
    than the first is not a frame of the sequence: it comes back with `error` set."""
    size = None
    for i, p in enumerate(seq.paths):
        stamp = int(round(i * 1e9 / fps))
        full = None
        if want_full is not None and want_full():
            full = cv2.imread(str(p), cv2.IMREAD_COLOR)
            img = shrink(full, reduce) if full is not None else None
        else:
            img = cv2.imread(str(p), REDUCED[reduce])
        if img is None or img.ndim != 3:
            yield BatchFrame(None, stamp, p.name, error="unreadable")
            continue
        if size is None:
            size = img.shape[:2]
        elif img.shape[:2] != size:
            yield BatchFrame(None, stamp, p.name, error=f"a different size ({img.shape[1]}x{img.shape[0]} at 1/{reduce}, "
                                                        f"the sequence is {size[1]}x{size[0]})")
            continue
        yield BatchFrame(img, stamp, p.name, full)


def shrink(img: np.ndarray, reduce: int) -> np.ndarray:
    """The image at 1/reduce size (area averaging, as a JPEG's reduced decoding)."""
    if reduce == 1:
        return img
    h, w = img.shape[:2]
    return cv2.resize(img, (-(-w // reduce), -(-h // reduce)), interpolation=cv2.INTER_AREA)


def video_frames(path: str | Path, fps: float | None = None, reduce: int = 1,
                 want_full: Callable[[], bool] | None = None) -> Iterator[BatchFrame]:
    """Every frame of a video file, named by its index. Times from the file's own clock, or,
    where it has none (they do not advance), i / fps: `fps`, else the container's rate, else 30."""
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise OSError(f"cannot open video {path}")
    rate = fps or cap.get(cv2.CAP_PROP_FPS) or 30.0
    i, last = 0, -1
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            t_ms = cap.get(cv2.CAP_PROP_POS_MSEC)
            stamp = int(round(t_ms * 1e6)) if t_ms > 0 and fps is None else int(round(i * 1e9 / rate))
            if stamp <= last:  # the file's clock does not advance here
                stamp = int(round(i * 1e9 / rate))
            last = stamp
            wanted = want_full is not None and want_full()
            yield BatchFrame(shrink(frame, reduce), stamp, i, frame if wanted else None)
            i += 1
    finally:
        cap.release()


class Camera:
    """An OpenCV camera (index or device path), capture settings applied, reopened on loss."""

    def __init__(self, device: str, capture: dict[str, int] | None = None, reopen_s: float = 1.0) -> None:
        self.device = int(device) if str(device).isdigit() else device
        self.capture = capture or {}
        self.reopen_s = reopen_s
        self.cap: cv2.VideoCapture | None = None
        self.reopens = 0
        self._next_try = 0.0

    def _open(self) -> bool:
        now = time.monotonic()
        if now < self._next_try:
            return False
        self._next_try = now + self.reopen_s
        cap = cv2.VideoCapture(self.device)
        if not cap.isOpened():
            return False
        for name, value in self.capture.items():
            if name in CAPTURE_PROPS:
                cap.set(CAPTURE_PROPS[name], float(value))
        self.cap = cap
        self.reopens += 1
        log.info("camera %s open", self.device)
        return True

    def read(self) -> tuple[np.ndarray | None, int]:
        """One frame (None if there is none now; the camera is then reopened later)."""
        if self.cap is None and not self._open():
            time.sleep(0.05)
            return None, now_ns()
        ok, frame = self.cap.read()
        stamp = now_ns()
        if not ok or frame is None:
            self.cap.release()
            self.cap = None
            return None, stamp
        return frame, stamp

    def close(self) -> None:
        if self.cap is not None:
            self.cap.release()
            self.cap = None

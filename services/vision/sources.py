"""Frame sources: a camera through OpenCV, a video file, a folder of images, or Zenoh frames.

Each source yields (frame_bgr or None, capture stamp_ns); None is a frame that could not be
read (counted by the caller). A camera that disappears is reopened by itself.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from schemas.messages import CameraFrame, now_ns

log = logging.getLogger("venus.vision.sources")
IMAGE_EXT = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}
CAPTURE_PROPS = {"brightness": cv2.CAP_PROP_BRIGHTNESS, "contrast": cv2.CAP_PROP_CONTRAST,
                 "hue": cv2.CAP_PROP_HUE, "saturation": cv2.CAP_PROP_SATURATION}


def decode_frame(msg: CameraFrame) -> np.ndarray | None:
    """A CameraFrame's image as BGR, or None if it does not decode or has the wrong size."""
    try:
        if msg.encoding == "bgr8":
            img = np.frombuffer(msg.data, np.uint8).reshape(msg.height_px, msg.width_px, 3)
        else:
            img = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_COLOR)
    except (ValueError, cv2.error):
        return None
    if img is None or img.ndim != 3 or img.shape[2] != 3:
        return None
    if msg.width_px and msg.height_px and img.shape[:2] != (msg.height_px, msg.width_px):
        return None
    return img


def folder_frames(folder: str | Path) -> Iterator[tuple[np.ndarray | None, int, str]]:
    """Every image in a folder, sorted by name: (frame or None, stamp_ns, name)."""
    for p in sorted(q for q in Path(folder).iterdir() if q.suffix.lower() in IMAGE_EXT):
        yield cv2.imread(str(p), cv2.IMREAD_COLOR), now_ns(), p.name


def video_frames(path: str | Path) -> Iterator[tuple[np.ndarray | None, int, str]]:
    """Every frame of a video file; stamps from the file's own clock (position in ms)."""
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise OSError(f"cannot open video {path}")
    i = 0
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            yield frame, int(cap.get(cv2.CAP_PROP_POS_MSEC) * 1e6), f"{i:06d}"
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

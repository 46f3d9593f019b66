"""The annotated feed on a thread of its own, at its own rate, off the frame loop.

    feed = FeedThread(publisher, "cam0", "yellow-green")
    feed.offer(whole, result, scale, camera, stamp_ns, seq)   # between frames; never waits
    feed.close()

The frame loop publishes a frame's world state first, then (at --feed-hz, and only while
someone subscribes) offers the frame to this thread: `whole()` gives the frame at the camera's
size (a JPEG decoded whole: 2-3 ms), the annotations are drawn over it, the image undistorted
when asked (through maps made once per camera model) and encoded, and the feed published. The
decoding, drawing and encoding are OpenCV's and let go of the GIL, so they run beside the next
frames instead of in front of them. One frame at a time: a frame offered while the last is in
the making is not drawn (counted, `feed.skipped`)."""
from __future__ import annotations

import logging
from typing import Callable

import cv2
import numpy as np

from schemas.messages import CameraFrame
from services.vision.annotate import annotate, jpeg
from venus.latest import LatestWorker

log = logging.getLogger("venus.vision.feed")


class FeedThread:
    def __init__(self, publisher, camera_id: str, our_robot: str, counters=None) -> None:
        self.publisher = publisher
        self.camera_id = camera_id
        self.our_robot = our_robot
        self.counters = counters
        self._maps: tuple[tuple, tuple[np.ndarray, np.ndarray]] | None = None
        self._worker = LatestWorker(lambda job: self._make(*job), "vision-feed", on_error=self._failed).start()

    def offer(self, whole: Callable[[], np.ndarray | None], result, scale: float, frame: np.ndarray, camera,
              stamp_ns: int, seq: int) -> bool:
        """A feed frame of `result` (vision.last): drawn over `whole()` (None: over `frame`, the
        image the result came from, at 1/scale), undistorted with `camera` (a venus.pitch
        Camera) unless it is None. False when the previous one is still in the making."""
        if self._worker.offer((whole, result, scale, frame, camera, stamp_ns, seq)):
            return True
        if self.counters is not None:
            self.counters.add("feed.skipped")
        return False

    def close(self) -> None:
        self._worker.stop()

    def _failed(self, job, exc: Exception) -> None:  # a bad frame must not end the feed
        if self.counters is not None:
            self.counters.add("feed.errors")
        log.warning("feed frame not made: %r", exc)

    def _undistorted(self, img: np.ndarray, camera) -> np.ndarray:
        cam = camera.for_resolution(img.shape[1], img.shape[0])
        key = (img.shape[:2], cam.matrix.tobytes(), cam.distortion.tobytes())
        if self._maps is None or self._maps[0] != key:  # (what cv2.undistort makes every call)
            size = (img.shape[1], img.shape[0])
            self._maps = (key, cv2.initUndistortRectifyMap(cam.matrix, cam.distortion, None, cam.matrix, size,
                                                           cv2.CV_16SC2))
        return cv2.remap(img, *self._maps[1], cv2.INTER_LINEAR)

    def _make(self, whole, result, scale, frame, camera, stamp_ns: int, seq: int) -> None:
        full = whole() if scale != 1 else frame
        img = annotate(full if full is not None else frame, result, self.our_robot, scale if full is not None else 1)
        if camera is not None:
            img = self._undistorted(img, camera)
        self.publisher.put(CameraFrame(stamp_ns=stamp_ns, camera_id=self.camera_id, seq=seq, width_px=img.shape[1],
                                       height_px=img.shape[0], encoding="jpeg", data=jpeg(img)))

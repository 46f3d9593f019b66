"""Frame sources with real OpenCV parts: a camera (here a video file opened as the camera's
device) that fails and comes back is reopened by itself."""
from __future__ import annotations

import time

import cv2
import numpy as np

from services.vision.sources import Camera, video_frames


def write_video(path, n: int = 8, size=(64, 48)) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, size)
    assert w.isOpened()
    for i in range(n):
        w.write(np.full((size[1], size[0], 3), 20 + 25 * i, np.uint8))
    w.release()


def read_until(cam: Camera, want_frame: bool, timeout_s: float = 3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        frame, stamp = cam.read()
        if (frame is not None) == want_frame:
            return frame, stamp
    raise AssertionError(f"no {'frame' if want_frame else 'failure'} within {timeout_s} s")


def test_camera_that_vanishes_and_comes_back_is_reopened(tmp_path):
    path = tmp_path / "cam.avi"
    write_video(path)
    cam = Camera(str(path), reopen_s=0.05)
    try:
        frames = [read_until(cam, True)[0] for _ in range(8)]
        assert cam.reopens == 1 and frames[0].shape == (48, 64, 3)
        assert int(frames[-1].mean()) > int(frames[0].mean())  # in order
        away = tmp_path / "gone.avi"
        read_until(cam, False)  # the device stops giving frames (here: the end of the file)
        path.rename(away)  # ... and vanishes
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.4:
            frame, _ = cam.read()
            assert frame is None
        assert cam.reopens == 1 and cam.cap is None  # tried, and failed, to reopen
        away.rename(path)  # it comes back
        frame, stamp = read_until(cam, True)
        assert cam.reopens == 2 and stamp > 0
        assert abs(int(frame.mean()) - int(frames[0].mean())) < 6  # from its first frame again
    finally:
        cam.close()
    assert cam.cap is None


def test_camera_reopen_is_rate_limited(tmp_path):
    cam = Camera(str(tmp_path / "missing.avi"), reopen_s=10.0)
    t0 = time.monotonic()
    for _ in range(5):
        assert cam.read()[0] is None
    assert cam.reopens == 0 and time.monotonic() - t0 < 2.0  # one try, then waiting (no busy loop)


def test_video_file_frames_and_stamps(tmp_path):
    path = tmp_path / "v.avi"
    write_video(path, 5)
    got = list(video_frames(path))
    assert len(got) == 5 and [f.name for f in got] == list(range(5))
    stamps = [f.stamp_ns for f in got]
    assert stamps == sorted(stamps) and len(set(stamps)) == 5

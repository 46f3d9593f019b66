"""The annotated feed off the frame loop (services/vision/feed.py): the same feed frames the
loop drew itself (annotations, undistortion, JPEG), published by its own thread, one at a time."""
from __future__ import annotations

import threading

import cv2
import numpy as np

from services.sim.render import RenderOptions, Renderer
from services.sim.scenes import random_truth
from services.vision.annotate import annotate, jpeg
from services.vision.feed import FeedThread
from services.vision.pipeline import Vision, VisionConfig
from services.vision.sources import shrink
from venus import bus
from venus.pitch import load_pitch

from tests.conftest import wait_for


class Recording:
    def __init__(self) -> None:
        self.frames = []

    def put(self, msg) -> None:
        self.frames.append(msg)


def test_the_feed_thread_draws_what_the_frame_loop_drew_and_one_frame_at_a_time():
    pitch = load_pitch(0)
    image = Renderer(pitch, options=RenderOptions()).render(random_truth(np.random.default_rng(4)),
                                                             np.random.default_rng(1)).image
    vision = Vision(VisionConfig.from_pitch(pitch))
    small = shrink(image, 2)
    vision.process(small, 33_000_000, 2)
    # what the service's loop made inline before: annotated at full size, cv2.undistort, JPEG 80
    old = annotate(image, vision.last, "yellow-green", 2)
    old = jpeg(cv2.undistort(old, pitch.camera.matrix, pitch.camera.distortion))

    pub, counters = Recording(), bus.Counters()
    feed = FeedThread(pub, "cam0", "yellow-green", counters)
    gate = threading.Event()
    try:
        assert feed.offer(lambda: (gate.wait(5), image)[1], vision.last, 2, small, pitch.camera, 33_000_000, 1)
        # the next is due while this one is in the making: not drawn, counted
        assert not feed.offer(lambda: image, vision.last, 2, small, pitch.camera, 66_000_000, 2)
        assert counters.get("feed.skipped") == 1
        gate.set()
        wait_for(lambda: len(pub.frames) == 1)
        f = pub.frames[0]
        assert (f.seq, f.stamp_ns, f.width_px, f.height_px) == (1, 33_000_000, 640, 480)
        assert f.data == old  # the same bytes
        wait_for(lambda: feed.offer(lambda: image, vision.last, 2, small, None, 99_000_000, 3))
        wait_for(lambda: len(pub.frames) == 2)
        assert pub.frames[1].data == jpeg(annotate(image, vision.last, "yellow-green", 2))  # not undistorted
    finally:
        gate.set()
        feed.close()

"""What vision keeps off a frame's latency gives the same world states (#13 item 3): the work
for later frames only (how well-seen robots' spots looked) is left to `Vision.settle`, which
the service calls once the world is published and `process` otherwise does first; and the
blurred HSV planes are made in buffers kept from frame to frame."""
from __future__ import annotations

import copy

import cv2
import msgspec
import numpy as np

from services.sim.render import RenderOptions, Renderer
from services.sim.scenes import Role, play_sequence
from services.vision.pipeline import Vision, VisionConfig
from services.vision.spots import SpotFinder
from venus.pitch import load_pitch


def _frames(seconds: float = 2.0):
    pitch = load_pitch(0)
    renderer = Renderer(pitch, options=RenderOptions(seed=7))
    rng = np.random.default_rng(3)
    truths = play_sequence(3, seconds, {"yellow-green": Role("chase"), "blue-pink": Role("chase")}, pitch=pitch)
    out = []
    for t in truths:
        jpeg = cv2.imencode(".jpg", renderer.render(t, rng).image, [cv2.IMWRITE_JPEG_QUALITY, 80])[1]
        out.append((int(t.sim_time_s * 1e9) + 1, cv2.imdecode(jpeg, cv2.IMREAD_REDUCED_COLOR_2)))
    return pitch, out


def _encoded(world) -> bytes:
    world.latency_ns = 0
    return msgspec.msgpack.encode(world)


def test_settling_after_publishing_changes_no_world_state_and_defers_the_looks():
    pitch, frames = _frames()
    service, plain = Vision(VisionConfig.from_pitch(pitch)), Vision(VisionConfig.from_pitch(pitch))
    deferred = 0
    for stamp, frame in frames:
        a = service.process(frame, stamp, 2)
        looks = copy.deepcopy({k: t.looks for k, t in service.tracks.items()})
        service.settle()  # as the service does, once the world is out
        deferred += looks != {k: t.looks for k, t in service.tracks.items()}
        b = plain.process(frame, stamp, 2)  # settled by the next process
        assert _encoded(a) == _encoded(b)
    assert all(r.visible for r in a.robots)
    assert deferred >= len(frames) // 4, deferred  # the looks were sampled after the world, not in it


def test_the_planes_kept_from_frame_to_frame_find_what_fresh_ones_do():
    pitch, frames = _frames(1.0)
    th = VisionConfig.from_pitch(pitch).thresholds
    kept = SpotFinder(th)
    first = None
    for _, frame in frames:
        got, fresh = kept.find(frame), SpotFinder(th).find(frame)
        first = first or (got, frame)
        for name in ("colour", "x", "y", "area"):
            assert np.array_equal(getattr(got, name), getattr(fresh, name))
    again = SpotFinder(th).find(first[1])  # what the first frame found is not overwritten by later ones
    assert all(np.array_equal(getattr(first[0], n), getattr(again, n)) for n in ("colour", "x", "y", "area"))

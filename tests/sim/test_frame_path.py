"""The simulator's frame path (#13 item 2): a frame goes out as soon as it is made, made off the
physics loop, and the renderer draws in one projection call what it drew with seventy."""
from __future__ import annotations

import hashlib
import subprocess
import threading
import time

import numpy as np

from schemas import keys
from schemas.messages import CameraFrame, GroundTruth
from services.sim.render import Renderer, RenderOptions
from services.sim.scenes import random_truth
from services.sim.service import CameraThread
from venus import bus
from venus.pitch import load_pitch

from tests.conftest import wait_for

# SHA-256 over 12 seeded frames (image bytes and spots) as the renderer drew them with one
# projection call per point (before the batching); a change meant to change the frames updates
# them on purpose (python -c "from tests.sim.test_frame_path import digest; ..."). "default"
# changed with issue #18's smear (the distance moved over the exposure, not a second ahead): the
# same digest as that smear drawn with one projection call per point.
DIGESTS = {
    "default": "38052863d3c718bd9cf9f8c30dc60ffd7ed3a03e2527191c148b2234196fef3d",
    "no_noise_no_blur": "7c8b162baa707be5d9bcfcc0ef426d641e8e8a9f5f0c6375770130345f3eb65a",
}


def digest(options: RenderOptions) -> str:
    ren = Renderer(load_pitch(0), options=options)
    rng = np.random.default_rng(2024)
    h = hashlib.sha256()
    for i in range(12):
        t = random_truth(rng)
        for r in t.robots:  # moving and spinning: motion blur on every robot
            r.vx, r.vy, r.omega = (float(v) for v in rng.normal(0, [0.8, 0.8, 3.0]))
        t.ball.vx, t.ball.vy = (float(v) for v in rng.normal(0, 2.0, 2))
        f = ren.render(t, np.random.default_rng(i))
        h.update(f.image.tobytes())
        h.update(repr(f.spots).encode())
    return h.hexdigest()


def test_the_renderer_draws_exactly_the_frames_it_drew_before_its_projections_were_batched():
    assert digest(RenderOptions()) == DIGESTS["default"]
    assert digest(RenderOptions(noise_sigma=0.0, blur=False)) == DIGESTS["no_noise_no_blur"]


class Recording:
    """Stands in for the frame's Publisher (no bus in this unit test): keeps what is put."""

    def __init__(self) -> None:
        self.frames: list[CameraFrame] = []

    def put(self, msg: CameraFrame) -> None:
        self.frames.append(msg)


def test_the_camera_thread_publishes_each_frame_when_made_and_drops_one_due_while_busy():
    gate = threading.Event()
    started = threading.Event()

    def shoot(truth):
        started.set()
        gate.wait(5)
        return b"jpeg-bytes"

    pub, counters = Recording(), bus.Counters()
    cam = CameraThread(shoot, pub, "cam0", (640, 480), counters)
    cam.start()
    try:
        assert cam.offer(GroundTruth(stamp_ns=1000, sim_time_s=0.0))
        assert started.wait(5)
        # the next frame falls due while this one is still being made: dropped, not queued
        assert not cam.offer(GroundTruth(stamp_ns=2000, sim_time_s=1 / 30))
        assert counters.get("sim.frames_dropped") == 1
        gate.set()
        wait_for(lambda: len(pub.frames) == 1)
        f = pub.frames[0]
        assert (f.stamp_ns, f.seq, f.hops.capture_ns, f.data) == (1000, 0, 1000, b"jpeg-bytes")
        assert f.hops.frame_published_ns >= time.time_ns() - 5e9  # the wall clock at publication
        wait_for(lambda: cam.offer(GroundTruth(stamp_ns=3000, sim_time_s=2 / 30)))
        wait_for(lambda: len(pub.frames) == 2)
        assert (pub.frames[1].seq, pub.frames[1].stamp_ns) == (1, 3000)
    finally:
        gate.set()
        cam.stop()


def test_frames_go_out_with_their_capture_and_publication_stamps_beside_their_truth(router, procs, tmp_path):
    procs.python("-m", "services.sim", "--firmware", "none", "--link-dir", str(tmp_path), *router.argv(),
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    frames: list[tuple[int, CameraFrame]] = []
    truths: set[int] = set()
    with bus.Node("simtest", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.TRUTH, lambda m, k: truths.add(m.stamp_ns))
        node.subscribe(keys.CAMERA_FRAME, lambda m, k: frames.append((time.time_ns(), m)), camera="cam0")
        wait_for(lambda: len(frames) >= 30, timeout_s=20)
    seqs = [f.seq for _, f in frames]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    for got, f in frames:
        h = f.hops
        assert h.capture_ns == f.stamp_ns and f.stamp_ns in truths  # the truth of the same instant
        assert f.stamp_ns < h.frame_published_ns <= got


def _busy_truths(seed: int, count: int) -> list[GroundTruth]:
    """Scenes that reach every case of the rectangles a frame redraws: robots and the ball all
    over the frame and past its borders (cut by them, or outside it), robots overlapping each
    other and the ball, a lifted robot, fast and spinning ones (blur), a ball too fast to smear
    in full, one at rest."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        t = random_truth(rng, half=(2.2, 1.8), robot_gap_m=0.05 if i % 3 == 0 else 0.3, ball_gap_m=0.0)
        for r in t.robots:
            r.vx, r.vy, r.omega = (float(v) for v in rng.normal(0, [1.5, 1.5, 6.0]))
        t.robots[i % 4].ghost = i % 5 == 0
        t.ball.vx, t.ball.vy = (float(v) for v in rng.normal(0, 4.0 if i % 2 else 0.0, 2))
        out.append(t)
    return out


def test_a_frame_redrawn_only_where_its_shapes_reach_is_the_frame_drawn_all_over(monkeypatch):
    """The renderer lays the noise over the background in one pass (for the simulator, before
    the capture) and redraws only round the shapes and their blur; the same frames, to the bit,
    as redrawing every pixel (the rectangles widened to the whole frame), fresh or into the
    renderer's own buffer with each frame prepared ahead as the camera thread does."""
    from services.sim import render as render_module

    pitch = load_pitch(0)
    truths = _busy_truths(5, 40)
    for options in (RenderOptions(), RenderOptions(noise_sigma=0.0)):
        live = Renderer(pitch, options=options)
        rng = np.random.default_rng(11)
        got = []
        for i, t in enumerate(truths):
            if i % 2:
                live.prepare(rng)  # (and every other frame made ready by render itself)
            f = live.render(t, rng, reuse=True)
            got.append((f.image.copy(), f.spots))
        fresh = [Renderer(pitch, options=options).render(t, np.random.default_rng(i)).image for i, t in enumerate(truths[:4])]
        with monkeypatch.context() as m:
            whole = Renderer(pitch, options=options)
            m.setattr(render_module, "_dirty", lambda lo, hi, rects, w, h: [(0, 0, w, h)])
            rng = np.random.default_rng(11)
            for (image, spots), t in zip(got, truths):
                f = whole.render(t, rng)
                assert spots == f.spots
                assert np.array_equal(image, f.image)
            for i, t in enumerate(truths[:4]):
                assert np.array_equal(fresh[i], whole.render(t, np.random.default_rng(i)).image)


def test_a_blur_kernel_counted_in_plain_python_is_numpys_to_the_bit():
    """The motion blur's kernel is counted in plain Python (cheaper between frames); the same
    float32 kernel as numpy's linspace, rint and bincount made it, for every kind of smear."""
    import math

    from services.sim.render import MAX_SMEAR_PX, _blur_plan

    def numpy_kernel(dx: float, dy: float) -> np.ndarray:
        length = math.hypot(dx, dy)
        if length > MAX_SMEAR_PX:
            dx, dy, length = dx * MAX_SMEAR_PX / length, dy * MAX_SMEAR_PX / length, float(MAX_SMEAR_PX)
        n = int(math.ceil(length / 2))
        size = 2 * n + 1
        t = np.linspace(-0.5, 0.5, 2 * int(math.ceil(length)) + 1)
        cells = np.rint(n + t * dy).astype(np.intp) * size + np.rint(n + t * dx).astype(np.intp)
        k = np.bincount(cells, minlength=size * size).astype(np.float32).reshape(size, size)
        return k / k.sum()

    rng = np.random.default_rng(4)
    tried = 0
    for i in range(3000):
        dx, dy = (float(v) for v in rng.normal(0, (40.0, 3.0)[i % 2], 2))
        if i % 5 == 0:  # whole and half pixels: the rounding's ties
            dx, dy = float(round(dx)), round(dy * 2) / 2
        job = _blur_plan((480, 640, 3), (320.0, 240.0), (dx, dy), 8.0)
        if job is not None:
            tried += 1
            assert job[1].dtype == np.float32 and np.array_equal(job[1], numpy_kernel(dx, dy)), (dx, dy)
    assert tried > 2000

"""Automatic colour calibration: from no thresholds at all, on rendered frames whose hue,
saturation and brightness are shifted, on the two real frames, and kept adapted while the
saturation drifts."""
from __future__ import annotations

import json
import math
import shutil

import cv2
import numpy as np
import pytest

from schemas.messages import Ball, GroundTruth, Robot
from services.sim.render import RenderOptions, Renderer
from services.vision import autocal
from services.vision.pipeline import Vision, VisionConfig
from services.vision.spots import SpotFinder
from tests.conftest import DATA
from tests.vision.test_pipeline import REAL, random_truth
from venus.pitch import load_pitch


def shifted(img: np.ndarray, dh: float = 0.0, s_k: float = 1.0, v_k: float = 1.0) -> np.ndarray:
    """The frame with its hue turned by dh (OpenCV units), saturation and value scaled."""
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV).astype(np.float32)
    hsv[..., 0] = (hsv[..., 0] + dh) % 180.0
    hsv[..., 1] = np.clip(hsv[..., 1] * s_k, 0, 255)
    hsv[..., 2] = np.clip(hsv[..., 2] * v_k, 0, 255)
    return cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2BGR)


def errors(world, truth) -> tuple[int, bool]:
    """Robots found within 2 cm of the truth, and whether the ball is."""
    found = {(r.team, r.marker): r for r in world.robots}
    ok = 0
    for g in truth.robots:
        r = found[(g.team, g.marker)]
        ok += r.visible and math.hypot(r.x - g.x, r.y - g.y) < 0.02
    ball = world.ball.visible and math.hypot(world.ball.x - truth.ball.x, world.ball.y - truth.ball.y) < 0.02
    return ok, ball


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.fixture(scope="module")
def renderer(pitch):
    return Renderer(pitch, options=RenderOptions(noise_sigma=5.0))


VARIANTS = [(0, 1.0, 1.0), (18, 1.0, 1.0), (-15, 1.0, 1.0), (0, 0.5, 1.0), (0, 1.0, 0.6), (0, 1.0, 1.3),
            (10, 0.7, 0.8), (-8, 0.6, 1.2)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rendered_frames_with_shifted_colours_from_no_thresholds(pitch, renderer, seed):
    rng = np.random.default_rng(100 + seed)
    truth = random_truth(rng)
    img = renderer.render(truth, rng).image
    for dh, s_k, v_k in VARIANTS:
        frame = shifted(img, dh, s_k, v_k)
        th = autocal.calibrate(frame, pitch)
        assert set(th) == {"red", "yellow", "blue", "green", "pink"}, (dh, s_k, v_k)
        world = Vision(VisionConfig.from_pitch(pitch, thresholds=th)).process(frame, 1)
        assert errors(world, truth) == (4, True), (seed, dh, s_k, v_k)


def test_hue_shift_is_found_and_colours_named_through_it(pitch, renderer):
    rng = np.random.default_rng(7)
    truth = random_truth(rng)
    img = renderer.render(truth, rng).image
    for dh in (-20, 0, 20):
        found = autocal.find_classes(shifted(img, dh), pitch)
        assert found.hue_shift == pytest.approx(dh, abs=6)
        assert len(found.plates) == 4 and all(p["centre"] is not None for p in found.plates)
        assert len(found.classes["red"]) == 1
        ball_px = next(s for s in renderer.render(truth, np.random.default_rng(0)).spots if s.role == "ball")
        assert math.hypot(found.ball.x - ball_px.px, found.ball.y - ball_px.py) < 3


@pytest.mark.parametrize("shift", [(0, 1.0, 1.0), (10, 1.0, 1.0), (-10, 1.0, 1.0), (0, 0.6, 1.0), (0, 1.0, 0.7),
                                   (0, 1.0, 1.2), (8, 0.7, 0.8)])
@pytest.mark.parametrize("n", [0, 1])
def test_real_frames_from_no_thresholds(n, shift):
    img = shifted(cv2.imread(str(DATA / f"pitch{n}.png")), *shift)
    pitch = load_pitch(n, DATA)
    th = autocal.calibrate(img, pitch)
    world = Vision(VisionConfig.from_pitch(pitch, thresholds=th)).process(img, 1)
    robots, ball = REAL[n]
    found = {(r.team, r.marker): r for r in world.robots if r.visible}
    assert set(found) == set(robots)
    for ident, (x, y) in robots.items():
        assert math.hypot(found[ident].px - x, found[ident].py - y) < 5, ident
    assert world.ball.visible and math.hypot(world.ball.px - ball[0], world.ball.py - ball[1]) < 4


def test_lines_and_walls_give_no_plates_and_an_empty_pitch_no_thresholds(pitch, renderer):
    rng = np.random.default_rng(3)
    empty = renderer.render(GroundTruth(ball=Ball(x=5.0, y=5.0), robots=[]), rng).image
    found = autocal.find_classes(empty, pitch)
    assert found.plates == []
    assert autocal.calibrate(empty, pitch) == {}


def drifting(renderer, truth, i: int, n: int, s_end: float, v_end: float, rng) -> tuple[np.ndarray, GroundTruth]:
    """Frame i of n: the robots wander a little, saturation and value fall from 1 to their ends."""
    robots = [Robot(team=g.team, marker=g.marker, x=g.x + 0.05 * math.sin(0.1 * i + j),
                    y=g.y + 0.05 * math.cos(0.1 * i + j), heading=g.heading + 0.02 * i)
              for j, g in enumerate(truth.robots)]
    t = GroundTruth(ball=Ball(x=truth.ball.x + 0.03 * math.sin(0.2 * i), y=truth.ball.y), robots=robots)
    k = i / (n - 1)
    return shifted(renderer.render(t, rng).image, 0, 1.0 + (s_end - 1.0) * k, 1.0 + (v_end - 1.0) * k), t


@pytest.mark.parametrize("seed, s_end, v_end", [(5, 0.4, 1.0), (6, 0.35, 1.0), (7, 1.0, 0.4), (8, 0.5, 0.6)])
def test_adaptation_keeps_tracking_while_the_light_drifts(pitch, renderer, seed, s_end, v_end):
    n = 60
    lost = {}
    boxes_find = {}
    for adapt in (False, True):
        rng = np.random.default_rng(seed)
        truth = random_truth(rng)
        auto = autocal.AutoCalibration()
        vision = Vision(VisionConfig.from_pitch(pitch, thresholds={}))
        lost[adapt] = []
        for i in range(n):
            frame, t = drifting(renderer, truth, i, n, s_end, v_end, rng)
            if i == 0 or adapt:
                auto.before(vision, frame)
            world = vision.process(frame, (i + 1) * 33_000_000)
            if adapt:
                auto.after(vision, frame)
            ok, ball = errors(world, t)
            lost[adapt].append((4 - ok) + (not ball))
        if adapt:
            assert auto.adapter.updates >= 10
        # the calibration's boxes alone (no tracks, no looser boxes for bright discs) on the last frame
        boxes_find[adapt] = len(SpotFinder(vision.config.thresholds, vision.finder.min_area, contrast=False).find(frame))
    assert sum(lost[True]) == 0, lost[True]
    # without adapting, the boxes lose most spots by the end (the tracks still keep the robots)
    assert boxes_find[True] >= 19 and boxes_find[False] <= 12, boxes_find


def test_adapter_guards_against_a_sudden_jump(pitch, renderer):
    rng = np.random.default_rng(8)
    truth = random_truth(rng)
    img = renderer.render(truth, rng).image
    adapter = autocal.Adapter(every=1)
    vision = Vision(VisionConfig.from_pitch(pitch, thresholds=adapter.calibrate(img, pitch)))
    hues = {k: v.hue for k, v in adapter.stats.items()}
    vision.process(img, 1)
    assert adapter.observe(img, vision.last) is not None  # a refit on the same light moves little
    assert all(abs(float(autocal._hue_diff(adapter.stats[k].hue, h))) < 3 for k, h in hues.items())
    # the light turns 30 hue units at once: the spots found are no evidence for such a jump
    jumped = shifted(img, 30)
    before = {k: (v.hue, v.s_lo, v.v_lo) for k, v in adapter.stats.items()}
    vision.process(jumped, 2)
    adapter.observe(jumped, vision.last)
    for k, (h, s, v) in before.items():
        st = adapter.stats[k]
        assert abs(float(autocal._hue_diff(st.hue, h))) <= adapter.max_step
    # nothing identified: no update at all
    vision.process(np.zeros_like(img), 3)
    assert adapter.observe(np.zeros_like(img), vision.last) is None


def test_thresholds_become_statistics_and_back():
    th = {"red": [((0, 150, 60), (8, 255, 255)), ((174, 150, 60), (180, 255, 255))],
          "blue": [((88, 150, 180), (125, 255, 255))]}
    assert autocal.to_thresholds(autocal.stats_from_thresholds(th)) == th


def test_batch_auto_from_no_thresholds_on_the_real_frames(tmp_path, procs):
    for n in (0, 1):
        folder = tmp_path / f"p{n}"
        folder.mkdir()
        shutil.copy(DATA / f"pitch{n}.png", folder / "a.png")
        shutil.copy(DATA / f"pitch{n}.png", folder / "b.png")
        out = tmp_path / f"w{n}.jsonl"
        p = procs.python("-m", "services.vision", "--batch", str(folder), "--out", str(out), "--pitch", str(n),
                         "--calibration", str(DATA), "--auto", "--no-thresholds")
        assert p.wait(60) == 0, p.stderr.read().decode()
        robots, ball = REAL[n]
        for line in out.read_text().splitlines():
            w = json.loads(line)
            found = {(r["team"], r["marker"]): r for r in w["robots"] if r["visible"]}
            assert set(found) == set(robots)
            assert w["ball"]["visible"] and math.hypot(w["ball"]["px"] - ball[0], w["ball"]["py"] - ball[1]) < 4


def test_searches_run_in_a_child_process_and_apply_between_frames():
    """The service's split: wanted() once a frame, the search in SearchWorker's child process
    while frames go on being processed, apply() between frames; stale results are dropped, and
    a child that dies is replaced."""
    import os
    import signal
    import time

    from services.vision.worker import SearchWorker

    img = cv2.imread(str(DATA / "pitch1.png"))
    pitch = load_pitch(1, DATA)
    vision = Vision(VisionConfig.from_pitch(pitch, thresholds={}))
    auto = autocal.AutoCalibration(retry=3)
    worker = SearchWorker()
    try:
        deadline = time.monotonic() + 20
        while not worker.idle and time.monotonic() < deadline:
            time.sleep(0.01)
        assert worker.idle
        assert auto.wanted() and [auto.wanted() for _ in range(4)] == [False, False, False, True]
        assert worker.submit(img, vision.pitch_for(img), auto.generation) and not worker.idle
        assert not worker.submit(img, pitch, auto.generation)  # one search at a time
        frames, done = 0, None
        while done is None and time.monotonic() < deadline:
            vision.process(img)  # the frame loop goes on meanwhile
            frames += 1
            done = worker.poll()
        assert done is not None and done.error == "" and frames >= 2 and done.seconds > 0
        assert not any(r.visible for r in vision.last.world.robots)
        assert autocal.AutoCalibration().apply(vision, done.result, done.generation + 1) is False  # stale
        assert auto.apply(vision, done.result, done.generation)
        assert set(vision.config.thresholds) == {"red", "yellow", "blue", "green", "pink"}
        robots, _ = REAL[1]
        assert {(r.team, r.marker) for r in vision.process(img).robots if r.visible} == set(robots)
        auto.reset()
        assert not auto.apply(vision, done.result, done.generation)  # started before the reset

        worker.RESTART_AFTER_S = 0.0
        os.kill(worker._proc.pid, signal.SIGKILL)
        while (d := worker.poll()) is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert d is not None and d.result is None and "died" in d.error
        while not worker.idle and time.monotonic() < deadline:
            time.sleep(0.01)
        assert worker.idle and worker.restarts == 1
        child = worker._proc
    finally:
        worker.close()
    assert worker._proc is None and child.poll() is not None

"""The service as a process: batch mode to JSON lines, and over real Zenoh with bad frames."""
from __future__ import annotations

import json
import math
import shutil
import time

import cv2
import numpy as np

from schemas import keys
from schemas.messages import CameraFrame, VisionCalibration, VisionControl, WorldState
from tests.conftest import PY, ROOT, DATA
from venus import bus


def test_batch_mode_writes_one_world_per_frame(tmp_path, procs):
    shutil.copy(DATA / "pitch0.png", tmp_path / "a.png")
    shutil.copy(DATA / "pitch1.png", tmp_path / "b.png")
    (tmp_path / "c.png").write_bytes(b"not an image")
    out = tmp_path / "world.jsonl"
    p = procs.python("-m", "services.vision", "--batch", str(tmp_path), "--out", str(out))
    assert p.wait(60) == 0
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert len(lines) == 3 and lines[0]["valid"] and lines[1]["valid"] and not lines[2]["valid"]
    assert lines[0]["ball"]["visible"] and len(lines[0]["robots"]) == 4


def test_service_over_zenoh_survives_bad_frames(router, procs):
    proc = procs.python("-m", "services.vision", "--source", "zenoh", "--feed-hz", "50", *router.argv())
    img = cv2.imread(str(DATA / "pitch0.png"))
    ok, jpg = cv2.imencode(".jpg", img)
    worlds, feeds, cals, beats = [], [], [], []
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.HEARTBEAT, lambda m, k: beats.append(m), service="vision")
        node.subscribe(keys.WORLD, lambda m, k: worlds.append(m))
        node.subscribe(keys.FEED, lambda m, k: feeds.append(m))
        node.subscribe(keys.VISION_CALIBRATION, lambda m, k: cals.append(m))
        pub = node.publisher(keys.CAMERA_FRAME, camera="cam0")
        ctl = node.publisher(keys.VISION_CONTROL)
        deadline = time.monotonic() + 30
        seq = 0
        while time.monotonic() < deadline and len(worlds) < 6:
            seq += 1
            bad = seq % 3 == 0
            data = b"garbage" if bad else jpg.tobytes()
            size = (640, 480) if seq % 5 else (320, 240)  # wrong size claimed: rejected
            pub.put(CameraFrame(stamp_ns=time.time_ns(), seq=seq, width_px=size[0], height_px=size[1],
                                encoding="jpeg", data=data))
            if seq == 4:
                ctl.put(VisionControl(undistort=False))
            time.sleep(0.1)
        assert proc.poll() is None
        assert len(worlds) >= 6, proc.stderr.read1().decode() if proc.poll() is not None else "no worlds"
        # a payload that is no CameraFrame at all: dropped by the bus layer, counted
        raw = node.session.declare_publisher(keys.CAMERA_FRAME.key(router.namespace, camera="cam0"))
        raw.put(b"\xc1 not msgpack")
        n_bad = sum(1 for k in range(1, seq + 1) if k % 3 == 0 or k % 5 == 0)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not (beats and beats[-1].counters.get("camera_frame.dropped", 0) >= 1):
            time.sleep(0.1)
        assert beats, "no heartbeat from vision"
        c = beats[-1].counters
        assert c.get("camera_frame.dropped", 0) >= 1, c
        assert 1 <= c.get("frames.bad", 0) <= n_bad, c  # garbage JPEGs and wrong claimed sizes
        assert c.get("frames.processed", 0) >= len(worlds) - 1, c
        assert c.get("camera_frame.received", 0) >= c["frames.processed"] + c["frames.bad"] - 1, c
        # the same frame again and again: after the first whole search, read in tracking windows
        assert 1 <= c.get("frames.windowed", 0) < c["frames.processed"], c
    assert all(isinstance(w, WorldState) for w in worlds)
    assert worlds[-1].stamp_ns > 0 and worlds[-1].ball.visible
    assert feeds and feeds[0].encoding == "jpeg" and cv2.imdecode(np.frombuffer(feeds[0].data, np.uint8), 1) is not None
    assert cals and isinstance(cals[0], VisionCalibration) and "red" in cals[0].thresholds


def test_service_camera_that_vanishes_and_comes_back(router, procs, tmp_path):
    """A real OpenCV source (a video file as the camera's device) that goes away and returns:
    the service counts the loss in its heartbeat, reopens it and goes on."""
    img = cv2.imread(str(DATA / "pitch0.png"))
    path = tmp_path / "cam.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    for _ in range(40):
        w.write(img)
    w.release()
    away = tmp_path / "unplugged.avi"
    proc = procs.python("-m", "services.vision", "--source", f"camera:{path}", "--feed-hz", "0", *router.argv())
    worlds, beats = [], []
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.WORLD, lambda m, k: worlds.append(time.monotonic()))
        node.subscribe(keys.HEARTBEAT, lambda m, k: beats.append(m), service="vision")

        def wait(cond, timeout_s=20.0):
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline and not cond():
                assert proc.poll() is None, proc.stderr.read().decode()
                time.sleep(0.05)
            return cond()

        assert wait(lambda: len(worlds) >= 5), "no worlds from the camera"
        path.rename(away)  # unplugged (the open capture reads on to its end, then fails)
        assert wait(lambda: beats and beats[-1].counters.get("camera.lost", 0) >= 3)
        assert wait(lambda: worlds and time.monotonic() - worlds[-1] > 1.0)  # no frames now
        lost = beats[-1].counters["camera.lost"]
        processed = beats[-1].counters.get("frames.processed", 0)
        away.rename(path)  # plugged back in
        n = len(worlds)
        assert wait(lambda: len(worlds) >= n + 5), "the camera was not reopened"
        assert wait(lambda: beats[-1].counters.get("frames.processed", 0) > processed)
        assert beats[-1].counters["camera.lost"] >= lost


def without_ball(img: np.ndarray, x: float, y: float) -> np.ndarray:
    """The frame with the ball painted over in the carpet's colour around it."""
    ring = [img[int(y + 12 * math.sin(a)), int(x + 12 * math.cos(a))] for a in np.linspace(0, 2 * math.pi, 24)]
    out = img.copy()
    cv2.circle(out, (int(round(x)), int(round(y))), 9, tuple(int(v) for v in np.median(ring, axis=0)), -1)
    return out


def test_service_auto_calibrates_off_its_frame_loop_over_zenoh(router, procs):
    """--auto --no-thresholds on pitch 1's real frame, first with the ball painted out: the colours
    come from the frame alone, and while the search for the missing red runs again and again
    (every 8 frames) every frame still gives a world in time; then the ball comes into view and
    a later search adds its red."""
    from tests.vision.test_pipeline import REAL

    proc = procs.python("-m", "services.vision", "--source", "zenoh", "--feed-hz", "0", "--pitch", "1",
                        "--calibration", str(DATA), "--auto", "--no-thresholds", "--auto-retry", "8",
                        *router.argv())
    img = cv2.imread(str(DATA / "pitch1.png"))
    robots, ball = REAL[1]
    png = {False: cv2.imencode(".png", without_ball(img, *ball))[1].tobytes(), True: cv2.imencode(".png", img)[1].tobytes()}
    worlds, cals, beats = [], [], []
    sent: dict[int, int] = {}  # capture stamp -> our frame number
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.WORLD, lambda m, k: worlds.append(m))
        node.subscribe(keys.VISION_CALIBRATION, lambda m, k: cals.append(m))
        node.subscribe(keys.HEARTBEAT, lambda m, k: beats.append(m), service="vision")
        pub = node.publisher(keys.CAMERA_FRAME, camera="cam0")
        seq = 0

        def feed(with_ball: bool, until, timeout_s: float = 20.0) -> bool:
            nonlocal seq
            deadline = time.monotonic() + timeout_s
            next_t = time.monotonic()
            while time.monotonic() < deadline and not until():
                assert proc.poll() is None, proc.stderr.read().decode()
                seq += 1
                stamp = time.time_ns()
                sent[stamp] = seq
                pub.put(CameraFrame(stamp_ns=stamp, seq=seq, width_px=640, height_px=480, encoding="png",
                                    data=png[with_ball]))
                next_t += 1 / 30  # 30 frames a second
                time.sleep(max(0.0, next_t - time.monotonic()))
            return until()

        def visible(w) -> set:
            return {(r.team, r.marker) for r in w.robots if r.visible}

        assert feed(False, lambda: worlds and visible(worlds[-1]) == set(robots)), "not calibrated"
        first = seq
        searches = lambda: beats[-1].counters.get("autocal.searches", 0) if beats else 0  # noqa: E731
        done_before = searches()
        assert feed(False, lambda: searches() >= done_before + 5, 15.0), "red was not looked for again"
        last = seq
        time.sleep(0.3)  # the last frames' worlds
        got = sorted(sent[w.stamp_ns] for w in worlds if w.stamp_ns in sent and first < sent[w.stamp_ns] <= last)
        assert len(got) >= 0.9 * (last - first), (len(got), last - first)
        gaps = [b - a - 1 for a, b in zip([first] + got, got + [last])]
        # searching in line, every search (0.1-0.2 s) dropped 3-6 frames in a row: a quarter of them
        assert max(gaps) <= 3, f"frames dropped in a row while autocal searched: {max(gaps)}"
        assert all(visible(w) == set(robots) and not w.ball.visible for w in worlds[-10:])
        auto = [c for c in cals if c.source == "auto"]
        assert auto and set(auto[-1].thresholds) == {"yellow", "blue", "green", "pink"} and auto[-1].auto_calibrate

        assert feed(True, lambda: worlds and worlds[-1].ball.visible), "the ball's red was not added"
        w = worlds[-1]
        assert math.hypot(w.ball.px - ball[0], w.ball.py - ball[1]) < 4 and visible(w) == set(robots)
        assert set(cals[-1].thresholds) == {"red", "yellow", "blue", "green", "pink"} and cals[-1].source == "auto"
        assert beats[-1].counters.get("autocal.errors", 0) == 0


def test_service_applies_a_pitch_geometry_sent_over_zenoh(router, procs):
    """A changed outline in vision_control refits the running service's camera at once: the same
    robot in the same frame is published at the new model's metres; a crossed one is refused."""
    from services.vision import calibration as C
    from venus.pitch import PLATE_HEIGHT_M, load_pitch

    proc = procs.python("-m", "services.vision", "--source", "zenoh", "--feed-hz", "0", *router.argv())
    jpg = cv2.imencode(".jpg", cv2.imread(str(DATA / "pitch0.png")))[1].tobytes()
    pitch = load_pitch(0)
    outline = pitch.geometry_px["pitch"]
    shifted = [(x + 20, y) for x, y in outline]
    expected = C.pitch_with_geometry(pitch, {"pitch": shifted})
    worlds, cals, beats = [], [], []
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.WORLD, lambda m, k: worlds.append(m))
        node.subscribe(keys.VISION_CALIBRATION, lambda m, k: cals.append(m))
        node.subscribe(keys.HEARTBEAT, lambda m, k: beats.append(m), service="vision")
        pub = node.publisher(keys.CAMERA_FRAME, camera="cam0")
        ctl = node.publisher(keys.VISION_CONTROL)
        seq = 0

        def until(cond, timeout_s=15.0):
            nonlocal seq
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline and not cond():
                assert proc.poll() is None, proc.stderr.read().decode()
                seq += 1
                pub.put(CameraFrame(stamp_ns=time.time_ns(), seq=seq, width_px=640, height_px=480, data=jpg))
                time.sleep(0.05)
            return cond()

        def robot(w):  # (with pitch 0's original thresholds, the robot they find and name right)
            return next(r for r in w.robots if (r.team, r.marker) == ("blue", "green"))

        assert until(lambda: worlds and robot(worlds[-1]).visible), "no robot seen"
        before = robot(worlds[-1])
        # the calibration the service published at its start may have gone before we subscribed:
        # an empty vision_control asks for it again
        ctl.put(VisionControl())
        assert until(lambda: cals), "no calibration published"
        assert [tuple(p) for p in cals[-1].geometry_px["pitch"]] == outline

        ctl.put(VisionControl(geometry_px={"pitch": [outline[0], outline[2], outline[1], outline[3]]}))  # crossed
        assert until(lambda: beats and beats[-1].counters.get("control.geometry_refused", 0) >= 1)
        assert [tuple(p) for p in cals[-1].geometry_px["pitch"]] == outline
        assert abs(robot(worlds[-1]).x - before.x) < 0.005

        ctl.put(VisionControl(geometry_px={"pitch": shifted}))
        assert until(lambda: cals and [tuple(p) for p in cals[-1].geometry_px["pitch"]] == shifted)
        assert cals[-1].source == "operator" and cals[-1].geometry_px["leftgoal"] == pitch.geometry_px["leftgoal"]
        want = expected.pixel_to_pitch([[before.px, before.py]], PLATE_HEIGHT_M)[0]
        assert until(lambda: abs(robot(worlds[-1]).x - want[0]) < 0.01 and abs(robot(worlds[-1]).y - want[1]) < 0.01), \
            (robot(worlds[-1]), want)
        after = robot(worlds[-1])
        assert after.visible and before.x - after.x > 0.1  # the same spot, further left of the new outline
        assert abs(after.px - before.px) < 1.0 and abs(after.py - before.py) < 1.0  # the same pixels
        assert until(lambda: beats[-1].counters.get("control.geometry_applied", 0) == 1)
        assert beats[-1].counters.get("control.geometry_refused") == 1

"""Batch mode on recordings (`python -m services.vision --batch`): every line names its frame,
--fps gives the frame times velocities are computed from, files in a folder that are not
frames of its sequence are reported and left out, user mistakes get one line and exit code 2
(never a traceback), and the original team's calibration layout is read."""
from __future__ import annotations

import json
import math
import shutil
import subprocess

import cv2
import numpy as np
import pytest

from schemas.messages import Ball, GroundTruth, Robot
from services.sim.camera_profile import ProfiledCamera
from tests.conftest import DATA, PY, ROOT
from venus.pitch import load_pitch

N = 40
FPS = 30.0
SPEED = 0.6  # m/s, the moving robot


def truth_at(i: int) -> GroundTruth:
    t = i / FPS
    return GroundTruth(sim_time_s=t, ball=Ball(x=0.6, y=-0.5), robots=[
        Robot(team="yellow", marker="green", x=-0.9 + SPEED * t, y=0.35, heading=0.4, vx=SPEED),
        Robot(team="yellow", marker="pink", x=0.8, y=0.5, heading=2.0),
        Robot(team="blue", marker="green", x=-0.6, y=-0.45, heading=-1.0),
        Robot(team="blue", marker="pink", x=0.2, y=-0.2, heading=3.0)])


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A folder of recording-like JPEG frames f1.jpg .. f40.jpg (natural order: f2 before f10),
    with things in it that are not frames of that sequence."""
    folder = tmp_path_factory.mktemp("rec")
    cam = ProfiledCamera(load_pitch(0), "recording", seed=4)
    for i in range(N):
        (folder / f"f{i + 1}.jpg").write_bytes(cam.shoot(truth_at(i), i / FPS).jpeg)
    (folder / "notes.txt").write_text("lab session 3\n")
    cv2.imwrite(str(folder / "thumb.png"), np.zeros((48, 64, 3), np.uint8))
    cv2.imwrite(str(folder / f"f{N + 1}.jpg"), np.zeros((240, 320, 3), np.uint8))  # the sequence's name, not its size
    (folder / "clips").mkdir()
    return folder


def batch(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "services.vision", "--batch", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def test_every_line_names_its_frame_and_velocities_come_from_fps(recording, tmp_path):
    out = tmp_path / "w.jsonl"
    p = batch(str(recording), "--fps", str(FPS), "--auto", "--no-thresholds", "--out", str(out))
    assert p.returncode == 0, p.stderr
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert [x["frame"] for x in lines] == [f"f{i + 1}.jpg" for i in range(N + 1)]
    assert all(x["valid"] for x in lines[:N])
    assert not lines[N]["valid"] and "different size" in lines[N]["error"]
    assert [x["stamp_ns"] for x in lines[:N]] == [int(round(i * 1e9 / FPS)) for i in range(N)]
    for i, x in enumerate(lines[:N]):
        g = truth_at(i)
        mine = {(r["team"], r["marker"]): r for r in x["robots"]}
        for r in g.robots:
            m = mine[(r.team, r.marker)]
            assert math.hypot(m["x"] - r.x, m["y"] - r.y) < 0.02, (i, r.robot_id)
    moving = [mine["vx"] for x in lines[N // 2:N] for mine in x["robots"] if mine["marker"] == "green"
              and mine["team"] == "yellow"]
    assert np.median(moving) == pytest.approx(SPEED, abs=0.08)  # per second of the frames' own times
    err = p.stderr
    assert "notes.txt (not an image)" in err and "thumb.png (not named like the sequence (f#.jpg))" in err
    assert "clips (a folder)" in err and f"{N} frames processed" in err and "1 not" in err
    assert "Traceback" not in err


def test_without_fps_a_folder_is_taken_at_30_and_says_so(recording, tmp_path):
    out = tmp_path / "w.jsonl"
    p = batch(str(recording), "--out", str(out), "--decode-scale", "1")
    assert p.returncode == 0, p.stderr
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert lines[1]["stamp_ns"] == int(round(1e9 / 30)) and "give --fps" in p.stderr


def test_a_video_names_frames_by_index(recording, tmp_path):
    path = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25, (640, 480))
    for i in range(10):
        w.write(cv2.imread(str(recording / f"f{i + 1}.jpg")))
    w.release()
    out = tmp_path / "w.jsonl"
    p = batch(str(path), "--out", str(out))
    assert p.returncode == 0, p.stderr
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert [x["frame"] for x in lines] == list(range(10))
    gaps = np.diff([x["stamp_ns"] for x in lines])
    assert np.allclose(gaps, 1e9 / 25, rtol=0.01)  # the file's own clock (25 fps)


def _calibration_copy(dst, names: dict[str, str]):
    dst.mkdir(parents=True)
    for src, to in names.items():
        shutil.copy(DATA / src, dst / to)


ORIGINAL_LAYOUT = {"color0.txt": "color0.txt", "pitch0.txt": "pitch0.txt", "room0.txt": "room0.txt",
                   "camera_matrix0.txt": "mtx0.txt", "distortion0.txt": "dist0.txt"}


def test_the_original_teams_layout_is_imported(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    for k in range(2):
        shutil.copy(DATA / "pitch0.png", frames / f"{k:03d}.png")
    repo = tmp_path / "venus2"  # their repository: the files in vision/, intrinsics as mtxN / distN
    _calibration_copy(repo / "vision", ORIGINAL_LAYOUT)
    (repo / "vision" / "newmtx0.txt").write_text((DATA / "camera_matrix0.txt").read_text())
    ours, theirs = tmp_path / "ours.jsonl", tmp_path / "theirs.jsonl"
    a = batch(str(frames), "--calibration", str(DATA), "--out", str(ours))
    b = batch(str(frames), "--calibration", str(repo), "--out", str(theirs))
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    strip = [{k: v for k, v in json.loads(x).items() if k not in ("latency_ns", "stamp_ns")}
             for x in ours.read_text().splitlines()]
    assert strip == [{k: v for k, v in json.loads(x).items() if k not in ("latency_ns", "stamp_ns")}
                     for x in theirs.read_text().splitlines()]
    assert any(r["visible"] for r in strip[0]["robots"])


def test_user_mistakes_get_one_line_and_exit_code_2(recording, tmp_path):
    broken = tmp_path / "broken"
    _calibration_copy(broken, {k: k for k in ORIGINAL_LAYOUT if k != "distortion0.txt"})
    garbled = tmp_path / "garbled"
    _calibration_copy(garbled, {k: k for k in ORIGINAL_LAYOUT})
    (garbled / "color0.txt").write_text("{'red': [((0, 1, 2), ")
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = {
        "missing folder": ([str(tmp_path / "nope")], "no such file or folder: "),
        "unknown pitch": ([str(recording), "--pitch", "5"], "no calibration for pitch 5 in "),
        "no calibration folder": ([str(recording), "--calibration", str(tmp_path / "none")], "no such calibration folder"),
        "incomplete calibration": ([str(recording), "--calibration", str(broken)], "incomplete: no distortion0.txt"),
        "unreadable calibration": ([str(recording), "--calibration", str(garbled)], "cannot read pitch 0's calibration"),
        "no frames": ([str(empty)], "no frames in "),
    }
    procs = {name: subprocess.Popen([PY, "-m", "services.vision", "--batch", *args], cwd=ROOT, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True) for name, (args, _) in cases.items()}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=60)
        lines = err.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith("vision: "), (name, err)
        assert cases[name][1] in lines[0] and "Traceback" not in err and out == "", (name, err)
        if name == "unknown pitch":
            assert "(it has pitches 0, 1)" in lines[0]  # the bundled calibrations

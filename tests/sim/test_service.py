"""`python -m services.sim` over a real router: frames, truth, referee and pty paths published;
a gateway-like client drives a robot through its published pty; sim/control lifts a robot out
of the frame."""
from __future__ import annotations

import math
import subprocess
import sys
import time

import cv2
import msgpack
import numpy as np
import pytest
import serial

from schemas import keys
from schemas.messages import SimControl
from services.sim.field import Field
from services.sim.motors import spec_powers
from venus import bus
from venus.pitch import PLATE_HEIGHT_M, load_pitch

from tests.conftest import ROOT, wait_for


def test_help():
    out = subprocess.run([sys.executable, "-m", "services.sim", "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 0 and "--fast-firmware" in out.stdout and "--speed" in out.stdout


def test_the_sim_keeps_a_small_shared_memory_pool_for_its_frames():
    """Zenoh's default 16 MiB pool would all end up resident in the sim; its own is sized to
    16 frames in flight."""
    import json

    from services.sim.__main__ import SHM_POOL_KEY, parse_args, session_options

    for size, mib in (("640x480", 2), ("1280x720", 5)):
        conf = session_options(parse_args(["--size", size, "--connect", "tcp/127.0.0.1:1"])).zenoh_config()
        assert json.loads(conf.get_json(SHM_POOL_KEY)) == mib << 20
        assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/127.0.0.1:1"]


def test_speed_needs_the_host_build():
    out = subprocess.run([sys.executable, "-m", "services.sim", "--speed", "4"], cwd=ROOT, capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 2 and "--fast-firmware" in out.stderr


def test_the_sim_service_end_to_end(router, procs, tmp_path):
    procs.python("-m", "services.sim", "--fast-firmware", "--link-dir", str(tmp_path), "--start",
                 *router.argv(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rid = "yellow-green"
    pitch = load_pitch(0)
    with bus.Node("simtest", router.options(), heartbeat=False, handle_signals=False) as node:
        board = node.latest(keys.SIM_BOARD, robot=rid)
        truth = node.latest(keys.TRUTH)
        frames = node.latest(keys.CAMERA_FRAME, camera="cam0")
        referee = node.latest(keys.REFEREE)
        control = node.publisher(keys.SIM_CONTROL)

        info = wait_for(lambda: (m := board.poll()) is not None and m.valid and m)
        assert info.port == str(tmp_path / rid) and info.firmware == "host" and info.alive
        f = wait_for(frames.poll)
        img = cv2.imdecode(np.frombuffer(f.data, np.uint8), cv2.IMREAD_COLOR)
        assert img.shape == (480, 640, 3) and f.encoding == "jpeg"
        ref = wait_for(referee.poll)
        assert ref.phase in ("kickoff", "play")
        # what a teammate needs to play: who attacks which goal, the pitch in metres
        field = Field.from_pitch(pitch)
        assert (ref.yellow_attacks, ref.blue_attacks) == ("right", "left")  # yellow defends the left goal
        assert ref.pitch.length_m == pytest.approx(field.length) and ref.pitch.width_m == pytest.approx(field.width)
        assert ref.pitch.goal_width_m == pytest.approx(field.goal_width) and field.goal_width > 0.3

        # issue #11: a one-byte `{}` on sim/control reset the match; now refused with a reason
        heartbeat = node.latest(keys.HEARTBEAT, service="sim")
        raw = node.session.declare_publisher(keys.SIM_CONTROL.key(node.namespace))
        before = wait_for(referee.poll).match_time_s
        for payload in ({}, {"stamp_ns": time.time_ns()}, {"stamp_ns": time.time_ns(), "robot": rid, "x": 0.0}):
            raw.put(msgpack.packb(payload))
        wait_for(lambda: (h := heartbeat.poll()) and h.counters.get("sim_control.dropped.missing_field") == 3)
        later = referee.wait(1.0)
        assert later.phase in ("kickoff", "play") and later.match_time_s > before
        raw.undeclare()

        def me(t):
            return next(r for r in t.robots if r.robot_id == rid)

        # drive the robot through the published port, as its gateway would
        with serial.Serial(info.port, 115200, timeout=0.05) as port:
            wait_for(lambda: (m := board.poll()) is not None and m.client_open)
            time.sleep(0.3)
            port.write(b"H\r")
            assert wait_for(lambda: port.read(1)) == b"D"
            start = me(wait_for(truth.poll))
            powers = spec_powers(0.0)  # straight ahead
            params = [v for m, p in enumerate(powers) for v in (m, p)]
            port.write(f"V 1 {sum(abs(v) for v in params)} {' '.join(map(str, params))}\r".encode())
            assert wait_for(lambda: port.read(1)) == b"D"
            time.sleep(0.35)
            now = me(truth.wait(1.0))
            moved = math.atan2(now.y - start.y, now.x - start.x)
            assert math.hypot(now.x - start.x, now.y - start.y) > 0.1
            assert abs((moved - start.heading + math.pi) % (2 * math.pi) - math.pi) < math.radians(8)

        # lift it: gone from the truth and from the frame
        node_truth = me(wait_for(truth.poll))
        u, v = pitch.pitch_to_pixel([[node_truth.x, node_truth.y]], PLATE_HEIGHT_M)[0]
        control.put(SimControl(action="lift", robot=rid))
        lifted = me(wait_for(lambda: (t := truth.poll()) is not None and me(t).ghost and t))
        assert not lifted.visible
        time.sleep(0.15)
        f = frames.wait(1.0) or frames.poll()
        img = cv2.imdecode(np.frombuffer(f.data, np.uint8), cv2.IMREAD_COLOR)
        hsv = cv2.cvtColor(img[int(v) - 15:int(v) + 16, int(u) - 15:int(u) + 16], cv2.COLOR_BGR2HSV)
        saturated = (hsv[..., 1] > 120) & (hsv[..., 2] > 100)
        assert saturated.sum() < 5  # no spots left where the plate was
        control.put(SimControl(action="put_back", robot=rid))
        wait_for(lambda: (t := truth.poll()) is not None and not me(t).ghost)


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_the_camera_follows_simulated_time(router, procs, tmp_path, speed):
    """A frame (and its truth) every 1/fps simulated seconds: at --speed 4, four times as many
    frames a wall second, each 1/30 s of simulated time after the last."""
    procs.python("-m", "services.sim", "--firmware", "none", "--speed", f"{speed:g}", "--fps", "30",
                 "--link-dir", str(tmp_path), *router.argv(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    got: list[tuple[float, float]] = []
    frames: list[int] = []
    with bus.Node("simtest", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.TRUTH, lambda m, k: got.append((time.monotonic(), m.sim_time_s)))
        node.subscribe(keys.CAMERA_FRAME, lambda m, k: frames.append(m.seq), camera="cam0")
        wait_for(lambda: len(got) > 5, timeout_s=15)
        time.sleep(0.3)
        n0, f0, t0 = len(got), len(frames), time.monotonic()
        time.sleep(1.5)
        window = got[n0:]
        wall = time.monotonic() - t0
        nframes = len(frames) - f0
    sim_gaps = np.diff([s for _, s in window])
    assert np.median(sim_gaps) == pytest.approx(1 / 30, rel=0.1)  # spaced by simulated time
    assert np.percentile(sim_gaps, 90) < 1.6 / 30
    rate = len(window) / wall
    assert 0.75 * 30 * speed < rate < 1.15 * 30 * speed, rate  # fps * speed a wall second
    assert 0.75 * 30 * speed < nframes / wall < 1.15 * 30 * speed
    sim_rate = (window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])
    assert sim_rate == pytest.approx(speed, rel=0.1)

"""Simulator benchmark: simulated seconds per wall second headless, the cost of a 640x480 frame,
and four simavr boards against the wall clock.

    .venv/bin/python bench/sim.py [--quick]

Targets (issue 5): headless >= 50x real time; a 640x480 frame <= 8 ms; four simavr boards keep
real time on a 2-core machine; the service (`python -m services.sim`, four simavr boards, 30 Hz
camera, over a router) well under 150 MB resident. Prints median, p99 and peak RSS; the last line
is one JSON object: {"headless_speedup": ..., "render_ms_p50": ..., "simavr4_speedup": ...,
"service_peak_rss_mb": ..., "service_fps": ...}.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.sim.boards import Boards, BoardSpec  # noqa: E402
from services.sim.engine import ROBOT_IDS, SimConfig, Simulation  # noqa: E402
from services.sim.motors import MotorParams, spec_powers  # noqa: E402
from services.sim.render import Renderer  # noqa: E402
from services.sim.runner import Runner  # noqa: E402
from venus.measure import cpu_s, hwm_mb, pct  # noqa: E402
from venus.pitch import load_pitch  # noqa: E402


def rss_mb_self() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def strategy_like(rng: np.random.Generator):
    """A stand-in strategy at 30 Hz: every robot chases the ball with some turning."""
    def control(sim: Simulation) -> None:
        b = sim.world.ball
        for rid in ROBOT_IDS:
            r = sim.robot(rid)
            direction = math.atan2(b.y - r.y, b.x - r.x) - r.heading
            sim.drive(rid, direction, 100, float(rng.uniform(-15, 15)))
        if b.speed < 0.05 and b.held_by is None:
            sim.place_ball(float(rng.uniform(-1, 1)), float(rng.uniform(-0.7, 0.7)),
                           float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)))
    return control


def bench_headless(sim_s: float, chunk_s: float, motors: MotorParams) -> list[float]:
    sim = Simulation(SimConfig(seed=1, motors=motors))
    sim.start_match()
    control = strategy_like(np.random.default_rng(2))
    speedups = []
    for _ in range(int(sim_s / chunk_s)):
        t0 = time.perf_counter()
        sim.run(chunk_s, control, control_hz=30)
        speedups.append(chunk_s / (time.perf_counter() - t0))
    return speedups


def bench_render(frames: int) -> tuple[list[float], list[float]]:
    pitch = load_pitch(0)
    sim = Simulation(SimConfig(seed=3), pitch=pitch)
    sim.start_match()
    renderer = Renderer(pitch, sim.world.field)
    rng = np.random.default_rng(4)
    control = strategy_like(np.random.default_rng(5))
    render_ms, jpeg_ms = [], []
    for _ in range(frames):
        sim.run(1.0 / 30.0, control)
        truth = sim.truth()
        t0 = time.perf_counter()
        frame = renderer.render(truth, rng)
        t1 = time.perf_counter()
        cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, 80])
        t2 = time.perf_counter()
        render_ms.append((t1 - t0) * 1e3)
        jpeg_ms.append((t2 - t1) * 1e3)
    return render_ms, jpeg_ms


def bench_simavr4(wall_s: float) -> dict:
    """Four venus.elf boards in simavr, each with a client on its pty sending move-forever lines
    at 10 Hz (as a gateway does), the physics paced at real time beside them."""
    import serial

    spec = BoardSpec(kind="simavr")
    if not spec.available():
        return {"available": False}
    sim = Simulation(SimConfig(seed=6))
    sim.start_match()
    with tempfile.TemporaryDirectory() as tmp:
        boards = Boards(sim, spec, link_dir=tmp)
        boards.start()
        ports = {}
        try:
            for rid, b in boards.boards.items():
                ports[rid] = serial.Serial(b.link, 115200, timeout=0)
            runner = Runner(sim, boards)
            runner.run_for(0.5)  # boot after the open's reset
            for p in ports.values():
                p.write(b"H\r")
            runner.rebase()
            wall0, sim0 = time.monotonic(), sim.time_s
            cpu0 = {rid: cpu_s(b.pid) for rid, b in boards.boards.items()}
            self_cpu0 = time.process_time()
            seq = 0
            next_cmd = 0.0
            acks = 0
            chunk_ratios = []
            chunk_t, chunk_s = wall0, sim0
            while time.monotonic() - wall0 < wall_s:
                runner.tick()
                now = time.monotonic()
                if now >= next_cmd:
                    next_cmd = now + 0.1
                    seq = (seq + 1) % 10
                    for i, (rid, p) in enumerate(ports.items()):
                        powers = spec_powers((seq + i) * 0.6, 60)
                        params = [v for m, pw in enumerate(powers) for v in (m, pw)]
                        p.write(f"V {seq} {sum(abs(v) for v in params)} {' '.join(map(str, params))}\r".encode())
                for rid, p in ports.items():
                    acks += p.read(64).count(b"D")
                if now - chunk_t >= 1.0:
                    chunk_ratios.append((sim.time_s - chunk_s) / (now - chunk_t))
                    chunk_t, chunk_s = now, sim.time_s
            wall = time.monotonic() - wall0
            sim_ratio = (sim.time_s - sim0) / wall
            board_ratios = []
            for b in boards.boards.values():
                # the slope of the board's clock against the wall over the measured window
                pts = np.array([(w, u / 1e6) for w, u in b.clock_samples if w >= wall0], dtype=float)
                if len(pts) > 10 and pts[-1, 0] - pts[0, 0] > 1.0:
                    board_ratios.append(float(np.polyfit(pts[:, 0] - pts[0, 0], pts[:, 1], 1)[0]))
            rss = {rid: hwm_mb(b.pid) for rid, b in boards.boards.items()}
            cpu = {rid: (cpu_s(b.pid) - cpu0[rid]) / wall for rid, b in boards.boards.items()}
            self_cpu = (time.process_time() - self_cpu0) / wall
            return {"available": True, "sim_ratio": sim_ratio, "board_ratios": board_ratios, "acks": acks,
                    "dropped_s": runner.dropped_s, "chunk_ratios": chunk_ratios, "rss_mb": rss,
                    "cpu": cpu, "self_cpu": self_cpu, "load": os.getloadavg()[0],
                    "bad_lines": sum(b.bad_lines for b in boards.boards.values()),
                    "restarts": sum(b.restarts for b in boards.boards.values())}
        finally:
            for p in ports.values():
                p.close()
            boards.stop()


def bench_service(wall_s: float, fps: float) -> dict:
    """`python -m services.sim` as deployed (four simavr boards, the camera at `fps`) behind a
    router: simulated seconds per wall second from its truth, frames per second received."""
    import signal
    import socket
    import subprocess

    from schemas import keys
    from venus import bus

    if not BoardSpec(kind="simavr").available():
        return {"available": False}
    with socket.socket() as sk:
        sk.bind(("127.0.0.1", 0))
        port = sk.getsockname()[1]
    ep, ns = f"tcp/127.0.0.1:{port}", f"venus/bench{port}"
    root = Path(__file__).resolve().parents[1]
    procs = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            procs.append(subprocess.Popen([sys.executable, "-m", "services.router", "--listen", ep, "--namespace", ns],
                                          cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                with socket.socket() as sk:
                    if sk.connect_ex(("127.0.0.1", port)) == 0:
                        break
                time.sleep(0.05)
            procs.append(subprocess.Popen([sys.executable, "-m", "services.sim", "--fps", f"{fps:g}", "--start",
                                           "--link-dir", tmp, "--connect", ep, "--namespace", ns],
                                          cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            with bus.Node("simbench", bus.SessionOptions(connect=[ep], namespace=ns), heartbeat=False,
                          handle_signals=False) as node:
                truths, frames = [], []
                node.subscribe(keys.TRUTH, lambda m, k: truths.append((time.monotonic(), m.sim_time_s)))
                node.subscribe(keys.CAMERA_FRAME, lambda m, k: frames.append((time.monotonic(), len(m.data))),
                               camera="cam0")
                deadline = time.monotonic() + 15
                while len(truths) < 30 and time.monotonic() < deadline:
                    time.sleep(0.05)
                time.sleep(1.0)  # boards booted, steady state
                t0 = time.monotonic()
                time.sleep(wall_s)
                t1 = time.monotonic()
                win = [(w, st) for w, st in list(truths) if t0 <= w <= t1]
                fr = [w for w, _ in list(frames) if t0 <= w <= t1]
                pid_rss = hwm_mb(procs[1].pid)
            ratio = (win[-1][1] - win[0][1]) / (win[-1][0] - win[0][0]) if len(win) > 2 else float("nan")
            gaps = np.diff(fr) * 1e3 if len(fr) > 2 else np.array([float("nan")])
            return {"available": True, "ratio": ratio, "fps": len(fr) / (t1 - t0), "gap_ms_p50": pct(gaps, 50),
                    "gap_ms_p99": pct(gaps, 99), "rss_mb": pid_rss, "load": os.getloadavg()[0]}
        finally:
            for p in reversed(procs):
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
            for p in reversed(procs):
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args()
    sim_s, frames, wall_s = (60.0, 150, 5.0) if args.quick else (300.0, 600, 12.0)

    real = bench_headless(sim_s, 10.0, MotorParams())
    ideal = bench_headless(sim_s / 2, 10.0, MotorParams.ideal_motors())
    print(f"headless, motor model, strategy at 30 Hz: {sim_s:.0f} sim s, speed-up median {pct(real, 50):.1f}x "
          f"p1 {pct(real, 1):.1f}x (slowest chunk {min(real):.1f}x)")
    print(f"headless, ideal motors:                 speed-up median {pct(ideal, 50):.1f}x p1 {pct(ideal, 1):.1f}x")
    render_ms, jpeg_ms = bench_render(frames)
    print(f"render 640x480 ({frames} frames, 4 robots moving): median {pct(render_ms, 50):.2f} ms "
          f"p99 {pct(render_ms, 99):.2f} ms; JPEG q80 median {pct(jpeg_ms, 50):.2f} ms p99 {pct(jpeg_ms, 99):.2f} ms")
    print(f"peak RSS of this process (headless + render): {rss_mb_self():.0f} MB")
    s4 = bench_simavr4(wall_s)
    simavr4 = None
    if s4["available"]:
        ratios = s4["board_ratios"]
        simavr4 = min([s4["sim_ratio"], *ratios]) if ratios else s4["sim_ratio"]
        cr = s4["chunk_ratios"] or [s4["sim_ratio"]]
        print(f"four simavr boards ({wall_s:.0f} s wall, V lines at 10 Hz each): physics {s4['sim_ratio']:.3f}x "
              f"real time (per-second median {pct(cr, 50):.3f}, p1 {pct(cr, 1):.3f}), boards' clocks "
              f"{', '.join(f'{r:.3f}' for r in ratios)}x, lag dropped {s4['dropped_s'] * 1e3:.0f} ms, "
              f"acks {s4['acks']}, bad lines {s4['bad_lines']}, restarts {s4['restarts']}")
        print("boards' CPU (share of a core): " + ", ".join(f"{k} {v:.2f}" for k, v in s4["cpu"].items())
              + f"; the physics process {s4['self_cpu']:.2f}; load average {s4['load']:.2f} (other work included)")
        print("peak RSS of the boards: " + ", ".join(f"{k} {v:.0f} MB" for k, v in s4["rss_mb"].items()))
    else:
        print("four simavr boards: not built (make -C firmware all)")
    svc = bench_service(wall_s, 30.0)
    if svc["available"]:
        print(f"the service (four simavr boards, camera 30 Hz, Zenoh via a router, {wall_s:.0f} s): "
              f"{svc['ratio']:.3f}x real time, {svc['fps']:.1f} frames/s received, frame gaps median "
              f"{svc['gap_ms_p50']:.1f} ms p99 {svc['gap_ms_p99']:.1f} ms, load average {svc['load']:.2f}")
        print(f"the service's peak RSS (VmHWM of its process): {svc['rss_mb']:.1f} MB (rule: well under 150 MB)")
    print(json.dumps({"headless_speedup": round(pct(real, 50), 1), "render_ms_p50": round(pct(render_ms, 50), 2),
                      "simavr4_speedup": None if simavr4 is None else round(simavr4, 3),
                      "service_peak_rss_mb": round(svc["rss_mb"], 1) if svc["available"] else None,
                      "service_fps": round(svc["fps"], 1) if svc["available"] else None}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

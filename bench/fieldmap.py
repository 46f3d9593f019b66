"""Field map and dashboard benchmark.

    .venv/bin/python bench/fieldmap.py [--seconds 30] [--firmware host|simavr] [--quick]

Part 1, the grid: for every state of Table 2, the fieldmap service's whole path for one map
(the state's plan on a world: scene, facts, fields; then its potential and force over the
2 cm grid of the pitch, 137 x 103 cells), each time on a world moved a little so nothing is
cached, as wall time: median and p99 per state and over all states. Beside it in the same run,
the original's method: a straightforward per-cell loop over the same fields (the strategy's
`plans.evaluate` at one point at a time), on a small 16 x 12 grid; `loop_ratio` is its time per
cell over the vectorised grid's time per cell (the median over the states).

Part 2, the dashboard: a simulated match (router, the simulator with its four boards and a
30 Hz camera, vision, four gateways, four strategies: our pair and two chasers, the fieldmap)
and `python -m services.dashboard`, watched by one headless Chromium page (Debian's, through
playwright) showing a field map, for --seconds after a warm-up: the dashboard process's CPU
share of one core and its peak resident memory (VmHWM), and what the page received (states,
feed frames and field maps a second).

Targets (issue 15): grid median <= 10 ms; dashboard <= 10 % of a core and <= 100 MB. The last
line is one JSON object: {"grid_ms_p50", "grid_ms_p99", "loop_ratio", "dashboard_cpu_pct",
"dashboard_peak_rss_mb"}.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.record import Procs, wait_port  # noqa: E402
from venus.measure import cpu_s, free_port, hwm_mb, pct  # noqa: E402
from schemas.messages import Ball, Robot, WorldState  # noqa: E402
from venus.fieldmap.grid import FIELD_STATES, Grid, field_over, geometry_for, state_plan  # noqa: E402
from venus.strategy import plans as P  # noqa: E402
from venus.strategy.config import StrategyConfig  # noqa: E402

POSES = {"yellow-green": (-0.5, 0.0, 0.0), "yellow-pink": (0.4, -0.5, 0.0), "blue-green": (0.8, 0.3, np.pi),
         "blue-pink": (0.2, 0.6, np.pi)}
BALL = (0.3, 0.2)


def busy_world(rng: np.random.Generator) -> WorldState:
    """Every robot on the pitch and a free ball, each moved by up to 2 cm."""
    j = lambda: float(rng.uniform(-0.02, 0.02))  # noqa: E731
    robots = [Robot(team=r.split("-")[0], marker=r.split("-")[1], x=x + j(), y=y + j(), heading=h, visible=True)
              for r, (x, y, h) in POSES.items()]
    return WorldState(stamp_ns=time.time_ns(), ball=Ball(x=BALL[0] + j(), y=BALL[1] + j(), visible=True),
                      robots=robots)


def grid_part(reps: int) -> dict:
    cfg = StrategyConfig()
    geometry = geometry_for(cfg, None)
    grid = Grid.over(geometry)
    small = Grid(grid.x0, grid.y0, grid.resolution * grid.cols / 16, 12, 16)  # 16 x 12 cells over the same pitch
    rng = np.random.default_rng(15)
    all_ms, ratios = [], []
    print(f"grid: {grid.cols} x {grid.rows} cells of {grid.resolution * 100:g} cm; baseline loop on "
          f"{small.cols} x {small.rows}")
    print(f"{'state':26s} {'p50 ms':>7s} {'p99 ms':>7s} {'cpu p50':>8s} {'loop us/cell':>12s} {'ratio':>7s}")
    for state in FIELD_STATES:
        wall, cpu = [], []
        for _ in range(reps):
            w = busy_world(rng)
            t0, c0 = time.perf_counter(), time.process_time()
            plan = state_plan(state, w, cfg, geometry, -1.0)
            field_over(plan, grid)
            wall.append((time.perf_counter() - t0) * 1e3)
            cpu.append((time.process_time() - c0) * 1e3)
        plan = state_plan(state, busy_world(rng), cfg, geometry, -1.0)
        loops = []
        for _ in range(3):
            t0 = time.perf_counter()
            for i in range(small.rows):
                for j in range(small.cols):
                    P.evaluate(plan.terms, small.xy(i, j))
            loops.append((time.perf_counter() - t0) / (small.rows * small.cols))
        loop_cell = float(np.median(loops))
        vec_cell = float(np.median(wall)) / 1e3 / (grid.rows * grid.cols)
        ratios.append(loop_cell / vec_cell)
        all_ms += wall
        print(f"{state:26s} {pct(wall, 50):7.2f} {pct(wall, 99):7.2f} {pct(cpu, 50):8.2f} {loop_cell * 1e6:12.1f} "
              f"{ratios[-1]:7.0f}")
    full_loop_s = float(np.median([r * np.median(all_ms) / 1e3 for r in ratios]))
    print(f"all states: median {pct(all_ms, 50):.2f} ms, p99 {pct(all_ms, 99):.2f} ms; the per-cell loop would take "
          f"about {full_loop_s:.1f} s for the whole grid")
    return {"grid_ms_p50": round(pct(all_ms, 50), 3), "grid_ms_p99": round(pct(all_ms, 99), 3),
            "loop_ratio": round(float(np.median(ratios)), 1)}


COUNTS = """() => ({states: Number(document.body.dataset.states || 0),
  feed: Number(document.getElementById('feed').dataset.n || 0),
  maps: Number(document.getElementById('fieldmap').dataset.n || 0)})"""


def dashboard_part(seconds: float, firmware: str, warmup_s: float) -> dict:
    from playwright import sync_api
    procs = Procs()
    tmp = Path(tempfile.mkdtemp(prefix="venus-bench-fieldmap-"))
    rport, dport = free_port(), free_port()
    ns = f"venus/benchfieldmap{os.getpid()}"
    bus_args = ["--connect", f"tcp/127.0.0.1:{rport}", "--namespace", ns]
    try:
        procs.start("-m", "services.router", "--listen", f"tcp/127.0.0.1:{rport}", "--namespace", ns)
        wait_port(rport)
        procs.start("-m", "services.sim", "--start", "--firmware", firmware, "--link-dir", str(tmp / "ports"),
                    *bus_args)
        procs.start("-m", "services.vision", "--source", "zenoh", "--pitch", "0", *bus_args)
        for robot in POSES:
            procs.start("-m", "services.arduino_gateway", "--robot", robot, "--port", str(tmp / "ports" / robot),
                        "--log-level", "WARNING", *bus_args)
            behaviour = "venus" if robot.startswith("yellow") else "chaser"
            procs.start("-m", "services.strategy", "--robot", robot, "--behaviour", behaviour, "--log-level",
                        "WARNING", *bus_args)
        procs.start("-m", "services.fieldmap", "--log-level", "WARNING", *bus_args)
        dash = procs.start("-m", "services.dashboard", "--port", str(dport), "--log-level", "WARNING", *bus_args)
        wait_port(dport, 30)
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True,
                                        args=["--headless", "--no-sandbox", "--disable-gpu",
                                              "--disable-background-networking"])
            page = browser.new_page(viewport={"width": 1500, "height": 1300})
            page.goto(f"http://127.0.0.1:{dport}/")
            page.wait_for_function("Number(document.getElementById('fieldmap').dataset.n || 0) > 0", timeout=90000)
            time.sleep(warmup_s)
            c0, t0, n0 = cpu_s(dash.pid), time.monotonic(), page.evaluate(COUNTS)
            time.sleep(seconds)
            c1, t1, n1 = cpu_s(dash.pid), time.monotonic(), page.evaluate(COUNTS)
            hwm = hwm_mb(dash.pid)
            browser.close()
        span = t1 - t0
        rates = {k: (n1[k] - n0[k]) / span for k in n0}
        cpu = 100.0 * (c1 - c0) / span
        print(f"dashboard over {span:.0f} s, one page: {cpu:.1f} % of a core, peak {hwm:.0f} MB resident; the page got "
              f"{rates['states']:.1f} states/s, {rates['feed']:.1f} feed frames/s, {rates['maps']:.1f} field maps/s "
              f"(firmware {firmware}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
        return {"dashboard_cpu_pct": round(cpu, 2), "dashboard_peak_rss_mb": round(hwm, 1)}
    finally:
        procs.stop()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0, help="the dashboard's measured window")
    ap.add_argument("--firmware", choices=("host", "simavr"), default="host",
                    help="the simulated boards: the host build (default: leaves the 2 cores to what is measured) "
                         "or the AVR image in simavr (make run's)")
    ap.add_argument("--reps", type=int, default=60, help="grids per state")
    ap.add_argument("--quick", action="store_true", help="10 grids per state, a 10 s window")
    args = ap.parse_args()
    if args.quick:
        args.reps, args.seconds = 10, 10.0
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (shared: timings are noisy)")
    out = grid_part(args.reps)
    out.update(dashboard_part(args.seconds, args.firmware, 3.0 if args.quick else 8.0))
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

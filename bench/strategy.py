"""Strategy benchmark: whole matches in the headless simulator, and what one decision costs.

    .venv/bin/python bench/strategy.py [--seeds 3] [--minutes 10] [--quick]

Each match is `--minutes` of simulated play (services/sim/engine.py `Simulation`, the default
motor model), every robot's MotionCommands through the gateway's own core (its arbiter, leases,
freshness, calibration and venus/holonomic.py mixing) and a stand-in for the firmware's
commands (tests/strategy/headless.py), for `--seeds` seeds of each configuration:
- `venus` (our pair, yellow) against two `chaser`s, on ground truth;
- the same with vision in the loop: the simulator's rendered frame -> JPEG bytes -> decode ->
  services/vision `Vision.process` -> world state -> strategies, as the deployment runs it;
- `venus` against `venus` (goal difference near 0 expected: a sanity check).

Prints the decision time per world update of the `venus` instances (median, p99, over every
match; the chaser's beside it as a baseline), goals for and against per configuration (per 10
simulated minutes, averaged over the seeds) and peak memory: this process (the simulator, vision
and four strategy cores) and one `python -m services.strategy` service deciding on 30 Hz worlds
over a router (VmHWM). Targets (issue 10): decision median <= 0.5 ms, p99 <= 2 ms; our pair
ahead of the chasers by >= 5 goals per 10 minutes with ground truth and with vision.
Last line: {"decision_ms_p50", "decision_ms_p99", "goals_for", "goals_against",
"vision_goals_for", "vision_goals_against", "self_play_goal_diff", "peak_rss_mb"}, then the
decision's CPU time ("decision_cpu_ms_p50", "decision_cpu_ms_p99": on a host shared with other
work the wall clock's tail is mostly time spent running someone else), the load average at the
end ("load_avg") and the bench's own wall time ("bench_wall_s").
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from venus.measure import hwm_mb, pct  # noqa: E402
from tests.strategy.headless import Match, VisionLoop, new_sim, players, strategy_inputs  # noqa: E402


class Timed:
    """A player whose every decision is timed, by behaviour set: the wall clock (what a robot
    waits) and this thread's CPU time (what the decision costs, which a loaded host does not
    inflate by the time it spends running other processes)."""

    def __init__(self, player, times: list[float], cpu: list[float]) -> None:
        self.player, self.times, self.cpu = player, times, cpu

    def tick(self, inputs):
        c = time.thread_time_ns()
        t = time.perf_counter()
        out = self.player.tick(inputs)
        self.times.append((time.perf_counter() - t) * 1e3)
        self.cpu.append((time.thread_time_ns() - c) * 1e-6)
        return out


def play(seed: int, minutes: float, yellow: str, blue: str, vision: bool) -> dict:
    """One match; its result and every decision's wall and CPU time by behaviour set (a
    process of its own with --jobs: everything it returns is plain data)."""
    from venus.pitch import load_pitch

    times: dict[str, list[float]] = {"venus": [], "chaser": []}
    cpu: dict[str, list[float]] = {"venus": [], "chaser": []}
    seconds = 60.0 * minutes
    sim = new_sim(seed=seed, match_s=seconds)
    sim.start_match()
    cores = players(yellow, blue)
    timed = {rid: Timed(p, times[p.cfg.behaviour], cpu[p.cfg.behaviour]) for rid, p in cores.items()}
    loop = VisionLoop(sim, load_pitch(0), seed=seed) if vision else None
    t = time.perf_counter()
    res = Match(sim, timed, strategy_inputs, vision=loop).run(seconds)
    return {"seed": seed, "yellow": res.goals["yellow"], "blue": res.goals["blue"], "wall_s": time.perf_counter() - t,
            "vision_ms_p50": float(np.median(loop.ms)) if loop else None, "times": times, "cpu": cpu}


def rss_mb_self() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def service_rss_mb(seconds: float = 6.0) -> float:
    """One strategy service over a router, fed 30 Hz worlds and a referee: its peak resident size."""
    import socket

    from schemas import keys
    from schemas.messages import Referee, now_ns
    from tests.strategy.worlds import world
    from venus import bus

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ns = f"venus/benchstrategy{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{port}"
    py = sys.executable
    router = subprocess.Popen([py, "-m", "services.router", "--listen", endpoint, "--namespace", ns], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    strategy = None
    try:
        time.sleep(1.0)
        strategy = subprocess.Popen([py, "-m", "services.strategy", "--robot", "yellow-green", "--log-level", "WARNING",
                                     "--connect", endpoint, "--namespace", ns], cwd=ROOT,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        opts = bus.SessionOptions(mode="peer", connect=[endpoint], namespace=ns)
        with bus.Node("bench", opts, heartbeat=False) as node:
            worlds = node.publisher(keys.WORLD)
            ref = node.publisher(keys.REFEREE)
            cmds = node.latest(keys.ROBOT_CMD, robot="yellow-green")
            end = time.monotonic() + seconds
            k = 0
            while time.monotonic() < end:
                stamp = now_ns()
                x = float(-0.8 + 0.6 * np.sin(k / 60.0))
                worlds.put(world(ball=(0.3, float(0.2 * np.cos(k / 45.0))), yellow_green=(x, 0.0, 0.0), stamp_ns=stamp))
                if k % 3 == 0:
                    ref.put(Referee(stamp_ns=stamp, phase="play"))
                k += 1
                time.sleep(1 / 30)
            got = cmds.poll()
        if got is None:
            print("  (the strategy service sent no command: its memory is measured idle)")
        return hwm_mb(strategy.pid)
    finally:
        for p in (strategy, router):
            if p is not None and p.poll() is None:
                p.terminate()
                try:
                    p.wait(5)
                except subprocess.TimeoutExpired:
                    p.kill()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3, help="matches per configuration (default 3)")
    parser.add_argument("--minutes", type=float, default=10.0, help="simulated minutes a match (default 10)")
    parser.add_argument("--first-seed", type=int, default=100, help="seeds are first-seed, first-seed + 1, ...")
    parser.add_argument("--quick", action="store_true", help="one seed of 2 minutes each (a smoke run)")
    parser.add_argument("--no-vision", action="store_true", help="leave out the vision-in-the-loop matches")
    parser.add_argument("--jobs", type=int, default=1, help="matches played at once, each in a process of its own "
                        "(default 1: one after another; the decision times are then the least disturbed)")
    args = parser.parse_args()
    if args.quick:
        args.seeds, args.minutes = 1, 2.0
    seeds = [args.first_seed + k for k in range(args.seeds)]
    scale = 10.0 / args.minutes  # goals per 10 simulated minutes
    times: dict[str, list[float]] = {"venus": [], "chaser": []}
    cpu: dict[str, list[float]] = {"venus": [], "chaser": []}
    started = time.monotonic()
    configs = [("ground truth: venus vs chaser", "venus", "chaser", False)]
    if not args.no_vision:
        configs.append(("vision in the loop: venus vs chaser", "venus", "chaser", True))
    configs.append(("self-play: venus vs venus", "venus", "venus", False))
    results: dict[str, list[dict]] = {}
    print(f"{args.seeds} seed(s) x {args.minutes:g} simulated minutes per configuration "
          f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    matches = [(name, seed, yellow, blue, vision) for name, yellow, blue, vision in configs for seed in seeds]
    matches.sort(key=lambda m: not m[4])  # the longest (vision in the loop) first, for a pool to pack
    if args.jobs > 1:
        pool = ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn"))
        pending = [pool.submit(play, seed, args.minutes, yellow, blue, vision) for _, seed, yellow, blue, vision in matches]
        played = (f.result() for f in pending)
    else:
        pool = None
        played = (play(seed, args.minutes, yellow, blue, vision) for _, seed, yellow, blue, vision in matches)
    for (name, seed, yellow, blue, vision), r in zip(matches, played):
        results.setdefault(name, []).append(r)
        wall_ms, cpu_ms = r.pop("times"), r.pop("cpu")
        for kind in times:
            times[kind] += wall_ms[kind]
            cpu[kind] += cpu_ms[kind]
        extra = f", vision {r['vision_ms_p50']:.1f} ms a frame" if vision else ""
        print(f"  {name}: seed {seed}: yellow {r['yellow']} - blue {r['blue']} ({r['wall_s']:.0f} s wall{extra})",
              flush=True)
    if pool is not None:
        pool.shutdown()
    for name, *_ in configs:
        ys = np.mean([r["yellow"] for r in results[name]]) * scale
        bs = np.mean([r["blue"] for r in results[name]]) * scale
        print(f"{name}: {ys:.1f} for, {bs:.1f} against per 10 minutes (difference {ys - bs:+.1f})")

    def per10(name: str, key: str) -> float:
        return round(float(np.mean([r[key] for r in results[name]])) * scale, 2) if name in results else float("nan")

    v = times["venus"]
    print(f"decision per world update, venus: median {pct(v, 50):.3f} ms, p99 {pct(v, 99):.3f} ms, "
          f"max {max(v):.2f} ms ({len(v)} decisions); chaser (baseline): median {pct(times['chaser'], 50):.3f} ms, "
          f"p99 {pct(times['chaser'], 99):.3f} ms; ratio of medians {pct(v, 50) / pct(times['chaser'], 50):.1f}")
    vc = cpu["venus"]
    print(f"  the same in CPU time (the decision's own cost, whatever the load): median {pct(vc, 50):.3f} ms, "
          f"p99 {pct(vc, 99):.3f} ms, max {max(vc):.2f} ms")
    own = rss_mb_self()
    service = service_rss_mb()
    print(f"peak memory: the strategy service {service:.0f} MB resident (VmHWM); this process (simulator, "
          f"vision, four cores) {own:.0f} MB")
    gt, vis, sp = configs[0][0], "vision in the loop: venus vs chaser", "self-play: venus vs venus"
    out = {"decision_ms_p50": round(pct(v, 50), 4), "decision_ms_p99": round(pct(v, 99), 4),
           "goals_for": per10(gt, "yellow"), "goals_against": per10(gt, "blue"),
           "vision_goals_for": per10(vis, "yellow"), "vision_goals_against": per10(vis, "blue"),
           "self_play_goal_diff": round(per10(sp, "yellow") - per10(sp, "blue"), 2),
           "peak_rss_mb": round(service, 1),
           "decision_cpu_ms_p50": round(pct(vc, 50), 4), "decision_cpu_ms_p99": round(pct(vc, 99), 4),
           "load_avg": round(os.getloadavg()[0], 1), "bench_wall_s": round(time.monotonic() - started)}
    print(json.dumps({k: (None if isinstance(v, float) and v != v else v) for k, v in out.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

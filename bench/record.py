"""Recording benchmark: `venus record` on a simulated match, then `venus play`'s timing.

    .venv/bin/python bench/record.py [--seconds 60] [--firmware simavr|host] [--quick]

The match is what `make run` starts (router, the simulator with its four boards in simavr and a
30 Hz camera, four gateways, vision) plus, since strategy and fieldmap do not publish yet, a
stand-in publishing what they will: a motion command per robot at 30 Hz, strategy status at
10 Hz, a 48 x 32 field map per robot at 2 Hz. Phase A records everything but raw frames (the
default) for --seconds, phase B everything (--all). For each: messages per second, messages
dropped (a witness process subscribed to the same keys: every (key, stamp) it saw inside the
recording's window must be in the file), the recorder's CPU share of one core and peak resident
memory (VmHWM), MB per minute. Then the match is stopped and phase A's file is played into a
fresh namespace at --rate 1: the error of each gap between two messages of a key, |replayed gap
- recorded gap|, median and p99, beside a baseline run at the same time in its own process: a
bare sleep loop keeping the same schedule (what the OS's wake-ups alone cost on this machine at
that moment). Last, the chunk compression measured per channel type on the
phase B file (zstd, lz4, none: ratio, MB/s, ms a 1 MB chunk).

Targets (issue 16): 0 dropped at the match's rate; recorder <= 15 % of a core without raw
frames; play gap error p99 <= 2 ms. The last line is one JSON object:
{"record_msgs_per_s", "record_dropped", "record_cpu_pct", "record_mb_per_min",
 "play_gap_err_ms_p50", "play_gap_err_ms_p99", ...} (phase A; phase B's as record_all_*).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import msgspec
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from schemas import keys  # noqa: E402
from schemas.messages import FieldMap, MotionCommand, StrategyStatus, now_ns  # noqa: E402
from venus import bus, measure  # noqa: E402
from venus.measure import cpu_s, free_port, hwm_mb, pct  # noqa: E402

PY = sys.executable
ROBOTS = ("yellow-green", "yellow-pink", "blue-green", "blue-pink")


class _Stamp(msgspec.Struct):
    stamp_ns: int = 0


_stamp = msgspec.msgpack.Decoder(_Stamp)


def wait_port(port: int, timeout_s: float = 20.0) -> None:
    if not measure.wait_port(port, timeout_s):
        raise SystemExit(f"bench: nothing listening on {port}")


class Procs:
    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, *argv: str, **kw) -> subprocess.Popen:
        kw.setdefault("stdout", subprocess.DEVNULL)
        kw.setdefault("stderr", subprocess.DEVNULL)
        p = subprocess.Popen([PY, *argv], cwd=ROOT, **kw)
        self.procs.append(p)
        return p

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.procs.clear()


def stand_in(options: bus.SessionOptions, stop: threading.Event) -> None:
    """What strategy and fieldmap will publish (neither does yet)."""
    with bus.Node("bench-strategy", options, heartbeat=False, handle_signals=False) as node:
        cmds = {r: node.publisher(keys.ROBOT_CMD, robot=r) for r in ROBOTS}
        status = {r: node.publisher(keys.STRATEGY_STATUS, robot=r) for r in ROBOTS}
        maps = {r: node.publisher(keys.FIELD_MAP, robot=r) for r in ROBOTS}
        rows, cols = 32, 48
        rng = np.random.default_rng(1)
        grid = [float(v) for v in rng.normal(size=rows * cols)]
        i = 0
        next_t = time.monotonic()
        while not stop.is_set():
            i += 1
            t = now_ns()
            for k, r in enumerate(ROBOTS):
                cmds[r].put(MotionCommand(stamp_ns=t, source=f"strategy-{r}", seq=i, direction=((i + 40 * k) % 60) / 10 - 3,
                                          speed=0.3, turn_rate=0.5))
            if i % 3 == 0:
                for r in ROBOTS:
                    status[r].put(StrategyStatus(stamp_ns=t, robot=r, state="ATTACK", potential=0.1, action="go"))
            if i % 15 == 0:
                for r in ROBOTS:
                    maps[r].put(FieldMap(stamp_ns=t, robot=r, state="ATTACK", x0=-1.2, y0=-0.8, resolution=0.05,
                                         rows=rows, cols=cols, potential=grid, force_x=grid, force_y=grid))
            next_t += 1 / 30
            stop.wait(max(0.0, next_t - time.monotonic()))


class Witness:
    """(key, stamp_ns) of every sample under the namespace, from its own session."""

    def __init__(self, options: bus.SessionOptions) -> None:
        self.seen: list[tuple[str, int]] = []
        self.node = bus.Node("bench-witness", options, heartbeat=False, handle_signals=False)
        self.node.__enter__()
        self.sub = self.node.session.declare_subscriber(f"{options.namespace}/**", self._on)

    def _on(self, sample) -> None:
        try:
            self.seen.append((str(sample.key_expr), _stamp.decode(sample.payload.to_bytes()).stamp_ns))
        except msgspec.DecodeError:
            pass

    def close(self) -> None:
        self.sub.undeclare()
        self.node.close()


def recorded(path: Path) -> dict[str, list[tuple[int, int]]]:
    """key -> [(log time, publish time)] through mcap's own reader."""
    from mcap.reader import make_reader
    out: dict[str, list[tuple[int, int]]] = {}
    with open(path, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(log_time_order=True):
            out.setdefault(ch.topic, []).append((m.log_time, m.publish_time))
    return out


def dropped(witness: list[tuple[str, int]], rec: dict[str, list[tuple[int, int]]], keep) -> tuple[int, int]:
    """(messages the witness saw inside each key's recorded window but the file lacks, window size)."""
    window = {k: (min(p for _, p in v), max(p for _, p in v)) for k, v in rec.items()}
    have = {(k, p) for k, v in rec.items() for _, p in v}
    missing = total = 0
    for k, stamp in witness:
        if not keep(k) or k not in window:
            continue
        lo, hi = window[k]
        if lo <= stamp <= hi:
            total += 1
            missing += (k, stamp) not in have
    return missing, total


def record_phase(name: str, args, base: bus.SessionOptions, tmp: Path, extra: list[str]) -> dict:
    path = tmp / f"{name.split()[0].lower()}.mcap"
    witness = Witness(base)
    rec = subprocess.Popen([PY, "-m", "venus", "record", "-o", str(path), "-q", *extra, *base.to_argv()],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)  # the recorder's start-up (imports, session) is not what is measured
    cpu0, t0 = cpu_s(rec.pid), time.monotonic()
    time.sleep(args.seconds)
    cpu1, t1 = cpu_s(rec.pid), time.monotonic()
    hwm = hwm_mb(rec.pid)
    rec.send_signal(signal.SIGINT)
    _, err = rec.communicate(timeout=60)
    time.sleep(0.5)
    witness.close()
    if rec.returncode != 0:
        raise SystemExit(f"bench: venus record failed: {err}")
    got = recorded(path)
    with_frames = "--all" in extra

    def keep(k: str) -> bool:
        found = keys.resolve(base.namespace, k)
        if found is None:
            return False
        return with_frames or found[0] is not keys.CAMERA_FRAME

    miss, total = dropped(witness.seen, got, keep)
    n = sum(len(v) for v in got.values())
    span = (max(t for v in got.values() for t, _ in v) - min(t for v in got.values() for t, _ in v)) / 1e9
    size = path.stat().st_size
    own = [line for line in err.splitlines() if line.startswith("wrote")]
    out = {"file": path, "msgs": n, "msgs_per_s": n / span, "dropped": miss, "witnessed": total,
           "cpu_pct": 100 * (cpu1 - cpu0) / (t1 - t0), "peak_rss_mb": hwm, "mb_per_min": size / 1e6 / (span / 60),
           "keys": len(got), "summary": own[-1] if own else err.strip().splitlines()[-1:], "span_s": span}
    print(f"{name}: {n} messages on {len(got)} keys in {span:.1f} s = {out['msgs_per_s']:.0f} msg/s; "
          f"dropped {miss} of {total} witnessed; recorder {out['cpu_pct']:.1f} % of a core, peak {hwm:.0f} MB "
          f"resident; {out['mb_per_min']:.1f} MB/min", flush=True)
    print(f"  recorder: {out['summary']}", flush=True)
    return out


def play_phase(path: Path, router_endpoint: str, namespace: str) -> tuple[dict, dict]:
    ns = f"{namespace}/replay"
    opts = bus.SessionOptions(mode="peer", connect=[router_endpoint], namespace=ns)
    got: list[tuple[str, float]] = []
    with bus.Node("bench-receiver", opts, heartbeat=False, handle_signals=False) as node:
        sub = node.session.declare_subscriber(f"{ns}/**", lambda s: got.append((str(s.key_expr), time.monotonic())))
        baseline = start_baseline(path)
        out = subprocess.run([PY, "-m", "venus", "play", str(path), *opts.to_argv()], cwd=ROOT, capture_output=True,
                             text=True, timeout=3600)
        time.sleep(0.5)
        sub.undeclare()
    if out.returncode != 0:
        raise SystemExit(f"bench: venus play failed: {out.stderr}")
    rec = recorded(path)
    old_ns = namespace
    want: dict[str, list[int]] = {}
    for k, v in rec.items():
        found = keys.resolve(old_ns, k)
        if found is None:
            continue  # a key the registry no longer has: not replayed
        topic, _, params = found
        if topic in (keys.ROBOT_CMD, keys.SIM_CONTROL, keys.VISION_CONTROL):
            continue  # commands are not replayed by default
        want[topic.key(ns, **params)] = [t for t, _ in v]
    arrivals: dict[str, list[float]] = {}
    for k, t in got:
        arrivals.setdefault(k, []).append(t)
    errs = []
    lost = 0
    for k, logs in want.items():
        arr = arrivals.get(k, [])
        lost += len(logs) - len(arr)
        for i in range(1, min(len(logs), len(arr))):
            errs.append(abs((arr[i] - arr[i - 1]) - (logs[i] - logs[i - 1]) / 1e9) * 1e3)
    late = [line for line in out.stderr.splitlines() if line.startswith("played")]
    r = {"p50": pct(errs, 50), "p99": pct(errs, 99), "max": max(errs) if errs else float("nan"), "gaps": len(errs),
         "lost": lost, "player": late[-1] if late else ""}
    print(f"play: {len(errs)} gaps, |replayed - recorded| median {r['p50']:.3f} ms, p99 {r['p99']:.3f} ms, "
          f"max {r['max']:.1f} ms; {lost} not received", flush=True)
    print(f"  player: {r['player']}", flush=True)
    return r, baseline_result(baseline)


def sleep_baseline(path: Path, seconds: float | None = None) -> dict:
    """The same schedule kept by a bare sleep loop (no decoding, no Zenoh, no receiver), on the
    same machine at the same moment: what the OS's wake-ups alone cost. Same metric: per key,
    |(wake_i - wake_i-1) - (log_i - log_i-1)|."""
    from venus.bag.reader import open_bag
    bag = open_bag(path)
    sched = [(ch.channel.topic, m.log_time) for ch, m in bag.messages()
             if ch.topic is not None and ch.topic not in (keys.ROBOT_CMD, keys.SIM_CONTROL, keys.VISION_CONTROL)]
    if seconds is not None:
        sched = [x for x in sched if x[1] - sched[0][1] <= seconds * 1e9]
    t0 = time.monotonic()
    woke: list[float] = []
    for _, log in sched:
        due = t0 + (log - sched[0][1]) / 1e9
        while True:
            wait = due - time.monotonic()
            if wait <= 0:
                break
            time.sleep(min(wait, 0.05))
        woke.append(time.monotonic())
    last: dict[str, tuple[int, float]] = {}
    errs = []
    for (k, log), t in zip(sched, woke):
        if k in last:
            errs.append(abs((t - last[k][1]) - (log - last[k][0]) / 1e9) * 1e3)
        last[k] = (log, t)
    return {"p50": pct(errs, 50), "p99": pct(errs, 99)}


def start_baseline(path: Path) -> subprocess.Popen:
    """sleep_baseline in its own process, to run beside venus play (same machine, same moment)."""
    return subprocess.Popen([PY, str(Path(__file__).resolve()), "--sleep-baseline", str(path)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)


def baseline_result(proc: subprocess.Popen) -> dict:
    out, _ = proc.communicate(timeout=3600)
    r = json.loads(out.strip().splitlines()[-1])
    print(f"baseline beside it (a bare sleep loop on the same schedule in its own process, no Zenoh): "
          f"gap error median {r['p50']:.3f} ms, p99 {r['p99']:.3f} ms", flush=True)
    return r


def compression_table(path: Path) -> None:
    """Chunk compression per channel type, on the recorded JSON (1 MB chunks of one type)."""
    import lz4.frame
    import zstandard
    from mcap.reader import make_reader

    per_type: dict[str, list[bytes]] = {}
    with open(path, "rb") as f:
        for schema, _, m in make_reader(f).iter_messages():
            per_type.setdefault(schema.name, []).append(m.data)
    print("chunk compression per channel type (1 MB chunks of recorded JSON; ratio = compressed / raw):")
    for name, msgs in sorted(per_type.items(), key=lambda kv: -sum(map(len, kv[1]))):
        chunk = b"".join(msgs)
        while 0 < len(chunk) < 1 << 20:
            chunk += chunk
        chunk = chunk[: 1 << 20]
        if not chunk:
            continue
        row = []
        for label, fn in (("zstd", zstandard.compress), ("lz4", lz4.frame.compress), ("none", lambda d: d)):
            times = []
            for _ in range(5):
                t0 = time.perf_counter()
                out = fn(chunk)
                times.append(time.perf_counter() - t0)
            best = min(times)
            row.append(f"{label} {len(out) / len(chunk):.2f} {best * 1e3:5.2f} ms")
        print(f"  {name:18} {sum(map(len, msgs)) / 1e6:7.1f} MB recorded   " + "   ".join(row), flush=True)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=60.0, help="length of each recording (default 60)")
    p.add_argument("--firmware", choices=("simavr", "host"), default="simavr",
                   help="the simulated boards (default simavr, as make run)")
    p.add_argument("--quick", action="store_true", help="10 s recordings")
    p.add_argument("--keep", metavar="DIR", help="copy the two recordings into DIR (a.mcap, b.mcap)")
    p.add_argument("--play-only", metavar="FILE", help="only measure venus play on this recording (no JSON line)")
    p.add_argument("--sleep-baseline", metavar="FILE", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.sleep_baseline:
        print(json.dumps(sleep_baseline(Path(args.sleep_baseline))))
        return 0
    if args.play_only:
        from venus.bag.reader import open_bag
        port = free_port()
        endpoint = f"tcp/127.0.0.1:{port}"
        ns = open_bag(args.play_only).namespace
        procs = Procs()
        procs.start("-m", "services.router", "--listen", endpoint, "--namespace", ns)
        wait_port(port)
        try:
            print(f"load: {os.getloadavg()[0]:.2f}")
            play_phase(Path(args.play_only), endpoint, ns)
        finally:
            procs.stop()
        return 0
    if args.quick:
        args.seconds = 10.0
    print(f"load before: {os.getloadavg()[0]:.2f} (2 cores, shared: figures are noisy)", flush=True)
    procs = Procs()
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    ns = f"venus/benchrec{os.getpid()}"
    base = bus.SessionOptions(mode="peer", connect=[endpoint], namespace=ns)
    stop = threading.Event()
    with tempfile.TemporaryDirectory(prefix="venus-bench-record-") as tmp_name:
        tmp = Path(tmp_name)
        try:
            procs.start("-m", "services.router", "--listen", endpoint, "--namespace", ns)
            wait_port(port)
            procs.start("-m", "services.sim", "--start", "--firmware", args.firmware, "--link-dir", str(tmp / "links"),
                        *base.to_argv())
            for r in ROBOTS:
                procs.start("-m", "services.arduino_gateway", "--robot", r, "--port", "sim", *base.to_argv())
            procs.start("-m", "services.vision", "--source", "zenoh", "--pitch", "0", *base.to_argv())
            strategy = threading.Thread(target=stand_in, args=(base, stop), daemon=True)
            strategy.start()
            with bus.Node("bench-waiter", base, heartbeat=False, handle_signals=False) as node:
                world, status = node.latest(keys.WORLD), node.latest(keys.ROBOT_STATUS)
                deadline = time.monotonic() + 90
                while time.monotonic() < deadline and not (world.poll() and status.poll()):
                    time.sleep(0.1)
                if world.msg is None:
                    raise SystemExit("bench: no world from vision in 90 s")
            time.sleep(2.0)  # the boards' first status and the referee settle
            a = record_phase("A (all but raw frames)", args, base, tmp, [])
            b = record_phase("B (everything, raw frames too)", args, base, tmp, ["--all"])
        finally:
            stop.set()
            procs.stop()
        time.sleep(5.0)  # the match's processes gone, before timing a replay
        print(f"load before play: {os.getloadavg()[0]:.2f} (a one-minute average: the match was part of it)", flush=True)
        procs.start("-m", "services.router", "--listen", endpoint, "--namespace", ns)
        wait_port(port)
        try:
            play, base_play = play_phase(a["file"], endpoint, ns)
        finally:
            procs.stop()
        compression_table(b["file"])
        if args.keep:
            import shutil
            Path(args.keep).mkdir(parents=True, exist_ok=True)
            for phase in (a, b):
                shutil.copy(phase["file"], Path(args.keep) / phase["file"].name)
    figures = {
        "record_msgs_per_s": round(a["msgs_per_s"], 1),
        "record_dropped": a["dropped"] + b["dropped"],
        "record_cpu_pct": round(a["cpu_pct"], 2),
        "record_mb_per_min": round(a["mb_per_min"], 2),
        "play_gap_err_ms_p50": round(play["p50"], 3),
        "play_gap_err_ms_p99": round(play["p99"], 3),
        "record_peak_rss_mb": round(a["peak_rss_mb"], 1),
        "record_all_msgs_per_s": round(b["msgs_per_s"], 1),
        "record_all_dropped": b["dropped"],
        "record_all_cpu_pct": round(b["cpu_pct"], 2),
        "record_all_mb_per_min": round(b["mb_per_min"], 2),
        "record_all_peak_rss_mb": round(b["peak_rss_mb"], 1),
        "play_gap_err_ms_max": round(play["max"], 2),
        "baseline_sleep_gap_err_ms_p50": round(base_play["p50"], 3),
        "baseline_sleep_gap_err_ms_p99": round(base_play["p99"], 3),
        "play_not_received": play["lost"],
        "seconds": args.seconds,
        "firmware": args.firmware,
    }
    targets = {"0 dropped": figures["record_dropped"] == 0, "recorder <= 15 % of a core": figures["record_cpu_pct"] <= 15,
               "play gap p99 <= 2 ms": figures["play_gap_err_ms_p99"] <= 2.0}
    print("targets: " + ", ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in targets.items()), flush=True)
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""End to end: the embedded default (compose/sim.yaml) as deployed, from the camera to the wheel.

Runs `venus launch compose/sim.yaml` (router, simulator with four simavr boards, four gateways,
vision; every service its own process, as `make run` starts them) in a namespace and on a
router port of its own, plus a small test client in its own process that answers every world
state with a MotionCommand for one robot (as a strategy would; `--driver strategy` runs one
strategy instance for it instead, `--compose compose/match.yaml --driver none` the match's four),
for `--seconds` of wall time after a warm-up, and prints:

- capture_to_world_ms_p50/_p99: a frame's capture stamp (`stamp_ns`) -> its world state at a
  subscriber (the test client, which also records what it gets; it runs in the scheduling class
  of the deployment's strategies, `priority: frame` (venus/launch.py), unless VENUS_PRIORITIES=off:
  an observer of ordinary priority would measure how long it waits behind the frame path);
- frame_to_serial_ms_p50/_p99: the frame published -> the bytes of the command that answers it
  written to the robot's serial port (the gateway's `RobotStatus.hops`, which carries every
  hop's wall clock of the last command it wrote; null where the deployment does not say);
- world_hz, frames_dropped (camera periods of the simulator that no world state came from:
  frames the simulator skipped, plus frames vision skipped);
- deployment_cpu_cores: user + system CPU time of every process of the deployment (the
  launcher and all its descendants, boards included) over the window, in cores; each process's
  own time from /proc/<pid>/stat, so other work on the machine does not count;
  boards_cpu_cores the four venus_simavr processes alone; client_cpu_cores the test client
  (and the strategy instance of `--driver strategy`);
- deployment_rss_mb: the sum of PSS (proportional set size, /proc/<pid>/smaps_rollup) over the
  deployment's processes, the largest seen in the window; max_service_rss_mb: the largest peak
  resident set (VmHWM) of any one process;
- where the time goes: the median and p99 of each hop (simulator, vision, client, gateway)
  when the messages carry their hops; and, after the run, the path's own work per frame, stage
  by stage (CPU time on one thread: waiting for a core does not count, so other work on a shared
  machine inflates it far less than the latencies), paced at the camera's rate as deployed
  (`path_cpu_ms`, its sum, in the JSON) and back to back (`path_cpu_ms_back_to_back`: the
  stages' code and data still in the caches, up to half the paced figure; `path_cpu_ms()`).

    .venv/bin/python bench/e2e.py [--seconds 60] [--root DIR] [--label NAME]

`--root DIR` runs the deployment from another checkout (its firmware built), e.g. main, so a
change can be measured side by side with what it changes; the test client and this process
always run from this checkout. The machine's load average and its CPU use by everything else
are printed with the figures: on a shared machine the latencies are not the deployment's own,
the CPU figures are. The last line is one JSON object with the keys above.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import msgspec  # noqa: E402
import numpy as np  # noqa: E402

from schemas import keys  # noqa: E402
from schemas.messages import MotionCommand, now_ns  # noqa: E402
from venus import bus, child, launch  # noqa: E402
from venus.measure import free_port, pss_kb, status_kb, wait_port  # noqa: E402
from venus.measure import pct as _pct  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")
CLIENT_SOURCE = "e2e-client"


# --------------------------------------------------------------------------- /proc


def _stat(pid: int) -> tuple[int, str, float] | None:
    """(parent pid, command name, CPU seconds user + system) of a process, None if gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    name = text[text.index("(") + 1:text.rindex(")")]
    f = text[text.rindex(")") + 2:].split()
    return int(f[1]), name, (int(f[11]) + int(f[12])) / TICK


def tree(root_pid: int) -> dict[int, tuple[str, float]]:
    """Every living process under root_pid (itself included): pid -> (name, CPU seconds)."""
    procs = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            s = _stat(int(d))
            if s is not None:
                procs[int(d)] = s
    out, todo = {}, [root_pid]
    while todo:
        pid = todo.pop()
        if pid in procs and pid not in out:
            out[pid] = (procs[pid][1], procs[pid][2])
            todo.extend(p for p, s in procs.items() if s[0] == pid)
    return out


def cmdline(pid: int) -> str:
    try:
        parts = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return "?"
    parts = [p.decode(errors="replace") for p in parts if p]
    if "-m" in parts:
        i = parts.index("-m")
        return " ".join(parts[i + 1:i + 4])
    return Path(parts[0]).name if parts else "?"


def machine_busy() -> tuple[float, float]:
    """(busy, total) jiffies of the whole machine so far (/proc/stat)."""
    f = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = f[3] + f[4]
    return sum(f) - idle, sum(f)


# --------------------------------------------------------------------------- the test client


def run_client(args: argparse.Namespace) -> int:
    """Answer every world state with a MotionCommand for `--robot`: towards the ball, the speed
    varied a little from frame to frame so each answer is a new line on the wire, as a
    strategy's would be. The command keeps the world's capture stamp and its hops. The client
    is also the subscriber the world's latency is measured at: what it got, and when, goes to
    `--record` (JSON) when it stops."""
    got_worlds: list[tuple] = []
    with bus.Node("e2e_client", bus.SessionOptions.from_args(args), heartbeat=False) as node:
        pub = node.publisher(keys.ROBOT_CMD, robot=args.robot)
        seq = [0]

        def on_world(world, key) -> None:
            got = now_ns()
            h = world.hops
            got_worlds.append((got, world.stamp_ns, world.frame_seq, h.frame_published_ns, h.frame_received_ns,
                               h.world_published_ns))
            me = next((r for r in world.robots if f"{r.team}-{r.marker}" == args.robot), None)
            direction = 0.0
            if me is not None and world.ball.visible:
                direction = math.remainder(math.atan2(world.ball.y - me.y, world.ball.x - me.x) - me.heading, math.tau)
            if not args.commands:
                return
            seq[0] += 1
            hops = msgspec.structs.replace(h, capture_ns=h.capture_ns or world.stamp_ns, world_received_ns=got,
                                           command_sent_ns=now_ns())
            pub.put(MotionCommand(stamp_ns=world.stamp_ns, source=CLIENT_SOURCE, priority=10, lease_ms=300,
                                  seq=seq[0], direction=direction, speed=0.15 + 0.1 * (seq[0] % 5) / 4,
                                  turn_rate=0.0, hops=hops))

        node.subscribe(keys.WORLD, on_world)
        node.wait()
    if args.record:
        Path(args.record).write_text(json.dumps(got_worlds))
    return 0


# --------------------------------------------------------------------------- measuring


class Recorder:
    """What arrives at this process: the simulator's truths (a frame each) in the window, and the
    gateway's status (the last command written, with its hops)."""

    def __init__(self, robot: str, source: str | None) -> None:
        self.robot = robot
        self.source = source  # the source that must be in control before the window opens
        self.on = False
        self.lock = threading.Lock()
        self.truths: list[tuple[float, int]] = []  # (sim_time_s, capture stamp) of each frame the simulator made
        self.writes: dict[int, object] = {}  # capture stamp -> hops of the command written
        self.link_up = False

    def truth(self, msg, key) -> None:
        if self.on:
            with self.lock:
                self.truths.append((msg.sim_time_s, msg.stamp_ns))

    def status(self, msg, key) -> None:
        self.link_up = msg.link_up and (self.source is None or msg.source_in_control == self.source)
        hops = msg.hops
        if self.on and hops.serial_written_ns and hops.frame_published_ns:
            with self.lock:
                self.writes[hops.capture_ns] = hops


def pct(xs, q: float) -> float | None:
    """venus.measure.pct rounded for the JSON line; None (null) when there are none."""
    v = _pct(xs, q)
    return None if math.isnan(v) else round(v, 2)


def stop(proc: subprocess.Popen | None, grace_s: float = 10.0) -> None:
    if proc is not None:
        child.end(proc, signal.SIGTERM, grace_s)


def hop_breakdown(worlds, writes, q: float = 50) -> dict[str, float | None]:
    """The q-th percentile (default the median) of each hop, ms, from the messages' own stamps
    (all on this machine's clock). `worlds`: (received, capture, seq, frame published, frame
    received, world published)."""
    def med(pairs):
        return pct([(b - a) / 1e6 for a, b in pairs if a and b], q)

    cmds = list(writes.values())
    return {
        "sim_capture_to_publish": med([(w[1], w[3]) for w in worlds]),
        "frame_to_vision": med([(w[3], w[4]) for w in worlds]),
        "vision": med([(w[4], w[5]) for w in worlds]),
        "world_to_subscriber": med([(w[5], w[0]) for w in worlds]),
        "world_to_client": med([(h.world_published_ns, h.world_received_ns) for h in cmds]),
        "client": med([(h.world_received_ns, h.command_sent_ns) for h in cmds]),
        "command_to_gateway": med([(h.command_sent_ns, h.command_received_ns) for h in cmds]),
        "gateway_to_serial": med([(h.command_received_ns, h.serial_written_ns) for h in cmds]),
    }


PATH_STAGES = ("sim_render", "sim_jpeg", "frame_codec", "vision_decode", "vision_pipeline", "world_codec")


def path_cpu_ms(seconds: float = 4.0, seed: int = 3, period_s: float = 1 / 30) -> dict[str, float]:
    """The work of the path itself, CPU milliseconds per frame on one thread (time.thread_time:
    waiting for a core does not count, but work beside it on the machine still slows it through
    the caches, by 40 % on this shared 2-core host at load 17): each stage as the deployment runs it, with
    its defaults (the simulator's renderer into its own buffer and JPEG quality, vision's decode
    scale, calibration and pipeline), over `seconds` of simulated play at 30 fps (four robots
    roaming and chasing: vision tracks them as it does live). Their sum is the least capture ->
    world can take on an idle machine, before the transfers between processes and their
    wake-ups. Medians; `vision_after` (the work vision does after publishing, for later frames)
    and `sim_prepare` (the simulator's next frame's noise, laid over its background once this
    one is out) are not in the sum (off the latency; `vision_after` a mean).

    Paced as deployed: a frame every `period_s` of wall time (the camera's period), the thread
    asleep in between, as the services wait between frames while other processes run; the
    stages then find their code and data out of the caches and take up to twice as long as
    back to back (`period_s=0`: every frame at once, the figure this benchmark gave before)."""
    import cv2

    from schemas import codec
    from schemas.messages import CameraFrame, WorldState
    from services.sim.render import RenderOptions, Renderer
    from services.sim.scenes import Role, play_sequence
    from services.sim.service import ServiceOptions
    from services.vision.__main__ import build
    from services.vision.sources import decode_frame
    from venus.pitch import BUNDLED, load_pitch

    opts = ServiceOptions()
    pitch = load_pitch(opts.pitch)
    renderer = Renderer(pitch, options=RenderOptions(seed=opts.seed + 7))
    rng = np.random.default_rng(seed)
    truths = play_sequence(seed, seconds, {"yellow-green": Role("chase"), "blue-pink": Role("chase")}, pitch=pitch)
    vision = build(argparse.Namespace(calibration=str(BUNDLED), pitch=opts.pitch, our_robot="yellow-green",
                                      camera_id=opts.camera_id, no_thresholds=False))
    scale = 2  # services.vision's --decode-scale default
    cpu: dict[str, list[float]] = {k: [] for k in PATH_STAGES}
    clock = time.thread_time_ns
    due = time.monotonic()
    for i, truth in enumerate(truths):
        if period_s > 0:
            due += period_s
            time.sleep(max(0.0, due - time.monotonic()))
        t0 = clock()
        image = renderer.render(truth, rng, reuse=True).image
        t1 = clock()
        data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, opts.jpeg_quality])[1].tobytes()
        t2 = clock()
        renderer.prepare(rng)  # (the camera thread's, once the frame is out: off the latency)
        cpu.setdefault("sim_prepare", []).append((clock() - t2) / 1e6)
        t2 = clock()
        msg = codec.decode(codec.encode(CameraFrame(stamp_ns=i + 1, camera_id=opts.camera_id, seq=i,
                                                    width_px=image.shape[1], height_px=image.shape[0],
                                                    encoding="jpeg", data=data)), CameraFrame)
        t3 = clock()
        frame = decode_frame(msg, scale)
        t4 = clock()
        world = vision.process(frame, int(truth.sim_time_s * 1e9) + 1, scale)
        t5 = clock()
        codec.decode(codec.encode(world), WorldState)
        t6 = clock()
        vision.settle()  # (as the service does once the world is out: for later frames only)
        t7 = clock()
        for k, a, b in zip(PATH_STAGES + ("vision_after",), (t0, t1, t2, t3, t4, t5, t6), (t1, t2, t3, t4, t5, t6, t7)):
            cpu.setdefault(k, []).append((b - a) / 1e6)
    out = {k: round(float(np.median(v[15:])), 3) for k, v in cpu.items()}  # (the first frames: tracks starting)
    out["vision_after"] = round(float(np.mean(cpu["vision_after"][15:])), 3)  # (every few frames: the mean)
    out["paced_ms"] = round(period_s * 1e3, 1)
    out["sum"] = round(sum(out[k] for k in PATH_STAGES), 3)
    return out


def measure(args: argparse.Namespace, watch=None, done=None) -> dict:
    """One run. `watch(node)`, if given, subscribes what else a caller wants on the bench's own
    session (bench/match.py: the referee); `done()`, if given, closes the window early when true."""
    root = Path(args.root).resolve()
    port = free_port()
    ep, ns = f"tcp/127.0.0.1:{port}", f"venus/e2e{port}"
    env = dict(os.environ, VENUS_ROUTER_PORT=str(port), PYTHONUNBUFFERED="1")
    env.pop("VENUS_NAMESPACE", None)
    logdir = Path(tempfile.mkdtemp(prefix="venus-e2e-"))
    bus_argv = ["--connect", ep, "--namespace", ns]
    launcher = client = driver = None
    source = {"client": CLIENT_SOURCE, "strategy": f"strategy-{args.robot}", "none": None}[args.driver]
    rec = Recorder(args.robot, source)
    try:
        with open(logdir / "deployment.log", "w") as log:
            launcher = subprocess.Popen([sys.executable, "-m", "venus", "launch", args.compose, *bus_argv], cwd=root,
                                        env=env, stdout=log, stderr=subprocess.STDOUT)
        if not wait_port(port, 30):
            raise SystemExit(f"e2e: the router did not come up (see {logdir}/deployment.log)")
        with bus.Node("e2e_bench", bus.SessionOptions(connect=[ep], namespace=ns), heartbeat=False,
                      handle_signals=False) as node:
            node.subscribe(keys.TRUTH, rec.truth)
            node.subscribe(keys.ROBOT_STATUS, rec.status, robot=args.robot)
            if watch is not None:
                watch(node)
            with open(logdir / "client.log", "w") as log:
                client = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--client", "--robot",
                                           args.robot, "--record", str(logdir / "worlds.json"), *bus_argv]
                                          + ([] if args.driver == "client" else ["--no-commands"]),
                                          cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
            scheduler = launch.Scheduler.from_env(env)
            scheduler.apply(client.pid, "frame")  # as the deployment's strategies run (the doc)
            if args.driver == "strategy":  # one strategy instance of the deployment's checkout drives the robot
                with open(logdir / "strategy.log", "w") as log:
                    driver = subprocess.Popen([sys.executable, "-m", "services.strategy", "--robot", args.robot,
                                               *bus_argv], cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
                scheduler.apply(driver.pid, "frame")
            deadline = time.monotonic() + 90
            while not rec.link_up and time.monotonic() < deadline:
                time.sleep(0.1)
            if not rec.link_up:
                raise SystemExit(f"e2e: {args.robot}'s gateway never had the link up under {source or 'anyone'}'s control "
                                 f"(see {logdir})")
            time.sleep(args.warmup)
            load0 = os.getloadavg()
            busy0 = machine_busy()
            procs0 = tree(launcher.pid)
            client0 = _stat(client.pid)[2] + (_stat(driver.pid)[2] if driver else 0.0)
            t0, t0_ns = time.monotonic(), now_ns()
            rec.on = True
            peak_pss, peak_hwm = 0, {}
            while time.monotonic() - t0 < args.seconds and not (done is not None and done()):
                time.sleep(min(2.0, args.seconds - (time.monotonic() - t0)) if args.seconds > 0 else 0)
                pids = tree(launcher.pid)
                peak_pss = max(peak_pss, sum(pss_kb(p) for p in pids))
                for p in pids:
                    peak_hwm[p] = max(peak_hwm.get(p, 0), status_kb(p, "VmHWM"))
            rec.on = False
            wall, t1_ns = time.monotonic() - t0, now_ns()
            procs1 = tree(launcher.pid)
            client1 = _stat(client.pid)[2] + (_stat(driver.pid)[2] if driver else 0.0)
            busy1 = machine_busy()
            load1 = os.getloadavg()
            names = {p: cmdline(p) for p in procs1}
    finally:
        stop(driver)
        stop(client)
        stop(launcher, 20.0)

    cpu = {p: (procs1[p][1] - procs0.get(p, (None, procs1[p][1]))[1]) / wall for p in procs1}
    boards = [p for p in procs1 if procs1[p][0] == "venus_simavr"]
    with rec.lock:
        truths = sorted(rec.truths)
        writes = dict(rec.writes)
    got = json.loads((logdir / "worlds.json").read_text()) if (logdir / "worlds.json").exists() else []
    shutil.rmtree(logdir, ignore_errors=True)  # (kept when the run fails: the error names it)
    worlds = sorted(w for w in got if t0_ns <= w[0] <= t1_ns)
    c2w = [(w[0] - w[1]) / 1e6 for w in worlds]
    # frames the simulator's camera should have made and did not (the physics loop late by a
    # period or more: the truths' simulated times skip one), and frames made (a truth, its
    # capture stamp) of which no world state came: the camera thread still busy with the
    # previous one, or vision skipping to a newer frame (the latest only); the last 0.3 s of
    # truths are left out, their worlds may come after the window
    sim_skipped = sum(max(0, round((b - a) * args.fps) - 1) for (a, _), (b, _) in zip(truths, truths[1:]))
    seen = {w[1] for w in got}
    vision_skipped = sum(1 for _, stamp in truths if stamp <= t1_ns - 300_000_000 and stamp not in seen)
    f2s = [(h.serial_written_ns - h.frame_published_ns) / 1e6 for h in writes.values()]
    machine = (busy1[0] - busy0[0]) / max(1, busy1[1] - busy0[1]) * os.cpu_count()
    deployment = sum(cpu.values())
    per_service = {}
    for p, c in cpu.items():
        name = "boards (venus_simavr)" if p in boards else names.get(p, "?")
        per_service[name] = per_service.get(name, 0.0) + c
    return {
        "label": args.label, "root": str(root), "seconds": round(wall, 1), "driver": args.driver,
        "worlds": len(worlds), "writes_seen": len(writes), "writes": list(writes.values()),
        "boards": len(boards),
        "capture_to_world_ms": c2w, "frame_to_serial_ms": f2s,
        "world_hz": len(worlds) / wall, "frames_dropped": vision_skipped + sim_skipped,
        "vision_skipped": vision_skipped, "sim_skipped": sim_skipped,
        "deployment_cpu_cores": deployment, "boards_cpu_cores": sum(cpu[p] for p in boards),
        "client_cpu_cores": (client1 - client0) / wall, "per_service_cores": per_service,
        "deployment_rss_mb": peak_pss / 1024, "max_service_rss_mb": max(peak_hwm.values(), default=0) / 1024,
        "rss_by_service_mb": {names.get(p, "?"): kb / 1024 for p, kb in peak_hwm.items()},
        "hops_ms_p50": hop_breakdown(worlds, writes),
        "hops_ms_p99": hop_breakdown(worlds, writes, 99),
        "load": (load0[0], load1[0]), "machine_cores_busy": machine, "others_cores": machine - deployment
        - (client1 - client0) / wall,
    }


def summary(r: dict) -> dict:
    return {
        "capture_to_world_ms_p50": pct(r["capture_to_world_ms"], 50),
        "capture_to_world_ms_p99": pct(r["capture_to_world_ms"], 99),
        "frame_to_serial_ms_p50": pct(r["frame_to_serial_ms"], 50),
        "frame_to_serial_ms_p99": pct(r["frame_to_serial_ms"], 99),
        "world_hz": round(r["world_hz"], 2),
        "frames_dropped": r["frames_dropped"],
        "deployment_cpu_cores": round(r["deployment_cpu_cores"], 3),
        "boards_cpu_cores": round(r["boards_cpu_cores"], 3),
        "deployment_rss_mb": round(r["deployment_rss_mb"], 1),
        "max_service_rss_mb": round(r["max_service_rss_mb"], 1),
        "client_cpu_cores": round(r["client_cpu_cores"], 3),
        "load_avg": round(sum(r["load"]) / 2, 2),
        "others_cores": round(r["others_cores"], 2),
    }


def report(r: dict) -> None:
    s = summary(r)
    print(f"== {r['label']} ({r['root']}), {r['seconds']:.0f} s, load average {r['load'][0]:.2f} -> {r['load'][1]:.2f}, "
          f"the machine's busy cores {r['machine_cores_busy']:.2f} (other work {r['others_cores']:.2f})")
    print(f"capture -> world at a subscriber: median {s['capture_to_world_ms_p50']} ms, p99 "
          f"{s['capture_to_world_ms_p99']} ms ({r['worlds']} world states, {s['world_hz']} Hz, "
          f"{r['frames_dropped']} frames dropped: {r['sim_skipped']} never made, {r['vision_skipped']} made without a world state)")
    if r["frame_to_serial_ms"]:
        print(f"frame published -> its command on the serial port: median {s['frame_to_serial_ms_p50']} ms, "
              f"p99 {s['frame_to_serial_ms_p99']} ms ({r['writes_seen']} writes seen in the gateway's status)")
    else:
        print("frame published -> serial write: not measurable (the deployment's messages carry no hops)")
    hops = {k: v for k, v in r["hops_ms_p50"].items() if v is not None}
    if hops:
        print("where the time goes (medians, ms): " + ", ".join(f"{k} {v}" for k, v in hops.items()))
        tails = {k: v for k, v in r.get("hops_ms_p99", {}).items() if v is not None}
        print("  and its tail (p99 of each hop, ms): " + ", ".join(f"{k} {v}" for k, v in tails.items()))
    print(f"CPU (own time, cores): deployment {s['deployment_cpu_cores']}, boards {s['boards_cpu_cores']}, "
          f"test client{' and strategy' if r['driver'] == 'strategy' else ''} {s['client_cpu_cores']}")
    print("  by service: " + ", ".join(f"{k} {v:.3f}" for k, v in sorted(r["per_service_cores"].items(),
                                                                           key=lambda kv: -kv[1])))
    print(f"memory: deployment {s['deployment_rss_mb']} MB (sum of PSS), largest process {s['max_service_rss_mb']} MB "
          f"(VmHWM); by process: " + ", ".join(f"{k} {v:.0f}" for k, v in sorted(r["rss_by_service_mb"].items(),
                                                                                  key=lambda kv: -kv[1])))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0, help="the measured window, wall seconds (default 60)")
    ap.add_argument("--warmup", type=float, default=5.0, help="seconds after the link is up, before measuring")
    ap.add_argument("--root", default=str(ROOT), help="the checkout whose deployment runs (default: this one)")
    ap.add_argument("--label", default="this checkout", help="a name for the run in the output")
    ap.add_argument("--compose", default="compose/sim.yaml", help="the compose file, relative to --root")
    ap.add_argument("--robot", default="yellow-green", help="the robot the client drives (default yellow-green)")
    ap.add_argument("--driver", choices=("client", "strategy", "none"), default="client",
                    help="what answers the world states for --robot: the test client (default), one strategy "
                         "instance (services.strategy of --root, its CPU counted as the client's), or none "
                         "(a compose file whose own strategies drive it, e.g. compose/match.yaml)")
    ap.add_argument("--fps", type=float, default=30.0, help="the simulator's camera rate (default 30)")
    ap.add_argument("--no-path-cpu", dest="path_cpu", action="store_false",
                    help="skip the path's own CPU per frame, stage by stage (measured after the run, in this "
                         "process: a few seconds; only for the deployment of this checkout)")
    ap.add_argument("--client", dest="run_client", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--record", help=argparse.SUPPRESS)  # the client: where its world arrivals go
    ap.add_argument("--no-commands", dest="commands", action="store_false", help=argparse.SUPPRESS)
    bus.add_session_arguments(ap)
    args = ap.parse_args(argv)
    if args.run_client:
        return run_client(args)
    r = measure(args)
    report(r)
    out = summary(r)
    if args.path_cpu and Path(args.root).resolve() == ROOT:
        paced, b2b = path_cpu_ms(4.0, period_s=1 / args.fps), path_cpu_ms(4.0, period_s=0.0)
        print(f"the path's own work per frame (CPU ms on one thread, waits for a core not counted; medians), paced "
              f"a frame every {paced['paced_ms']} ms as deployed [back to back]: "
              + ", ".join(f"{k} {paced[k]} [{b2b[k]}]" for k in PATH_STAGES)
              + f"; {paced['sum']} [{b2b['sum']}] in all: the least capture -> world takes here before the hops "
              f"between processes (and after publishing, off the latency: the simulator's next noisy background "
              f"{paced['sim_prepare']} [{b2b['sim_prepare']}], vision's work for later frames {paced['vision_after']} "
              f"[{b2b['vision_after']}])")
        out["path_cpu_ms"] = paced["sum"]
        out["path_cpu_ms_back_to_back"] = b2b["sum"]
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

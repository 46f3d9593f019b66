"""The hops between processes, variant against variant: how a sample is handed from Zenoh to a
service's code, and what that costs per hop.

A paced probe shaped like the deployment's path: a router (services.router, as deployed), a
"camera" process putting a 56 KB CameraFrame at 30 Hz, a "vision" process taking each frame,
working `--work-ms` on it and putting a ~1 KB WorldState, a "client" process answering each world
state with a MotionCommand, and the camera process taking the command back: three hops, each
stamped on this machine's wall clock as the deployment stamps them (Hops: published before the
put, received after the decode). Every process uses venus.bus.Node.

The receiving side is the variant (`--variants`, run one after the other in rounds, so a change
in the machine's load hits them alike):
- latest: `node.latest(...)` + `wait()` in the main thread (whatever venus.bus.Latest does now);
- callback: `node.subscribe(...)`: the service's code on Zenoh's callback thread;
- ring: a bare `zenoh.handlers.RingChannel(1)` subscriber, the main thread blocking in `recv()`
  (Rust wakes it: no Python on Zenoh's thread, no threading.Event);
- fifo: the same with a FifoChannel(4).
`--switch S` sets sys.setswitchinterval in the three processes (venus.bus sets 0.0005);
`--mode client` sends every sample through the router (the deployment's peers may link to each
other directly: the probe prints who is linked to whom).

    .venv/bin/python bench/hops.py [--seconds 10] [--rounds 2] [--variants latest,callback,ring]

Prints each variant's hop medians and p99 (ms) and ends with one JSON line of them.

Measured here (2 x 6 s a variant, load 2.1 -> 1.1; frame / world / command hop, median and p99,
ms): latest 1.22/2.44, 0.85/2.43, 0.54/1.74; callback 1.07/2.17, 0.76/1.98, 0.46/2.30; ring
1.05/2.01, 0.69/1.50, 0.44/1.08. A bare RingChannel saves 0.1-0.17 ms a hop over Latest (one
thread woken, by Rust, with no GIL to hand over), but zenoh-python 1.10.2's `recv()` has no
timeout, holds off signal handlers until a sample comes, and its subscriber cannot be undeclared
from another thread while it blocks ("Already borrowed"): Latest.wait(timeout) cannot use it as
it is. A switch interval of 5 ms instead of venus.bus's 0.5 ms cost nothing visible here (the
receivers idle between frames); client mode (every sample through the router) 0.05-0.1 ms a hop
more than peers, which link to each other directly. Bare zenoh put -> callback between two
processes at 30 Hz took 0.9-1.2 ms round trip on this machine (a pipe's: 0.09 ms): most of
each hop is Zenoh's own threads and wake-ups, not the Python side.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import msgspec  # noqa: E402
import zenoh  # noqa: E402

from schemas import codec, keys  # noqa: E402
from schemas.messages import Ball, CameraFrame, Hops, MotionCommand, Robot, WorldState, now_ns  # noqa: E402
from venus import bus, child  # noqa: E402
from venus.measure import free_port, pct, wait_port  # noqa: E402

FRAME_BYTES = 56_000
HOPS = ("frame_to_vision", "world_to_client", "command_to_sink")
VARIANTS = ("latest", "callback", "ring", "fifo")


def world_for(frame: CameraFrame, hops: Hops) -> WorldState:
    robots = [Robot(team=t, marker=k, x=0.1 * i, y=0.2, heading=1.0, vx=0.1, vy=0.1, visible=True, px=100.0 + i,
                    py=200.0) for i, (t, k) in enumerate([("yellow", "green"), ("yellow", "pink"),
                                                          ("blue", "green"), ("blue", "pink")])]
    return WorldState(stamp_ns=frame.stamp_ns, frame_seq=frame.seq, ball=Ball(x=0.3, y=0.1, visible=True, px=320.0,
                                                                           py=240.0), robots=robots, hops=hops)


def receive(node: bus.Node, variant: str, topic, on_msg, **params) -> None:
    """Hand each message of `topic` to `on_msg(msg)` the variant's way until it returns True (the
    run's last message: the camera's stop frame and what answers it)."""
    done = threading.Event()

    def take(msg) -> None:
        if on_msg(msg):
            done.set()

    if variant == "callback":
        sub = node.subscribe(topic, lambda msg, key: take(msg), **params)
        while not done.is_set() and node.running:
            done.wait(0.1)
        node.undeclare(sub)
        return
    if variant == "latest":
        latest = node.latest(topic, **params)
        while not done.is_set() and node.running:
            msg = latest.wait(0.2)
            if msg is not None:
                take(msg)
        node.undeclare(latest)
        return
    handler = zenoh.handlers.RingChannel(1) if variant == "ring" else zenoh.handlers.FifoChannel(4)
    sub = node.session.declare_subscriber(node.pattern(topic, **params), handler)
    try:
        while not done.is_set():
            take(codec.decode(sub.recv().payload.to_bytes(), topic.type))
    finally:
        sub.undeclare()


def busy(ms: float) -> None:
    """Work of `ms` of CPU on this thread, in Python (holding the GIL, as much of a service's does)."""
    end = time.thread_time() + ms / 1000.0
    while time.thread_time() < end:
        pass


STOP = "stop"  # the camera_id of the last frame, and what answers it


def run_role(args: argparse.Namespace) -> int:
    opts = bus.SessionOptions(mode=args.mode, connect=[args.router], namespace=args.namespace)
    with bus.Node(f"hops_{args.role}", opts, heartbeat=False, switch_interval_s=args.switch or 0.0005) as node:
        if args.role == "vision":
            pub = node.publisher(keys.WORLD)

            def on_frame(frame: CameraFrame) -> bool:
                got = now_ns()
                busy(args.work_ms)
                hops = msgspec.structs.replace(frame.hops, frame_received_ns=got, world_published_ns=now_ns())
                world = world_for(frame, hops)
                world.camera_id = frame.camera_id
                pub.put(world)
                return frame.camera_id == STOP

            print("ready", flush=True)
            receive(node, args.variant, keys.CAMERA_FRAME, on_frame, camera="*")
        elif args.role == "client":
            pub = node.publisher(keys.ROBOT_CMD, robot="yellow-green")

            def on_world(world: WorldState) -> bool:
                hops = msgspec.structs.replace(world.hops, world_received_ns=now_ns(), command_sent_ns=now_ns())
                pub.put(MotionCommand(stamp_ns=world.stamp_ns, source=world.camera_id, seq=world.frame_seq,
                                      speed=0.2, hops=hops))
                return world.camera_id == STOP

            print("ready", flush=True)
            receive(node, args.variant, keys.WORLD, on_world)
        else:  # the camera: puts frames on a thread, takes the commands back in the main thread
            pubs = {c: node.publisher(keys.CAMERA_FRAME, camera=c) for c in ("hops", STOP)}
            data = os.urandom(FRAME_BYTES)
            got: list[list[int]] = []
            t_measure = time.monotonic() + args.warmup
            t_end = t_measure + args.seconds

            def frames() -> None:
                period, seq, t0 = 1.0 / 30, 0, time.monotonic()
                while node.running:
                    seq += 1
                    cam = "hops" if time.monotonic() < t_end else STOP
                    stamp = now_ns()
                    pubs[cam].put(CameraFrame(stamp_ns=stamp, camera_id=cam, seq=seq, width_px=640, height_px=480,
                                              data=data, hops=Hops(capture_ns=stamp, frame_published_ns=now_ns())))
                    if cam == STOP and not node.sleep(0.5):  # (again, until it is answered)
                        return
                    node.sleep(max(0.0, t0 + seq * period - time.monotonic()))

            def on_cmd(cmd: MotionCommand) -> bool:
                if cmd.source == STOP:
                    return True
                if time.monotonic() >= t_measure:
                    h = cmd.hops
                    got.append([h.frame_published_ns, h.frame_received_ns, h.world_published_ns,
                                h.world_received_ns, h.command_sent_ns, now_ns()])
                return False

            pubs["hops"].wait_matched(10.0)
            node.spawn(frames, "frames")
            receive(node, args.variant, keys.ROBOT_CMD, on_cmd, robot="yellow-green")
            info = node.session.info
            print(json.dumps({"got": got, "routers": len(info.routers_zid()), "peers": len(info.peers_zid())}),
                  flush=True)
            node.stop()
    return 0


def run_variant(variant: str, args: argparse.Namespace, router: str, ns: str) -> dict:
    common = ["--router", router, "--namespace", ns, "--variant", variant, "--mode", args.mode,
              "--switch", str(args.switch), "--work-ms", str(args.work_ms), "--warmup", str(args.warmup)]
    procs = []
    try:
        for role in ("vision", "client"):
            p = subprocess.Popen([sys.executable, __file__, "--role", role] + common,
                                 cwd=ROOT, stdout=subprocess.PIPE, text=True)
            procs.append(p)
            if p.stdout.readline().strip() != "ready":
                raise SystemExit(f"hops: the {role} process did not start")
        cam = subprocess.Popen([sys.executable, __file__, "--role", "camera", "--seconds", str(args.seconds)] + common, cwd=ROOT, stdout=subprocess.PIPE, text=True)
        procs.append(cam)
        out = json.loads(cam.stdout.readline())
    finally:
        for p in reversed(procs):
            child.end(p, grace_s=10.0)
    rows = out["got"]
    ms = {name: [(r[b] - r[a]) / 1e6 for r in rows] for name, (a, b) in
          zip(HOPS + ("vision_work", "client_work", "loop"), ((0, 1), (2, 3), (4, 5), (1, 2), (3, 4), (0, 5)))}
    return {"variant": variant, "n": len(rows), "links": {"routers": out["routers"], "peers": out["peers"]},
            "p50": {k: round(pct(v, 50), 3) for k, v in ms.items()},
            "p99": {k: round(pct(v, 99), 3) for k, v in ms.items()}, "ms": ms}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="measured seconds per variant and round (default 10)")
    ap.add_argument("--rounds", type=int, default=2, help="rounds over the variants (default 2)")
    ap.add_argument("--variants", default="latest,callback,ring", help=f"comma-separated, of {', '.join(VARIANTS)}")
    ap.add_argument("--mode", choices=("peer", "client"), default="peer", help="the three processes' Zenoh mode")
    ap.add_argument("--switch", type=float, default=0.0, help="sys.setswitchinterval (0: venus.bus's default)")
    ap.add_argument("--work-ms", type=float, default=3.0, help="vision's CPU per frame, in Python (default 3)")
    ap.add_argument("--warmup", type=float, default=1.0, help=argparse.SUPPRESS)
    ap.add_argument("--role", choices=("camera", "vision", "client"), help=argparse.SUPPRESS)
    ap.add_argument("--variant", help=argparse.SUPPRESS)
    ap.add_argument("--router", help=argparse.SUPPRESS)
    ap.add_argument("--namespace", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role:
        return run_role(args)
    variants = args.variants.split(",")
    port = free_port()
    router_ep, ns = f"tcp/127.0.0.1:{port}", f"venus/hops{port}"
    router = subprocess.Popen([sys.executable, "-m", "services.router", "--listen", router_ep, "--namespace", ns],
                              cwd=ROOT, stderr=subprocess.DEVNULL)
    results: dict[str, dict] = {}
    load0 = os.getloadavg()[0]
    try:
        if not wait_port(port, 20):
            raise SystemExit("hops: the router did not come up")
        for _ in range(args.rounds):
            for v in variants:
                r = run_variant(v, args, router_ep, ns)
                acc = results.setdefault(v, {"n": 0, "ms": {k: [] for k in r["ms"]}, "links": r["links"]})
                acc["n"] += r["n"]
                for k, xs in r["ms"].items():
                    acc["ms"][k].extend(xs)
    finally:
        child.end(router, grace_s=10.0)
    load1 = os.getloadavg()[0]
    print(f"== {args.rounds} x {args.seconds:g} s per variant, mode {args.mode}, switch interval "
          f"{args.switch or 'venus.bus default'}, vision work {args.work_ms:g} ms, load {load0:.2f} -> {load1:.2f}")
    summary = {}
    for v, r in results.items():
        p50 = {k: round(pct(xs, 50), 3) for k, xs in r["ms"].items()}
        p99 = {k: round(pct(xs, 99), 3) for k, xs in r["ms"].items()}
        print(f"{v:9} n={r['n']:4d} links {r['links']}: " + ", ".join(f"{k} {p50[k]}/{p99[k]}" for k in p50)
              + "  (ms, median/p99)")
        summary[v] = {"n": r["n"], **{f"{k}_p50": p50[k] for k in HOPS}, **{f"{k}_p99": p99[k] for k in HOPS},
                      "loop_p50": p50["loop"], "loop_p99": p99["loop"]}
    print(json.dumps({"mode": args.mode, "switch": args.switch, "work_ms": args.work_ms,
                      "load": round((load0 + load1) / 2, 2), "variants": summary}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

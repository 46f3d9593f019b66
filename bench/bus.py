"""Bus benchmark: a world state and a 640x480 JPEG frame between two processes over Zenoh.

    .venv/bin/python bench/bus.py [--count N]

A router process, a sink process and this process (the publisher), all on loopback. Phases:
- raw: bare zenoh put -> bare callback of the same bytes (the baseline, no Venus layer);
- world: a WorldState through venus.bus (encode, put, decode + validate, callback), paced;
- burst: WorldStates back to back (messages per second received);
- frame: CameraFrames carrying a 640x480 JPEG, at 30 Hz.
Latency is publish -> callback on one machine's wall clock. It also times the codec alone:
msgspec's typed decode (with validation) beside msgpack's untyped unpackb.
The last line is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import resource
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cv2  # noqa: E402
import msgpack  # noqa: E402
import numpy as np  # noqa: E402
import zenoh  # noqa: E402

from schemas import codec, keys  # noqa: E402
from schemas import messages as m  # noqa: E402
from venus import bus  # noqa: E402
from venus.measure import free_port, pct  # noqa: E402

NS = "venus/bench"
RAW_NS = "venus/benchraw"  # its own key, so no bare payload reaches a typed subscriber


def world_sample() -> m.WorldState:
    robots = [m.Robot(team=t, marker=k, x=0.1 * i, y=0.2, heading=1.0, vx=0.1, vy=0.1, visible=True, px=100.0,
                      py=200.0) for i, (t, k) in enumerate([("yellow", "green"), ("yellow", "pink"),
                                                            ("blue", "green"), ("blue", "pink")])]
    return m.WorldState(frame_seq=1, ball=m.Ball(x=0.3, y=0.1, visible=True, px=320.0, py=240.0), robots=robots)


def jpeg_640() -> bytes:
    rng = np.random.default_rng(1)
    img = np.full((480, 640, 3), (40, 110, 60), np.uint8)
    cv2.rectangle(img, (38, 23), (613, 454), (230, 230, 230), 2)
    for _ in range(8):
        c = tuple(int(v) for v in rng.integers(40, 600, 2))
        cv2.circle(img, c, 12, tuple(int(v) for v in rng.integers(0, 255, 3)), -1)
    img = cv2.add(img, rng.integers(0, 12, img.shape, dtype=np.uint8))
    return cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 80])[1].tobytes()


# --------------------------------------------------------------------------- sink (a child process)


def run_sink(args: argparse.Namespace) -> int:
    opts = bus.SessionOptions(connect=[args.router], namespace=NS)
    lat_us: list[float] = []
    first_last = [0.0, 0.0]

    def record(stamp_ns: int) -> None:
        now = time.time_ns()
        lat_us.append((now - stamp_ns) / 1000.0)
        if len(lat_us) == 1:
            first_last[0] = time.monotonic()
        first_last[1] = time.monotonic()

    with bus.Node("benchsink", opts, heartbeat=False) as node:
        if args.phase == "raw":
            sub = node.session.declare_subscriber(keys.WORLD.key(RAW_NS),
                                                  lambda s: record(int.from_bytes(s.payload.to_bytes()[:8], "little")))
        elif args.phase == "frame":
            sub = node.subscribe(keys.CAMERA_FRAME, lambda msg, key: record(msg.stamp_ns), camera="bench")
        else:
            sub = node.subscribe(keys.WORLD, lambda msg, key: record(msg.stamp_ns))
        print("ready", flush=True)
        deadline = time.monotonic() + args.timeout
        while len(lat_us) < args.count and time.monotonic() < deadline:
            if lat_us and time.monotonic() - first_last[1] > 3.0:
                break  # the rest were dropped
            time.sleep(0.01)
        sub.undeclare()
    duration = max(first_last[1] - first_last[0], 1e-9)
    print(json.dumps({"received": len(lat_us), "p50_us": pct(lat_us, 50), "p99_us": pct(lat_us, 99),
                      "per_s": (len(lat_us) - 1) / duration if len(lat_us) > 1 else 0.0,
                      "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}), flush=True)
    return 0


# --------------------------------------------------------------------------- publisher (this process)


def run_phase(phase: str, router: str, count: int, rate_hz: float | None) -> dict:
    sink = subprocess.Popen([sys.executable, __file__, "--sink", phase, "--router", router, "--count", str(count)],
                            stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert sink.stdout.readline().strip() == "ready"
        opts = bus.SessionOptions(connect=[router], namespace=NS)
        world = world_sample()
        frame = m.CameraFrame(camera_id="bench", width_px=640, height_px=480, encoding="jpeg", data=jpeg_640())
        with bus.Node("benchpub", opts, heartbeat=False) as node:
            if phase == "raw":
                raw = node.session.declare_publisher(keys.WORLD.key(RAW_NS), congestion_control=zenoh.CongestionControl.BLOCK)
                matched = lambda: raw.matching_status.matching  # noqa: E731
                body = codec.encode(world)

                def send() -> None:
                    raw.put(time.time_ns().to_bytes(8, "little") + body)
            else:
                topic, params, msg = ((keys.CAMERA_FRAME, {"camera": "bench"}, frame) if phase == "frame"
                                      else (keys.WORLD, {}, world))
                pub = node.publisher(topic, **params)
                matched = lambda: pub.matched  # noqa: E731

                def send() -> None:
                    msg.stamp_ns = time.time_ns()
                    pub.put(msg)
            deadline = time.monotonic() + 10
            while not matched() and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(0.3)  # the direct peer link settles
            t0 = time.monotonic()
            for i in range(count):
                send()
                if rate_hz:
                    pause = t0 + (i + 1) / rate_hz - time.monotonic()
                    if pause > 0:
                        time.sleep(pause)
        out = json.loads(sink.stdout.readline())
        out["sent"] = count
        out["pub_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        return out
    finally:
        if sink.poll() is None:
            sink.terminate()
        sink.wait(10)


def codec_figures(n: int = 20000) -> dict:
    data = codec.encode(world_sample())
    dec = codec._decoder(m.WorldState)
    for _ in range(1000):
        dec.decode(data)
        msgpack.unpackb(data)
    t = time.perf_counter()
    for _ in range(n):
        dec.decode(data)
    typed = (time.perf_counter() - t) / n * 1e6
    t = time.perf_counter()
    for _ in range(n):
        msgpack.unpackb(data)
    untyped = (time.perf_counter() - t) / n * 1e6
    return {"msgspec_decode_us": typed, "msgpack_unpackb_us": untyped, "world_bytes": len(data)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=2000, help="messages in the latency phases")
    parser.add_argument("--sink", help=argparse.SUPPRESS)
    parser.add_argument("--router", help=argparse.SUPPRESS)
    parser.add_argument("--timeout", type=float, default=60.0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.sink:
        args.phase = args.sink
        return run_sink(args)

    port = free_port()
    router_ep = f"tcp/127.0.0.1:{port}"
    router = subprocess.Popen([sys.executable, "-m", "services.router", "--listen", router_ep, "--namespace", NS],
                              cwd=ROOT, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 10
        while socket.socket().connect_ex(("127.0.0.1", port)) != 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        raw = run_phase("raw", router_ep, args.count, rate_hz=500)
        world = run_phase("world", router_ep, args.count, rate_hz=500)
        burst = run_phase("burst", router_ep, max(args.count * 10, 20000), rate_hz=None)
        frame = run_phase("frame", router_ep, 300, rate_hz=30)
    finally:
        router.terminate()
        router.wait(10)
    cod = codec_figures()

    print(f"codec: WorldState {cod['world_bytes']} bytes; msgspec typed decode+validate "
          f"{cod['msgspec_decode_us']:.2f} us vs msgpack.unpackb (untyped, no validation) {cod['msgpack_unpackb_us']:.2f} us")
    for name, r in (("raw zenoh (baseline)", raw), ("world state", world), ("frame 640x480 JPEG", frame)):
        print(f"{name:22} publish->callback p50 {r['p50_us']:8.1f} us  p99 {r['p99_us']:8.1f} us"
              f"  received {r['received']}")
    print(f"world state burst: {burst['per_s']:.0f} msgs/s received ({burst['received']} of {burst['sent']} sent back "
          f"to back; state publishers drop rather than block when the link is full)")
    print(f"venus layer / raw zenoh p50 ratio: {world['p50_us'] / raw['p50_us']:.2f}")
    rss = max(r["rss_mb"] for r in (raw, world, burst, frame))
    pub_rss = max(r["pub_rss_mb"] for r in (raw, world, burst, frame))
    print(f"peak RSS: sink {rss:.0f} MB, publisher {pub_rss:.0f} MB")
    print(f"target world p50 <= 300 us: {'met' if world['p50_us'] <= 300 else 'NOT met'}")
    print(json.dumps({"world_p50_us": round(world["p50_us"], 1), "world_p99_us": round(world["p99_us"], 1),
                      "world_msgs_per_s": round(burst["per_s"]), "frame_p50_us": round(frame["p50_us"], 1),
                      "raw_p50_us": round(raw["p50_us"], 1), "frame_p99_us": round(frame["p99_us"], 1),
                      "msgspec_decode_us": round(cod["msgspec_decode_us"], 2),
                      "msgpack_unpackb_us": round(cod["msgpack_unpackb_us"], 2),
                      "sink_rss_mb": round(rss, 1), "pub_rss_mb": round(pub_rss, 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

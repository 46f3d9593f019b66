"""`venus topic list|echo|hz|delay|pub`: the ros2 topic verbs, over Venus's registry and Zenoh."""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import threading
import time
from collections import deque

import msgspec
import yaml
import zenoh

from schemas import codec, keys
from schemas.messages import Heartbeat, Message, now_ns
from venus import bus


def add_parsers(sub: argparse._SubParsersAction) -> None:
    topic = sub.add_parser("topic", help="inspect and publish topics")
    verbs = topic.add_subparsers(dest="verb", required=True)

    p = verbs.add_parser("list", help="keys seen on the bus, their types, live publishers and the registry's")
    p.add_argument("-t", "--show-types", action="store_true", help="show each key's message type")
    p.add_argument("-v", "--verbose", action="store_true", help="also the registry's topics not seen")
    p.add_argument("--timeout", type=float, default=1.0, help="seconds to listen for keys (default 1)")
    p.set_defaults(func=cmd_list)

    p = verbs.add_parser("echo", help="print decoded messages, `---` between them")
    p.add_argument("key", help="a registry name (world), a key relative to the namespace, or a full key")
    p.add_argument("--once", action="store_true", help="print one message and exit")
    p.add_argument("--field", help="print only this field, e.g. ball.x or robots.0.heading")
    p.add_argument("--no-arr", action="store_true", help="do not print arrays and bytes, only their size")
    p.add_argument("--timeout", type=float, default=None, help="give up after this many seconds")
    p.set_defaults(func=cmd_echo)

    p = verbs.add_parser("hz", help="print the average rate of a key, as ros2 topic hz does")
    p.add_argument("key")
    p.add_argument("--window", "-w", type=int, default=10000, help="samples kept for the statistics")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.set_defaults(func=cmd_hz)

    p = verbs.add_parser("delay", help="how old messages are on arrival (by their stamp_ns, the capture they "
                                       "rest on) and where the time went (their hops), as ros2 topic delay")
    p.add_argument("key")
    p.add_argument("--window", "-w", type=int, default=10000, help="messages kept for the statistics")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.set_defaults(func=cmd_delay)

    p = verbs.add_parser("pub", help="publish a message given as YAML")
    p.add_argument("key")
    p.add_argument("values", nargs="?", default="{}", help="the message's fields as YAML, e.g. '{stop: true}'")
    p.add_argument("--rate", "-r", type=float, default=1.0, help="publishing rate in Hz (default 1)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--once", "-1", action="store_true", help="publish one message and exit")
    g.add_argument("--times", "-t", type=int, default=0, help="publish this many messages and exit")
    p.add_argument("--wait-matching", type=float, default=1.0,
                   help="seconds to wait for a subscriber before the first message (default 1)")
    p.set_defaults(func=cmd_pub)

    for verb in verbs.choices.values():
        bus.add_session_arguments(verb)


# --------------------------------------------------------------------------- helpers


def _node(args: argparse.Namespace) -> bus.Node:
    return bus.Node("venus-cli", bus.SessionOptions.from_args(args), heartbeat=False)


def _resolve(args: argparse.Namespace) -> tuple[keys.Topic | None, str]:
    ns = keys.check_namespace(args.namespace)
    found = keys.resolve(ns, args.key)
    if found is not None:
        topic, key_expr, _ = found
        return topic, key_expr
    if any(c in args.key for c in "*$"):
        return None, args.key
    if not args.key.startswith(ns + "/"):
        return None, f"{ns}/{args.key.strip('/')}"
    return None, args.key


def _plain(value: object, no_arr: bool) -> object:
    """Builtins fit for YAML: bytes shown by size, arrays too with --no-arr."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        return f"<{len(value)} bytes>"
    if isinstance(value, dict):
        return {k: _plain(v, no_arr) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        if no_arr and len(value) > 0 and not isinstance(value[0], dict):
            return f"<array of {len(value)}>"
        return [_plain(v, no_arr) for v in value]
    return value


def _pick(value: object, path: str) -> object:
    for part in path.split("."):
        if isinstance(value, dict):
            if part not in value:
                raise KeyError(part)
            value = value[part]
        elif isinstance(value, (list, tuple)):
            value = value[int(part)]
        else:
            raise KeyError(part)
    return value


def format_message(msg: object, field: str | None = None, no_arr: bool = False) -> str:
    """A message as YAML-like text, as `ros2 topic echo` prints it."""
    data = msgspec.to_builtins(msg, builtin_types=(bytes,)) if isinstance(msg, msgspec.Struct) else msg
    if field:
        data = _pick(data, field)
    data = _plain(data, no_arr)
    if not isinstance(data, (dict, list)):
        return f"{data}"
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, width=120).rstrip()


def _decode_any(topic: keys.Topic | None, payload: bytes) -> object:
    if topic is not None:
        return codec.decode(payload, topic.type)
    return msgspec.msgpack.decode(payload)


# --------------------------------------------------------------------------- verbs


def cmd_echo(args: argparse.Namespace) -> int:
    topic, key_expr = _resolve(args)
    done = threading.Event()
    printed = 0
    bad = 0
    lock = threading.Lock()

    def on_sample(sample: zenoh.Sample) -> None:
        nonlocal printed, bad
        try:
            msg = _decode_any(topic, sample.payload.to_bytes())
            text = format_message(msg, args.field, args.no_arr)
        except (codec.DecodeError, msgspec.DecodeError) as exc:
            with lock:
                bad += 1
            print(f"# {sample.key_expr}: undecodable payload: {exc}", file=sys.stderr, flush=True)
            return
        except (KeyError, IndexError, ValueError) as exc:
            print(f"# {sample.key_expr}: no field {args.field!r} ({exc})", file=sys.stderr, flush=True)
            done.set()
            return
        with lock:
            if done.is_set():
                return
            if topic is not None and "*" in key_expr:
                print(f"# {sample.key_expr}")
            print(text)
            print("---", flush=True)
            printed += 1
            if args.once:
                done.set()

    with _node(args) as node:
        sub = node.session.declare_subscriber(key_expr, on_sample)
        deadline = None if args.timeout is None else time.monotonic() + args.timeout
        while node.running and not done.is_set():
            if deadline is not None and time.monotonic() > deadline:
                break
            done.wait(0.1)
        sub.undeclare()
    if args.once and printed == 0:
        print(f"no message on {key_expr}", file=sys.stderr)
        return 1
    return 0


class RateStats:
    """Inter-arrival statistics over a window, as `ros2 topic hz` computes them."""

    def __init__(self, window: int) -> None:
        self.times: deque[float] = deque(maxlen=window + 1)
        self.lock = threading.Lock()

    def add(self, t: float) -> None:
        with self.lock:
            self.times.append(t)

    def report(self) -> str | None:
        with self.lock:
            times = list(self.times)
        if len(times) < 2:
            return None
        gaps = [b - a for a, b in zip(times, times[1:])]
        mean = statistics.fmean(gaps)
        std = math.sqrt(statistics.fmean([(g - mean) ** 2 for g in gaps]))
        rate = 1.0 / mean if mean > 0 else 0.0
        return (f"average rate: {rate:.3f}\n"
                f"\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s std dev: {std:.5f}s window: {len(gaps) + 1}")


def _report_every_second(args: argparse.Namespace, key_expr: str, on_sample, report) -> int:
    """Subscribe `on_sample` to key_expr and print `report()` once a second (as `ros2 topic hz` and
    `delay` do), until Ctrl-C or --duration."""
    with _node(args) as node:
        sub = node.session.declare_subscriber(key_expr, on_sample)
        start = time.monotonic()
        while node.sleep(1.0):
            text = report()
            print(text if text else f"no new messages on {key_expr}", flush=True)
            if args.duration is not None and time.monotonic() - start >= args.duration:
                break
        sub.undeclare()
    return 0


def cmd_hz(args: argparse.Namespace) -> int:
    _, key_expr = _resolve(args)
    stats = RateStats(args.window)
    return _report_every_second(args, key_expr, lambda s: stats.add(time.monotonic()), stats.report)


# each hop of a Hops record, named by where the time went: the field it ends at
HOP_NAMES = {"frame_published_ns": "camera", "frame_received_ns": "to vision", "world_published_ns": "vision",
             "world_received_ns": "to source", "command_sent_ns": "source", "command_received_ns": "to gateway",
             "serial_written_ns": "gateway to serial"}


class DelayStats:
    """Ages on arrival (now - stamp_ns) and, for messages carrying hops, each hop's time, over a
    window; a path already counted (the same capture in a later RobotStatus) is not counted again."""

    def __init__(self, window: int) -> None:
        self.ages: deque[float] = deque(maxlen=window)
        self.hops: dict[str, deque[float]] = {name: deque(maxlen=window) for name in (*HOP_NAMES, "total")}
        self.seen: deque[int] = deque(maxlen=64)
        self.lock = threading.Lock()

    def add(self, msg: Message, now: int) -> None:
        with self.lock:
            self.ages.append((now - msg.stamp_ns) / 1e9)
            hops = getattr(msg, "hops", None)
            if hops is None or not hops.capture_ns or hops.capture_ns in self.seen:
                return
            self.seen.append(hops.capture_ns)
            prev = hops.capture_ns
            for name in HOP_NAMES:
                t = getattr(hops, name)
                if t:
                    self.hops[name].append((t - prev) / 1e9)
                    prev = t
            self.hops["total"].append((prev - hops.capture_ns) / 1e9)

    def report(self) -> str | None:
        with self.lock:
            ages = list(self.ages)
            hops = {k: statistics.median(v) for k, v in self.hops.items() if v}
        if not ages:
            return None
        mean = statistics.fmean(ages)
        std = math.sqrt(statistics.fmean([(a - mean) ** 2 for a in ages]))
        text = (f"average delay: {mean:.3f}\n"
                f"\tmin: {min(ages):.3f}s max: {max(ages):.3f}s std dev: {std:.5f}s window: {len(ages)}")
        if hops:
            total = hops.pop("total")
            text += ("\n\thops (median ms): " + ", ".join(f"{HOP_NAMES[k]} {v * 1e3:.2f}" for k, v in hops.items())
                     + f"; capture to the last hop {total * 1e3:.2f}")
        return text


def cmd_delay(args: argparse.Namespace) -> int:
    topic, key_expr = _resolve(args)
    if topic is None:
        print(f"venus topic delay: {args.key!r} is not a key of the registry (see `venus topic list -v`)",
              file=sys.stderr)
        return 2
    stats = DelayStats(args.window)

    def on_sample(sample: zenoh.Sample) -> None:
        now = now_ns()
        try:
            stats.add(codec.decode(sample.payload.to_bytes(), topic.type), now)
        except codec.DecodeError:
            pass  # not a message of this type: no age to tell

    return _report_every_second(args, key_expr, on_sample, stats.report)


def _parse_values(topic: keys.Topic, text: str) -> Message:
    data = yaml.safe_load(text) if text.strip() else {}
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise codec.DecodeError(f"expected a YAML mapping of {topic.type.__name__} fields, got {text!r}")
    return codec.from_builtins(data, topic.type)


def cmd_pub(args: argparse.Namespace) -> int:
    topic, key_expr = _resolve(args)
    if topic is None or "*" in key_expr:
        print(f"venus topic pub: {args.key!r} is not a concrete key of the registry "
              f"(see `venus topic list -v`)", file=sys.stderr)
        return 2
    try:
        template = _parse_values(topic, args.values)
    except (codec.DecodeError, yaml.YAMLError) as exc:
        print(f"venus topic pub: {exc}", file=sys.stderr)
        return 2
    fixed_stamp = "stamp_ns" in (yaml.safe_load(args.values) or {})
    count = 1 if args.once else args.times
    period = 1.0 / args.rate if args.rate > 0 else 1.0
    with _node(args) as node:
        pub = node.session.declare_publisher(key_expr)
        deadline = time.monotonic() + args.wait_matching
        while time.monotonic() < deadline and node.running and not pub.matching_status.matching:
            time.sleep(0.01)
        sent = 0
        next_t = time.monotonic()
        while node.running:
            msg = template if fixed_stamp else msgspec.structs.replace(template, stamp_ns=now_ns())
            pub.put(codec.encode(msg))
            sent += 1
            print(f"publishing #{sent}: {msgspec.to_builtins(msg, builtin_types=(bytes,)) if sent == 1 else ''}".rstrip(),
                  flush=True)
            if count and sent >= count:
                break
            next_t += period
            if not node.sleep(max(0.0, next_t - time.monotonic())):
                break
        time.sleep(0.05)  # let the last sample leave before the session closes
        pub.undeclare()
    return 0


def live_instances(node: bus.Node, timeout_s: float) -> list[Heartbeat]:
    """Every service instance that answers for its heartbeat now (bus.Node's queryable): what it
    is, and the keys it publishes on."""
    found = []
    for reply in node.session.get(keys.HEARTBEAT.pattern(node.namespace), timeout=timeout_s):
        if reply.ok is None:
            continue
        try:
            found.append(codec.decode(reply.ok.payload.to_bytes(), Heartbeat))
        except codec.DecodeError:
            continue
    return found


def cmd_list(args: argparse.Namespace) -> int:
    """Keys seen on the bus (and those live instances say they publish on), with their live
    publishers (from the instances' heartbeats and liveliness tokens) beside the registry's."""
    ns = keys.check_namespace(args.namespace)
    seen: dict[str, int] = {}
    lock = threading.Lock()

    heard: list[Heartbeat] = []

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with lock:
            seen[key] = seen.get(key, 0) + 1
        found = keys.resolve(ns, key)
        if found and found[0] is keys.HEARTBEAT:
            # a heartbeat heard in the window counts as much as one answered on request: on a loaded
            # machine the query's replies may come after the window while the periodic ones arrived
            try:
                hb = codec.decode(sample.payload.to_bytes(), Heartbeat)
            except codec.DecodeError:
                return
            with lock:
                heard.append(hb)

    with _node(args) as node:
        sub = node.session.declare_subscriber(f"{ns}/**", on_sample)
        alive: dict[str, set[str]] = {}

        def on_token(sample: zenoh.Sample) -> None:
            parts = str(sample.key_expr).split("/")
            with lock:
                if sample.kind == zenoh.SampleKind.PUT:
                    alive.setdefault(parts[-2], set()).add(parts[-1])
                else:
                    alive.get(parts[-2], set()).discard(parts[-1])

        tokens = node.session.liveliness().declare_subscriber(keys.alive_pattern(ns), on_token, history=True)
        started = time.monotonic()
        instances = live_instances(node, args.timeout)
        node.sleep(max(0.0, args.timeout - (time.monotonic() - started)))
        tokens.undeclare()
        sub.undeclare()

    alive.pop("venus-cli", None)
    live: dict[str, list[str]] = {}
    answered = {(hb.service, hb.instance) for hb in instances}
    with lock:
        instances += [hb for hb in heard if (hb.service, hb.instance) not in answered]
    for hb in {(hb.service, hb.instance): hb for hb in instances}.values():
        if hb.service == "venus-cli" or hb.instance not in alive.get(hb.service, {hb.instance}):
            continue
        for key in hb.publishes:
            live.setdefault(key, []).append(f"{hb.service}/{hb.instance}")
    rows = []
    for key in sorted(set(seen) | set(live)):
        found = keys.resolve(ns, key)
        type_name = found[0].type.__name__ if found else "?"
        publishers = ", ".join(sorted(live.get(key, []))) or "none that says so"
        rows.append((key, type_name, f"live: {publishers}  registry: {found[0].publisher if found else '?'}"))
    if args.verbose:
        for t in keys.TOPICS:
            if not any(keys.resolve(ns, k) and keys.resolve(ns, k)[0] is t for k in set(seen) | set(live)):
                rows.append((t.pattern(ns), t.type.__name__, f"not seen  registry: {t.publisher}"))
    for key, type_name, publishers in rows:
        print(f"{key} [{type_name}]  {publishers}" if args.show_types else f"{key}")
    if any(alive.values()):
        print("alive: " + ", ".join(f"{svc} ({len(inst)})" for svc, inst in sorted(alive.items()) if inst))
    return 0
"""`venus record [TOPICS...] -o FILE.mcap`: the bus into an MCAP file, as `ros2 bag record` does.

Zenoh's callbacks only stamp each sample with its arrival time and queue it; one writer thread
validates it, writes it as JSON and closes the chunks, so a slow disk or a chunk's compression
never holds up the network threads. Ctrl-C or SIGTERM drain the queue and write the summary.
"""
from __future__ import annotations

import argparse
import collections
import errno
import math
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

import zenoh

from schemas import keys
from schemas.messages import VisionControl, now_ns
from venus import bus
from venus.bag import progress
from venus.bag.topics import NOT_BY_DEFAULT, TopicError, resolve_subscriptions
from venus.bag.writer import COMPRESSIONS, DEFAULT_CHUNK_BYTES, DEFAULT_CHUNK_S, BagWriter, RecordError

TICK_S = 0.2  # how often the writer thread closes an old chunk and flushes
QUIET_HINT_S = 3.0  # say so when nothing but our own messages has come in by then
CALIBRATION_ASKS = 10  # how many times a recording of vision_calibration asks vision for it
CALIBRATION_ASK_PERIOD_S = 1.0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "record", help="record topics into an MCAP file (open it in Foxglove or Lichtblick)",
        description="Record topics into an MCAP file: one channel per key, JSON messages with their "
                    "JSON Schemas, log time = arrival, publish time = the message's stamp_ns.")
    p.add_argument("topics", nargs="*", metavar="TOPIC",
                   help="registry names (world, robot_status) or keys (robot/blue-pink/cmd); default: every "
                        f"topic but {', '.join(t.name for t in NOT_BY_DEFAULT)}")
    p.add_argument("-o", "--output", help="the MCAP file to write (default: venus_YYYY-MM-DD-HH-MM-SS.mcap)")
    p.add_argument("-a", "--all", action="store_true",
                   help=f"also record {', '.join(t.name for t in NOT_BY_DEFAULT)} (raw frames: large)")
    p.add_argument("-x", "--exclude", action="append", default=[], metavar="TOPIC",
                   help="leave out this topic or key (repeatable)")
    p.add_argument("--overwrite", action="store_true", help="replace the output file if it exists")
    p.add_argument("--compression", choices=tuple(COMPRESSIONS), default="zstd",
                   help="chunk compression (default zstd: see README, 'Recording')")
    p.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_BYTES, metavar="BYTES",
                   help=f"close a chunk at this many bytes (default {DEFAULT_CHUNK_BYTES})")
    p.add_argument("--chunk-s", type=float, default=DEFAULT_CHUNK_S, metavar="SECONDS",
                   help=f"... or when it has been open this long (default {DEFAULT_CHUNK_S:g}): at most this much "
                        "is lost if the recorder is killed")
    p.add_argument("--duration", type=float, metavar="SECONDS", help="stop after this many seconds")
    p.add_argument("--max-queue-mb", type=float, default=256.0,
                   help="samples waiting for the writer beyond this are dropped and counted (default 256)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    bus.add_session_arguments(p)
    p.set_defaults(func=cmd_record)


class Recorder:
    """Subscriptions -> a queue -> one writer thread -> BagWriter."""

    def __init__(self, node: bus.Node, writer: BagWriter, subscriptions: list[tuple[keys.Topic, str]],
                 skip_keys: set[str], max_queue_bytes: int) -> None:
        self.node = node
        self.writer = writer
        self.skip_keys = skip_keys
        self.max_queue_bytes = max_queue_bytes
        self._queue: collections.deque[tuple[str, int, bytes]] = collections.deque()
        self._queued_bytes = 0
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._done = threading.Event()  # the writer thread has stopped (drained or failed)
        self._stop_taking = False
        self.received = 0
        self.dropped = 0
        self.error: str | None = None
        self._calibration_key = (node.key(keys.VISION_CALIBRATION)
                                 if any(t is keys.VISION_CALIBRATION for t, _ in subscriptions) else None)
        self.has_calibration = False
        self._subs = [node.session.declare_subscriber(k, self._on_sample) for _, k in subscriptions]
        self._thread = threading.Thread(target=self._write_loop, name="record-writer", daemon=True)
        self._thread.start()
        # vision publishes its calibration when it changes and when asked (an empty vision_control):
        # ask, so the recording starts with the calibration in force; and ask again until one is
        # recorded, for vision's answer can beat this session's subscription to the router (CI saw
        # a recording with none while a recorder started beside it got two)
        self._ask = node.publisher(keys.VISION_CONTROL) if self._calibration_key else None
        self._asks, self._asked_at = 0, -math.inf
        self.ask_calibration()

    def ask_calibration(self, now: float | None = None) -> bool:
        """Ask vision for its calibration if none is recorded yet: at most CALIBRATION_ASKS times,
        CALIBRATION_ASK_PERIOD_S apart. True if it asked now."""
        now = time.monotonic() if now is None else now
        if (self._ask is None or self.has_calibration or self._asks >= CALIBRATION_ASKS
                or now - self._asked_at < CALIBRATION_ASK_PERIOD_S):
            return False
        self._ask.put(VisionControl(stamp_ns=now_ns()))
        self._asks, self._asked_at = self._asks + 1, now
        return True

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key in self.skip_keys:
            return
        if key == self._calibration_key:
            self.has_calibration = True
        payload = sample.payload.to_bytes()
        with self._lock:
            if self._stop_taking:
                return
            self.received += 1
            if self._queued_bytes + len(payload) > self.max_queue_bytes or self.error is not None:
                self.dropped += 1
                self.node.counters.add("record.dropped")
                return
            # the arrival time is taken under the lock, so the queue is in log-time order
            self._queue.append((key, time.time_ns(), payload))
            self._queued_bytes += len(payload)
        self.node.counters.add("record.received")
        self._wake.set()

    def _write_loop(self) -> None:
        next_tick = time.monotonic() + TICK_S
        try:
            while True:
                while True:
                    with self._lock:
                        if not self._queue:
                            break
                        key, t, payload = self._queue.popleft()
                        self._queued_bytes -= len(payload)
                    if not self.writer.write(key, t, payload):
                        self.node.counters.add("record.rejected")
                        self.node.ratelog.warning(f"reject:{key}", "not recorded: %s is not a valid %s message",
                                                  key, (keys.resolve(self.writer.namespace, key) or (None,))[0])
                    now = time.monotonic()
                    if now >= next_tick:
                        self.writer.tick(now)
                        next_tick = now + TICK_S
                with self._lock:
                    if self._stop_taking and not self._queue:
                        return
                self._wake.wait(TICK_S)
                self._wake.clear()
                now = time.monotonic()
                if now >= next_tick:
                    self.writer.tick(now)
                    next_tick = now + TICK_S
        except OSError as exc:
            if exc.errno == errno.ENOSPC:
                self.error = f"the disk is full ({exc.strerror})"
            else:
                self.error = f"cannot write {self.writer.path}: {exc.strerror or exc}"
            with self._lock:
                self.dropped += len(self._queue)
                self._queue.clear()
                self._queued_bytes = 0
        finally:
            self._done.set()

    @property
    def failed(self) -> bool:
        return self._done.is_set() and self.error is not None

    def queued(self) -> int:
        with self._lock:
            return len(self._queue)

    def stop(self, timeout_s: float = 30.0) -> None:
        """Stop taking samples, let the writer drain the queue, then close the file."""
        for s in self._subs:
            s.undeclare()
        with self._lock:
            self._stop_taking = True
        self._wake.set()
        self._done.wait(timeout_s)
        if self.error is None:
            self.writer.close()
        else:
            try:
                self.writer.close()  # a summary, if there is room for it after all
            except OSError:
                self.writer.abandon()


def default_output() -> str:
    return datetime.now().strftime("venus_%Y-%m-%d-%H-%M-%S.mcap")


def cmd_record(args: argparse.Namespace) -> int:
    ns = keys.check_namespace(args.namespace)
    try:
        subscriptions, skip_keys = resolve_subscriptions(ns, args.topics, args.all, args.exclude)
    except TopicError as exc:
        print(f"venus record: {exc}", file=sys.stderr)
        return 2
    if not subscriptions:
        print("venus record: nothing to record (every topic excluded)", file=sys.stderr)
        return 2
    path = Path(args.output or default_output())
    if path.suffix != ".mcap":
        print(f"venus record: note: {path} does not end in .mcap (the viewers look for that)", file=sys.stderr)
    if path.exists() and not args.overwrite:
        print(f"venus record: {path} exists: choose another name or pass --overwrite", file=sys.stderr)
        return 1
    line = progress.Line(sys.stderr, quiet=args.quiet)
    with bus.Node("venus-record", bus.SessionOptions.from_args(args)) as node:
        try:
            writer = BagWriter(path, ns, overwrite=args.overwrite, compression=args.compression,
                               chunk_size=args.chunk_size, chunk_s=args.chunk_s,
                               metadata={"command": " ".join(["venus", "record", *sys.argv[2:]])[:1000]})
        except RecordError as exc:
            print(f"venus record: {exc}", file=sys.stderr)
            return 1
        started = time.monotonic()
        recorder = Recorder(node, writer, subscriptions, skip_keys, int(args.max_queue_mb * 1e6))
        try:
            names = sorted({t.name for t, _ in subscriptions})
            line.note(f"recording {', '.join(names)} from {ns} into {path} (Ctrl-C to stop)")
            own = {node.key(keys.HEARTBEAT, team=node.team, service=node.service, instance=node.instance),
                   node.key(keys.VISION_CONTROL)}
            hinted = False
            while node.running and not recorder.failed:
                elapsed = time.monotonic() - started
                if args.duration is not None and elapsed >= args.duration:
                    break
                if not hinted and elapsed >= QUIET_HINT_S and all(c.key in own for c in writer.channels):
                    hinted = True
                    where = ", ".join(node.options.connect) or "the default router"
                    line.note(f"venus record: nothing from the bus after {QUIET_HINT_S:g} s: is the router up "
                              f"({where}), and is anything publishing in {ns}? (still recording)")
                node.sleep(0.25)
                recorder.ask_calibration()
                line.update(_status(recorder, started))
        finally:
            recorder.stop()
    line.done(_status(recorder, started))
    summary = (f"wrote {path}: {writer.stats.messages} messages on {len(writer.channels)} keys, "
               f"{time.monotonic() - started:.1f} s, {progress.mb(writer.size_bytes)} ({writer.compression}), "
               f"{recorder.dropped} dropped, {writer.stats.rejected} rejected")
    if recorder.error is not None:
        print(f"venus record: {recorder.error}: recording stopped; {summary}; "
              f"the file is readable up to its last whole chunk (venus info {path})", file=sys.stderr)
        return 1
    print(summary + f"  (venus info {path})", file=sys.stderr)
    return 0


def _status(recorder: Recorder, started: float) -> str:
    elapsed = time.monotonic() - started
    w = recorder.writer
    rate = w.stats.messages / elapsed if elapsed > 0 else 0.0
    return (f"{progress.clock(elapsed)}  {w.stats.messages} msgs  {progress.mb(w.size_bytes)}  "
            f"{rate:.0f} msg/s  {len(w.channels)} keys  {recorder.dropped} dropped")

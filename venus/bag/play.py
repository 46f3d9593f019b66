"""`venus play FILE.mcap`: publish a recording again with its timing, as `ros2 bag play` does.

Messages go out in log-time order, each when its recorded gap (scaled by 1 / --rate) has passed
since the one before; the loop decodes ahead (JSON back to the bus's MessagePack) in the gaps
between messages, so a burst goes out from what is ready. On a terminal: space pauses and resumes, the right arrow
publishes the next message while paused, up and down change the rate by 10 %.

Commands (robot_cmd, sim_control, vision_control) are not replayed unless asked for
(--commands, or by name in --topics): a replay must not drive a live robot.
"""
from __future__ import annotations

import argparse
import collections
import os
import queue
import select
import sys
import threading
import time
from dataclasses import dataclass, field

import zenoh

from schemas import codec as wire
from schemas import keys
from schemas.messages import Referee
from venus import bus
from venus.bag import codec, progress
from venus.bag.reader import Bag, BagError, ChannelStats, open_bag
from venus.bag.topics import COMMANDS, TopicError, unknown

AHEAD = 2000  # messages decoded ahead of the timing loop at most
PRIMED = 200  # ... of which this many before the clock starts
SLACK_S = 0.010  # no decoding when the next message is due sooner than this (a new chunk takes a few ms)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("play", help="publish a recording again with its timing (as ros2 bag play)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", help="the MCAP file (from venus record, or the bridge's --mcap)")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor (default 1.0)")
    p.add_argument("--loop", action="store_true", help="start again at the end")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                   help="start this many seconds into the recording")
    p.add_argument("-p", "--start-paused", action="store_true",
                   help="start paused (space resumes, right arrow steps, on a terminal)")
    p.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                   help="only these registry names or keys (recorded keys, or relative to the namespace)")
    p.add_argument("--exclude-topics", nargs="+", default=[], metavar="TOPIC", help="all but these")
    p.add_argument("--commands", action="store_true",
                   help=f"also replay {', '.join(t.name for t in COMMANDS)} (they move robots)")
    p.add_argument("--wait-matching", type=float, default=1.0, metavar="SECONDS",
                   help="wait this long at most for subscribers before the first message (default 1)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    bus.add_session_arguments(p)
    p.set_defaults(func=cmd_play, namespace=None)
    for action in p._actions:
        if action.dest == "namespace":
            action.help = "replay into this namespace (default: the one it was recorded in)"


# --------------------------------------------------------------------------- the clock


class PlayClock:
    """Recording time <-> wall time under pauses, steps and rate changes (pure; times in ns / s).

    `due(t)` is the monotonic wall time at which the message logged at `t` goes out.
    """

    def __init__(self, rate: float, paused: bool = False) -> None:
        if rate <= 0:
            raise ValueError("the rate must be positive")
        self.rate = rate
        self.paused = paused
        self._bag0: int | None = None  # anchor: recording time ...
        self._wall0 = 0.0  # ... and the wall time it is (or was) played at
        self._frozen: int | None = None  # recording time held while paused

    def start(self, bag_ns: int, now: float) -> None:
        self._bag0, self._wall0 = bag_ns, now
        self._frozen = bag_ns if self.paused else None

    def now_bag(self, now: float) -> int:
        if self._bag0 is None:
            return 0
        if self._frozen is not None:
            return self._frozen
        return self._bag0 + int((now - self._wall0) * self.rate * 1e9)

    def due(self, bag_ns: int) -> float:
        if self._frozen is not None:
            return float("inf")
        return self._wall0 + (bag_ns - self._bag0) / 1e9 / self.rate

    def pause(self, now: float) -> None:
        if not self.paused:
            self._frozen = self.now_bag(now)
            self.paused = True

    def resume(self, now: float) -> None:
        if self.paused:
            self._bag0, self._wall0 = self._frozen, now
            self._frozen = None
            self.paused = False

    def toggle(self, now: float) -> None:
        self.resume(now) if self.paused else self.pause(now)

    def stepped(self, bag_ns: int) -> None:
        """A message was published by a step while paused: the paused time moves to it."""
        self._frozen = bag_ns

    def set_rate(self, rate: float, now: float) -> None:
        if rate <= 0:
            return
        here = self.now_bag(now)
        self.rate = rate
        if self._frozen is None:
            self._bag0, self._wall0 = here, now


# --------------------------------------------------------------------------- what is played


@dataclass
class Outgoing:
    log_time: int
    key: str  # where it is published
    payload: bytes  # MessagePack, as on the bus
    channel: ChannelStats
    referee: Referee | None = None  # kept for the progress bar's match time


def choose_channels(bag: Bag, topics: list[str], exclude: list[str], commands: bool) -> dict[int, ChannelStats]:
    """The recorded channels to play; raises TopicError for a name that matches no channel."""
    ns = bag.namespace or keys.default_namespace()

    def matching(name: str) -> list[int]:
        found = keys.resolve(ns, name)
        if found is None:
            if any(c.channel.topic == name for c in bag.channels.values()):
                return [cid for cid, c in bag.channels.items() if c.channel.topic == name]
            raise unknown(name)
        topic, key_expr, _ = found
        whole = key_expr == topic.pattern(ns)
        return [cid for cid, c in bag.channels.items()
                if c.topic is topic and (whole or c.channel.topic == key_expr)]

    playable = {cid: c for cid, c in bag.channels.items() if c.topic is not None}
    if topics:
        wanted: set[int] = set()
        for name in topics:
            ids = matching(name)
            if not ids:
                raise TopicError(f"{name!r} is not in {bag.path.name} (venus info {bag.path} lists what is)")
            wanted.update(ids)
        chosen = {cid: c for cid, c in playable.items() if cid in wanted}
    else:
        chosen = {cid: c for cid, c in playable.items() if commands or c.topic not in COMMANDS}
    for name in exclude:
        for cid in matching(name):
            chosen.pop(cid, None)
    return chosen


class Ahead:
    """Messages read and re-encoded ahead of the timing loop, in the loop's own spare time.

    Decoding runs on the timing loop's thread, only while the next message is more than
    SLACK_S away (a decoding thread would hold the GIL through a large message's decode just
    when a message is due): the buffer fills in the gaps and bursts go out from it.
    """

    def __init__(self, bag: Bag, channels: dict[int, ChannelStats], targets: dict[int, str], start_ns: int | None) -> None:
        wanted = {c.channel.topic for c in channels.values()}
        self._source = bag.messages(wanted, start_ns=start_ns)
        self._channels = channels
        self._targets = targets
        self.buffer: collections.deque[Outgoing] = collections.deque()
        self.bad = 0
        self.exhausted = False

    def _read_one(self) -> bool:
        for ch, message in self._source:
            if ch.channel.id not in self._channels:
                continue
            try:
                msg = codec.from_json(message.data, ch.topic.type)
            except wire.DecodeError:
                self.bad += 1
                continue
            self.buffer.append(Outgoing(message.log_time, self._targets[ch.channel.id], wire.encode(msg), ch,
                                        msg if ch.topic is keys.REFEREE else None))
            return True
        self.exhausted = True
        return False

    def fill(self, until: float | None = None, up_to: int = AHEAD) -> None:
        """Read ahead while there is time before `until` (monotonic; None: no limit) and room."""
        while not self.exhausted and len(self.buffer) < up_to:
            if until is not None and time.monotonic() >= until:
                return
            self._read_one()

    def next(self) -> Outgoing | None:
        if not self.buffer:
            self._read_one()
        return self.buffer.popleft() if self.buffer else None


# --------------------------------------------------------------------------- the keyboard


class Keys:
    """Space, arrows from a terminal in cbreak mode (restored on close); nothing when not a terminal."""

    def __init__(self, enabled: bool) -> None:
        self.events: queue.SimpleQueue[str] = queue.SimpleQueue()
        self._saved = None
        self._stop = threading.Event()
        self.enabled = enabled and sys.stdin.isatty()
        if not self.enabled:
            return
        import termios
        import tty
        fd = sys.stdin.fileno()
        self._saved = termios.tcgetattr(fd)
        tty.setcbreak(fd)
        threading.Thread(target=self._read, name="play-keys", daemon=True).start()

    def _read(self) -> None:
        fd = sys.stdin.fileno()
        pending = b""
        while not self._stop.is_set():
            ready, _, _ = select.select([fd], [], [], 0.1)
            if not ready:
                pending = b""
                continue
            pending += os.read(fd, 16)
            while pending:
                for seq, name in ((b"\x1b[C", "step"), (b"\x1b[A", "faster"), (b"\x1b[B", "slower"),
                                  (b" ", "toggle"), (b"s", "step")):
                    if pending.startswith(seq):
                        self.events.put(name)
                        pending = pending[len(seq):]
                        break
                else:
                    if pending.startswith(b"\x1b") and len(pending) < 3:
                        break  # the rest of an arrow's sequence is on its way
                    pending = pending[1:]

    def close(self) -> None:
        self._stop.set()
        if self._saved is not None:
            import termios
            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self._saved)
            self._saved = None


# --------------------------------------------------------------------------- the verb


@dataclass
class PlayStats:
    published: int = 0
    # how late each message went out (the last 200 000: a --loop may run for hours)
    late_ms: collections.deque = field(default_factory=lambda: collections.deque(maxlen=200_000))
    passes: int = 0


def cmd_play(args: argparse.Namespace) -> int:
    try:
        bag = open_bag(args.file)
    except BagError as exc:
        print(f"venus play: {exc}", file=sys.stderr)
        return 1
    if args.rate <= 0:
        print("venus play: --rate must be positive", file=sys.stderr)
        return 2
    recorded_ns = bag.namespace or keys.default_namespace()
    target_ns = keys.check_namespace(args.namespace or recorded_ns)
    args.namespace = target_ns
    try:
        channels = choose_channels(bag, args.topics, args.exclude_topics, args.commands)
    except TopicError as exc:
        print(f"venus play: {exc}", file=sys.stderr)
        return 2
    if not channels:
        print(f"venus play: nothing to play in {args.file}", file=sys.stderr)
        return 1
    targets = {cid: c.topic.key(target_ns, **c.params) for cid, c in channels.items()}
    start_ns = None if bag.start_ns is None else bag.start_ns + int(args.start_offset * 1e9)
    line = progress.Line(sys.stderr, quiet=args.quiet)
    if not bag.complete:
        line.note(f"venus play: {args.file} has no summary (recording cut short): playing its whole chunks")
    held = sorted({c.topic.name for c in bag.channels.values() if c.topic in COMMANDS} -
                  {c.topic.name for c in channels.values()})
    unknown_keys = sorted(c.channel.topic for c in bag.channels.values() if c.topic is None)
    line.note(f"playing {args.file} ({progress.clock(bag.duration_s)}, {len(channels)} keys) into {target_ns}"
              + (f"; not replayed: {', '.join(held)} (--commands)" if held else ""))
    if unknown_keys:
        line.note(f"venus play: {len(unknown_keys)} recorded keys are not in the registry (another version's keys, "
                  f"or views of the bridge) and are not replayed, e.g. {unknown_keys[0]}")
    stats = PlayStats()
    kb = Keys(enabled=line.tty)
    try:
        with bus.Node("venus-play", bus.SessionOptions.from_args(args), heartbeat=False) as node:
            # a replay blocks rather than drops when the network is behind (Zenoh's default for a
            # put is to drop it when the link's queue is full)
            pubs = {key: node.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
                    for key in set(targets.values())}
            _wait_matching(node, list(pubs.values()), args.wait_matching)
            clock = PlayClock(args.rate, paused=args.start_paused)
            while node.running:
                done = _one_pass(node, bag, channels, targets, start_ns, pubs, clock, kb, line, stats)
                stats.passes += 1
                if not done or not args.loop:
                    break
            time.sleep(0.05)  # let the last samples leave before the session closes
            for p in pubs.values():
                p.undeclare()
    finally:
        kb.close()
    late = sorted(stats.late_ms or [0.0])
    p50, p99 = late[len(late) // 2], late[min(len(late) - 1, int(len(late) * 0.99))]
    line.note(f"played {stats.published} messages ({stats.passes} pass{'es' if stats.passes != 1 else ''}); "
              f"lateness median {p50:.2f} ms, p99 {p99:.2f} ms")
    return 0


def _wait_matching(node: bus.Node, pubs: list, timeout_s: float) -> None:
    """Until the subscribers' interest has reached us (the set of matched publishers stops
    growing for a moment), or timeout_s."""
    deadline = time.monotonic() + timeout_s
    last, steady_since = -1, time.monotonic()
    while node.running and time.monotonic() < deadline:
        n = sum(1 for p in pubs if p.matching_status.matching)
        now = time.monotonic()
        if n != last:
            last, steady_since = n, now
        elif n > 0 and now - steady_since >= 0.1:
            return
        time.sleep(0.01)


def _one_pass(node, bag, channels, targets, start_ns, pubs, clock: PlayClock, kb: Keys, line: progress.Line,
              stats: PlayStats) -> bool:
    """Play the recording once; True if it reached its end."""
    ahead = Ahead(bag, channels, targets, start_ns)
    ahead.fill(up_to=PRIMED)  # a head start before the clock runs
    t0 = bag.start_ns or 0
    first = start_ns if start_ns is not None else t0
    total = max(1e-9, (bag.end_ns or t0) - t0)
    referee: Referee | None = None
    next_draw = 0.0
    clock.start(first, time.monotonic())
    try:
        while node.running:
            item = ahead.next()
            if item is None:
                return True
            step = False
            while node.running:
                while True:  # keys first
                    try:
                        ev = kb.events.get_nowait()
                    except queue.Empty:
                        break
                    now = time.monotonic()
                    if ev == "toggle":
                        clock.toggle(now)
                    elif ev == "step" and clock.paused:
                        step = True
                    elif ev == "faster":
                        clock.set_rate(clock.rate * 1.1, now)
                    elif ev == "slower":
                        clock.set_rate(clock.rate / 1.1, now)
                now = time.monotonic()
                if now >= next_draw:
                    next_draw = now + 0.2
                    line.update(_bar(clock, now, t0, total, referee, stats))
                if step:
                    break
                due = clock.due(item.log_time)
                ahead.fill(until=min(due, now + 0.05) - SLACK_S)
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                time.sleep(min(wait, 0.05))
            if not node.running:
                return False
            pubs[item.key].put(item.payload)
            if step:
                clock.stepped(item.log_time)
            else:
                stats.late_ms.append((time.monotonic() - clock.due(item.log_time)) * 1e3)
            stats.published += 1
            if item.referee is not None:
                referee = item.referee
        return False
    finally:
        line.done(_bar(clock, time.monotonic(), t0, total, referee, stats))


def _bar(clock: PlayClock, now: float, t0: int, total: float, referee: Referee | None, stats: PlayStats) -> str:
    at = max(0, clock.now_bag(now) - t0)
    state = "PAUSED " if clock.paused else "RUNNING"
    text = (f"[{state}] {progress.clock(at / 1e9)} / {progress.clock(total / 1e9)} "
            f"|{progress.bar(at / total)}| x{clock.rate:.2f}  {stats.published} msgs")
    if referee is not None:
        text += (f"  match {progress.clock(referee.match_time_s)} {referee.phase} "
                 f"yellow {referee.score_yellow}-{referee.score_blue} blue")
    return text

"""The bus layer every Venus service uses: sessions from flags, typed publishers and subscribers.

A service's main is meant to read like a zenoh-python example::

    parser = argparse.ArgumentParser()
    bus.add_session_arguments(parser)
    args = parser.parse_args()
    with bus.Node("vision", bus.SessionOptions.from_args(args)) as node:
        world = node.publisher(keys.WORLD)
        frames = node.latest(keys.CAMERA_FRAME, camera="cam0")
        while node.running:
            ...

What it guarantees:
- multicast scouting is off unless asked for, and every endpoint is explicit;
- a payload that does not decode or validate is logged (once per key per few seconds), counted
  and dropped: it never reaches the service's code and never raises into it;
- an exception in a service's callback is logged and counted, and the subscription goes on;
- "latest only" subscriptions for state (a ring channel of one), freshness from the registry;
- one liveliness token per running instance, and a heartbeat with the counters, both in the
  subtree of the team the session logged in as (`team/<user>/...`, `team/lab/...` without a
  login: see schemas/keys.py); the heartbeat is also answered on request, with the keys the
  instance publishes on (`venus topic list`), and `unique=True` refuses to start a second
  instance of the same name in the namespace (a robot's gateway, the simulator);
- every session stamps what it publishes (Zenoh timestamping on), and every put carries the
  sender's liveliness key as its attachment, so a receiver can judge a sample's age and tell
  when its sender has gone (`subscribe(..., with_info=True)`);
- the session is closed on the way out of the `with` block (SIGINT and SIGTERM end the block
  cleanly from the main thread), so no process hangs at exit.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import socket
import sys
import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
import typing
from typing import Callable, Generic, TypeVar

import msgspec
import zenoh

from schemas import codec, keys
from schemas.keys import Topic
from schemas.messages import Heartbeat, Message, Team, now_ns
from venus.logs import RateLimitedLog

log = logging.getLogger("venus.bus")

M = TypeVar("M", bound=Message)

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
HEARTBEAT_PERIOD_S = 1.0 / keys.HEARTBEAT.rate_hz


# --------------------------------------------------------------------------- configuration


@dataclass
class SessionOptions:
    """How to join the bus; built from command-line flags or given directly (tests, tools)."""

    mode: str = "peer"
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    namespace: str = field(default_factory=keys.default_namespace)
    config_file: str | None = None
    scouting: bool = False
    user: str | None = None  # credentials for a router with `transport/auth/usrpwd`
    password_file: str | None = None
    # what one service sets for itself on top of the flags, as {"config/path": value} (e.g. the
    # simulator's smaller shared-memory pool); not carried by to_argv()
    overrides: dict[str, object] = field(default_factory=dict)

    @property
    def team(self) -> str:
        """The team subtree this session's heartbeats and liveliness token go in: the user it
        logs in as (the lab router lets a user write only there), else `lab`."""
        return keys.check_segment(self.user, "user") if self.user else keys.LAB_TEAM

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> "SessionOptions":
        return cls(
            mode=args.mode or default_mode(args.user),
            connect=list(args.connect or []),
            listen=list(args.listen or []),
            namespace=keys.check_namespace(args.namespace),
            config_file=args.config,
            scouting=args.scouting,
            user=args.user,
            password_file=args.password_file,
        )

    def to_argv(self) -> list[str]:
        """The same options as flags, to hand to a child process."""
        argv = ["--mode", self.mode, "--namespace", self.namespace]
        for ep in self.connect:
            argv += ["--connect", ep]
        for ep in self.listen:
            argv += ["--listen", ep]
        if self.config_file:
            argv += ["--config", self.config_file]
        if self.scouting:
            argv.append("--scouting")
        if self.user:
            argv += ["--user", self.user]
        if self.password_file:
            argv += ["--password-file", self.password_file]
        return argv

    def zenoh_config(self) -> zenoh.Config:
        """A zenoh.Config: the file first (if any), then the flags on top of it."""
        conf = zenoh.Config.from_file(self.config_file) if self.config_file else zenoh.Config()
        if self.mode not in ("peer", "client", "router"):
            raise ValueError(f"mode must be peer, client or router, not {self.mode!r}")
        conf.insert_json5("mode", json.dumps(self.mode))
        connect = self.connect
        listen = self.listen
        if not connect and not listen and not self.config_file:
            # The default deployment: a router on this machine, services around it.
            if self.mode == "router":
                listen = [DEFAULT_ROUTER]
            else:
                connect = [DEFAULT_ROUTER]
        if connect:
            conf.insert_json5("connect/endpoints", json.dumps(connect))
        if listen:
            conf.insert_json5("listen/endpoints", json.dumps(listen))
        elif self.mode == "peer" and not self.config_file:
            # A peer listens on every interface by default; keep it on loopback unless told.
            conf.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
        if self.mode != "client":
            conf.insert_json5("connect/retry", json.dumps({"period_init_ms": 200, "period_max_ms": 1000}))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(self.scouting))
        # every sample carries its publisher's clock (HLC) at put time: receivers judge ages by it
        conf.insert_json5("timestamping/enabled", "true")
        if self.user:
            if not self.password_file:
                raise ValueError("--user needs --password-file")
            if self.mode == "peer":
                log.warning("--mode peer with --user: a router's access control does not pass data between "
                            "peers (they would link past it); a session that logs in should be a client")
            password = Path(self.password_file).read_text().strip()
            conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": self.user, "password": password}))
        for path, value in self.overrides.items():
            conf.insert_json5(path, json.dumps(value))
        return conf


def default_mode(user: str | None) -> str:
    """The mode when --mode is not given: peer, but client for a session that logs in. A router
    that asks for credentials checks what passes through it; peers would open links to each
    other past it, which the lab router's peers cannot even authenticate (issue #12 item 4: 0 of
    20 messages peer to peer under compose/zenoh/router-lab.json5, 20 of 20 as clients)."""
    return "client" if user else "peer"


def add_session_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags every service and tool takes to join the bus."""
    g = parser.add_argument_group("bus (Zenoh session)")
    g.add_argument("--mode", choices=("peer", "client", "router"), default=None,
                   help="Zenoh mode (default: peer; client with --user: see default_mode)")
    g.add_argument("--connect", "-e", action="append", metavar="ENDPOINT",
                   help=f"endpoint to connect to, repeatable (default: {DEFAULT_ROUTER}, the local router)")
    g.add_argument("--listen", "-l", action="append", metavar="ENDPOINT",
                   help="endpoint to listen on, repeatable (default: tcp/127.0.0.1:0 for peers)")
    g.add_argument("--namespace", default=keys.default_namespace(),
                   help=f"key namespace (default: ${keys.NAMESPACE_ENV} or {keys.DEFAULT_NAMESPACE})")
    g.add_argument("--config", metavar="FILE", help="a Zenoh JSON5 config file; flags override it")
    g.add_argument("--scouting", action="store_true", help="turn multicast scouting on (off by default)")
    g.add_argument("--user", help="user name for a router that asks for credentials")
    g.add_argument("--password-file", metavar="FILE", help="file holding the password for --user")


# --------------------------------------------------------------------------- counters


class Counters:
    """received / dropped / errors per topic instance, thread-safe, published with the heartbeat."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: dict[str, int] = defaultdict(int)

    def add(self, name: str, n: int = 1) -> None:
        with self._lock:
            self._counts[name] += n

    def get(self, name: str) -> int:
        with self._lock:
            return self._counts.get(name, 0)

    def by_reason(self, topic: Topic) -> dict[str, int]:
        """The payloads dropped on `topic`, by codec.DecodeError's reason (undecodable, ...)."""
        prefix = f"{topic.name}.dropped."
        return {k[len(prefix):]: n for k, n in self.snapshot().items() if k.startswith(prefix)}

    def snapshot(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)

    def totals(self) -> dict[str, int]:
        """received, dropped and errors summed over every key."""
        out = {"received": 0, "dropped": 0, "errors": 0}
        for name, n in self.snapshot().items():
            kind = name.rsplit(".", 1)[-1]
            if kind in out:
                out[kind] += n
        return out


# --------------------------------------------------------------------------- publishers and subscribers


class Publisher(Generic[M]):
    def __init__(self, node: "Node", topic: Topic, key: str) -> None:
        self.topic = topic
        self.key = key
        self._node = node
        self._pub = node.session.declare_publisher(key)
        self._attachment = node.alive_key.encode()

    def put(self, msg: M) -> None:
        """Publish; a message with stamp_ns 0 is stamped now (receivers refuse a message without one)."""
        if not isinstance(msg, self.topic.type):
            raise TypeError(f"{self.key} carries {self.topic.type.__name__}, not {type(msg).__name__}")
        if not msg.stamp_ns:
            msg = msgspec.structs.replace(msg, stamp_ns=now_ns())
        self._pub.put(codec.encode(msg), attachment=self._attachment)
        self._node.counters.add(f"{self.topic.name}.sent")

    @property
    def matched(self) -> bool:
        """Some subscriber somewhere matches this key."""
        return self._pub.matching_status.matching

    def wait_matched(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not self.matched:
            if time.monotonic() >= deadline or not self._node.running:
                return False
            time.sleep(0.005)
        return True

    def undeclare(self) -> None:
        self._pub.undeclare()


class _Decoding:
    """Decode one sample for a topic; count and rate-limit-log what fails."""

    def __init__(self, node: "Node", topic: Topic) -> None:
        self.node = node
        self.topic = topic

    def decode(self, sample: zenoh.Sample) -> M | None:
        key = str(sample.key_expr)
        self.node.counters.add(f"{self.topic.name}.received")
        try:
            return codec.decode(sample.payload.to_bytes(), self.topic.type)
        except codec.DecodeError as exc:
            self.node.counters.add(f"{self.topic.name}.dropped")
            self.node.counters.add(f"{self.topic.name}.dropped.{exc.reason}")  # Counters.by_reason
            self.node.ratelog.warning(f"decode:{key}", "dropped a bad payload on %s (%s): %s", key, exc.reason, exc)
            return None


@dataclass(frozen=True)
class SampleInfo:
    """What Zenoh says about a sample beyond its payload."""

    key: str
    timestamp_ns: int | None  # the publisher's clock at put time (UNIX ns), None if unstamped
    source_id: str  # the Zenoh id of the session that stamped it ("" if unstamped)
    sender: str  # the sender's liveliness key (its Publisher's attachment), "" if none

    @classmethod
    def of(cls, sample: zenoh.Sample) -> "SampleInfo":
        ts = sample.timestamp
        stamp, source = None, ""
        if ts is not None:
            stamp = ts.get_time_as_ntp64().as_nanos()  # NTP64 counted from the UNIX epoch
            source = str(ts.get_id())
        sender = ""
        if sample.attachment is not None:
            try:
                sender = sample.attachment.to_bytes().decode("ascii")
            except UnicodeDecodeError:
                sender = ""
        return cls(str(sample.key_expr), stamp, source, sender)


class Subscription(_Decoding):
    """Every sample, decoded, handed to `callback(msg, key)` on Zenoh's thread (or
    `callback(msg, key, info)` with `with_info`, info a SampleInfo)."""

    def __init__(self, node: "Node", topic: Topic, key_expr: str, callback: Callable[..., None],
                 with_info: bool = False) -> None:
        super().__init__(node, topic)
        self.key_expr = key_expr
        self._callback = callback
        self._with_info = with_info
        self._sub = node.session.declare_subscriber(key_expr, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        msg = self.decode(sample)
        if msg is None:
            return
        key = str(sample.key_expr)
        try:
            if self._with_info:
                self._callback(msg, key, SampleInfo.of(sample))
            else:
                self._callback(msg, key)
        except Exception as exc:  # a service bug on one message must not kill the subscription
            self.node.counters.add(f"{self.topic.name}.errors")
            self.node.ratelog.warning(f"callback:{key}", "callback for %s failed: %r", key, exc)
            log.debug("callback traceback", exc_info=True)

    def undeclare(self) -> None:
        self._sub.undeclare()


class Latest(_Decoding, Generic[M]):
    """The newest sample of a state topic (one slot, the newest sample replacing the one
    before), with its freshness.

    `poll()` takes the newest sample and returns it decoded if valid (or the message held
    before). `wait()` sleeps until a sample arrives (Zenoh's thread wakes it: no polling, no
    latency added). The receive time is taken when a poll first sees a sample, so a service
    that polls at least at the topic's rate measures ages to within one of its own periods.
    The callback only stores the sample (decoding is the poller's), so Zenoh's thread is
    never held by a slow reader.
    """

    def __init__(self, node: "Node", topic: Topic, key_expr: str, stale_periods: float = 5.0) -> None:
        super().__init__(node, topic)
        self.key_expr = key_expr
        self.stale_after_s = topic.stale_after_s(stale_periods)
        self.msg: M | None = None
        self.key: str | None = None
        self.recv_mono: float | None = None
        self._slot: zenoh.Sample | None = None
        self._lock = threading.Lock()
        self._arrived = threading.Event()
        self._sub = node.session.declare_subscriber(key_expr, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self._slot = sample
            self._arrived.set()

    def poll(self) -> M | None:
        with self._lock:
            sample, self._slot = self._slot, None
            self._arrived.clear()
        if sample is not None:
            msg = self.decode(sample)
            if msg is not None:
                self.msg, self.key, self.recv_mono = msg, str(sample.key_expr), time.monotonic()
        return self.msg

    def wait(self, timeout_s: float) -> M | None:
        """Wait until a new message arrives or `timeout_s` passes; returns it or None."""
        deadline = time.monotonic() + timeout_s
        before = self.recv_mono
        while True:
            self.poll()
            if self.recv_mono != before:
                return self.msg
            rest = deadline - time.monotonic()
            if rest <= 0 or not self.node.running:
                return None
            self._arrived.wait(min(rest, 0.1))  # (0.1 s: a stopping node is noticed)

    @property
    def age_s(self) -> float:
        return float("inf") if self.recv_mono is None else time.monotonic() - self.recv_mono

    @property
    def fresh(self) -> bool:
        """A message has arrived within a few nominal periods and says it is valid."""
        return self.msg is not None and self.msg.valid and self.age_s <= self.stale_after_s

    def undeclare(self) -> None:
        self._sub.undeclare()


# --------------------------------------------------------------------------- the node


class Node:
    """One running service instance: its session, liveliness token, heartbeat and counters."""

    def __init__(self, service: str, options: SessionOptions | None = None, instance: str | None = None,
                 heartbeat: bool = True, handle_signals: bool = True, switch_interval_s: float | None = 0.0005,
                 unique: bool = False) -> None:
        self.service = keys.check_segment(service, "service")
        # unique: only one such instance in the namespace (a robot's gateway, the simulator);
        # joining refuses when another one holds the same liveliness token
        self._unique = unique
        self.instance = keys.check_segment(instance or f"{socket.gethostname().lower()}-{os.getpid()}", "instance")
        self.options = options or SessionOptions()
        self.namespace = keys.check_namespace(self.options.namespace)
        self.team = self.options.team
        self.alive_key = keys.alive_key(self.namespace, self.service, self.instance, team=self.team)
        self.counters = Counters()
        self.log = logging.getLogger(f"venus.{service}")
        self.ratelog = RateLimitedLog(self.log)
        self.session: zenoh.Session | None = None
        self._stop = threading.Event()
        self._heartbeat_enabled = heartbeat
        self._handle_signals = handle_signals
        self._old_handlers: dict[int, object] = {}
        self._declared: list[object] = []
        self._threads: list[threading.Thread] = []
        self._started = time.monotonic()
        self._token = None
        # Zenoh runs each callback on its own thread; a busy main thread holds the GIL for the
        # interpreter's switch interval (5 ms by default) before a callback gets to run.
        self._switch_interval_s = switch_interval_s

    # -- lifecycle
    def __enter__(self) -> "Node":
        if self._handle_signals and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old_handlers[sig] = signal.signal(sig, self._on_signal)
        if self._switch_interval_s is not None:
            sys.setswitchinterval(self._switch_interval_s)
        try:
            self.session = zenoh.open(self.options.zenoh_config())
        except (zenoh.ZError, ValueError, OSError) as exc:
            self.close()
            raise SystemExit(f"{self.service}: cannot join the bus: {exc}") from None
        if self._unique:
            other = self._other_instance()
            if other is not None:
                self.close()
                raise SystemExit(f"{self.service}: {other} already runs in namespace {self.namespace}: "
                                 f"stop it, or run this one in another --namespace")
        self._token = self.session.liveliness().declare_token(self.alive_key)
        if self._heartbeat_enabled:
            self._heartbeat_pub = self.publisher(keys.HEARTBEAT, team=self.team, service=self.service,
                                                 instance=self.instance)
            # the same heartbeat on request, so a tool (venus topic list) need not wait a period
            self._declared.append(self.session.declare_queryable(self._heartbeat_pub.key, self._on_heartbeat_query))
            self.spawn(self._heartbeat_loop, name="heartbeat")
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        if self.session is not None:
            for d in reversed(self._declared):
                try:
                    d.undeclare()
                except Exception:  # already gone with a broken session: nothing to undo
                    pass
            if self._token is not None:
                self._token.undeclare()
            self.session.close()
            self.session = None
        for sig, handler in self._old_handlers.items():
            signal.signal(sig, handler)
        self._old_handlers.clear()

    def _on_signal(self, signum: int, frame: object) -> None:
        self.log.info("%s: stopping", signal.Signals(signum).name)
        self._stop.set()

    @property
    def running(self) -> bool:
        return not self._stop.is_set()

    def stop(self) -> None:
        self._stop.set()

    def sleep(self, seconds: float) -> bool:
        """Sleep unless asked to stop; returns False once stopping."""
        return not self._stop.wait(seconds)

    def wait(self) -> None:
        """Block the main thread until SIGINT/SIGTERM or `stop()`."""
        while not self._stop.wait(0.2):
            pass

    def spawn(self, target: Callable[[], None], name: str) -> threading.Thread:
        """A worker thread that is joined before the session closes; it should watch `running`."""
        t = threading.Thread(target=target, name=f"{self.service}-{name}", daemon=True)
        self._threads.append(t)
        t.start()
        return t

    # -- declarations
    def key(self, topic: Topic, **params: str) -> str:
        return topic.key(self.namespace, **params)

    def publisher(self, topic: Topic, **params: str) -> Publisher:
        pub = Publisher(self, topic, self.key(topic, **params))
        self._declared.append(pub)
        return pub

    def pattern(self, topic: Topic, **params: str) -> str:
        """The key expression this node subscribes `topic` with. A session logged in as a team
        (--user yellow) reads its own team's subtree where no team or robot is given: the lab
        router refuses a subscriber over every team's keys as a whole to a team's publishers
        (they never learn of it, so a team's dashboard and fieldmap saw none of its own
        strategies), and lets a team read only its own subtree anyway."""
        if (keys.TEAM in topic.placeholders and keys.TEAM not in params and params.get("robot") in (None, "*")
                and self.options.user in typing.get_args(Team)):
            params = {**params, keys.TEAM: self.options.user}
        return topic.pattern(self.namespace, **params)

    def subscribe(self, topic: Topic, callback: Callable[..., None], with_info: bool = False,
                  **params: str) -> Subscription:
        """Every message of `topic`; placeholders left out match every instance. With
        `with_info` the callback also gets the sample's SampleInfo (stamp, sender)."""
        sub = Subscription(self, topic, self.pattern(topic, **params), callback, with_info)
        self._declared.append(sub)
        return sub

    def watch_alive(self, on_change: Callable[[str, bool], None], team: str = "*"):
        """`on_change(alive_key, alive)` on Zenoh's thread when a service instance's liveliness
        token appears (True, also for those already there) or vanishes (False: the process ended,
        was killed, or lost its session)."""
        def on_sample(sample: zenoh.Sample) -> None:
            try:
                on_change(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)
            except Exception as exc:
                self.counters.add("alive.errors")
                self.ratelog.warning("alive", "liveliness callback failed: %r", exc)
        if team == "*" and self.options.user in typing.get_args(Team):
            team = self.options.user  # a team's login reads its own subtree (see `pattern`)
        sub = self.session.liveliness().declare_subscriber(keys.alive_pattern(self.namespace, team), on_sample,
                                                           history=True)
        self._declared.append(sub)
        return sub

    def undeclare(self, declared: object) -> None:
        """Undeclare a publisher or subscription of this node before the node closes (a viewer
        that stops following a key), and forget it."""
        if declared in self._declared:
            self._declared.remove(declared)
        declared.undeclare()

    def latest(self, topic: Topic, stale_periods: float = 5.0, **params: str) -> Latest:
        sub = Latest(self, topic, self.pattern(topic, **params), stale_periods)
        self._declared.append(sub)
        return sub

    def _other_instance(self, timeout_s: float = 1.0) -> str | None:
        """Another live holder of this node's liveliness token, in words (with its host and pid
        from its heartbeat, when it answers), or None."""
        deadline = time.monotonic() + 2.0  # first be connected to someone who would know
        while not (self.session.info.routers_zid() or self.session.info.peers_zid()) and time.monotonic() < deadline:
            time.sleep(0.02)
        # A peer that has just connected misses tokens about 1 time in 5 (its routes to the other
        # peers are still settling; measured: none missed in 20 after 0.2 s): wait, ask twice.
        for pause_s in (0.25, 0.25):
            time.sleep(pause_s)
            if any(r.ok is not None for r in self.session.liveliness().get(self.alive_key, timeout=timeout_s)):
                break
        else:
            return None
        who = f"{self.service} {self.instance}"
        key = keys.HEARTBEAT.key(self.namespace, team=self.team, service=self.service, instance=self.instance)
        for reply in self.session.get(key, timeout=timeout_s):
            if reply.ok is not None:
                try:
                    hb = codec.decode(reply.ok.payload.to_bytes(), Heartbeat)
                except codec.DecodeError:
                    continue
                return f"{who} (pid {hb.pid} on {hb.host})"
        return who

    # -- heartbeat
    def heartbeat(self) -> Heartbeat:
        counters = self.counters.snapshot()
        counters.update(self.counters.totals())
        return Heartbeat(stamp_ns=now_ns(), service=self.service, instance=self.instance,
                         host=socket.gethostname(), pid=os.getpid(),
                         uptime_s=time.monotonic() - self._started, counters=counters,
                         publishes=sorted({p.key for p in self._declared if isinstance(p, Publisher)}))

    def _on_heartbeat_query(self, query: zenoh.Query) -> None:
        try:
            query.reply(self._heartbeat_pub.key, codec.encode(self.heartbeat()))
        except Exception as exc:  # the session may be closing under us
            self.ratelog.warning("heartbeat-query", "heartbeat query not answered: %r", exc)

    def _heartbeat_loop(self) -> None:
        while self.running:
            try:
                self._heartbeat_pub.put(self.heartbeat())
            except Exception as exc:  # the session may be closing under us
                self.ratelog.warning("heartbeat", "heartbeat not sent: %r", exc)
            self._stop.wait(HEARTBEAT_PERIOD_S)

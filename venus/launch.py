"""`venus launch FILE [--role ROLE]`: start what compose/FILE says runs on this machine.

A compose file is data (YAML)::

    roles:
      laptop:                      # one machine's worth of processes
        - name: router
          module: services.router  # run as `python -m services.router ARGS`
          args: [--listen, "tcp/127.0.0.1:7447"]
        - name: demo
          module: venus
          args: [demo]
          session: true            # append the launcher's bus flags (--connect, --namespace ...)
          restart: true            # restart when it exits (default true), with back-off
        - name: keeper
          script: examples/teammate/keeper.py   # run as `python SCRIPT ARGS` (this Python)
          session: true

A file may build on another one: `extends: match.yaml` (a path relative to the file) takes that
file's roles and `bus:`, then each entry here replaces the entry of the same name in the same
role (in its place), a new name is appended, and `{name: X, remove: true}` drops one
(compose/teammate.yaml swaps our teammate's strategy for examples/teammate this way).

An argument may name an environment variable, `${NAME}` or `${NAME:-default}` (as in a shell or
docker compose), e.g. the router's port: scripts/run.sh sets VENUS_ROUTER_PORT per deployment.

A file may also say how its sessions join the bus, e.g. `bus: {mode: client}` (compose/lab.yaml:
behind the lab router every process is a client, so that the router checks all it carries);
the command line's `--mode` overrides it, and without either sessions are peers.

The launcher is generic: it starts each process in order, prefixes its output with its name,
restarts a process that dies (doubling the wait up to 10 s, reset after 30 s of good running),
and on SIGINT/SIGTERM/SIGHUP stops them all by pid (SIGTERM, then SIGKILL after 5 s): all
but the first at once, then the first (the router the others lean on).

It also restarts a process that hangs: every service sends a heartbeat a second (venus/bus.py,
with its pid), and the launcher follows its own processes' heartbeats on a session of its own
(the same bus flags, so the same login and team subtree). A process that has sent heartbeats
and then falls silent for `--hang-s` seconds (default 5; 0: never) while the others' heartbeats
still arrive is killed (SIGKILL: a stopped or deadlocked process cannot stop itself) and
restarted like one that died. Judging against the others keeps a network cut (when nobody's
heartbeat arrives) from looking like every process hung at once. A process with `session: true`
that has sent no heartbeat at all `--first-beat-s` seconds (default 30; 0: never) after it
started, not counting the time its main thread waited for a core (/proc/<pid>/schedstat: a
starved start-up on a loaded machine is slow, not hung), while the others' heartbeats arrive, is
hung too (stuck in its start-up: a lock, a
device that never answers, a bus it cannot join) and is killed and restarted the same way.

Scheduling classes: an entry may say `priority: frame` or `priority: background` (default
`normal`), as real-time robot stacks do (openpilot's config_realtime_process, ROS 2's real-time
executors): the processes a camera frame passes through on its way to the wheels (the camera or
simulator, vision, the gateways, the strategies, the router) must not wait behind the ones that
only show or keep it (the field map's drawing, the dashboard, a recorder). The launcher applies
the class to each child as it starts it (and to every restart):

- `frame`: SCHED_RR at real-time priority 10 (low: above every ordinary process, below the
  kernel's own threads at 50), which its threads inherit (the simulator's boards and vision's
  calibration worker go back to the ordinary class: venus.child.ordinary); where that is refused (no CAP_SYS_NICE, a zero RLIMIT_RTPRIO), nice -10 and its
  session's autogroup nice -10; where that is refused too, nothing. Either fallback is said once
  in the log (`priority frame: SCHED_RR refused (...); nice -10 instead`).
- `background`: nice 5, its autogroup's nice 5 (always permitted: only raising it): a third of
  an ordinary process's share when the cores are contended (the frame class preempts it anyway),
  not so little that a loaded machine starves its start-up or its heartbeat.
- `normal`: left as the launcher's.

Each child runs in a session of its own, so (with the kernel's autogroups, on by default) the
scheduler weighs it against the others by its autogroup's nice, not its own: the launcher sets
both. `--priorities nice` (or VENUS_PRIORITIES=nice) gives the frame class by nice alone, never
real time; `--priorities off` leaves every child as the launcher is, e.g. to measure what the
classes change (bench/e2e.py side by side: compose/README.md has the figures).
"""
from __future__ import annotations

import argparse
import logging
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from schemas import keys
from venus import bus

log = logging.getLogger("venus.launch")

STOP_GRACE_S = 5.0
HANG_S = 5.0  # a heartbeat a second: this many missed while the others' arrive is a hung process
FIRST_BEAT_S = 30.0  # a started process's first heartbeat, at the latest (imports on a loaded machine)
LISTEN_S = 3.0  # the hang watch judges no silence until it has listened this long (three beats)
PRIORITIES = ("frame", "normal", "background")
RT_PRIORITY = 10  # SCHED_RR priority of the frame path (1-99; the kernel's irq threads run at 50)
FRAME_NICE = -10  # the frame path's nice where real time is refused
BACKGROUND_NICE = 5  # weight 335 against an ordinary 1024


@dataclass
class ProcessSpec:
    name: str
    argv: list[str]
    restart: bool = True
    session: bool = False
    env: dict[str, str] = field(default_factory=dict)
    delay_s: float = 0.0  # wait this long after starting it before the next one
    priority: str = "normal"  # its scheduling class (PRIORITIES; see the module's doc)


BUS_KEYS = ("mode",)  # what a compose file's `bus:` may set


def document(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict:
    """A compose file as data, with what it `extends:` merged in (see the module's doc)."""
    path = Path(path).resolve()
    if path in _seen:
        raise ValueError(f"{path}: `extends:` goes round in a circle")
    doc = yaml.safe_load(path.read_text())
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a mapping with `roles:`")
    base_name = doc.get("extends")
    if base_name is None:
        return doc
    base = document(path.parent / str(base_name), _seen + (path,))
    merged = dict(base, **{k: v for k, v in doc.items() if k not in ("extends", "roles", "bus")})
    merged["bus"] = {**(base.get("bus") or {}), **(doc.get("bus") or {})}
    roles = {name: list(entries or []) for name, entries in (base.get("roles") or {}).items()}
    for role, entries in (doc.get("roles") or {}).items():
        into = roles.setdefault(role, [])
        for entry in entries or []:
            if not isinstance(entry, dict) or "name" not in entry:
                raise ValueError(f"{path}: every entry of role {role} needs a name")
            at = next((i for i, e in enumerate(into) if isinstance(e, dict) and e.get("name") == entry["name"]), None)
            if entry.get("remove"):
                if at is None:
                    raise ValueError(f"{path}: nothing named {entry['name']!r} in role {role} to remove")
                del into[at]
            elif at is None:
                into.append(entry)
            else:
                into[at] = entry
    merged["roles"] = roles
    return merged


def bus_defaults(path: str | Path) -> dict[str, str]:
    """The compose file's `bus:` settings (its sessions' mode), checked."""
    doc = document(path)
    found = (doc or {}).get("bus") or {}
    if not isinstance(found, dict) or set(found) - set(BUS_KEYS):
        raise ValueError(f"{path}: `bus:` may set only {', '.join(BUS_KEYS)}")
    if found.get("mode", "peer") not in ("peer", "client"):
        raise ValueError(f"{path}: bus mode must be peer or client")
    return {k: str(v) for k, v in found.items()}


_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?::-([^}]*))?\}")


def expand(text: str, env: dict[str, str] | None = None) -> str:
    """`${NAME}` and `${NAME:-default}` replaced from the environment; ValueError if NAME is unset
    and has no default."""
    env = os.environ if env is None else env

    def value(m: re.Match) -> str:
        name, default = m.group(1), m.group(2)
        if env.get(name):
            return env[name]
        if default is None:
            raise ValueError(f"${{{name}}} is not set (give it a default: ${{{name}:-...}})")
        return default

    return _VAR.sub(value, text)


def load(path: str | Path, role: str | None = None) -> tuple[str, list[ProcessSpec]]:
    """The processes of one role in a compose file (the only role if there is just one)."""
    doc = document(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("roles"), dict) or not doc["roles"]:
        raise ValueError(f"{path}: expected a mapping with `roles:`")
    roles = doc["roles"]
    if role is None:
        if len(roles) != 1:
            raise ValueError(f"{path}: choose a role with --role: {', '.join(roles)}")
        role = next(iter(roles))
    if role not in roles:
        raise ValueError(f"{path}: no role {role!r} (roles: {', '.join(roles)})")
    specs = []
    for i, entry in enumerate(roles[role] or []):
        if not isinstance(entry, dict) or "name" not in entry:
            raise ValueError(f"{path}: entry {i} of role {role} needs a name")
        if "module" in entry:
            argv = [sys.executable, "-m", str(entry["module"])]
        elif "script" in entry:
            argv = [sys.executable, str(entry["script"])]
        elif "command" in entry:
            argv = [str(a) for a in entry["command"]]
        else:
            raise ValueError(f"{path}: {entry['name']} needs `module`, `script` or `command`")
        argv += [expand(str(a)) for a in entry.get("args", [])]
        priority = str(entry.get("priority", "normal"))
        if priority not in PRIORITIES:
            raise ValueError(f"{path}: {entry['name']}: priority must be one of {', '.join(PRIORITIES)}, not {priority!r}")
        specs.append(ProcessSpec(name=str(entry["name"]), argv=argv, restart=bool(entry.get("restart", True)),
                                 session=bool(entry.get("session", False)),
                                 env={k: str(v) for k, v in (entry.get("env") or {}).items()},
                                 delay_s=float(entry.get("delay_s", 0.0)), priority=priority))
    return role, specs


def _threads(pid: int) -> list[int]:
    """The thread ids of a process (its own pid first), [] if it is gone."""
    try:
        return sorted((int(t) for t in os.listdir(f"/proc/{pid}/task")), key=lambda t: t != pid)
    except OSError:
        return []


def _renice(pid: int, nice: int) -> None:
    """Every thread of `pid` and its session's autogroup to `nice` (OSError where refused)."""
    for tid in _threads(pid):
        os.setpriority(os.PRIO_PROCESS, tid, nice)
    try:
        Path(f"/proc/{pid}/autogroup").write_text(str(nice))
    except FileNotFoundError:  # a kernel without autogroups: the process's own nice is all there is
        pass


class Scheduler:
    """Gives each started child its scheduling class (see the module's doc); says once per class
    what was refused and what it did instead."""

    MODES = ("on", "nice", "off")  # on: real time where permitted; nice: never real time; off: nothing

    def __init__(self, mode: str = "on") -> None:
        if mode not in self.MODES:
            raise ValueError(f"priorities must be one of {', '.join(self.MODES)}, not {mode!r}")
        self.mode = mode
        self.said: set[str] = set()

    @classmethod
    def from_env(cls, env: dict[str, str] | None = None) -> "Scheduler":
        """The mode VENUS_PRIORITIES says (default on): for processes started beside a launcher's."""
        return cls((os.environ if env is None else env).get("VENUS_PRIORITIES") or "on")

    def apply(self, pid: int, priority: str) -> str:
        """Apply `priority` to the process `pid` (just started: its threads inherit); what it got."""
        if self.mode == "off" or priority == "normal":
            return "normal"
        if priority == "background":
            try:
                _renice(pid, BACKGROUND_NICE)
                return f"nice {BACKGROUND_NICE}"
            except OSError as exc:
                return self._refused(priority, f"nice {BACKGROUND_NICE} refused ({exc.strerror})", "normal")
        if self.mode == "nice":
            try:
                _renice(pid, FRAME_NICE)
                return f"nice {FRAME_NICE}"
            except OSError as exc:
                return self._refused(priority, f"nice {FRAME_NICE} refused ({exc.strerror})", "normal")
        try:
            for tid in _threads(pid):
                os.sched_setscheduler(tid, os.SCHED_RR, os.sched_param(RT_PRIORITY))
            return f"SCHED_RR {RT_PRIORITY}"
        except OSError as exc:
            why = f"SCHED_RR {RT_PRIORITY} refused ({exc.strerror})"
        try:
            _renice(pid, FRAME_NICE)
            return self._refused(priority, why, f"nice {FRAME_NICE}")
        except OSError as exc:
            return self._refused(priority, f"{why}, nice {FRAME_NICE} refused ({exc.strerror})", "normal")

    def _refused(self, priority: str, why: str, got: str) -> str:
        if priority not in self.said:
            self.said.add(priority)
            log.warning("priority %s: %s; %s instead", priority, why, "left as it is" if got == "normal" else got)
        return got


class Supervised:
    """One child process and its restarts."""

    def __init__(self, spec: ProcessSpec, extra_argv: list[str], scheduler: Scheduler | None = None) -> None:
        self.spec = spec
        self.scheduler = scheduler or Scheduler("off")
        self.argv = spec.argv + (extra_argv if spec.session else [])
        self.proc: subprocess.Popen | None = None
        self.started = 0.0
        self.backoff = 0.5
        self.next_start = 0.0
        self.restarts = 0

    def start(self) -> None:
        env = dict(os.environ, PYTHONUNBUFFERED="1", **self.spec.env)
        self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True, text=True, errors="replace")
        self.started = time.monotonic()
        got = self.scheduler.apply(self.proc.pid, self.spec.priority)
        threading.Thread(target=self._pump, args=(self.proc,), daemon=True).start()
        log.info("started %s (pid %d%s)", self.spec.name, self.proc.pid, "" if got == "normal" else f", {got}")

    def _pump(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            sys.stdout.write(f"[{self.spec.name}] {line}")
            sys.stdout.flush()

    def poll(self, now: float) -> None:
        if self.proc is None or self.proc.poll() is None:
            if self.proc is None and self.spec.restart and now >= self.next_start:
                self.start()
            return
        code = self.proc.returncode
        if not self.spec.restart:
            return
        if now - self.started > 30.0:
            self.backoff = 0.5
        log.warning("%s exited with %s; restarting in %.1f s", self.spec.name, code, self.backoff)
        self.proc = None
        self.restarts += 1
        self.next_start = now + self.backoff
        self.backoff = min(self.backoff * 2, 10.0)

    def running_s(self, now: float) -> float:
        """Seconds since it started, less the time its main thread waited for a core (its
        runqueue delay, /proc/<pid>/schedstat; all of it since the start of a fresh process)."""
        elapsed = now - self.started
        try:
            waited_ns = int(Path(f"/proc/{self.proc.pid}/schedstat").read_text().split()[1])
        except (OSError, ValueError, IndexError, AttributeError):
            return elapsed
        return elapsed - waited_ns / 1e9

    def kill_hung(self, silent_s: float, first: bool = False) -> None:
        """Its heartbeat stopped (or never came, `first`) while the process is still there:
        SIGKILL, then `poll` restarts it."""
        proc = self.proc
        if proc is None or proc.poll() is not None:
            return
        if first:
            log.warning("%s (pid %d) sent no heartbeat in the %.1f s it has run since it started: hung, killing it",
                        self.spec.name, proc.pid, silent_s)
        else:
            log.warning("%s (pid %d) sent no heartbeat for %.1f s: hung, killing it", self.spec.name, proc.pid,
                        silent_s)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass

    def stop(self) -> None:
        self.terminate()
        self.wait_stopped(time.monotonic() + STOP_GRACE_S)

    def terminate(self) -> None:
        """SIGTERM, if it runs (wait_stopped then waits for it)."""
        proc = self.proc
        if proc is None or proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass

    def wait_stopped(self, deadline: float) -> None:
        """Wait for a terminated process until `deadline` (monotonic), then SIGKILL it."""
        proc = self.proc
        if proc is None:
            return
        try:
            proc.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            log.warning("%s did not stop in %.0f s: SIGKILL", self.spec.name, STOP_GRACE_S)
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()


class HangWatch:
    """The heartbeats of the launcher's own processes, by pid, on a session of its own; which
    process fell silent while the others still beat (see the module's doc)."""

    def __init__(self, options: bus.SessionOptions, hang_s: float, first_beat_s: float = FIRST_BEAT_S) -> None:
        self.options = options
        self.hang_s = hang_s
        self.first_beat_s = first_beat_s
        self.lock = threading.Lock()
        self.last: dict[int, float] = {}  # pid -> when its last heartbeat arrived (monotonic)
        self.heard: set[int] = set()  # every pid that has sent a heartbeat
        self.listening_since: float | None = None  # when the watch's subscription was declared

    def on_heartbeat(self, msg, key) -> None:
        with self.lock:
            self.last[msg.pid] = time.monotonic()
            self.heard.add(msg.pid)

    def run(self, stop: threading.Event) -> None:
        """Join the bus (retrying until the router, maybe our own child, is up) and listen until
        `stop`."""
        while not stop.is_set():
            try:
                with bus.Node("launcher", self.options, heartbeat=False, handle_signals=False,
                              switch_interval_s=None) as node:
                    node.subscribe(keys.HEARTBEAT, self.on_heartbeat, team=node.team)
                    with self.lock:
                        self.listening_since = time.monotonic()
                    stop.wait()
                    return
            except SystemExit as exc:  # no router yet
                log.debug("hang watch: %s", exc)
                stop.wait(1.0)

    def hung(self, pids: dict[int, "Supervised"], now: float) -> list[tuple["Supervised", float]]:
        """(child, silent seconds) of each child whose heartbeat stopped while others' arrive."""
        if self.hang_s <= 0:
            return []
        with self.lock:
            self.last = {pid: t for pid, t in self.last.items() if pid in pids}  # forget processes gone
            heard = dict(self.last)
        out = []
        for pid, t in heard.items():
            others = max((u for p, u in heard.items() if p != pid), default=None)
            if now - t > self.hang_s and others is not None and others - t > self.hang_s:
                out.append((pids[pid], now - t))
                with self.lock:
                    self.last.pop(pid, None)
        return out

    def never_beat(self, pids: dict[int, "Supervised"], now: float) -> list[tuple["Supervised", float]]:
        """(child, seconds it has run) of each session child that has sent no heartbeat at all in
        `first_beat_s` of running (not waiting for a core) since it started, while the others'
        heartbeats arrive."""
        if self.first_beat_s <= 0:
            return []
        with self.lock:
            since, heard = self.listening_since, set(self.heard)
            self.heard &= set(pids)  # forget processes gone
            newest = max((t for p, t in self.last.items() if p in pids), default=None)
        if since is None or now - since < LISTEN_S or newest is None or now - newest > (self.hang_s or HANG_S):
            return []  # not listening long enough to say, or nobody heard lately (a network cut)
        return [(c, ran) for pid, c in pids.items()
                if c.spec.session and pid not in heard and (ran := c.running_s(now)) > self.first_beat_s]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("launch", help="start one machine's services from a compose file")
    p.add_argument("file", help="a compose file, e.g. compose/demo.yaml")
    p.add_argument("--role", help="which machine's role to start (default: the only one)")
    p.add_argument("--list", action="store_true", help="print what would run, and exit")
    p.add_argument("--hang-s", type=float, default=HANG_S,
                   help=f"restart a process whose heartbeat stops this long while the others' arrive "
                        f"(default {HANG_S:g}; 0: never)")
    p.add_argument("--first-beat-s", type=float, default=FIRST_BEAT_S,
                   help=f"restart a session process that has sent no heartbeat this long after it started, "
                        f"while the others' arrive (default {FIRST_BEAT_S:g}; 0: never)")
    p.add_argument("--priorities", choices=Scheduler.MODES, default=os.environ.get("VENUS_PRIORITIES") or "on",
                   help="give each process its compose entry's scheduling class (default on, or "
                        "VENUS_PRIORITIES; nice: the frame class by nice alone, never real time; off: every "
                        "process as the launcher is)")
    bus.add_session_arguments(p)
    p.set_defaults(func=run, mode=None)  # None: the compose file's `bus: mode`, else peer


def run(args: argparse.Namespace) -> int:
    try:
        role, specs = load(args.file, args.role)
        if args.mode is None:
            args.mode = bus_defaults(args.file).get("mode", "peer")
    except (OSError, ValueError, yaml.YAMLError) as exc:
        print(f"venus launch: {exc}", file=sys.stderr)
        return 2
    options = bus.SessionOptions.from_args(args)
    extra = options.to_argv()
    if args.list:
        for s in specs:
            print(f"{s.name}: {' '.join(s.argv + (extra if s.session else []))}"
                  + ("" if s.priority == "normal" else f"  [priority {s.priority}]"))
        return 0
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # SIGHUP: its terminal went away
        signal.signal(sig, lambda *_: stop.set())
    scheduler = Scheduler(args.priorities)
    children = [Supervised(s, extra, scheduler) for s in specs]
    log.info("role %s: %s", role, ", ".join(s.name for s in specs))
    watching = (args.hang_s > 0 or args.first_beat_s > 0) and any(s.session for s in specs)
    watch = HangWatch(options, args.hang_s, args.first_beat_s) if watching else None
    watcher = None
    if watch is not None:
        watcher = threading.Thread(target=watch.run, args=(stop,), name="hang-watch", daemon=True)
        watcher.start()
    try:
        for child in children:
            child.start()
            if child.spec.delay_s and stop.wait(child.spec.delay_s):
                break
        while not stop.wait(0.2):
            now = time.monotonic()
            if watch is not None:
                running = {c.proc.pid: c for c in children if c.proc is not None and c.proc.poll() is None}
                for child, silent_s in watch.hung(running, now):
                    child.kill_hung(silent_s)
                for child, silent_s in watch.never_beat(running, now):
                    child.kill_hung(silent_s, first=True)
            for child in children:
                child.poll(now)
            if all(c.proc is not None and c.proc.poll() is not None and not c.spec.restart for c in children):
                break
    finally:
        stop.set()
        # all at once, then the first started (the router the others lean on): one after the
        # other, each a second or two on a loaded machine, 17 processes took over 40 s
        for wave in (children[1:], children[:1]):
            for child in reversed(wave):
                child.terminate()
            deadline = time.monotonic() + STOP_GRACE_S
            for child in reversed(wave):
                child.wait_stopped(deadline)
        if watcher is not None:
            watcher.join(10.0)
    log.info("all stopped")
    return 0

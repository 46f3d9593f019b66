"""The robots' boards: one firmware process per robot behind a pty, driven by its side channel.

Each board is `firmware/build/venus_simavr FIRMWARE.elf` (the AVR image in simavr, the default)
or `firmware/build/venus_host --speed N` (the portable core built for the PC), speaking
firmware/SIDE_CHANNEL.md on stdin/stdout. The board's `motor`, `float` and `stopall` lines turn
the simulated wheels; the simulator writes `enc` (counts moved since the last line) and `light`
lines back. A stable symlink (`--link`) points at the pty, so a gateway keeps one path even
when a dead board is restarted behind it.

Bad input never stops the simulator: a malformed line is counted and logged (rate-limited), a
board that dies is counted and started again after a back-off.
"""
from __future__ import annotations

import logging
import os
import signal
import subprocess
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from venus.child import close_pipes, end, ordinary
from venus.logs import RateLimitedLog
from venus.sidechannel import Event, check_event

log = logging.getLogger("venus.sim.boards")

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "firmware" / "build"
SIMAVR = BUILD / "venus_simavr"
HOST = BUILD / "venus_host"
VENUS_ELF = BUILD / "venus.elf"


@dataclass(frozen=True)
class BoardSpec:
    """How to run one robot's firmware."""

    kind: str = "simavr"  # "simavr" or "host"
    elf: Path = VENUS_ELF  # simavr only
    speed: float = 1.0  # host only: the board's clock runs this many times faster
    freerun: bool = False  # simavr only: do not pace the AVR at real time
    hold: bool = True  # held in reset until a client opens the port (as an Uno)
    command: tuple[str, ...] = ()  # any other program speaking the side channel (tests, tools)

    def argv(self, link: str | None) -> list[str]:
        if self.command:
            return list(self.command)
        if self.kind == "host":
            argv = [str(HOST)]
            if self.speed != 1.0:
                argv += ["--speed", f"{self.speed:g}"]
        elif self.kind == "simavr":
            argv = [str(SIMAVR)]
            if self.freerun:
                argv.append("--freerun")
        else:
            raise ValueError(f"board kind must be simavr or host, not {self.kind!r}")
        if link:
            argv += ["--link", link]
        if not self.hold:
            argv.append("--no-hold")
        if self.kind == "simavr":
            argv.append(str(self.elf))
        return argv

    def available(self) -> bool:
        if self.command:
            return True
        binary = HOST if self.kind == "host" else SIMAVR
        return binary.exists() and (self.kind == "host" or Path(self.elf).exists())


BoardEvent = Event


def parse_line(line: str) -> Event:
    """One side-channel line from a board; raises ValueError when it is malformed."""
    return check_event(line)


class Board:
    """One robot's firmware process, restarted when it dies."""

    def __init__(self, robot_id: str, spec: BoardSpec, link: str | None = None,
                 ratelog: RateLimitedLog | None = None) -> None:
        self.robot_id = robot_id
        self.spec = spec
        self.link = link
        self.ratelog = ratelog or RateLimitedLog(log)
        self.proc: subprocess.Popen | None = None
        self.pty = ""
        self.client_open = False
        self.restarts = 0
        self.bad_lines = 0
        self.deaths = 0
        self.lines_in = 0
        self._events: deque[BoardEvent] = deque()
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._next_start = 0.0
        self._backoff = 0.5
        self._started_at = 0.0
        self._last_light = -1
        # (monotonic wall time, board clock in us) of the first line since the board's last reset
        # and of the latest line: how fast the board's clock runs against the wall
        self.clock_first: tuple[float, int] | None = None
        self.clock_last: tuple[float, int] | None = None
        self.clock_samples: deque[tuple[float, int]] = deque(maxlen=4096)  # since the last reset

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        if self.link:
            Path(self.link).parent.mkdir(parents=True, exist_ok=True)
        self._ready.clear()
        self.pty = ""
        self.client_open = False
        self._last_light = -1
        self.proc = subprocess.Popen(self.spec.argv(self.link), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, text=True, bufsize=1, errors="replace",
                                     start_new_session=True)
        ordinary(self.proc.pid)  # simulated hardware: not the frame path's real-time class
        self._started_at = time.monotonic()
        threading.Thread(target=self._read, args=(self.proc,), name=f"board-{self.robot_id}", daemon=True).start()
        log.info("%s: started %s board (pid %d)", self.robot_id, self.spec.kind, self.proc.pid)

    def wait_ready(self, timeout_s: float = 10.0) -> bool:
        return self._ready.wait(timeout_s)

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    @property
    def pid(self) -> int:
        return self.proc.pid if self.proc is not None else 0

    def check(self, now: float | None = None) -> bool:
        """Restart a dead board after its back-off; returns True when it was (re)started."""
        now = time.monotonic() if now is None else now
        if self.alive:
            if now - self._started_at > 30.0:
                self._backoff = 0.5
            return False
        if self.proc is not None:
            self.deaths += 1
            self.ratelog.warning(f"dead:{self.robot_id}", "%s: board process %d died (exit %s); restarting",
                                 self.robot_id, self.proc.pid, self.proc.returncode)
            close_pipes(self.proc)
            self.proc = None
            self._next_start = now + self._backoff
            self._backoff = min(self._backoff * 2, 10.0)
        if now >= self._next_start:
            self.restarts += 1 if self.deaths else 0
            self.start()
            return True
        return False

    def stop(self, grace_s: float = 2.0) -> None:
        proc = self.proc
        if proc is None:
            return
        if proc.poll() is None:
            try:
                proc.stdin.write("quit\n")
                proc.stdin.flush()
            except (OSError, ValueError):
                pass
            try:
                proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                end(proc, signal.SIGTERM, grace_s)
        close_pipes(proc)
        self.proc = None

    # ------------------------------------------------------------------ the side channel

    def _read(self, proc: subprocess.Popen) -> None:
        try:
            for line in proc.stdout:
                self.lines_in += 1
                try:
                    ev = parse_line(line)
                except ValueError as exc:
                    self.bad_lines += 1
                    self.ratelog.warning(f"bad:{self.robot_id}", "%s: bad side-channel line %r (%s)",
                                         self.robot_id, line.strip()[:80], exc)
                    continue
                stamp = (time.monotonic(), ev.us)
                if ev.word == "reset" or self.clock_first is None:
                    self.clock_first = stamp
                    self.clock_samples.clear()
                self.clock_last = stamp
                self.clock_samples.append(stamp)
                if ev.word == "ready":
                    self.pty = ev.args[0][4:]
                    self._ready.set()
                elif ev.word in ("open", "close"):
                    self.client_open = ev.word == "open"
                with self._lock:
                    self._events.append(ev)
        except (OSError, ValueError):
            pass  # the pipe closed under us: check() sees the death

    def events(self) -> list[BoardEvent]:
        """The events read since the last call, oldest first."""
        with self._lock:
            out = list(self._events)
            self._events.clear()
        return out

    def _write(self, text: str) -> bool:
        proc = self.proc
        if proc is None or proc.poll() is not None:
            return False
        try:
            proc.stdin.write(text)
            proc.stdin.flush()
            return True
        except (OSError, ValueError):
            return False

    def send_encoders(self, counts: list[int]) -> bool:
        if not any(counts):
            return True
        return self._write("enc " + " ".join(str(int(c)) for c in counts) + "\n")

    def send_light(self, value: int, force: bool = False) -> bool:
        if value == self._last_light and not force:
            return True
        self._last_light = value
        return self._write(f"light {int(value)}\n")

    def send_reset(self) -> bool:
        return self._write("reset\n")


def apply_events(sim, robot_id: str, events: list[BoardEvent]) -> None:
    """Turn a board's motor-board writes into the simulated robot's motor powers."""
    for ev in events:
        if ev.word == "motor":
            sim.set_motor(robot_id, int(ev.args[0]), int(ev.args[1]))
        elif ev.word == "float":
            sim.float_motor(robot_id, int(ev.args[0]))
        elif ev.word in ("stopall", "reset"):
            sim.stop_all(robot_id)


class Boards:
    """The four boards of a match, stepped alongside the physics."""

    def __init__(self, sim, spec: BoardSpec, link_dir: str | None = None,
                 ratelog: RateLimitedLog | None = None) -> None:
        self.sim = sim
        self.spec = spec
        self.link_dir = link_dir
        self.boards = {rid: Board(rid, spec, os.path.join(link_dir, rid) if link_dir else None, ratelog)
                       for rid in sim.robot_ids}
        self._light_every = 4
        self._tick = 0

    def start(self, timeout_s: float = 10.0) -> None:
        for b in self.boards.values():
            b.start()
        for b in self.boards.values():
            if not b.wait_ready(timeout_s):
                log.warning("%s: no ready line in %.0f s", b.robot_id, timeout_s)

    def before_step(self) -> None:
        """Apply the boards' motor writes; restart any dead board."""
        now = time.monotonic()
        for rid, b in self.boards.items():
            if b.check(now):
                self.sim.stop_all(rid)
            apply_events(self.sim, rid, b.events())

    def after_step(self) -> None:
        """Feed every board the encoder counts of this step, and the light sensor now and then."""
        self._tick += 1
        light = self._tick % self._light_every == 0
        for rid, b in self.boards.items():
            b.send_encoders(self.sim.take_encoder_counts(rid))
            if light:
                b.send_light(self.sim.light_reading(rid))

    def stop(self) -> None:
        for b in self.boards.values():
            b.stop()

    def __enter__(self) -> "Boards":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

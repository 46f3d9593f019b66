"""The boards' side channel (firmware/SIDE_CHANNEL.md), from Python: one board process.

Both ways of running the firmware off the real board, `venus_host` and `venus_simavr FILE.elf`,
are a process whose stdout carries board events (`<board us> <word> <args..>`) and whose stdin
takes orders (`enc ..`, `light V`, `reset`, `quit`), with the robot's serial port on a pty.
`BoardProcess` starts one, collects its events on a reader thread, and ends it by its own pid.
The simulator, the firmware's tests and benchmarks, and the gateway's tests all drive boards
through it.

    with BoardProcess([VENUS_HOST]) as board:
        port = board.open_serial()          # opening the port resets the board
        board.wait_event("stopall")         # boot: every motor stopped
        board.send("enc 10 10 10 10 0")
"""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

from venus.child import close_pipes, end

BUS_WORDS = frozenset({"motor", "float", "stopall", "i2c"})  # what the I2C boards were told


@dataclass
class Event:
    """One side-channel line: board clock [us], the word, its arguments, our receive time [s]."""

    us: int
    word: str
    args: list[str]
    wall: float = field(default=0.0)

    @property
    def text(self) -> str:
        return " ".join([self.word, *self.args])

    @property
    def ints(self) -> list[int]:
        return [int(a) for a in self.args]


EVENT_WORDS = frozenset({"ready", "open", "close", "reset", "rx", "stats"}) | BUS_WORDS


def check_event(line: str, wall: float = 0.0) -> Event:
    """A stdout line -> Event, checked against SIDE_CHANNEL.md; raises ValueError saying why."""
    parts = line.split()
    if len(parts) < 2:
        raise ValueError("too short")
    clock, word, args = parts[0], parts[1], parts[2:]
    if not clock.isdigit() or word not in EVENT_WORDS:
        raise ValueError("no clock or unknown word")
    try:
        if word == "motor" and (len(args) != 2 or not 0 <= int(args[0]) <= 5 or not -100 <= int(args[1]) <= 100):
            raise ValueError("motor M P out of range")
        if word == "float" and (len(args) != 1 or not 0 <= int(args[0]) <= 5):
            raise ValueError("float M out of range")
    except ValueError as exc:
        raise ValueError(str(exc) if "range" in str(exc) else f"{word}: not numbers") from None
    if word == "ready" and (not args or not args[0].startswith("pty=")):
        raise ValueError("ready without pty=")
    return Event(int(clock), word, args, wall)


def parse_event(line: str, wall: float = 0.0) -> Event | None:
    """A stdout line -> Event, or None for a line that is not a valid event."""
    try:
        return check_event(line, wall)
    except ValueError:
        return None


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


class BoardProcess:
    """One board process and its side channel; events kept in order for waiting on them."""

    def __init__(self, argv: Sequence[str]) -> None:
        self.argv = [str(a) for a in argv]
        self.proc: subprocess.Popen | None = None
        self.pty = ""
        self.events: list[Event] = []
        self.stderr_lines: list[str] = []
        self.bad_lines = 0
        self._cond = threading.Condition()
        self._threads: list[threading.Thread] = []
        self._ports: list = []
        self.port = None  # the last port open_serial opened

    # -- process -------------------------------------------------------------------------
    def start(self, timeout_s: float = 5.0) -> "BoardProcess":
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, bufsize=1)
        self._threads = [threading.Thread(target=self._read_side, daemon=True),
                         threading.Thread(target=self._read_stderr, daemon=True)]
        for t in self._threads:
            t.start()
        ready = self.wait_event("ready", timeout_s=timeout_s)
        self.pty = ready.args[0].removeprefix("pty=")
        return self

    def stop(self, grace_s: float = 3.0) -> int | None:
        """Close our ports, then end the process: `quit`, SIGTERM, SIGKILL, by its pid."""
        for port in self._ports:
            try:
                port.close()
            except OSError:
                pass
        self.port = None
        proc = self.proc
        if proc is None:
            return None
        if proc.poll() is None:
            try:
                self.send("quit")
                proc.wait(min(1.0, grace_s))
            except (BrokenPipeError, ValueError, OSError, subprocess.TimeoutExpired):
                pass
        end(proc, signal.SIGTERM, grace_s)
        for t in self._threads:
            t.join(timeout=2)  # the readers end at EOF, now that the process has gone
        close_pipes(proc)
        return proc.returncode

    def __enter__(self) -> "BoardProcess":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    # -- side channel ----------------------------------------------------------------------
    def _read_side(self) -> None:
        assert self.proc and self.proc.stdout
        for line in self.proc.stdout:
            ev = parse_event(line, time.monotonic())
            with self._cond:
                if ev is None:
                    self.bad_lines += 1
                else:
                    self.events.append(ev)
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def _read_stderr(self) -> None:
        assert self.proc and self.proc.stderr
        for line in self.proc.stderr:
            with self._cond:
                self.stderr_lines.append(line.rstrip("\n"))
                self._cond.notify_all()

    def send(self, order: str) -> None:
        """One order on the side channel (enc, light, reset, quit; simavr also: fault, trace)."""
        assert self.proc and self.proc.stdin
        self.proc.stdin.write(order + "\n")
        self.proc.stdin.flush()

    def mark(self) -> int:
        """An index into events: `since=mark` sees only later lines."""
        with self._cond:
            return len(self.events)

    def since(self, mark: int, words: set[str] | frozenset[str] | None = None) -> list[Event]:
        with self._cond:
            evs = self.events[mark:]
        return [e for e in evs if words is None or e.word in words]

    def events_of(self, word: str, since: int = 0) -> list[Event]:
        return self.since(since, {word})

    def wait_event(self, word: str, pred: Callable[[Event], bool] | None = None, *, since: int = 0,
                   timeout_s: float = 3.0) -> Event:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            i = since
            while True:
                while i < len(self.events):
                    ev = self.events[i]
                    i += 1
                    if ev.word == word and (pred is None or pred(ev)):
                        return ev
                left = deadline - time.monotonic()
                if left <= 0 or (self.proc and self.proc.poll() is not None and i >= len(self.events)):
                    raise TimeoutError(f"no {word!r} event in {timeout_s} s; saw "
                                       f"{[e.text for e in self.events[since:]][-20:]}; "
                                       f"stderr {self.stderr_lines[-5:]}")
                self._cond.wait(left)

    def wait_count(self, words: set[str] | frozenset[str], n: int, since: int, timeout_s: float = 1.0) -> list[Event]:
        """Wait until at least n events of these words arrived since mark; return them all."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                got = [e for e in self.events[since:] if e.word in words]
                left = deadline - time.monotonic()
                if len(got) >= n or left <= 0:
                    return got
                self._cond.wait(left)

    def wait_until(self, test: Callable[[list[Event]], bool], timeout_s: float = 3.0) -> bool:
        """Wait until test(events so far) holds; False if it still does not after timeout_s."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not test(self.events):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def wait_stderr(self, text: str, timeout_s: float = 3.0) -> str:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for line in self.stderr_lines:
                    if text in line:
                        return line
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no stderr line with {text!r}: {self.stderr_lines[-5:]}")
                self._cond.wait(left)

    # -- serial port -----------------------------------------------------------------------
    def open_serial(self, timeout_s: float = 2.0):
        """Open the pty as a client would open /dev/ttyACM0 (115200 8N1)."""
        import serial  # pyserial

        port = serial.Serial(self.pty, 115200, timeout=timeout_s)
        self._ports.append(port)
        self.port = port
        return port

"""Drive venus_simavr from Python: start it, read its side channel, open its serial port.

Used by tests/firmware/test_simavr_*.py and bench/firmware.py. The process is always ended by
its own pid (SIGTERM, then SIGKILL after a grace period).

    with SimavrBoard(elf) as board:
        port = board.open_serial()          # releases the board from reset, as an Uno
        board.wait_event("reset")
        port.write(b"H\\r")
        board.send("enc 10 10 10 10 0")
        board.wait_event("motor", lambda e: e.args == ["0", "50"])
"""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import serial

FIRMWARE = Path(__file__).resolve().parents[1]
BUILD = FIRMWARE / "build"
BINARY = BUILD / "venus_simavr"
TESTFW_ELF = BUILD / "simavr_testfw.elf"
VENUS_ELF = BUILD / "venus.elf"


def build_harness(testfw: bool = True) -> None:
    """make -C firmware/simavr [testfw]; raises CalledProcessError with make's output."""
    targets = ["all", "testfw"] if testfw else ["all"]
    subprocess.run(["make", "-s", "-C", str(FIRMWARE / "simavr"), *targets],
                   check=True, capture_output=True, text=True)


def build_firmware() -> None:
    """make -C firmware all: the real venus.elf (and, through it, the harness)."""
    subprocess.run(["make", "-s", "-C", str(FIRMWARE), "all"],
                   check=True, capture_output=True, text=True)


@dataclass
class Event:
    """One side channel line: board clock [us], the word, its arguments, our wall time [s]."""

    us: int
    word: str
    args: list[str]
    wall: float = field(default=0.0)

    @property
    def ints(self) -> list[int]:
        return [int(a) for a in self.args]


class SimavrBoard:
    """One venus_simavr process and its side channel."""

    def __init__(self, elf: Path | str, *, hold: bool = True, freerun: bool = False,
                 link: Path | str | None = None, binary: Path | str = BINARY) -> None:
        self.argv = [str(binary)]
        if link:
            self.argv += ["--link", str(link)]
        if not hold:
            self.argv.append("--no-hold")
        if freerun:
            self.argv.append("--freerun")
        self.argv.append(str(elf))
        self.proc: subprocess.Popen | None = None
        self.pty = ""
        self.events: list[Event] = []
        self.stderr_lines: list[str] = []
        self._cond = threading.Condition()
        self._ports: list[serial.Serial] = []

    # -- process -----------------------------------------------------------------------
    def start(self, timeout_s: float = 5.0) -> "SimavrBoard":
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, bufsize=1)
        threading.Thread(target=self._read_side, daemon=True).start()
        threading.Thread(target=self._read_stderr, daemon=True).start()
        ready = self.wait_event("ready", timeout_s=timeout_s)
        self.pty = ready.args[0].removeprefix("pty=")
        return self

    def stop(self, grace_s: float = 3.0) -> int | None:
        """Close our ports, then end the process by its pid."""
        for port in self._ports:
            if port.is_open:
                port.close()
        proc = self.proc
        if proc is None:
            return None
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGTERM)
            try:
                proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait()
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            if stream:
                try:
                    stream.close()
                except OSError:
                    pass
        return proc.returncode

    def __enter__(self) -> "SimavrBoard":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    # -- side channel ------------------------------------------------------------------
    def _read_side(self) -> None:
        assert self.proc and self.proc.stdout
        for line in self.proc.stdout:
            parts = line.split()
            if len(parts) < 2:
                continue
            ev = Event(int(parts[0]), parts[1], parts[2:], time.monotonic())
            with self._cond:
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

    def send(self, line: str) -> None:
        """One order on the side channel (enc, light, reset, quit)."""
        assert self.proc and self.proc.stdin
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def mark(self) -> int:
        """An index into events: wait_event(..., since=mark) sees only later lines."""
        with self._cond:
            return len(self.events)

    def wait_event(self, word: str, pred: Callable[[Event], bool] | None = None, *,
                   since: int = 0, timeout_s: float = 3.0) -> Event:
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
                                       f"{[(e.us, e.word, *e.args) for e in self.events[since:]][-20:]}; "
                                       f"stderr {self.stderr_lines[-5:]}")
                self._cond.wait(left)

    def events_of(self, word: str, since: int = 0) -> list[Event]:
        with self._cond:
            return [e for e in self.events[since:] if e.word == word]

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

    # -- serial port -------------------------------------------------------------------
    def open_serial(self, timeout_s: float = 2.0) -> serial.Serial:
        """Open the pty as a client would open /dev/ttyACM0 (115200 8N1)."""
        port = serial.Serial(self.pty, 115200, timeout=timeout_s)
        self._ports.append(port)
        return port

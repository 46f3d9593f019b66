"""Drive firmware/build/venus_host from Python: its pty as a pyserial port, its side channel
(stdin orders, stdout events) per firmware/SIDE_CHANNEL.md.

    with HostBoard() as board:
        port = board.open_serial()          # opening the port resets the board
        board.wait_event("stopall")         # boot: every motor stopped
        port.write(b"V 1 50 0 50\\r"); port.read(1)
        board.send("enc 10 10 10 10 0")

Used by tests/firmware/test_host_*.py. Standard library and pyserial only.
"""
from __future__ import annotations

import os
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[1]
VENUS_HOST = FIRMWARE / "build" / "venus_host"


def build_host() -> Path:
    """Build venus_host if needed (a few seconds at most); return its path."""
    subprocess.run(["make", "-s", "-C", str(FIRMWARE), "host"], check=True)
    return VENUS_HOST


@dataclass(frozen=True)
class Event:
    us: int
    word: str
    args: list[str]

    @property
    def text(self) -> str:
        return " ".join([self.word, *self.args])


class HostBoard:
    """One venus_host process. Events are collected by a reader thread."""

    def __init__(self, *args: str, binary: Path = VENUS_HOST) -> None:
        self.args = [str(binary), *args]
        self.events: list[Event] = []
        self.stderr_lines: list[str] = []
        self._cond = threading.Condition()
        self.proc: subprocess.Popen | None = None
        self.pty: str | None = None
        self.port = None

    # ---- process -------------------------------------------------------------------------
    def start(self) -> "HostBoard":
        self.proc = subprocess.Popen(self.args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, bufsize=1)
        self._threads = [threading.Thread(target=self._read_stdout, daemon=True),
                         threading.Thread(target=self._read_stderr, daemon=True)]
        for t in self._threads:
            t.start()
        ready = self.wait_event("ready", timeout_s=5)
        self.pty = ready.args[0].split("=", 1)[1]
        return self

    def _read_stdout(self) -> None:
        assert self.proc and self.proc.stdout
        for line in self.proc.stdout:
            parts = line.split()
            if len(parts) < 2:
                continue
            ev = Event(int(parts[0]), parts[1], parts[2:])
            with self._cond:
                self.events.append(ev)
                self._cond.notify_all()

    def _read_stderr(self) -> None:
        assert self.proc and self.proc.stderr
        for line in self.proc.stderr:
            with self._cond:
                self.stderr_lines.append(line.rstrip("\n"))
                self._cond.notify_all()

    def send(self, order: str) -> None:
        """One side-channel order (enc, light, reset, quit)."""
        assert self.proc and self.proc.stdin
        self.proc.stdin.write(order + "\n")
        self.proc.stdin.flush()

    def stop(self) -> int | None:
        if self.port is not None:
            self.port.close()
            self.port = None
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            try:
                self.send("quit")
            except (BrokenPipeError, ValueError):
                pass
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                self.proc.kill()          # this process only, by its own handle
                self.proc.wait(timeout=3)
        for t in getattr(self, "_threads", []):
            t.join(timeout=2)         # the readers end at EOF, now that the process has gone
        for f in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            try:
                if f:
                    f.close()
            except (BrokenPipeError, ValueError):
                pass
        return self.proc.returncode

    def __enter__(self) -> "HostBoard":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # ---- serial ------------------------------------------------------------------------------
    def open_serial(self, timeout_s: float = 1.0):
        import serial  # pyserial

        self.port = serial.Serial(self.pty, 115200, timeout=timeout_s)
        return self.port

    # ---- events ------------------------------------------------------------------------------
    def mark(self) -> int:
        with self._cond:
            return len(self.events)

    def since(self, mark: int, words: set[str] | None = None) -> list[Event]:
        with self._cond:
            evs = self.events[mark:]
        return [e for e in evs if words is None or e.word in words]

    def wait_event(self, word: str, pred=None, since: int = 0, timeout_s: float = 2.0) -> Event:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for e in self.events[since:]:
                    if e.word == word and (pred is None or pred(e)):
                        return e
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no {word!r} event within {timeout_s} s; got "
                                       f"{[x.text for x in self.events[since:]]}")
                self._cond.wait(left)

    def wait_count(self, words: set[str], n: int, since: int, timeout_s: float = 1.0) -> list[Event]:
        """Wait until at least n events of these words arrived since mark; return them all."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                got = [e for e in self.events[since:] if e.word in words]
                left = deadline - time.monotonic()
                if len(got) >= n or left <= 0:
                    return got
                self._cond.wait(left)

    def wait_stderr(self, text: str, timeout_s: float = 2.0) -> str:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for line in self.stderr_lines:
                    if text in line:
                        return line
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no stderr line with {text!r}: {self.stderr_lines}")
                self._cond.wait(left)


BUS_WORDS = {"motor", "float", "stopall", "i2c"}


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True

"""A firmware process (host build or the AVR image in simavr) behind its pty, with its events.

The side channel (firmware/SIDE_CHANNEL.md) is read on a thread; `events()` returns what the
board did since the start, as (clock_us, word, args) tuples, and `wait_for` waits for one.
"""
from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "firmware" / "build"
HOST = BUILD / "venus_host"
SIMAVR = BUILD / "venus_simavr"
ELF = BUILD / "venus.elf"


def available(kind: str) -> bool:
    return HOST.exists() if kind == "host" else (SIMAVR.exists() and ELF.exists())


class Board:
    def __init__(self, kind: str = "host", link: str | None = None, hold: bool = True,
                 extra: list[str] | None = None, start=subprocess.Popen) -> None:
        argv = [str(HOST)] if kind == "host" else [str(SIMAVR)]
        if link:
            argv += ["--link", link]
        if not hold:
            argv.append("--no-hold")
        argv += extra or []
        if kind != "host":
            argv.append(str(ELF))
        self.kind = kind
        self.proc = start(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                          text=True, bufsize=1)
        self._events: list[tuple[int, str, tuple[str, ...]]] = []
        self.arrived: list[float] = []  # monotonic time each event was read
        self._cond = threading.Condition()
        self.pty = ""
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.wait_for("ready", timeout=10.0)
        ready = [e for e in self.events() if e[1] == "ready"][0]
        self.pty = ready[2][0].split("=", 1)[1]

    def _read(self) -> None:
        for line in self.proc.stdout:
            parts = line.split()
            if len(parts) < 2:
                continue
            with self._cond:
                self.arrived.append(time.monotonic())
                self._events.append((int(parts[0]), parts[1], tuple(parts[2:])))
                self._cond.notify_all()

    def events(self, word: str | None = None) -> list[tuple[int, str, tuple[str, ...]]]:
        with self._cond:
            return [e for e in self._events if word is None or e[1] == word]

    def motor_events(self) -> list[tuple[str, tuple[str, ...]]]:
        return [(w, a) for _, w, a in self.events() if w in ("motor", "float", "stopall")]

    def wait_for(self, word: str, count: int = 1, timeout: float = 5.0, pred=None) -> bool:
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                n = sum(1 for e in self._events if e[1] == word and (pred is None or pred(e)))
                if n >= count:
                    return True
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)

    def order(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self.order("quit")
                self.proc.wait(3.0)
            except (OSError, subprocess.TimeoutExpired, ValueError):
                self.proc.kill()
                self.proc.wait()
        self._reader.join(2.0)  # the process is gone: its stdout ends, then close the pipes
        for s in (self.proc.stdin, self.proc.stdout):
            try:
                s.close()
            except OSError:
                pass

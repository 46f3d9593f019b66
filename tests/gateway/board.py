"""A firmware process (host build or the AVR image in simavr) behind its pty, with its events.

A thin view over venus.sidechannel.BoardProcess for the gateway's tests: `events()` returns
what the board did since the start, as (clock_us, word, args) tuples, and `wait_for` waits for
one.
"""
from __future__ import annotations

from pathlib import Path

from venus.sidechannel import BoardProcess

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "firmware" / "build"
HOST = BUILD / "venus_host"
SIMAVR = BUILD / "venus_simavr"
ELF = BUILD / "venus.elf"
MOTOR_WORDS = ("motor", "float", "stopall")


class Board:
    def __init__(self, kind: str = "host", link: str | None = None, hold: bool = True,
                 extra: list[str] | None = None) -> None:
        argv = [str(HOST)] if kind == "host" else [str(SIMAVR)]
        if link:
            argv += ["--link", link]
        if not hold:
            argv.append("--no-hold")
        argv += extra or []
        if kind != "host":
            argv.append(str(ELF))
        self.kind = kind
        self.process = BoardProcess(argv).start(timeout_s=10.0)
        self.proc = self.process.proc
        self.pty = self.process.pty

    def events(self, word: str | None = None) -> list[tuple[int, str, tuple[str, ...]]]:
        return [(e.us, e.word, tuple(e.args)) for e in self.process.since(0, None if word is None else {word})]

    @property
    def arrived(self) -> list[float]:
        """Monotonic time each event was read, in the order of events()."""
        return [e.wall for e in self.process.since(0)]

    def motor_events(self) -> list[tuple[str, tuple[str, ...]]]:
        return [(w, a) for _, w, a in self.events() if w in MOTOR_WORDS]

    def wait_for(self, word: str, count: int = 1, timeout: float = 5.0, pred=None) -> bool:
        def enough(events) -> bool:
            n = sum(1 for e in events if e.word == word and (pred is None or pred((e.us, e.word, tuple(e.args)))))
            return n >= count
        return self.process.wait_until(enough, timeout)

    def order(self, line: str) -> None:
        self.process.send(line)

    def stop(self) -> None:
        self.process.stop()

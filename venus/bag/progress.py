"""The one-line progress of `venus record` and `venus play`: redrawn in place on a terminal,
a plain line every few seconds otherwise (logs, pipes)."""
from __future__ import annotations

import time
from typing import TextIO

PLAIN_PERIOD_S = 10.0


def mb(n_bytes: int) -> str:
    return f"{n_bytes / 1e6:.1f} MB"


def clock(seconds: float) -> str:
    """mm:ss.s (or h:mm:ss.s)."""
    seconds = max(0.0, seconds)
    m, s = divmod(seconds, 60.0)
    h, m = divmod(int(m), 60)
    return f"{h}:{m:02d}:{s:04.1f}" if h else f"{m:02d}:{s:04.1f}"


def bar(fraction: float, width: int = 24) -> str:
    fraction = min(1.0, max(0.0, fraction))
    full = int(round(fraction * width))
    return "#" * full + "-" * (width - full)


class Line:
    def __init__(self, stream: TextIO, quiet: bool = False) -> None:
        self.stream = stream
        self.quiet = quiet
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._last_plain = time.monotonic()
        self._drawn = False

    def note(self, text: str) -> None:
        """A line of its own (above the progress line on a terminal)."""
        if self.quiet:
            return
        self._clear()
        print(text, file=self.stream, flush=True)

    def update(self, text: str, force: bool = False) -> None:
        if self.quiet:
            return
        if self.tty:
            self.stream.write("\r\x1b[2K" + text)
            self.stream.flush()
            self._drawn = True
        elif force or time.monotonic() - self._last_plain >= PLAIN_PERIOD_S:
            self._last_plain = time.monotonic()
            print(text, file=self.stream, flush=True)

    def done(self, text: str) -> None:
        if self.quiet:
            return
        if self.tty:
            self.update(text)
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
        else:
            print(text, file=self.stream, flush=True)

    def _clear(self) -> None:
        if self.tty and self._drawn:
            self.stream.write("\r\x1b[2K")
            self._drawn = False

"""What the accepted primitives are doing: running, done or cancelled, and why.

Pure bookkeeping for the core (no I/O). Two parts run side by side on separate motors:

- `drive` (motors 0..3): a move_cm, a rotate_deg or the kick's spin, an R on the board, which
  stops every motor (one stop-all byte) when the encoders reach the goal;
- `grabber` (motor 4, no encoder): a timed M. It must get its `grabber_ms` of running however
  often the board stops every motor under it (a plain stop's S, the end of an R), so the time
  it has run is counted here and the rest is sent again after each such stop (`GrabberMove`).

`Book` keeps the part running on each and the last ones that ended, for RobotStatus.primitives.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from schemas.messages import PrimitiveStatus, now_ns

KEEP_ENDED = 8  # ended parts listed in RobotStatus.primitives
MIN_RESUME_S = 0.02  # a grabber move stopped this close to its end is taken as done


class Book:
    def __init__(self, keep: int = KEEP_ENDED) -> None:
        self.running: dict[str, PrimitiveStatus] = {}  # part -> the one running on it
        self.ended: deque[PrimitiveStatus] = deque(maxlen=keep)

    def start(self, part: str, kind: str, source: str, seq: int, action: str) -> PrimitiveStatus:
        """A part accepted; whatever ran on the same motors must have been ended first."""
        assert part not in self.running, f"{part} still runs {self.running[part]}"
        entry = PrimitiveStatus(kind=kind, part=part, source=source, seq=seq, action=action, started_ns=now_ns())
        self.running[part] = entry
        return entry

    def end(self, part: str, state: str, why: str) -> PrimitiveStatus | None:
        """End the part running on `part` (if any) as done or cancelled, with why."""
        entry = self.running.pop(part, None)
        if entry is not None:
            entry.state, entry.why, entry.ended_ns = state, why, now_ns()
            self.ended.append(entry)
        return entry

    def cancel_all(self, why: str) -> None:
        for part in list(self.running):
            self.end(part, "cancelled", why)

    def snapshot(self) -> list[PrimitiveStatus]:
        """Oldest first: the ended ones, then those running."""
        live = sorted(self.running.values(), key=lambda e: e.started_ns)
        return [PrimitiveStatus(**{f: getattr(e, f) for f in e.__struct_fields__}) for e in (*self.ended, *live)]


@dataclass
class GrabberMove:
    """A timed run of the grabber motor that must get `total_s` of running in all."""

    action: str  # open, close
    power: int
    total_s: float
    run_s: float = 0.0  # run before the current stretch
    since: float | None = None  # when the current stretch began (the M's ack); None: not running
    resume: bool = False  # the board stopped it: the rest is to be sent again
    pending: bool = False  # an M for it is on its way

    def powered(self, now: float) -> None:
        self.since, self.resume, self.pending = now, False, False

    def stopped(self, at: float) -> None:
        """The board stopped every motor at `at` (or, for an R's end, no earlier than that)."""
        if self.since is not None:
            self.run_s += max(0.0, at - self.since)
            self.since = None
        self.resume = True

    def remaining(self, now: float) -> float:
        ran = self.run_s + (now - self.since if self.since is not None else 0.0)
        return self.total_s - ran

    def finished(self, now: float) -> bool:
        """It has had its time (or so nearly that sending the rest is not worth a line)."""
        if self.since is not None:
            return self.remaining(now) <= 0.0
        return self.resume and self.remaining(now) < MIN_RESUME_S

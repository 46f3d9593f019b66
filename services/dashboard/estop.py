"""The dashboard's one way to act: an e-stop per robot. No I/O.

Engaged, a robot gets `stop` at e-stop priority (100, above strategy 10 and teleop 50) with a
`LEASE_MS` lease, sent again every `REFRESH_S` while it stays engaged, so the gateway keeps the
motors stopped whatever else is sent; released, a `release` hands control back at once (the
gateway then obeys the next live source). A dashboard that dies lets go within the lease (and at
once by its liveliness token: the gateway drops a source whose process is gone).
"""
from __future__ import annotations

from dataclasses import dataclass

from schemas.messages import PRIORITY_ESTOP, MotionCommand

LEASE_MS = 1000
REFRESH_S = 0.25


@dataclass
class Engaged:
    since: float  # the caller's monotonic clock [s]
    last_sent: float = -1e9


class EStops:
    def __init__(self, source: str, robots: tuple[str, ...]) -> None:
        self.source = source[:64]
        self.robots = robots
        self.engaged: dict[str, Engaged] = {}
        self.seq = 0
        self.sent = 0

    def check(self, robot: object) -> str:
        if robot not in self.robots:
            raise ValueError(f"robot must be one of {', '.join(self.robots)}, not {robot!r}")
        return robot  # type: ignore[return-value]

    def _command(self, stamp_ns: int, **what) -> MotionCommand:
        self.seq += 1
        self.sent += 1
        return MotionCommand(stamp_ns=stamp_ns, source=self.source, priority=PRIORITY_ESTOP, seq=self.seq, **what)

    def engage(self, robot: str, now: float, stamp_ns: int) -> MotionCommand:
        """The first stop, sent at once."""
        e = self.engaged.setdefault(self.check(robot), Engaged(now))
        e.last_sent = now
        return self._command(stamp_ns, stop=True, lease_ms=LEASE_MS)

    def release(self, robot: str, now: float, stamp_ns: int) -> MotionCommand | None:
        """The release, or None if it was not engaged."""
        if self.engaged.pop(self.check(robot), None) is None:
            return None
        return self._command(stamp_ns, release=True)

    def due(self, now: float, stamp_ns: int) -> list[tuple[str, MotionCommand]]:
        """The stops to send again now."""
        out = []
        for robot, e in sorted(self.engaged.items()):
            if now - e.last_sent >= REFRESH_S:
                e.last_sent = now
                out.append((robot, self._command(stamp_ns, stop=True, lease_ms=LEASE_MS)))
        return out

    def view(self, now: float) -> dict:
        """For the page: every engaged robot, since when, under which source."""
        return {r: {"engaged": True, "since_s": round(now - e.since, 1), "source": self.source,
                    "priority": PRIORITY_ESTOP} for r, e in sorted(self.engaged.items())}

"""Who is in control: motion command sources, each with a priority and a lease (twist_mux style).

The highest-priority source whose lease is live is in control; ties go to the most recent
command. An e-stop (priority >= PRIORITY_ESTOP) outranks everyone. When the controlling lease
lapses, the next live source takes over; when none is left, nobody is (and the gateway stops the
motors). Like twist_mux, the arbiter itself never invents motion.

A source hands control back with a release (`MotionCommand.release`, or `lease_ms` 0): its lease
ends at once and the decision is taken again as if it had lapsed.

A lease counts from the command's stamp (the shell hands in the time the command was issued,
not when it arrived), and a source whose process is gone (its liveliness token vanished) loses
control at once: `gone(sender, now)`.

Velocity commands are a deadman: their lease counts for at most `deadman_s`, so motors stop
within that time (plus one gateway tick and one line on the wire) of the last source going quiet,
whatever lease a source asked for. Primitive moves (R on the board, which stops itself) keep the
lease they asked for, so a long rotate is not cut short.
"""
from __future__ import annotations

from dataclasses import dataclass

from schemas.messages import PRIORITY_ESTOP, MotionCommand


@dataclass
class Source:
    name: str
    priority: int
    expires: float  # monotonic seconds
    received: float
    cmd: MotionCommand
    released: bool = False
    sender: str = ""  # the publishing process's liveliness key ("" when unknown)
    ended: str = ""  # why its lease was ended before its time ("its process is gone", ...)


@dataclass(frozen=True)
class Decision:
    source: Source | None
    reason: str


def is_primitive(cmd: MotionCommand) -> bool:
    return bool(cmd.move_cm or cmd.rotate_deg or cmd.grabber != "none" or cmd.kick != "none")


class Arbiter:
    def __init__(self, deadman_s: float = 0.25) -> None:
        self.deadman_s = deadman_s
        self.sources: dict[str, Source] = {}
        self._last: str | None = None  # the source in control at the last decision
        self._note = ""

    def offer(self, cmd: MotionCommand, now: float, sender: str = "") -> Source:
        """Record a command from its source (a source's newest command replaces its last);
        `now` is when it was issued (its stamp, on this clock): the lease counts from there."""
        lease = cmd.lease_ms / 1000.0
        if not is_primitive(cmd) and not cmd.stop:
            lease = min(lease, self.deadman_s)
        src = Source(cmd.source, cmd.priority, now + lease, now, cmd, sender=sender)
        self.sources[cmd.source] = src
        return src

    def release(self, source: str, now: float) -> None:
        """`source` hands control back: its lease ends now."""
        src = self.sources.get(source)
        if src is not None and self.end(source, now, f"{source} released control"):
            src.released = True

    def end(self, name: str, now: float, why: str) -> bool:
        """End a source's lease now (`why` goes into the reasons); True if it was live."""
        src = self.sources.get(name)
        if src is None or src.expires <= now:
            return False
        src.expires = now
        src.ended = why
        return True

    def hold(self, name: str, until: float) -> None:
        """Keep `name`'s lease live until at least `until` (its primitive still runs), unless
        its lease was ended on purpose (a release, valid false, its process gone)."""
        src = self.sources.get(name)
        if src is not None and not src.ended and src.expires < until:
            src.expires = until

    def gone(self, sender: str, now: float) -> list[str]:
        """The process behind `sender` went away: every source it spoke for loses control now.
        Returns their names."""
        names = [s.name for s in self.sources.values() if sender and s.sender == sender]
        return [n for n in names if self.end(n, now, f"{n}'s process is gone")]

    @staticmethod
    def _ended(src: Source) -> str:
        return src.ended or f"{src.name}'s lease lapsed"

    def decide(self, now: float) -> Decision:
        live = [s for s in self.sources.values() if s.expires > now]
        for name in [n for n, s in self.sources.items() if s.expires <= now and now - s.expires > 60.0]:
            del self.sources[name]  # forget sources quiet for a minute
        if not live:
            prev = self.sources.get(self._last) if self._last else None
            if prev is not None:
                reason = f"no live source: motors stopped ({self._ended(prev)})"
            elif self._last:
                reason = f"no live source: motors stopped ({self._last}'s lease lapsed)"
            else:
                reason = "no live source: motors stopped" if self.sources else "no source yet"
            return Decision(None, reason)
        best = max(live, key=lambda s: (s.priority, s.received))
        if best.priority >= PRIORITY_ESTOP:
            reason = f"e-stop from {best.name}"
        elif len(live) == 1:
            reason = f"only live source (priority {best.priority})"
        else:
            others = sorted((s for s in live if s is not best), key=lambda s: -s.priority)
            reason = f"highest live priority {best.priority} over {others[0].name} ({others[0].priority})"
        if self._last != best.name:
            prev = self.sources.get(self._last) if self._last else None
            self._note = f"; took over when {self._ended(prev)}" if prev and prev.expires <= now else ""
        reason += self._note
        self._last = best.name
        return Decision(best, reason)

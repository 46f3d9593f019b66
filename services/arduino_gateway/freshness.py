"""How old a motion command is, and whether the lab's clocks agree well enough to tell.

Pure: no bus, no clock of its own; the shell hands in the gateway's wall clock and what Zenoh
says about each sample.

- A command's age is the gateway's wall clock (UNIX ns, `time.time_ns()`) minus its `stamp_ns`
  (the capture time of what it rests on: a strategy's command carries its world frame's stamp,
  teleop stamps the key press). Every machine of a lab keeps its wall clock by NTP (chrony), so
  the stamps of the camera PC, the laptops and the gateway are comparable. A command older than
  `max_age_s` (default 100 ms), one stamped more than `max_age_s` in the future, and one that
  says `valid: false` are refused. A command's lease counts from its stamp, not from its
  arrival, so a late command also ends early.
- Whether the clocks agree is measured, not assumed: with Zenoh's timestamping on (the bus turns
  it on for every session) each sample carries its publisher's clock at the moment of the put.
  Over a window, the smallest (gateway clock - publisher's stamp) of one sender is its clock's
  offset plus the shortest transit (well under a millisecond on a lab's network): a measured
  clock offset per sender, robust to the late bursts a network cut delivers. When it exceeds
  the bound, every command of that sender looks stale (or early) for a reason that is not the
  network, and the status says so in words (`clock_warning`), rather than refusing silently.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from schemas.messages import MotionCommand

DEFAULT_MAX_AGE_S = 0.1
WINDOW_S = 10.0  # the clock offset is the lowest envelope over this long
BUCKET_S = 1.0  # ... kept as one minimum per bucket


@dataclass(frozen=True)
class Verdict:
    """What the gateway makes of one command: `refused` is '' (take it), 'stale' or 'invalid'."""

    refused: str
    why: str
    age_s: float  # gateway clock - stamp_ns, seconds (negative: stamped ahead)


class LowerEnvelope:
    """The minimum of a stream of values over a sliding time window, in O(1) memory."""

    def __init__(self, window_s: float = WINDOW_S, bucket_s: float = BUCKET_S) -> None:
        self.window_s = window_s
        self.bucket_s = bucket_s
        self._buckets: deque[tuple[float, float]] = deque()  # (bucket start, min)

    def add(self, t: float, value: float) -> None:
        start = t - (t % self.bucket_s)
        if self._buckets and self._buckets[-1][0] == start:
            if value < self._buckets[-1][1]:
                self._buckets[-1] = (start, value)
        else:
            self._buckets.append((start, value))
        self._expire(t)

    def _expire(self, t: float) -> None:
        while self._buckets and self._buckets[0][0] < t - self.window_s:
            self._buckets.popleft()

    def value(self, t: float) -> float | None:
        self._expire(t)
        return min(v for _, v in self._buckets) if self._buckets else None


class Freshness:
    """Judges commands by age and keeps, per sender, the measured offset of its clock."""

    def __init__(self, max_age_s: float = DEFAULT_MAX_AGE_S, window_s: float = WINDOW_S) -> None:
        if not max_age_s > 0:
            raise ValueError(f"max_age_s must be > 0, not {max_age_s}")
        self.max_age_s = max_age_s
        self.window_s = window_s
        self._offsets: dict[str, LowerEnvelope] = {}  # sender -> gateway clock - publisher clock, s
        self._ages: dict[str, LowerEnvelope] = {}  # source -> lowest age on arrival, s
        self._seen: dict[str, float] = {}  # sender/source -> wall seconds last heard

    def judge(self, cmd: MotionCommand, now_ns: int, sent_ns: int | None = None, sender: str = "") -> Verdict:
        """`now_ns`: the gateway's wall clock on arrival; `sent_ns`: the Zenoh timestamp of the
        sample (the publisher's clock at put time) if any; `sender`: who published it (its
        liveliness key, or the Zenoh id that stamped it)."""
        now_s = now_ns / 1e9
        who = sender or cmd.source
        if sent_ns is not None:
            self._envelope(self._offsets, who, now_s).add(now_s, (now_ns - sent_ns) / 1e9)
            self._seen[who] = now_s
        if not cmd.valid:
            return Verdict("stale", f"{cmd.source} says valid: false", 0.0)
        if cmd.stamp_ns <= 0:
            return Verdict("stale", "no stamp_ns: its age cannot be judged", float("inf"))
        age = (now_ns - cmd.stamp_ns) / 1e9
        self._envelope(self._ages, cmd.source, now_s).add(now_s, age)
        self._seen[cmd.source] = now_s
        if age > self.max_age_s:
            return Verdict("stale", f"{age * 1e3:.0f} ms old (bound {self.max_age_s * 1e3:.0f} ms)", age)
        if age < -self.max_age_s:
            return Verdict("stale", f"stamped {-age * 1e3:.0f} ms ahead of this gateway's clock "
                                    f"(bound {self.max_age_s * 1e3:.0f} ms)", age)
        return Verdict("", "", age)

    def _envelope(self, table: dict[str, LowerEnvelope], who: str, now_s: float) -> LowerEnvelope:
        env = table.get(who)
        if env is None:
            if len(table) > 256:  # forget the quietest: senders come and go (a pid in each name)
                for name in sorted(table, key=lambda n: self._seen.get(n, 0.0))[:64]:
                    del table[name]
            env = table[who] = LowerEnvelope(self.window_s)
        return env

    def clock_offsets(self, now_ns: int) -> dict[str, float]:
        """Measured (gateway clock - sender's clock) per sender heard in the window, seconds."""
        now_s = now_ns / 1e9
        out = {}
        for who, env in self._offsets.items():
            v = env.value(now_s)
            if v is not None:
                out[who] = v
        return out

    def warning(self, now_ns: int) -> str:
        """A sentence for RobotStatus.clock_warning: the senders whose clocks disagree with this
        gateway's beyond the bound, and the sources whose every command arrives too old; '' when
        all is well."""
        now_s = now_ns / 1e9
        bound_ms = self.max_age_s * 1e3
        parts = []
        for who, off in sorted(self.clock_offsets(now_ns).items()):
            if abs(off) > self.max_age_s:
                side = "behind" if off > 0 else "ahead of"
                parts.append(f"the clock of {who} is {abs(off) * 1e3:.0f} ms {side} this gateway's")
        for source, env in sorted(self._ages.items()):
            lowest = env.value(now_s)
            if lowest is not None and lowest > self.max_age_s and not any(source in p for p in parts):
                parts.append(f"every command of {source} arrives at least {lowest * 1e3:.0f} ms old")
        if not parts:
            return ""
        return ("; ".join(parts) + f": commands older than {bound_ms:.0f} ms are refused as stale. "
                "Synchronise the lab's clocks (chrony/NTP) or make the source stamp its commands when it issues them.")

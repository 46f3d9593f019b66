"""The link state machine: one line in flight, acks, retries, handshake and reset detection.

Sans-IO: the driver hands in bytes and the time, and asks what to write and when to call again.
No sockets, no threads, no sleeps here, so the tests feed it synthetic byte streams.

Rules (measured-notes: the Uno's 64-byte receive buffer loses bytes of lines sent back to back):
- never more than one line in flight; the next one goes when the reply has come;
- the ack timeout is the line's time on the wire plus the reply byte plus a margin;
- no reply, or a reply that says the line arrived damaged (C, B, K, L, U, O): send the very
  same bytes again (same seq: the board acks a duplicate without running it again). A board
  that answers at all, if only to say a copy arrived damaged, is there: its line goes again
  however noisy the wire (up to MAX_SENDS copies). Only `retries` copies in a row that get no
  reply byte whatever, with nothing at all heard from the board for `silence_s`, make the
  request fail; the link then handshakes afresh. (With 5 % of the bytes lost a 35-byte CRC line
  gets through one time in eight: a fixed count of copies lost commands that a live board would
  have taken. And a count alone is a time that a loaded host shrinks: at a load of 14 on two
  cores the board behind simavr went 0.6 s without a byte, 30 copies' worth at the shipped
  20 ms margin, and 3 of 10,000 commands were lost to such gaps at a load of 13-27.);
- replies carry no seq, so a late reply to an earlier copy could be taken for the answer to the
  next line. After any request that needed more than one copy, or saw a stray byte, the link
  waits until the last copy's timeout has run out ("settle") and throws away what arrives; on a
  noisy link it waits two byte times after every reply, so a reply byte the radio doubled is not
  the next line's;
- on a noisy link a single `C` can be corrupted into `D`. With `confirm="noisy"` an ack that
  comes while the link has shown corruption (a damaged-line reply, a byte that is no possible
  answer) in the last `noisy_window_s` is confirmed by sending the line once more and getting a
  second ack (the board cannot run a duplicate twice), which costs one round trip. Only a byte
  read after the confirming copy (or a resend) was written can answer it: late replies of the
  last line's copies that come in one read would otherwise ack and confirm a line unseen;
- CRC mode (Venus firmware): the handshake is `H 1 *HH`, with its CRC token, which the board
  takes whether or not it is in CRC mode (in CRC mode a bare `H` is refused like any token-less
  line, so a bit flip of the probe cannot switch CRC mode off). A bare `I` without CRC must then
  be refused with `C`. The link sends that probe now and then: `D`/`N` means the board has reset
  (or left CRC mode), so it handshakes again and tells its owner the link came back
  (`generation`). No single-bit corruption of the probe can change the board's state.
- `firmware="original"`: a bare `H`, as the original PC software sent; if that is refused with
  `C` (a Venus board left in CRC mode), the same handshake goes again with its token. The
  original firmware answers every line ten times (`DDDDDDDDDD`): after a reply the link drains
  the nine copies by count (the next line waits until they are in, or until they cannot come
  any more), so a late copy is never taken for the next line's answer. And it says nothing to
  `I`/`Y` while a motor runs: with the original, an unanswered `I`/`Y` is "busy", not a lost
  line, and never counts against the link.
"""
from __future__ import annotations

import statistics
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from services.arduino_gateway.protocol import Codec, Line, ProtocolError, reply_name

RTT_WINDOW = 16  # acks in the median that RobotStatus.rtt_s shows
MAX_SENDS = 2000  # copies of one line to a board that keeps answering, at most
LATE_MAX_S = 0.25  # the settle after a line of several copies grows with late replies up to this
ORIGINAL_REPEAT = 10  # the original firmware sends each reply byte this many times
DAMAGED = {"checksum", "unknown", "bad_token", "count", "too_long", "range"}
# The answers each command can give when its line arrived whole; any other byte is noise.
OUTCOMES = {"I": {"done", "no"}, "Y": {"done", "no"}, "A": {"done", "no", "bus"}, "T": {"done", "bus"},
            "J": {"done", "full"}}


def outcomes(letter: str) -> set[str]:
    return OUTCOMES.get(letter, {"done"})


@dataclass
class Request:
    """A command or query for the board; `on_done(result)` gets 'done', 'no', 'bus' or None."""

    letter: str
    params: tuple[int, ...] = ()
    on_done: Callable[[str | None], None] | None = None
    tag: object = None
    hops: object = None  # the schemas Hops of the command this line answers (its owner stamps the write)
    # filled in by the link
    line: Line | None = None
    sends: int = 0
    result: str | None = None
    heard: bool = False  # a reply byte arrived since the last copy went
    silent: int = 0  # copies in a row that got no reply byte at all


@dataclass
class LinkStats:
    acks: int = 0
    retries: int = 0
    timeouts: int = 0
    checksum_errors: int = 0
    line_errors: int = 0  # other "arrived damaged" replies
    stray_bytes: int = 0
    failures: int = 0
    confirms: int = 0
    resets_detected: int = 0
    busy_silences: int = 0  # the original's unanswered I/Y: a motor runs
    reset_doubts: int = 0  # a probe answered D/N once (a reset, or a garbled C): asked again
    drained: int = 0  # copies of the original's repeated replies let pass
    handshakes: int = 0
    handshake_failures: int = 0
    # ack round trip of the state-changing lines (first byte written -> reply byte read): the
    # median of the last RTT_WINDOW; queries (the probe's 2 bytes) and replies that may belong to
    # an earlier copy (after a timeout) are not counted
    rtt_s: float = 0.0
    rtts: list[float] = field(default_factory=list, repr=False)  # every one counted, up to keep_rtts


class Link:
    """One board's link. `firmware` is 'venus' (CRC mode), 'original' or 'auto' (probe)."""

    def __init__(self, firmware: str = "venus", margin_s: float = 0.02, retries: int = 20,
                 confirm: str = "noisy", noisy_window_s: float = 2.0, probe_period_s: float = 0.25,
                 keep_rtts: int = 0, harden: bool = True, silence_s: float = 2.0) -> None:
        if firmware not in ("venus", "original", "auto"):
            raise ValueError(f"firmware must be venus, original or auto, not {firmware!r}")
        if confirm not in ("never", "noisy", "always"):
            raise ValueError(f"confirm must be never, noisy or always, not {confirm!r}")
        self.firmware = firmware
        self.codec = Codec(crc=False, harden=harden)
        self.spec = self.codec.spec
        self.byte_s = self.spec.bits_per_byte / self.spec.baud
        self.margin_s = margin_s
        self.retries = retries
        self.silence_s = silence_s
        self.confirm = confirm
        self.noisy_window_s = noisy_window_s
        self.probe_period_s = probe_period_s
        self.keep_rtts = keep_rtts
        self.stats = LinkStats()
        self.state = "down"  # down, handshake, up
        self.generation = 0  # +1 each time the link comes up (port opened, board reset)
        self.detected = ""  # "venus" or "original" once up
        self._queue: deque[Request] = deque()
        self._inflight: Request | None = None
        self._confirming = False
        self._deadline = 0.0
        self._last_tx = 0.0
        self._timed_out = False  # the line in flight timed out once: a reply may be an older copy's
        self._heard_at = 0.0  # when the board last sent a byte that is a reply code
        self._recent_rtts: deque[float] = deque(maxlen=RTT_WINDOW)
        self._late: deque[tuple[float, float]] = deque()  # (when, how long after the last write) of replies
        self._settle_until = 0.0
        self._noisy_until = 0.0
        self._next_probe = 0.0
        self._seq = 0
        self._stage = ""  # handshake stage: "h" then "probe"
        self._h_token = False  # original firmware: the bare H was refused with C, send H *HH
        self._probed_plain = False  # auto: one probe answered D/N already (a second must agree)
        self._reset_doubt = False  # up: one probe answered D/N; the next one decides
        self._drain_byte = 0  # the original's repeated reply byte being let pass
        self._drain_left = 0
        self._drain_until = 0.0
        self._why = ""  # why the in-flight line goes again at the next poll: damaged, confirm
        self._prepared: tuple | None = None  # (request, seq, crc mode, Line) encoded ahead

    # -- owner's side
    @property
    def up(self) -> bool:
        return self.state == "up"

    @property
    def busy(self) -> bool:
        return self._inflight is not None or bool(self._queue)

    @property
    def inflight(self) -> Request | None:
        """The request whose line is on the wire (or about to be: just returned by `poll`)."""
        return self._inflight

    def queued(self) -> int:
        return len(self._queue)

    def submit(self, req: Request) -> Request:
        """Queue a request; raises ProtocolError for a command the board would refuse."""
        cmd = self.spec.commands.get(req.letter)
        seq = 0 if cmd is not None and cmd.state_changing else None
        self.codec.check(req.letter, tuple(req.params), seq)
        self._queue.append(req)
        return req

    def opened(self, now: float) -> None:
        """The port is open: handshake."""
        self._fail_all()
        self._heard_at = now
        self._start_handshake(now)

    def closed(self, now: float) -> None:
        """The port is gone: every request fails, nothing is sent until `opened`."""
        self.state = "down"
        self._fail_all()

    # -- driver's side
    def next_deadline(self) -> float | None:
        if self.state == "down":
            return None
        if self._drain_left:
            return self._drain_until
        if self._inflight is not None:
            return self._deadline
        if self._settle_until:
            return self._settle_until
        if self._queue or self.state == "handshake":
            return 0.0
        return self._next_probe if self._probing() else None

    def poll(self, now: float) -> bytes | None:
        """Bytes to write now, or None."""
        if self.state == "down":
            return None
        if self._drain_left:
            if now < self._drain_until:
                return None  # the original's copies of its last reply are still coming
            self._drain_left = 0  # the rest were lost: none is left to wait for
        if self._inflight is not None:
            why, self._why = self._why, ""
            if why == "confirm":
                self._arm(now)
                return self._inflight.line.data
            if not why:
                if now < self._deadline:
                    return None
                req = self._inflight
                if self._silence_means_busy(req):
                    self.stats.busy_silences += 1
                    self._complete(req, "no", now)  # the original's silence: a motor runs
                    return None
                self.stats.timeouts += 1  # lost bytes or a slow board: no sign of corruption
                self._timed_out = True
                req.silent = 0 if req.heard else req.silent + 1
            return self._resend(now)
        if self._settle_until:
            if now < self._settle_until:
                return None
            self._settle_until = 0.0
        if self.state == "handshake":
            return self._send_handshake(now)
        if self._probing() and now >= self._next_probe:
            return self._send(Request("I", tag="probe"), self._bare_probe(), now)
        if not self._queue:
            return None
        req = self._queue.popleft()
        cmd = self.spec.commands[req.letter]
        seq = None
        if cmd.state_changing:
            seq = self._seq = (self._seq + 1) % self.spec.seq_modulo
        prepared, self._prepared = self._prepared, None
        if prepared is not None and prepared[:3] == (req, seq, self.codec.crc):
            return self._send(req, prepared[3], now)
        try:
            line = self.codec.encode(req.letter, tuple(req.params), seq)
        except ProtocolError:
            self._finish(req, None)
            return None
        return self._send(req, line, now)

    def prepare(self) -> None:
        """Encode the next queued line while one is in flight: CPU time off the wire's path."""
        if self._prepared is not None or not self._queue or self.state != "up":
            return
        req = self._queue[0]
        seq = None
        if self.spec.commands[req.letter].state_changing:
            seq = (self._seq + 1) % self.spec.seq_modulo
        try:
            self._prepared = (req, seq, self.codec.crc, self.codec.encode(req.letter, tuple(req.params), seq))
        except ProtocolError:
            pass

    def written(self, now: float) -> None:
        """The bytes of the last `poll` went on the wire at `now` (the driver's clock just before
        its write): the ack timeout and the round trip count from there, not from the poll."""
        if self._inflight is not None:
            self._arm(now)

    def feed(self, data: bytes, now: float) -> None:
        for b in data:
            self._on_byte(b, now)

    # -- internals
    def _silence_means_busy(self, req: Request) -> bool:
        return (self.detected == "original" and self.state == "up" and req.tag is None
                and req.letter in ("I", "Y") and not req.heard)

    def _probing(self) -> bool:
        return self.state == "up" and self.codec.crc and self.probe_period_s > 0

    def _bare_probe(self) -> Line:
        return Line(b"I\r", "I", None, (), False)

    def _start_handshake(self, now: float) -> None:
        self.state = "handshake"
        self._stage = "h"
        self._probed_plain = False
        self.codec.crc = False
        self._inflight = None
        self._why = ""
        self._settle_until = 0.0

    def _send_handshake(self, now: float) -> bytes:
        if self._stage == "h":
            flag = () if self.firmware == "original" else (1,)
            line = self.codec.encode("H", flag, crc=self.firmware != "original" or self._h_token)
            return self._send(Request("H", flag, tag="handshake"), line, now)
        return self._send(Request("I", tag="probe"), self._bare_probe(), now)

    def _send(self, req: Request, line: Line, now: float) -> bytes:
        req.line = line
        req.sends = 1
        self._inflight = req
        self._confirming = False
        self._timed_out = False
        self._why = ""
        self._arm(now)
        return line.data

    def _resend(self, now: float) -> bytes | None:
        req = self._inflight
        if (req.silent >= self.retries and now - self._heard_at >= self.silence_s) or req.sends >= MAX_SENDS:
            self.stats.failures += 1
            self._inflight = None
            if req.tag in ("handshake", "probe"):
                self.stats.handshake_failures += 1
            if req.tag in ("handshake", "probe") and self.state == "handshake":
                self._h_token = False
                self._start_handshake(now)  # keep trying; the driver reopens the port if it must
                self._settle_until = now + self._timeout(req.line)
                return None
            self._finish(req, None)
            self._start_handshake(now)
            self._settle_until = now + self._timeout(req.line)
            return None
        req.sends += 1
        self.stats.retries += 1
        self._arm(now)
        return req.line.data

    def _timeout(self, line: Line) -> float:
        return (len(line.data) + 1) * self.byte_s + self.margin_s

    def _arm(self, now: float) -> None:
        self._last_tx = now
        self._deadline = now + self._timeout(self._inflight.line)
        self._inflight.heard = False

    def _mark_noisy(self, now: float) -> None:
        self._noisy_until = now + self.noisy_window_s

    def _on_byte(self, b: int, now: float) -> None:
        req = self._inflight
        name = reply_name(self.spec, b)
        if name is not None:
            self._heard_at = now
            self._note_late(now)
        if self._drain_left and b == self._drain_byte:
            self._drain_left -= 1  # one more copy of the original's repeated reply
            self.stats.drained += 1
            return
        if req is not None and name is not None:
            req.heard = True
        if req is not None and self._why:
            # a copy is due to go (the confirming one, or a resend after a damaged-line reply):
            # bytes before it cannot be its answer. Two late Ds of the last line's copies in one
            # read (a relay or a radio that held them) acked a line and then confirmed it,
            # before the confirming copy had even been written, and the line never ran.
            self.stats.stray_bytes += 1
            return
        if req is None:
            if self._settle_until:
                self._settle_until = max(self._settle_until, now + 3 * self.byte_s)
            if not self._settle_until or self.firmware != "original":
                self.stats.stray_bytes += 1
                if name is None or name in DAMAGED:  # a late valid reply is no sign of corruption
                    self._mark_noisy(now)
            return
        if name is None or (name not in DAMAGED and name not in outcomes(req.letter)):
            self.stats.stray_bytes += 1
            self._mark_noisy(now)
            return
        if name in DAMAGED and not (req.tag == "probe" and name == "checksum"):
            if name == "checksum":
                self.stats.checksum_errors += 1
                if req.tag == "handshake" and self.firmware == "original" and not self._h_token:
                    # a Venus board in CRC mode refuses a bare H: send it with its token
                    self._h_token = True
                    req.line = self.codec.encode("H", req.params, crc=True)
            else:
                self.stats.line_errors += 1
            self._mark_noisy(now)
            self._why = "damaged"  # send the same line again at the next poll
            self._deadline = now
            return
        self._rtt(req, now)
        if self.firmware == "original" or self.detected == "original":
            # the original sends each reply ten times: whatever goes next (the next line, a
            # confirming copy) waits for the nine copies, counted, or for as long as they take
            self._drain_byte = b
            self._drain_left = ORIGINAL_REPEAT - 1
            self._drain_until = now + (ORIGINAL_REPEAT + 2) * self.byte_s + self.margin_s
        if req.line.state_changing and name == "done":
            self.stats.acks += 1
            if not self._confirming and (self.confirm == "always" or
                                         (self.confirm == "noisy" and now < self._noisy_until)):
                self._confirming = True
                self.stats.confirms += 1
                self._why = "confirm"  # the confirming copy goes at the next poll
                self._deadline = now
                return
        self._complete(req, name, now)

    def _note_late(self, now: float) -> None:
        """A reply byte came this long after the last write (a lower bound on how late it is)."""
        if not self._last_tx:
            return  # nothing written yet: no lateness to tell
        late = self._late
        late.append((now, now - self._last_tx))
        while late and late[0][0] < now - self.noisy_window_s:
            late.popleft()

    def _late_s(self, now: float) -> float:
        """How late replies have come in the last noisy_window_s, at most LATE_MAX_S."""
        return min(max((d for t, d in self._late if t >= now - self.noisy_window_s), default=0.0), LATE_MAX_S)

    def _rtt(self, req: Request, now: float) -> None:
        if not req.line.state_changing or self._timed_out:
            return
        rtt = now - self._last_tx
        self._recent_rtts.append(rtt)
        self.stats.rtt_s = statistics.median(self._recent_rtts)
        if self.keep_rtts and len(self.stats.rtts) < self.keep_rtts:
            self.stats.rtts.append(rtt)

    def _complete(self, req: Request, name: str, now: float) -> None:
        self._inflight = None
        # on a noisy wire, a doubled reply byte is not the next line's answer (a clean one pays nothing)
        self._settle_until = now + 2 * self.byte_s if now < self._noisy_until else 0.0
        if req.sends > 1 or self._confirming:
            # a copy's reply may still come: wait out its timeout, and one margin more for a
            # board (or a host) that was late (a late D taken as the next line's ack loses it);
            # longer while replies have come later than that (a loaded host, a relay or a radio
            # that held bytes: replies 15 ms after the last copy, past a 5 ms margin, acked and
            # confirmed the next line with two Ds, and it never ran)
            wait = max(self._timeout(req.line), self._late_s(now)) + self.margin_s
            self._settle_until = max(self._settle_until, self._last_tx + wait)
        if self.state == "handshake":
            self._handshake_step(req, name, now)
            return
        if req.tag == "probe":
            self._next_probe = now + self.probe_period_s
            if name in ("done", "no") and not self._reset_doubt:
                # CRC mode is off (the board has reset), or the C was garbled into D/N: ask again
                # at once, after a settle, before handshaking (a false reset costs a handshake)
                self._reset_doubt = True
                self.stats.reset_doubts += 1
                self._next_probe = now
                self._settle_until = max(self._settle_until, now + self._timeout(req.line))
            elif name in ("done", "no"):  # twice: the board has reset
                self._reset_doubt = False
                self.stats.resets_detected += 1
                self._start_handshake(now)
            else:
                self._reset_doubt = False
            return
        self._finish(req, name)

    def _handshake_step(self, req: Request, name: str, now: float) -> None:
        if self._stage == "h":
            if name != "done":
                self._start_handshake(now)
                return
            self.stats.handshakes += 1
            if self.firmware == "original":
                self._link_up("original", crc=False, now=now)
            else:
                self._stage = "probe"
                self.codec.crc = True  # the board is in CRC mode from here on, if it is ours
            return
        if name == "checksum":
            self._link_up("venus", crc=True, now=now)
        elif self.firmware == "auto" and not self._probed_plain:
            # D or N: the original firmware, or a stray byte (a late copy of H's D, the original's
            # ten Ds): ask once more after a settle before concluding
            self._probed_plain = True
            self._settle_until = max(self._settle_until, now + self._timeout(req.line))
        elif self.firmware == "auto":
            self._link_up("original", crc=False, now=now)
        else:  # a Venus board that did not take `H 1`: say so and try again
            self._start_handshake(now)

    def _link_up(self, kind: str, crc: bool, now: float) -> None:
        self.codec.crc = crc
        self.detected = kind
        self.state = "up"
        self.generation += 1
        self._next_probe = now + self.probe_period_s

    def _finish(self, req: Request, result: str | None) -> None:
        req.result = result
        if req.on_done is not None:
            req.on_done(result)

    def _fail_all(self) -> None:
        if self._inflight is not None and self._inflight.tag not in ("handshake", "probe"):
            self._finish(self._inflight, None)
        self._inflight = None
        while self._queue:
            self._finish(self._queue.popleft(), None)
        self._settle_until = 0.0

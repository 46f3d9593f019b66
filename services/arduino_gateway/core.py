"""The gateway's core: motion commands in, link requests out, status for the bus.

Plain class, no I/O: `offer` takes a decoded MotionCommand, `step(now)` arbitrates and submits
protocol requests to the Link, `status(now)` builds the RobotStatus. The shell (__main__) calls
them from one thread; `offer` and `sender_gone` are also safe from Zenoh's threads (they only
queue).

Freshness (freshness.py): the shell hands `offer` an Arrival (its wall clock, the sample's Zenoh
timestamp, the sender's liveliness key). A command older than the bound, stamped ahead of it, or
marked `valid: false` is refused and counted (`refused["stale"]`); the rest take part with their
lease counted from their stamp. When a sender's liveliness token vanishes (`sender_gone`), the
sources it spoke for lose control at the next step, and what it sends later is refused.
"""
from __future__ import annotations

import logging
import math
import threading
from collections import deque
from dataclasses import dataclass

from schemas.messages import (PRIORITY_ESTOP, REFUSAL_REASONS, REFUSED_INVALID, REFUSED_LOWER_PRIORITY,
                              REFUSED_STALE, Hops, MotionCommand, RobotStatus, now_ns)
from services.arduino_gateway import primitives as prim
from services.arduino_gateway.arbiter import Arbiter, is_primitive
from services.arduino_gateway.freshness import DEFAULT_MAX_AGE_S, Freshness
from services.arduino_gateway.link import Link, Request
from services.arduino_gateway.protocol import ProtocolError
from services.arduino_gateway.running import Book, GrabberMove
from venus.drive import DriveSpec
from venus.holonomic import Mix
from venus.logs import RateLimitedLog

log = RateLimitedLog(logging.getLogger("venus.arduino_gateway"))
IDLE_POLL_S = 0.05  # how often a running drive primitive is asked whether it has finished (Y)
GRAB_POLL_S = 0.01  # ... while a grabber move runs beside it (its stop-all stops the grabber too)
HOLD_S = 0.1  # a source's lease is kept at least this far ahead while its drive primitive runs
GONE_MEMORY_S = 60.0  # a vanished sender's later commands are refused for this long


@dataclass(frozen=True)
class Arrival:
    """What the shell knows of a command beyond its payload."""

    wall_ns: int  # the gateway's wall clock when it arrived (time.time_ns())
    sent_ns: int | None = None  # the sample's Zenoh timestamp: its publisher's clock at put time
    sender: str = ""  # the publisher's liveliness key (the bus's attachment), "" if unknown


def is_release(cmd: MotionCommand) -> bool:
    """`release`, or a lease of 0 ms: the source hands control back."""
    return cmd.release or cmd.lease_ms == 0


def check_command(cmd: MotionCommand) -> str | None:
    """Why a decoded command is refused (as invalid), or None. Ranges are already checked by the
    schema; a command built in Python (not decoded) is checked here as well."""
    if not cmd.source or len(cmd.source) > 64:
        return "source must be a name of 1..64 characters"
    for name in ("direction", "speed", "turn_rate", "move_cm", "rotate_deg"):
        if not math.isfinite(getattr(cmd, name)):
            return f"{name} is not a finite number"
    moving = cmd.speed > 0 or cmd.turn_rate != 0
    if is_release(cmd):
        if moving or cmd.stop or is_primitive(cmd):
            return "a release (release, or lease_ms 0) hands control back: it cannot also ask for motion or stop"
        return None
    if cmd.priority >= PRIORITY_ESTOP and not cmd.stop:
        return f"priority {cmd.priority} is the e-stop's: such a command must say stop"
    drives = [n for n in ("move_cm", "rotate_deg") if getattr(cmd, n)] + (["kick"] if cmd.kick != "none" else [])
    if len(drives) > 1 or (drives and moving):
        return f"one drive motion at a time, got {drives + (['velocity'] if moving else [])}"
    return None


class Gateway:
    def __init__(self, robot: str, cal: prim.Calibration, link: Link, deadman_s: float = 0.25,
                 drive: DriveSpec | None = None, max_age_s: float = DEFAULT_MAX_AGE_S) -> None:
        self.robot = robot
        self.drive = drive or DriveSpec.for_robot(robot)
        self.cal = cal.for_drive(self.drive)
        self.mix: Mix | None = None  # the velocity command in force, as mixed (saturation)
        self.link = link
        self.arbiter = Arbiter(deadman_s)
        self.freshness = Freshness(max_age_s)
        self._gone: dict[str, float] = {}  # vanished sender -> monotonic time it vanished
        self._ends: deque[tuple[str, str, float]] = deque(maxlen=1000)  # ("sender"|"source", name, t)
        self.port = ""
        self.reconnects = 0
        self.refused = dict.fromkeys(REFUSAL_REASONS, 0)  # RobotStatus.refused, this core's part
        self.released: dict[str, int] = {}  # source -> seq of its last release (RobotStatus.released)
        self.send_errors = 0
        self.powers = [0] * link.spec.motor_count  # believed in force, from acked commands
        self._timed_until = [0.0] * link.spec.motor_count
        self.ball = False
        self.ball_stamp_ns = 0
        self.ball_fresh = False  # a reading arrived since the last status
        self.reason = "no source yet"
        self.in_control = ""
        self._inbox: deque[tuple[MotionCommand, float, str]] = deque(maxlen=1000)  # (cmd, issued, sender)
        self._lock = threading.Lock()
        self._mode = "stopped"  # stopped, velocity, primitive
        self._prim_owner = ""
        self._sent_powers: list[int] | None = None
        self._last_v = 0.0
        self._drive_pending = False
        self._done_keys: set[tuple[str, int]] = set()
        self._next_ball = 0.0
        self._next_idle_poll = 0.0
        self._ball_pending = False
        self._generation = 0
        self._now = 0.0
        self._fed = 0.0  # when the core last sent the board a line
        self._estops_done: set[tuple[str, int]] = set()  # e-stops (source, seq) the board acked
        # the accepted primitives (RobotStatus.primitives) and the grabber's timed move
        self.book = Book()
        self.grab: GrabberMove | None = None
        self.grabber = "unknown"  # RobotStatus.grabber
        self._prim_motor = 0  # the drive motor Y asks about while an R runs
        self._drive_seen = 0.0  # when the board last said that R still ran
        # latency (RobotStatus.hops): the command in force last seen by _drive, the hops of a new
        # one until its line is submitted, and the whole path of the last one written
        self._driven: MotionCommand | None = None
        self._hops_pending: Hops | None = None
        self.last_hops = Hops()

    # -- input
    def offer(self, cmd: MotionCommand, now: float, arrival: Arrival | None = None) -> str | None:
        """Queue a command for the next step; returns why it is refused, or None. `now` is the
        monotonic clock on arrival; `arrival` its wall clock and sender (the shell always gives
        it; without it the command is taken as issued `now`, for tests of arbitration alone)."""
        why = check_command(cmd)
        if why is not None:
            return self.refuse(REFUSED_INVALID, why)
        issued, sender = now, ""
        if arrival is not None:
            sender = arrival.sender
            with self._lock:
                verdict = self.freshness.judge(cmd, arrival.wall_ns, arrival.sent_ns, sender)
                gone = sender in self._gone
            if verdict.refused:
                if not cmd.valid:
                    with self._lock:  # its newest word says not to trust it: its lease ends too
                        self._ends.append(("source", cmd.source, now))
                return self.refuse(REFUSED_STALE, f"stale: {verdict.why}")
            if gone:
                return self.refuse(REFUSED_STALE, f"its sender {sender} has gone (liveliness token vanished)")
            issued = now - max(verdict.age_s, 0.0)  # the lease counts from the stamp
            if cmd.hops.capture_ns:
                cmd.hops.command_received_ns = arrival.wall_ns
        with self._lock:
            self._inbox.append((cmd, issued, sender))
        return None

    def sender_gone(self, sender: str, now: float) -> None:
        """A liveliness token vanished: its process is gone (killed, crashed, cut off)."""
        with self._lock:
            self._gone[sender] = now
            self._ends.append(("sender", sender, now))

    def sender_back(self, sender: str) -> None:
        """A liveliness token (re)appeared: that process is there (again)."""
        with self._lock:
            self._gone.pop(sender, None)

    def refuse(self, reason: str, why: str) -> str:
        """Count a refused command under `reason` (a key of RobotStatus.refused); returns `why`."""
        with self._lock:
            self.refused[reason] = self.refused.get(reason, 0) + 1
        return why

    @property
    def rejected(self) -> int:
        """Commands refused for what they are (every reason but lower_priority)."""
        return sum(n for r, n in self.refused.items() if r != REFUSED_LOWER_PRIORITY)

    # -- the step
    def step(self, now: float) -> None:
        self._now = now
        with self._lock:
            inbox = list(self._inbox)
            self._inbox.clear()
            ends = list(self._ends)
            self._ends.clear()
            for sender, t in list(self._gone.items()):
                if now - t > GONE_MEMORY_S:
                    del self._gone[sender]
        for cmd, t, sender in inbox:
            if is_release(cmd):
                self.arbiter.release(cmd.source, t)
                self.released[cmd.source] = cmd.seq
                continue
            self.released.pop(cmd.source, None)  # it takes part again
            self.arbiter.offer(cmd, t, sender)
            if cmd.query_ball and (cmd.source, cmd.seq, "ball") not in self._done_keys:
                self._done_keys.add((cmd.source, cmd.seq, "ball"))
                self._next_ball = 0.0
        for kind, name, t in ends:
            if kind == "sender":
                self.arbiter.gone(name, t)
            else:
                self.arbiter.end(name, t, f"{name} said valid: false")
        for m, until in enumerate(self._timed_until):
            if until and now >= until:
                self.powers[m], self._timed_until[m] = 0, 0.0
        if not self.link.up:
            self._drive_pending = False
            self._ball_pending = False
            self._cut("the link went down")
            if self.link.detected != "original":
                # Venus firmware: out of reach, its own watchdog stops every motion
                self.powers = [0] * len(self.powers)
            # the original firmware has no watchdog: the powers stay what the board was last
            # told (the status says so, with link_up false) until a line reaches it again
            return
        if self.link.generation != self._generation:
            self._link_came_up()
        if "drive" in self.book.running:  # a drive primitive keeps its source in control to its end
            self.arbiter.hold(self._prim_owner, now + HOLD_S)
        decision = self.arbiter.decide(now)
        self.reason = decision.reason
        src = decision.source
        self.in_control = src.name if src else ""
        outranked = sum(1 for cmd, _, _ in inbox if not is_release(cmd) and cmd.source != self.in_control)
        if outranked:
            with self._lock:
                self.refused[REFUSED_LOWER_PRIORITY] += outranked
        for s in self.arbiter.sources.values():  # primitives of sources not in control are dropped
            if s is not src and is_primitive(s.cmd):
                self._done_keys.add((s.name, s.cmd.seq))
        self._drive(src.cmd if src else None, now, decision.reason)
        self._tend_grabber(now)
        self._poll_ball(now)
        self._keep_fed(now)
        if len(self._done_keys) > 10_000:
            self._done_keys.clear()

    def _drive(self, cmd: MotionCommand | None, now: float, reason: str = "") -> None:
        """The command in control (None: nobody) -> what the board should do.

        Primitives (schemas/README.md "Primitives"): a (source, seq) not seen before starts its
        parts; a running drive primitive is cancelled by a newer drive primitive, a velocity or a
        stop from the source in control, another source taking control, or its source's lease
        ending early (release, valid false, its process gone); a grabber move only by an e-stop
        or a newer grabber command (a kick opens). Both end with a board reset or a lost link."""
        if cmd is not self._driven:  # a new command in force: its line, if one goes, carries its hops
            self._driven = cmd
            self._hops_pending = cmd.hops if cmd is not None and cmd.hops.capture_ns else None
        if cmd is not None and cmd.stop and cmd.priority >= PRIORITY_ESTOP:
            self.mix = None
            self._cut(f"e-stop from {cmd.source}")
            return self._estop(cmd)
        key = (cmd.source, cmd.seq) if cmd is not None else None
        fresh = cmd is not None and is_primitive(cmd) and key not in self._done_keys
        if fresh:
            self._done_keys.add(key)
        if fresh and cmd.kick != "none":
            self._start_grabber(cmd)  # the kick: open, then spin (the next line, ~3.5 ms later)
        self._drive_part(cmd, fresh, now, reason)
        if fresh and cmd.grabber != "none" and cmd.kick == "none":
            self._start_grabber(cmd)  # after the drive's line: a stop (S) in it must not cut this

    def _drive_part(self, cmd: MotionCommand | None, fresh: bool, now: float, reason: str) -> None:
        running = self.book.running.get("drive")
        if cmd is None:
            self.mix = None
            if running is not None:
                self._end_drive(f"{reason}")
            return self._want_stop()
        by = f"{cmd.source} (seq {cmd.seq})"
        if running is not None and running.source != cmd.source:
            self._end_drive(f"{cmd.source} took control")
            running = None
        if cmd.stop:
            self.mix = None
            if running is not None:
                self._end_drive(f"a stop from {by}")
            return self._want_stop()
        if fresh and (cmd.move_cm or cmd.rotate_deg or cmd.kick != "none"):
            if running is not None:
                self._end_drive(f"replaced by a newer primitive from {by}")
            self.mix = None
            return self._run_primitive(cmd, now)
        if cmd.speed > 0 or cmd.turn_rate != 0:
            if running is not None:
                self._end_drive(f"a velocity command from {by}")
            self.mix = prim.velocity(self.drive, cmd.direction, cmd.speed, cmd.turn_rate)
            return self._want_velocity(self.mix.powers, now)
        self.mix = None
        if running is not None and self._mode == "primitive":
            return self._poll_idle(now)  # no motion asked: the primitive runs on
        self._want_stop()

    def _end_drive(self, why: str, state: str = "cancelled") -> None:
        self.book.end("drive", state, why)

    def _cut(self, why: str) -> None:
        """Whatever runs is over (e-stop, board reset, lost link): every part is cancelled."""
        if self.book.running:
            self.book.cancel_all(why)
        if self.grab is not None:
            self.grab = None
            self.grabber = "unknown"

    def _estop(self, cmd: MotionCommand) -> None:
        """An e-stop always writes S to the board, whatever the core believes is running (a
        board it lost track of, an original firmware reset with its motors on), once per e-stop
        command and again until the board has acked it."""
        key = (cmd.source, cmd.seq)
        if key in self._estops_done or self._drive_pending:
            return
        self._mode = "stopped"
        self._sent_powers = None

        def done(result: str | None) -> None:
            if result == "done":
                self._estops_done.add(key)
                if len(self._estops_done) > 1000:
                    self._estops_done = {key}

        self._submit(prim.stop(), drive=True, then=done)

    def may_reopen(self) -> bool:
        """May the driver close and reopen the port (which resets an Uno)? Not while motors may
        run on a board that nothing else would stop (the original firmware has no watchdog)."""
        return not (self.link.detected == "original" and any(self.powers))

    def _want_stop(self) -> None:
        if self._mode != "stopped" and not self._drive_pending:
            self._mode = "stopped"
            self._sent_powers = None
            self._submit(prim.stop(), drive=True)

    def _want_velocity(self, powers: list[int], now: float) -> None:
        if self._drive_pending:
            return
        if self._mode == "velocity" and powers == self._sent_powers and now - self._last_v < self.cal.refresh_s:
            self._hops_pending = None  # nothing to write for it: the next refresh is not its consequence
            return
        if not any(powers):
            return self._want_stop()
        self._mode = "velocity"
        self._sent_powers = powers
        self._last_v = now
        self._submit(prim.run_forever(powers), drive=True)

    def _run_primitive(self, cmd: MotionCommand, now: float) -> None:
        """A drive primitive: one R, which the board ends by itself (and stops every motor)."""
        if cmd.move_cm:
            kind, drive = "move_cm", prim.move_cm(self.cal, cmd.move_cm)
            action = f"{'forward' if cmd.move_cm > 0 else 'back'} {abs(cmd.move_cm):g} cm"
        elif cmd.rotate_deg:
            kind, drive, action = "rotate_deg", prim.rotate_deg(self.cal, cmd.rotate_deg), f"rotate {cmd.rotate_deg:+g} deg"
        else:
            kind, drive, action = "kick", prim.kick_spin(self.cal, cmd.kick), f"spin {cmd.kick}"
        self.book.start("drive", kind, cmd.source, cmd.seq, action)
        if not drive:  # too small to move at all
            return self._end_drive("nothing to do (below the calibration's smallest move)", "done")
        self._mode = "primitive"
        self._prim_owner = cmd.source
        params = drive[0][1]
        self._prim_motor = next((m for m, p in zip(params[1::2], params[2::2]) if p), params[1])
        self._sent_powers = None
        self._drive_seen = now
        self._next_idle_poll = now + IDLE_POLL_S
        self._submit(drive, drive=True)

    def _start_grabber(self, cmd: MotionCommand) -> None:
        """A grabber move (or a kick's opening): it replaces the one running, if any."""
        action = "open" if cmd.kick != "none" else cmd.grabber
        kind = "kick" if cmd.kick != "none" else "grabber"
        if self.grab is not None:
            self.book.end("grabber", "cancelled", f"replaced by a newer grabber command from {cmd.source} (seq {cmd.seq})")
        self.book.start("grabber", kind, cmd.source, cmd.seq, action)
        (letter, params), = prim.grabber(self.cal, action)
        self.grab = GrabberMove(action, params[2], params[0] / 1000.0)
        self.grabber = "opening" if action == "open" else "closing"
        self._send_grabber(self.grab, params[0])

    def _send_grabber(self, move: GrabberMove, ms: int) -> None:
        move.pending = True

        def done(result: str | None) -> None:
            if self.grab is not move:
                return  # replaced or cut meanwhile
            if result == "done":
                move.powered(self._now)
            else:
                self.grab, self.grabber = None, "unknown"
                self.book.end("grabber", "cancelled", "the board did not take it")

        self._submit([("M", (ms, self.link.spec.grabber_motor, move.power))], drive=False, then=done)

    def _tend_grabber(self, now: float) -> None:
        """A grabber move ends when it has had its time; after the board stopped every motor
        under it (a stop's S, an R's end) the rest of its time is sent again."""
        g = self.grab
        if g is None or g.pending:
            return
        if g.finished(now):
            self.grab = None
            self.grabber = "open" if g.action == "open" else "closed"
            self.book.end("grabber", "done", f"ran its {g.total_s * 1000:.0f} ms")
        elif g.resume:
            self._send_grabber(g, max(1, int(round(g.remaining(now) * 1000))))

    def _poll_idle(self, now: float) -> None:
        """Ask whether the R has ended (Y on one of its motors: an I would wait for the grabber)."""
        if self._drive_pending or now < self._next_idle_poll:
            return
        self._next_idle_poll = now + (GRAB_POLL_S if self.grab is not None else IDLE_POLL_S)

        def done(result: str | None) -> None:
            self._drive_pending = False
            if self._mode != "primitive":
                return
            if result == "no":
                self._drive_seen = self._now
            elif result == "done":  # the board's stop-all ended the R, and stopped every motor
                self._mode = "stopped"
                self.powers[:] = [0] * len(self.powers)
                self._end_drive("ran to its end (the board stopped it on its encoders)", "done")
                if self.grab is not None:
                    self.grab.stopped(self._drive_seen)

        self._drive_pending = True
        self._send(Request("Y", (self._prim_motor,), on_done=done))

    def _poll_ball(self, now: float) -> None:
        if self._ball_pending or now < self._next_ball:
            return
        period = 1.0 / self.cal.ball_poll_hz if self.cal.ball_poll_hz > 0 else math.inf
        self._next_ball = now + period

        def done(result: str | None) -> None:
            self._ball_pending = False
            if result in ("done", "no"):
                self.ball = result == "done"
                self.ball_stamp_ns = now_ns()
                self.ball_fresh = True

        self._ball_pending = True
        self._send(Request("A", (self.cal.ball_threshold,), on_done=done))

    def _send(self, req: Request) -> None:
        """Every line the core sends is one the board accepts, and feeds its watchdog."""
        self.link.submit(req)
        self._fed = self._now

    def _keep_fed(self, now: float) -> None:
        """While a motor may run (a timed grabber move, say, with nothing else to send), a
        query at least every refresh_s keeps the board's watchdog fed: the board then stops by
        itself within watchdog_ms of the gateway going away, and not before."""
        if (self.link.detected == "venus" and any(self.powers) and not self._drive_pending
                and now - self._fed >= self.cal.refresh_s):
            self._send(Request("I"))

    def _submit(self, cmds: list[prim.Cmd], drive: bool, then=None) -> None:
        for i, (letter, params) in enumerate(cmds):
            last = i == len(cmds) - 1

            def done(result: str | None, letter=letter, params=params, last=last) -> None:
                if result == "done":
                    self._in_force(letter, params)
                elif result is None:
                    self.send_errors += 1
                    if drive:
                        self._mode, self._sent_powers = "unknown", None  # send the wish again
                if drive and last:
                    self._drive_pending = False
                if last and then is not None:
                    then(result)

            hops, self._hops_pending = (self._hops_pending, None) if drive and last else (None, self._hops_pending)
            try:
                self._send(Request(letter, params, on_done=done, hops=hops))
            except ProtocolError as exc:  # a calibration that asks for what the board refuses
                self.send_errors += 1
                log.warning(f"refused:{letter}", "not sent to the board: %s", exc)
                return
            if drive and last:
                self._drive_pending = True

    def _in_force(self, letter: str, params: tuple[int, ...]) -> None:
        if letter == "S":
            self.powers = [0] * len(self.powers)
            self._timed_until = [0.0] * len(self._timed_until)
            if self.grab is not None:  # a plain stop: the grabber's rest goes again
                self.grab.stopped(self._now)
            return
        head = {"V": 0, "R": 1, "M": 1}.get(letter)
        if head is None:
            return
        for m, p in zip(params[head::2], params[head + 1::2]):
            self.powers[m] = p
            if letter == "M":
                self._timed_until[m] = self._now + params[0] / 1000.0

    def _link_came_up(self) -> None:
        self._generation = self.link.generation
        if self.link.detected == "original":
            # the original firmware may not stop its motors at a reset: what it was last told
            # may still run; whatever is wished now (a stop, a velocity) is sent again
            if any(self.powers):
                self._mode, self._sent_powers = "unknown", None
        else:
            self.powers = [0] * len(self.powers)  # Venus firmware boots with every motor stopped
        self._drive_pending = self._ball_pending = False
        if self.cal.watchdog_ms and self.link.detected == "venus":
            self._send(Request("W", (self.cal.watchdog_ms,)))
        if self._mode == "velocity":
            self._mode, self._sent_powers = "unknown", None  # restore the commanded state
        elif self._mode == "primitive":
            self._mode = "stopped"  # a move cut by a reset is not resumed
        self._cut("the board reset (or the link came up again) before it ended")
        self._next_ball = 0.0

    def written(self, req: Request | None, wall_ns: int) -> None:
        """The driver wrote `req`'s line to the port at `wall_ns`: the first copy of a line that
        answers a command with hops completes them (RobotStatus.hops)."""
        if req is not None and req.hops is not None and req.sends == 1 and not req.hops.serial_written_ns:
            req.hops.serial_written_ns = wall_ns
            self.last_hops = req.hops

    # -- output
    def status(self, dropped: dict[str, int] | None = None) -> RobotStatus:
        """The RobotStatus now; `dropped`: the payloads the bus refused before they were commands
        (bus.Counters.by_reason), added to this core's refusals."""
        s = self.link.stats
        self.ball_fresh = False
        with self._lock:
            refused = dict(self.refused)
        for reason, n in (dropped or {}).items():
            refused[reason] = refused.get(reason, 0) + n
        rejected = sum(n for r, n in refused.items() if r != REFUSED_LOWER_PRIORITY)
        return RobotStatus(
            stamp_ns=now_ns(), valid=self.link.up, robot=self.robot, link_up=self.link.up, port=self.port,
            firmware=self.link.detected, line_check="crc8" if self.link.codec.crc else "sum",
            rtt_s=s.rtt_s, acks=s.acks, retries=s.retries, timeouts=s.timeouts,
            checksum_errors=s.checksum_errors, reconnects=self.reconnects,
            motor_powers=list(self.powers), ball_sensor=self.ball, ball_sensor_stamp_ns=self.ball_stamp_ns,
            source_in_control=self.in_control, control_reason=self.reason, rejected_commands=rejected,
            refused=refused, released=dict(self.released), saturated=bool(self.mix and self.mix.saturated),
            command_scale=self.mix.scale if self.mix else 1.0, clock_warning=self._clock_warning(),
            primitives=self.book.snapshot(), grabber=self.grabber,
            hops=self.last_hops)

    def _clock_warning(self) -> str:
        with self._lock:
            return self.freshness.warning(now_ns())

"""The serial side of the shell: find the port, open it, pump bytes between it and the Link.

A port is given as a path (`/dev/ttyACM0`, a pty), a glob (`/dev/ttyACM*`: the radio stick
comes back as ttyACM1 after an unplug) or a USB id `usb:VID:PID[:SERIAL]` (hex, as lsusb shows
them); `set_port` changes it while running (the simulator's published path, `--port sim`). When the port vanishes the driver closes it, looks for it again every `reopen_s`, and
the link handshakes on the new one; the gateway core then restores the commanded state.
"""
from __future__ import annotations

import glob
import logging
import os
import select
import threading
import time
from typing import Callable

import serial
from serial.tools import list_ports

from services.arduino_gateway.link import Link, Request

log = logging.getLogger("venus.arduino_gateway.serial")


def find_ports(spec: str) -> list[str]:
    """Candidate device paths for a port spec, best first."""
    if spec.startswith("usb:"):
        parts = spec.split(":")[1:]
        if len(parts) < 2:
            raise ValueError(f"bad USB id {spec!r}: use usb:VID:PID[:SERIAL]")
        vid, pid = int(parts[0], 16), int(parts[1], 16)
        serial_no = parts[2] if len(parts) > 2 else None
        return sorted(p.device for p in list_ports.comports()
                      if p.vid == vid and p.pid == pid and (serial_no is None or p.serial_number == serial_no))
    if any(c in spec for c in "*?["):
        return sorted(glob.glob(spec))
    return [spec] if os.path.exists(spec) else []


class SerialDriver:
    """Owns the port; call `run` on one thread. `tick(now)` runs the gateway core each turn, and
    `after(now)`, if given, once the turn's line is written (the status: it never delays a line).

    `act_now()` (from another thread: a command's arrival) runs the core and writes its line on
    the calling thread when the serial thread is waiting, rather than waking that thread to do it:
    one thread hand-off less between a command's arrival and its bytes on the wire. The two
    threads take turns under one lock (the port, the link and the core are never touched by both
    at once), and a caller that finds the serial thread busy never waits: it wakes it instead."""

    def __init__(self, link: Link, port_spec: str, tick: Callable[[float], None], baud: int | None = None,
                 tick_s: float = 0.005, reopen_s: float = 0.1, stuck_s: float = 5.0,
                 on_open: Callable[[str], None] | None = None,
                 may_reopen: Callable[[], bool] | None = None,
                 on_written: Callable[[Request | None, int], None] | None = None,
                 after: Callable[[float], None] | None = None) -> None:
        self.link = link
        self.port_spec = port_spec
        self.tick = tick
        self.after = after
        self.baud = baud or link.spec.baud
        self.tick_s = tick_s
        self.reopen_s = reopen_s
        self.stuck_s = stuck_s  # no link this long after opening: close and look again
        self.on_open = on_open
        # asked before a stuck port is closed and opened again (which resets an Uno): the core
        # says no while motors may run that nothing else would stop (the original firmware)
        self.may_reopen = may_reopen
        # told (request, wall clock ns) after each write: the core stamps a command's hops
        self.on_written = on_written
        # `wake()` ends the turn's wait at once (a command arrived on another thread): the core
        # runs now rather than at the next tick
        self._wake_r, self._wake_w = os.pipe()
        self._turn_lock = threading.Lock()  # the serial thread's turn, or act_now's, never both
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self.held_open = 0  # times a stuck port was kept open for that reason
        self.port: serial.Serial | None = None
        self.path = ""
        self.opens = 0
        self._opened_at = 0.0
        self._up_at = 0.0
        self._next_open = 0.0
        self._closed = False  # run() has ended: act_now leaves the port alone

    # -- port handling
    def _open(self, now: float) -> bool:
        if now < self._next_open:
            return False
        self._next_open = now + self.reopen_s
        for path in find_ports(self.port_spec):
            try:
                port = serial.Serial(path, self.baud, timeout=0, write_timeout=1.0, exclusive=True)
            except (OSError, serial.SerialException) as exc:
                log.debug("cannot open %s: %s", path, exc)
                continue
            self.port, self.path = port, path
            self.opens += 1
            self._opened_at = now
            log.info("opened %s", path)
            self.link.opened(now)
            if self.on_open:
                self.on_open(path)
            return True
        return False

    def set_port(self, spec: str, now: float) -> bool:
        """Take a new port spec (`--port sim`: the path the simulator publishes). A port open
        under another path is closed and the new one opened at the next turn; the link then
        handshakes as after any reopen. Returns True when the spec changed."""
        if spec == self.port_spec:
            return False
        log.info("port %s -> %s", self.port_spec or "(none)", spec or "(none)")
        self.port_spec = spec
        if self.port is not None and self.path != spec:
            self.close(now, f"the port moved to {spec or '(none)'}")
        self._next_open = 0.0
        return True

    def close(self, now: float, why: str = "") -> None:
        if self.port is not None:
            log.warning("closed %s%s", self.path, f": {why}" if why else "")
            try:
                self.port.close()
            except (OSError, serial.SerialException):
                pass
        self.port = None
        self.link.closed(now)

    def wake(self) -> None:
        """End the current wait (safe from any thread): the next turn starts now."""
        try:
            os.write(self._wake_w, b"w")
        except BlockingIOError:
            pass  # a wake is pending already

    def _woken(self) -> None:
        try:
            while os.read(self._wake_r, 512):
                pass
        except BlockingIOError:
            pass

    def act_now(self) -> None:
        """Run the core and write what it has to say now, on this thread, if the serial thread is
        waiting (else it is woken to: this never blocks the caller). The serial thread, which
        waits at most tick_s between turns and on the port's bytes (the line's reply), is woken
        only when the line's deadline comes sooner than that."""
        if self._turn_lock.acquire(blocking=False):
            try:
                if self.port is not None and not self._closed:
                    now = time.monotonic()
                    self.tick(now)
                    try:
                        if self.port is not None:  # (the core may have moved it: --port sim)
                            self._send(now)
                            self.link.prepare()
                    except (OSError, serial.SerialException) as exc:
                        self.close(time.monotonic(), str(exc))
                    if self.after is not None:
                        self.after(now)
                deadline = self.link.next_deadline()
                if deadline is None or deadline - time.monotonic() >= self.tick_s:
                    return
            finally:
                self._turn_lock.release()
        self.wake()

    # -- the pump
    def run(self, running: Callable[[], bool]) -> None:
        try:
            while running():
                self.turn()
            self._closed = True  # from here on the last S is the last line: act_now only wakes
            self.stop_motors()
        finally:
            with self._turn_lock:
                self._closed = True
                self.close(time.monotonic(), "stopping")
            os.close(self._wake_r)
            os.close(self._wake_w)

    def stop_motors(self, timeout_s: float = 0.3) -> None:
        """On the way out: a last S, so the robot does not wait for the firmware's watchdog."""
        if self.port is None or not self.link.up:
            return
        self.link.submit(Request("S"))
        deadline = time.monotonic() + timeout_s
        while self.port is not None and self.link.busy and time.monotonic() < deadline:
            self.turn(tick=False)

    def turn(self, tick: bool = True) -> None:
        with self._turn_lock:
            wait_on = self._work(tick)
        if wait_on is not None:
            self._wait(*wait_on)

    def _work(self, tick: bool) -> tuple[int | None, float] | None:
        """A turn's work (under the turn lock): what to wait on next, (port fd or None, seconds)."""
        now = time.monotonic()
        if tick:
            self.tick(now)
        try:
            return self._port_work(now)
        finally:
            if tick and self.after is not None:
                self.after(now)

    def _port_work(self, now: float) -> tuple[int | None, float] | None:
        if self.port is None:
            if not self._open(now):
                return None, self.tick_s
            return None
        if self.link.up:
            self._up_at = now
        # stuck: no handshake for stuck_s since the port opened or the link was last up (not
        # since the open alone: a link that goes down after an hour must get its stuck_s too)
        if not self.link.up and now - max(self._opened_at, self._up_at) > self.stuck_s:
            if self.may_reopen is None or self.may_reopen():
                self.close(now, f"no handshake in {self.stuck_s:g} s")
                return
            self.held_open += 1
            self._opened_at = now  # keep handshaking on this port; ask again in stuck_s
            log.warning("no handshake in %g s, but motors may run on a board with no watchdog: "
                        "not reopening the port (that would reset it); still trying", self.stuck_s)
        try:
            self._send(now)
            # the next queued line is encoded while this one is on the wire, not after its reply
            self.link.prepare()
        except (OSError, serial.SerialException) as exc:
            self.close(time.monotonic(), str(exc))
            return None
        deadline = self.link.next_deadline()
        wait = self.tick_s if deadline is None else min(max(deadline - time.monotonic(), 0.0), self.tick_s)
        return self.port.fd, wait

    def _wait(self, fd: int | None, wait: float) -> None:
        """Wait (not under the turn lock: act_now may write meanwhile) for the port's bytes, a
        wake or `wait` seconds; what the port said is fed to the link at once, and the line that
        its reply lets go is written now, not a turn later."""
        ready, _, _ = select.select([self._wake_r] if fd is None else [fd, self._wake_r], [], [], wait)
        if self._wake_r in ready:
            self._woken()
        if fd is None or fd not in ready:
            return
        with self._turn_lock:
            if self.port is None or self.port.fd != fd:
                return  # closed (or reopened) meanwhile
            try:
                if not select.select([fd], [], [], 0)[0]:
                    return  # act_now read them meanwhile (before writing its line)
                data = os.read(fd, 1024)
                if not data:
                    raise OSError("port returned no data (device gone)")
                now = time.monotonic()
                self.link.feed(data, now)
                self._send(now)  # the reply freed the wire: the next line goes now, not a turn later
            except (OSError, serial.SerialException) as exc:
                self.close(time.monotonic(), str(exc))

    def _send(self, now: float) -> None:
        # With no line on the wire, bytes already waiting arrived before the next line can go:
        # they answer nothing. Read after its write they would be taken for its answer, and a
        # host that stalled past a settle (the link's wait for a late copy's reply is counted
        # in wall time) would let a late D of the last line ack the next one, which then never
        # runs. (A line on the wire keeps the order it had: its timeout is judged first.)
        fd = self.port.fd
        while self.link.inflight is None and select.select([fd], [], [], 0)[0]:
            data = os.read(fd, 1024)
            if not data:
                raise OSError("port returned no data (device gone)")
            now = time.monotonic()
            self.link.feed(data, now)
        out = self.link.poll(now)
        if out:
            sent = time.monotonic()
            self.port.write(out)
            self.link.written(sent)
            if self.on_written is not None:
                self.on_written(self.link.inflight, time.time_ns())

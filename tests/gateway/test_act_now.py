"""A command's line is written on the thread the command arrived on (SerialDriver.act_now), not
handed to the serial thread: one thread hand-off less between a MotionCommand's arrival and its
bytes on the wire. A real pty, the test playing the board; the serial thread runs as in the
service (driver.run). The rules stay: one line in flight (the next goes when the board answers),
and a caller that finds the serial thread mid-turn is never blocked by it."""
from __future__ import annotations

import os
import threading
import time
import tty

from services.arduino_gateway.link import Link, Request
from services.arduino_gateway.serial_link import SerialDriver

from test_serial_stall import read_lines, turn_until


class Rig:
    def __init__(self) -> None:
        self.master, slave = os.openpty()
        self.slave = slave
        tty.setraw(self.master)
        tty.setraw(slave)
        self.link = Link(firmware="venus", confirm="never", probe_period_s=0, margin_s=0.005)
        self.pending: list[Request] = []  # what the "core" submits at its next tick
        self.hold = threading.Event()  # set: the tick blocks (the serial thread mid-turn)
        self.held = threading.Event()
        self.release = threading.Event()
        self.writers: list[str] = []  # the thread each line was written on
        # (a long tick: the serial thread waits in select, as it does between a board's events)
        self.driver = SerialDriver(self.link, os.ttyname(slave), tick=self.tick, on_written=self.written, tick_s=1.0)
        self.running = True
        self.thread: threading.Thread | None = None

    def tick(self, now: float) -> None:
        if self.hold.is_set() and threading.current_thread() is self.thread:
            self.hold.clear()
            self.held.set()
            self.release.wait(5.0)
        while self.pending:
            self.link.submit(self.pending.pop(0))

    def written(self, req, wall_ns: int) -> None:
        self.writers.append(threading.current_thread().name)

    def handshake(self) -> None:
        def board() -> bool:
            for line in read_lines(self.master, 0.005):
                os.write(self.master, b"D" if line.startswith(b"H") else b"C")
            return self.link.up
        assert turn_until(self.driver, board)
        # idle: nothing in flight, no settle after the handshake's last line
        assert turn_until(self.driver, lambda: not self.link.busy and self.link.next_deadline() is None)
        self.link.margin_s = 0.5  # (no copy of a line goes again while the test reads the wire)
        self.writers.clear()
        self.thread = threading.Thread(target=self.driver.run, args=(lambda: self.running,), name="serial")
        self.thread.start()
        time.sleep(0.1)  # (its first turn done: it waits)

    def close(self) -> None:
        self.running = False
        self.release.set()
        self.driver.wake()
        if self.thread is not None:
            self.thread.join(5.0)
        os.close(self.master)
        os.close(self.slave)


def lines_within(fd: int, n: int, timeout_s: float = 2.0) -> list[bytes]:
    got: list[bytes] = []
    end = time.monotonic() + timeout_s
    while len(got) < n and time.monotonic() < end:
        got += read_lines(fd, 0.01)
    return got


def test_the_line_is_written_on_the_commands_thread_and_one_line_stays_in_flight():
    rig = Rig()
    try:
        rig.handshake()
        done: dict[str, str] = {}
        rig.pending += [Request("V", (0, 50, 1, -50), on_done=lambda r: done.setdefault("a", r)),
                        Request("V", (0, 20, 1, -20), on_done=lambda r: done.setdefault("b", r))]
        threading.current_thread().name = "zenoh-callback"
        rig.driver.act_now()
        assert rig.writers == ["zenoh-callback"], "the line was not written on the caller's thread"
        first = lines_within(rig.master, 1)
        assert len(first) == 1 and b" 50 " in first[0]
        assert lines_within(rig.master, 1, 0.1) == [], "a second line went before the first was answered"
        os.write(rig.master, b"D")  # the board answers A: B goes (from the serial thread, on the reply)
        second = lines_within(rig.master, 1)
        assert len(second) == 1 and b" 20 " in second[0]
        os.write(rig.master, b"D")
        end = time.monotonic() + 2.0
        while len(done) < 2 and time.monotonic() < end:
            time.sleep(0.005)
        assert done == {"a": "done", "b": "done"}
        assert rig.writers == ["zenoh-callback", "serial"]
    finally:
        rig.close()


def test_a_caller_never_waits_for_a_busy_serial_thread():
    rig = Rig()
    try:
        rig.handshake()
        rig.hold.set()
        rig.driver.wake()
        assert rig.held.wait(2.0)  # the serial thread is inside its turn, holding it
        rig.pending.append(Request("V", (0, 30, 1, -30)))
        t0 = time.monotonic()
        rig.driver.act_now()
        assert time.monotonic() - t0 < 0.05, "act_now waited for the serial thread's turn"
        assert rig.writers == []
        rig.release.set()  # the serial thread goes on: it was woken, it writes the line
        got = lines_within(rig.master, 1)
        assert len(got) == 1 and b" 30 " in got[0] and rig.writers == ["serial"]
    finally:
        rig.close()

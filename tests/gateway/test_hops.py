"""The gateway keeps a command's hops (schemas Hops) and stamps the write of the line that answers
it: RobotStatus.hops is the whole path of the last command written. Core and link, no I/O."""
from __future__ import annotations

import sys
from pathlib import Path

from schemas.messages import Hops, MotionCommand, now_ns
from services.arduino_gateway.core import Arrival, Gateway
from services.arduino_gateway.link import Link
from services.arduino_gateway.primitives import Calibration

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fakeboard import FakeBoard  # noqa: E402
from test_link import Wire  # noqa: E402


class StampingWire(Wire):
    """The wire as the serial driver drives it: each write is told to the core with a wall clock
    (here a counter, so the test knows which write stamped what)."""

    def __init__(self, link, board, gw_ref):
        super().__init__(link, board)
        self.gw_ref = gw_ref
        self.stamps: dict[int, bytes] = {}  # the wall clock told for each write -> its bytes

    def run(self, until: float, dt: float = 0.0005) -> None:
        end = self.now + until
        while self.now < end:
            out = self.link.poll(self.now)
            if out:
                self.written.append(out)
                if self.gw_ref:
                    stamp = 1_000_000 + len(self.written)
                    self.stamps[stamp] = out
                    self.gw_ref[0].written(self.link.inflight, stamp)
                reply = self.board.feed(out)
                if reply:
                    self.link.feed(reply, self.now + 0.0002)
            self.now += dt


def rig():
    ref = []
    link = Link(firmware="venus", confirm="never", probe_period_s=0)
    w = StampingWire(link, FakeBoard(), ref)
    w.up()
    gw = Gateway("yellow-green", Calibration(ball_poll_hz=0, watchdog_ms=0), link)
    ref.append(gw)
    return gw, w


def command(speed: float, capture_ns: int) -> MotionCommand:
    return MotionCommand(stamp_ns=capture_ns, source="strategy", speed=speed, lease_ms=300,
                         hops=Hops(capture_ns=capture_ns, frame_published_ns=capture_ns + 1,
                                   frame_received_ns=capture_ns + 2, world_published_ns=capture_ns + 3,
                                   world_received_ns=capture_ns + 4, command_sent_ns=capture_ns + 5))


def offer(gw, w, cmd, received_ns):
    assert gw.offer(cmd, w.now, Arrival(received_ns, None, "")) is None


def test_the_status_carries_the_whole_path_of_the_command_written():
    gw, w = rig()
    assert gw.status().hops == Hops()  # nothing written yet
    t = now_ns()
    offer(gw, w, command(0.3, t), t + 10)
    gw.step(w.now)
    w.run(0.01)
    h = gw.status().hops
    assert (h.capture_ns, h.command_sent_ns, h.command_received_ns) == (t, t + 5, t + 10)
    assert w.stamps[h.serial_written_ns].startswith(b"V 1 142 0 34 ")  # the V line's write, no other


def test_a_command_that_changes_nothing_on_the_wire_is_not_credited_with_a_later_write():
    gw, w = rig()
    t = now_ns()
    offer(gw, w, command(0.3, t), t + 10)
    gw.step(w.now)
    w.run(0.01)
    first = gw.status().hops
    offer(gw, w, command(0.3, t + 1000), t + 1010)  # the same powers: nothing to write
    gw.step(w.now)
    w.run(0.01)
    gw.step(w.now)  # ... until the watchdog refresh, which is no answer to it
    w.run(gw.cal.refresh_s + 0.01)
    gw.step(w.now)
    w.run(0.01)
    assert lines_v(w) >= 2  # the refresh went
    assert gw.status().hops == first


def test_a_command_that_waits_for_the_line_in_flight_is_stamped_at_its_own_write():
    gw, w = rig()
    t = now_ns()
    offer(gw, w, command(0.3, t), t + 10)
    gw.step(w.now)  # its V is queued; nothing written yet
    offer(gw, w, command(0.5, t + 2000), t + 2010)
    gw.step(w.now)  # the first V is not acked: the second waits
    w.run(0.01)
    gw.step(w.now)
    w.run(0.01)
    h = gw.status().hops
    assert h.capture_ns == t + 2000 and w.stamps[h.serial_written_ns].startswith(b"V 2 ")


def test_commands_without_hops_leave_the_last_path_alone():
    gw, w = rig()
    t = now_ns()
    offer(gw, w, command(0.3, t), t + 10)
    gw.step(w.now)
    w.run(0.01)
    first = gw.status().hops
    offer(gw, w, MotionCommand(stamp_ns=now_ns(), source="strategy", speed=0.6, lease_ms=300), now_ns())
    gw.step(w.now)
    w.run(0.01)
    assert lines_v(w) == 2 and gw.status().hops == first  # teleop-like: no frame behind it


def lines_v(w) -> int:
    return sum(1 for line in w.written if line.startswith(b"V"))

"""Motors stop whoever dies (issue #12 item 2): the AVR image in simavr driven by the real
gateway on its shipped defaults, with the faults the simavr side channel can cause.

The issue saw simavr's board stop 316-369 ms (quiet machine) and 655-729 ms (loaded) after the
gateway was killed, a watchdog that watched V only (an R with a dead encoder board, or stalled
wheels, ran on with the PC gone), and I2C timeouts inside the loop that outlasted the serial
receive buffer. Here every stop is read off the board's own clock: `trace rx on` makes simavr
report each line's end as it enters the UART (`rx`), so "the last line" is the board's, not
ours; a kill of the gateway, a dead encoder board (`fault enc dead`), wheels that do not turn
(no `enc` counts), a bus held low (`fault bus hold`).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from schemas import keys
from schemas.messages import MotionCommand, now_ns
from venus import bus
from venus.sidechannel import BoardProcess

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "simavr"))
from simavr_board import BINARY as SIMAVR, VENUS_ELF, build_firmware, build_harness  # noqa: E402

ROBOT = "yellow-green"
STOP_BOUND_US = 300_000  # the bound: within 300 ms of the last line, on the board's clock


@pytest.fixture(scope="module", autouse=True)
def built():
    build_firmware()
    build_harness(testfw=False)


class Rig:
    """simavr + the gateway (shipped defaults) + a command source on the bus."""

    def __init__(self, router, procs, tmp_path) -> None:
        link = tmp_path / "ttyACM0"
        self.board = BoardProcess([str(SIMAVR), "--link", str(link), str(VENUS_ELF)]).start(10)
        self.board.send("trace rx on")
        self.gateway = procs.python("-m", "services.arduino_gateway", "--robot", ROBOT, "--port", str(link),
                                    *router.argv(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.node = bus.Node("fault-test", router.options(), heartbeat=False, handle_signals=False).__enter__()
        self.cmds = self.node.publisher(keys.ROBOT_CMD, robot=ROBOT)
        self.status = self.node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (self.status.wait(0.5) and self.status.msg.link_up):
            pass
        assert self.status.msg is not None and self.status.msg.link_up, "the gateway did not come up"
        assert self.status.msg.firmware == "venus"

    def close(self) -> None:
        self.node.close()
        self.board.stop()

    def drive(self, seconds: float, **kw) -> None:
        kw.setdefault("speed", 0.3)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.cmds.put(MotionCommand(stamp_ns=now_ns(), source="test", lease_ms=300, **kw))
            time.sleep(1 / 30)

    def kill_gateway(self) -> int:
        mark = self.board.mark()
        os.kill(self.gateway.pid, signal.SIGKILL)
        self.gateway.wait()
        return mark

    def stop_after_last_line(self, since: int, timeout_s: float = 3.0) -> int:
        """Board us from the last line's end to the stop-all that followed it."""
        stop = self.board.wait_event("stopall", since=since, timeout_s=timeout_s)
        lines = [e for e in self.board.since(0, {"rx"}) if e.us <= stop.us]
        assert lines, "no line seen before the stop"
        return stop.us - lines[-1].us


@pytest.fixture
def rig(router, procs, tmp_path):
    r = Rig(router, procs, tmp_path)
    yield r
    r.close()


def test_gateway_killed_while_driving_stops_within_300_ms_of_its_last_line(rig):
    rig.drive(0.6)
    assert rig.board.events_of("motor")
    since = rig.kill_gateway()
    after = rig.stop_after_last_line(since)
    assert after <= STOP_BOUND_US, f"stopped {after / 1000:.0f} ms after the last line"


def test_dead_encoder_board_ends_an_r_by_itself_and_with_the_gateway_gone(rig):
    rig.board.send("fault enc dead")
    mark = rig.board.mark()
    rig.cmds.put(MotionCommand(stamp_ns=now_ns(), source="test", seq=1, move_cm=100.0, lease_ms=20000))
    start = rig.board.wait_event("motor", since=mark, timeout_s=5)
    stop = rig.board.wait_event("stopall", since=mark, timeout_s=3)
    assert stop.us - start.us <= 600_000   # no encoder progress for 500 ms: the R ends
    # and again with the gateway killed during the R: the watchdog
    mark = rig.board.mark()
    rig.cmds.put(MotionCommand(stamp_ns=now_ns(), source="test", seq=2, move_cm=100.0, lease_ms=20000))
    rig.board.wait_event("motor", since=mark, timeout_s=5)
    since = rig.kill_gateway()
    after = rig.stop_after_last_line(since)
    assert after <= STOP_BOUND_US, f"stopped {after / 1000:.0f} ms after the last line"


def test_stalled_wheels_and_a_lost_gateway_stop_within_300_ms(rig):
    """The encoder board is fine but the wheels do not turn (no counts at all): with the gateway
    alive the R would end on its stall; killed 100 ms in, the watchdog ends it first."""
    mark = rig.board.mark()
    rig.cmds.put(MotionCommand(stamp_ns=now_ns(), source="test", seq=3, rotate_deg=720.0, lease_ms=20000))
    rig.board.wait_event("motor", since=mark, timeout_s=5)
    time.sleep(0.1)
    since = rig.kill_gateway()
    after = rig.stop_after_last_line(since)
    assert after <= STOP_BOUND_US, f"stopped {after / 1000:.0f} ms after the last line"


def test_a_bus_held_low_loses_no_line_and_the_stop_goes_out_when_it_is_back(rig):
    rig.drive(0.4)
    before = rig.status.wait(1.0)
    rig.board.send("fault bus hold")
    rig.drive(1.0)  # the gateway keeps talking: every line still answered, no handshake
    during = rig.status.wait(1.0)
    assert during.link_up and during.reconnects == before.reconnects
    assert during.timeouts - before.timeouts <= 2, "lines went unanswered while the bus was held"
    since = rig.kill_gateway()
    time.sleep(0.6)
    assert not rig.board.since(since, {"stopall", "motor", "float"})   # nothing gets through
    released = rig.board.mark()
    rig.board.send("fault bus release")
    rig.board.wait_event("stopall", since=released, timeout_s=1.0)   # the watchdog's stop, owed

"""`--firmware original` against a board that behaves as the original did (issue #12 item 6).

The fake (tests/gateway/original_board.py) answers every D ten times a byte time apart, says
nothing to I/Y while a motor runs and has no watchdog, at real serial timing, behind a pty the
real gateway opens. The issue saw, against the original sketch in simavr: after move_cm none of
31 probes answered, the link handshook again and the port was reopened (resetting the board)
while the motors ran at +-80; the status then showed zero powers, and a later e-stop wrote no S
at all. Leftover Ds of the ten were taken as answers to later lines (78 of 1725 lines acked
before they could have been; false ball readings).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from schemas import keys
from schemas.messages import PRIORITY_ESTOP, MotionCommand, now_ns
from venus import bus

sys.path.insert(0, str(Path(__file__).resolve().parent))
from original_board import OriginalBoard  # noqa: E402

ROBOT = "yellow-green"


class Rig:
    def __init__(self, router, procs, *flags: str) -> None:
        self.board = OriginalBoard(light=0).start()
        self.gw = procs.python("-m", "services.arduino_gateway", "--robot", ROBOT, "--port", self.board.path,
                               "--firmware", "original", *flags, *router.argv(),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.node = bus.Node("original-test", router.options(), heartbeat=False, handle_signals=False).__enter__()
        self.cmds = self.node.publisher(keys.ROBOT_CMD, robot=ROBOT)
        self.status = self.node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        self.wait(lambda s: s.link_up and s.firmware == "original", 20)

    def wait(self, pred, timeout_s: float = 5.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            s = self.status.wait(0.3)
            if s is not None and pred(s):
                return s
        raise AssertionError(f"no status like that: {self.status.msg}")

    def statuses(self, seconds: float) -> list:
        out, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            s = self.status.wait(0.3)
            if s is not None:
                out.append(s)
        return out

    def put(self, **kw) -> None:
        kw.setdefault("source", "test")
        self.cmds.put(MotionCommand(stamp_ns=now_ns(), **kw))

    def close(self) -> None:
        self.node.close()
        self.board.stop()


@pytest.fixture
def rig(router, procs):
    r = Rig(router, procs)
    yield r
    r.close()


def test_a_move_the_original_is_silent_about_is_busy_not_a_dead_link(rig):
    rig.put(seq=1, move_cm=30.0, lease_ms=10000)
    during = rig.statuses(1.0)   # about 1.7 s of R at 80: the gateway polls I, the board is silent
    assert rig.board.running() and rig.board.opens == 1, rig.board.events
    assert all(s.link_up for s in during) and during[-1].reconnects == 0
    assert any(p != 0 for p in during[-1].motor_powers[:4]), "the status lost what the board was told"
    done = rig.wait(lambda s: s.motor_powers == [0] * 6, 5.0)   # the R ended: I answered D
    assert done.link_up and rig.board.opens == 1 and "reset" not in [e for _, e in rig.board.events]


def test_ten_ds_are_drained_and_never_answer_a_later_line(rig):
    for i in range(60):   # V lines back to back, each answered by ten Ds
        rig.put(speed=0.2 + 0.005 * (i % 20), lease_ms=300)
        time.sleep(0.02)
    rig.put(stop=True, lease_ms=300)
    s = rig.wait(lambda s: s.motor_powers == [0] * 6, 5.0)
    assert rig.board.early_lines == 0, f"{rig.board.early_lines} lines sent while Ds were still coming"
    assert s.acks >= 20 and not s.ball_sensor   # the light reads 0: every A answer was N
    assert not any(st.ball_sensor for st in rig.statuses(0.6))


def test_an_estop_always_writes_s_even_when_the_gateway_thinks_all_is_stopped(rig):
    rig.put(seq=1, move_cm=50.0, lease_ms=10000)
    rig.wait(lambda s: any(s.motor_powers[:4]), 5.0)
    rig.board.mute = True            # the radio goes: the gateway cannot see the board now
    time.sleep(0.3)
    rig.board.mute = False
    lines_before = len(rig.board.lines)
    rig.put(source="panic", priority=PRIORITY_ESTOP, stop=True, lease_ms=2000, seq=7)
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline and rig.board.running():
        time.sleep(0.02)
    assert not rig.board.running(), "the e-stop never reached the board"
    assert any(text.startswith("S ") for _, text in rig.board.lines[lines_before:])
    rig.wait(lambda s: s.motor_powers == [0] * 6 and s.source_in_control == "panic")


def test_the_port_is_never_reopened_while_motors_may_run(router, procs):
    """The radio goes silent while a V runs (the original has no watchdog: it runs on). The
    gateway's link fails and cannot handshake; a stuck port would be reopened after
    --reopen-after-s, which resets an Uno: not while motors may run. The status keeps what the
    board was last told; when the radio is back the stop goes out."""
    r = Rig(router, procs, "--reopen-after-s", "0.5")
    try:
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            r.put(speed=0.4, lease_ms=300)
            time.sleep(1 / 30)
        assert r.board.running()
        r.board.mute = True
        down = r.wait(lambda s: not s.link_up, 5.0)
        time.sleep(1.5)   # three times --reopen-after-s
        assert r.board.opens == 1, "the port was reopened (the board reset) while its motors ran"
        assert any(down.motor_powers[:4]) and any(r.status.msg.motor_powers[:4])
        r.board.mute = False
        r.wait(lambda s: s.link_up, 5.0)
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and r.board.running():
            time.sleep(0.02)
        assert not r.board.running() and r.board.opens == 1
    finally:
        r.close()

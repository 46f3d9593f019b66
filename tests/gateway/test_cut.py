"""Network cuts and dead clients against the real gateway (issue #12 item 1, reproduced).

A command source runs as its own process and reaches the router through a TCP relay that can
cut the network (tests/gateway/netcut.py: the bytes wait in the sockets, as behind a pulled
cable, and arrive in a burst when it is restored); the gateway drives the host build of the
firmware behind a pty. The issue saw, after a 3 s cut, a 2.7 s old command run before the fresh
one (5 of 6 trials), and, with the client killed during the cut, the dead client's 1.5-3 s old
commands run for 350-382 ms while the status named it in control (3 of 3).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from schemas import keys
from schemas.messages import REFUSED_STALE
from services.arduino_gateway import primitives as prim
from tests.conftest import PY, ROOT
from venus import bus
from venus.drive import DriveSpec

sys.path.insert(0, str(Path(__file__).resolve().parent))
from board import Board  # noqa: E402
from netcut import NetCut  # noqa: E402

ROBOT = "yellow-green"
CUT_S = 3.0


def powers(speed: float) -> list[int]:
    return prim.velocity(DriveSpec.for_robot(ROBOT), 0.0, speed, 0.0).powers


class Client:
    """tests/gateway/cmd_client.py as a process, its speed set through stdin."""

    def __init__(self, procs, relay: NetCut, namespace: str, source: str, *extra: str) -> None:
        self.proc = procs.start([PY, "-m", "tests.gateway.cmd_client", "--robot", ROBOT, "--source", source,
                                 "--mode", "client", "--connect", relay.endpoint, "--namespace", namespace, *extra],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                text=True, cwd=ROOT)
        assert self.proc.stdout.readline().strip() == "ready"

    def speed(self, value: float) -> None:
        self.proc.stdin.write(f"speed {value}\n")
        self.proc.stdin.flush()


@pytest.fixture
def rig(router, procs, tmp_path):
    board = Board("host", link=str(tmp_path / "ttyACM0"))
    procs.python("-m", "services.arduino_gateway", "--robot", ROBOT, "--port", str(tmp_path / "ttyACM*"),
                 "--ack-margin-ms", "10", *router.argv(), stdout=subprocess.DEVNULL)
    relay = NetCut(router.port)
    node = bus.Node("cut-test", router.options(), heartbeat=False, handle_signals=False)
    node.__enter__()
    try:
        status = node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        assert status.wait(20) is not None
        deadline = time.monotonic() + 20
        while not (status.msg and status.msg.link_up) and time.monotonic() < deadline:
            status.wait(0.5)
        assert status.msg.link_up
        yield board, relay, status, router.namespace
    finally:
        node.close()
        relay.close()
        board.stop()


def drive_events(board, since_wall: float) -> list[tuple[float, int, int]]:
    return [(e.wall, int(e.args[0]), int(e.args[1])) for e in board.process.since(0, {"motor"})
            if e.wall >= since_wall and int(e.args[0]) < 4]


def ran(board, since_wall: float, speed: float) -> bool:
    want = powers(speed)
    return any(want[m] == p for _, m, p in drive_events(board, since_wall) if p != 0)


def test_after_a_cut_only_commands_issued_after_it_run(rig, procs):
    board, relay, status, ns = rig
    client = Client(procs, relay, ns, "teleop")
    client.speed(0.30)
    assert board.wait_for("motor", pred=lambda e: int(e[2][1]) == powers(0.30)[int(e[2][0])] != 0, timeout=10)
    relay.cut()
    client.speed(0.60)  # issued during the cut: queued in the client and the sockets
    time.sleep(CUT_S - 0.5)  # the cut itself: what a test of a cut has to wait out
    client.speed(0.15)  # from here on the 0.60 commands are all at least 0.5 s old
    time.sleep(0.5)
    restored = relay.restore()
    assert board.process.wait_until(lambda _: ran(board, restored, 0.15), timeout_s=10)
    assert not ran(board, restored, 0.60), "a command issued during the cut ran after it"
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline and not (status.wait(0.2) and status.msg.refused[REFUSED_STALE] > 0):
        pass
    assert status.msg.refused[REFUSED_STALE] > 0, (time.time_ns(), status.msg)


def test_a_client_killed_during_a_cut_runs_nothing_and_is_never_in_control(rig, procs):
    board, relay, status, ns = rig
    victim = Client(procs, relay, ns, "victim")
    victim.speed(0.30)
    assert board.wait_for("motor", pred=lambda e: int(e[2][1]) == powers(0.30)[int(e[2][0])] != 0, timeout=10)
    relay.cut()
    victim.speed(0.60)
    time.sleep(CUT_S / 2)  # the cut itself: what a test of a cut has to wait out
    victim.proc.kill()
    victim.proc.wait()
    time.sleep(CUT_S / 2)
    restored = relay.restore()
    named = []
    end = time.monotonic() + 1.5
    while time.monotonic() < end:
        s = status.wait(0.2)
        if s is not None and s.source_in_control:
            named.append(s.source_in_control)
    assert not ran(board, restored, 0.60), "the dead client's commands ran after the cut"
    assert not named, f"the status named {set(named)} in control after the cut"
    assert status.msg.refused[REFUSED_STALE] > 0 and status.msg.motor_powers == [0] * 6


def test_a_killed_client_loses_control_at_once_not_at_its_lease(rig, procs):
    """kill -9 of the commanding process: its liveliness token vanishes within milliseconds and
    the gateway stops the motors then, well before the 250 ms deadman would."""
    board, relay, status, ns = rig
    client = Client(procs, relay, ns, "teleop")
    client.speed(0.30)
    assert board.wait_for("motor", pred=lambda e: int(e[2][1]) == powers(0.30)[int(e[2][0])] != 0, timeout=10)
    time.sleep(0.3)
    stops = len(board.events("stopall"))
    killed = time.monotonic()
    client.proc.kill()
    assert board.wait_for("stopall", count=stops + 1, timeout=2.0)
    stopped = [e.wall for e in board.process.since(0, {"stopall"})][stops]
    assert stopped - killed < 0.2, f"stopped {stopped - killed:.3f} s after the kill"
    deadline = time.monotonic() + 2
    while time.monotonic() < deadline and "process is gone" not in (status.msg.control_reason or ""):
        status.wait(0.2)
    assert "teleop's process is gone" in status.msg.control_reason


def test_a_source_whose_stamps_lag_is_refused_with_a_clear_warning(rig, procs):
    """A laptop whose clock is 400 ms behind (or whose source stamps late): every command looks
    400 ms old. They are refused, and the status says why in words, not silently."""
    board, relay, status, ns = rig
    before = len(board.events("motor"))
    client = Client(procs, relay, ns, "laggard", "--skew-ms", "400")
    client.speed(0.3)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and not (status.wait(0.3) and status.msg.refused[REFUSED_STALE] > 10):
        pass
    warning = status.msg.clock_warning
    assert "laggard" in warning and "arrives at least 4" in warning and "chrony" in warning, warning
    assert status.msg.refused[REFUSED_STALE] > 10 and status.msg.source_in_control == ""
    assert len(board.events("motor")) == before

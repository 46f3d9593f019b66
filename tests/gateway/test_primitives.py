"""Issue #18, 2: a lone grabber command was dropped when a velocity change or a stop followed
it (it worked only when repeated every frame for about 0.6 s). A primitive, once accepted, runs
to its end or is cancelled by an explicit rule (schemas/README.md "Primitives"), and
RobotStatus.primitives says which.

Every test drives one simulated robot through the real gateway core, link and serial driver
and the firmware's host build behind a pty (simrig.py): what the grabber did is read from the
simulated motor, never from the gateway's belief."""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import pytest

from schemas.messages import PRIORITY_ESTOP

sys.path.insert(0, str(Path(__file__).resolve().parent))
from simrig import SimRig  # noqa: E402


@pytest.fixture
def rig():
    r = SimRig("host")
    try:
        r.wait_link()
        yield r
    finally:
        r.close()


def entry(rig, seq: int, part: str = "grabber"):
    for e in rig.gw.status().primitives:
        if e.seq == seq and e.part == part:
            return e
    return None


def stream(rig, **kw):
    """A new velocity command (its own seq) at 30 Hz, as a strategy sends them."""
    state = {"t": 0.0}

    def send():
        now = time.monotonic()
        if now - state["t"] >= 1 / 30:
            state["t"] = now
            rig.command(**kw)
    return send


def drive_up(rig):
    """The robot driving (the gateway in velocity mode), its grabber open."""
    rig.robot.drive.grabber = 1.0
    rig.run(0.3, every=stream(rig, speed=0.2))
    assert rig.gw.status().motor_powers[0] != 0


@pytest.mark.parametrize("then", ["velocity", "stop", "nothing"])
def test_a_lone_grabber_command_closes_the_grabber_whatever_follows(rig, then):
    drive_up(rig)
    close = rig.command(grabber="close")  # once, no motion asked
    assert rig.run(0.1, until=lambda: entry(rig, close.seq) is not None)
    assert entry(rig, close.seq).state == "running" and rig.gw.status().grabber == "closing"
    if then == "velocity":
        rig.run(1.0, every=stream(rig, speed=0.2, direction=0.5))
        assert rig.gw.status().motor_powers[0] != 0  # still driving
    elif then == "stop":
        rig.command(stop=True, lease_ms=2000)
        rig.run(1.0)
        assert rig.robot.drive.power[:4] == [0, 0, 0, 0]
    else:
        rig.run(1.0)
    assert rig.robot.drive.grabber == 0.0  # closed: it ran its whole time
    e = entry(rig, close.seq)
    assert e.state == "done" and e.why == "ran its 600 ms" and rig.gw.status().grabber == "closed"


def test_a_grabber_move_beside_a_rotation_outlives_its_stop_all(rig):
    """R stops every motor when its encoders reach the goal, the grabber's too: the gateway sends
    the rest of the grabber's time again, and asks the drive's end with Y (I would wait for the
    grabber as well)."""
    rig.robot.drive.grabber = 1.0
    cmd = rig.command(rotate_deg=40, grabber="close", lease_ms=2000)
    h0 = rig.robot.heading
    assert rig.run(2.0, until=lambda: (e := entry(rig, cmd.seq, "drive")) is not None and e.state == "done")
    assert rig.robot.drive.grabber > 0.0  # the R ended first and cut the grabber short...
    assert rig.run(1.0, until=lambda: entry(rig, cmd.seq).state == "done")
    assert rig.robot.drive.grabber == 0.0  # ...which then ran on to its end
    assert math.degrees(math.remainder(rig.robot.heading - h0, math.tau)) == pytest.approx(40, abs=8)


def test_a_move_runs_to_its_end_on_the_default_lease(rig):
    """A 300 ms lease (the default) used to stop a 30 cm move after 300 ms: a drive primitive
    now keeps its source in control until the board says it has ended."""
    x0, y0 = rig.robot.x, rig.robot.y
    cmd = rig.command(move_cm=30)
    assert rig.run(4.0, until=lambda: (e := entry(rig, cmd.seq, "drive")) is not None and e.state == "done")
    rig.run(0.3)
    assert math.hypot(rig.robot.x - x0, rig.robot.y - y0) == pytest.approx(0.30, abs=0.04)
    assert entry(rig, cmd.seq, "drive").why.startswith("ran to its end")


def test_the_rules_that_cancel_a_primitive_and_the_status_says_which(rig):
    # a velocity command from the same source cancels a move
    move = rig.command(move_cm=80)
    rig.run(0.3)
    vel = rig.command(speed=0.2)
    assert rig.run(0.5, until=lambda: entry(rig, move.seq, "drive").state == "cancelled")
    assert entry(rig, move.seq, "drive").why == f"a velocity command from strategy (seq {vel.seq})"
    # a newer grabber command replaces a running one
    rig.robot.drive.grabber = 1.0
    close = rig.command(grabber="close", speed=0.2)
    rig.run(0.15, every=stream(rig, speed=0.2))
    opened = rig.command(grabber="open", speed=0.2)
    rig.run(0.9, every=stream(rig, speed=0.2))
    assert entry(rig, close.seq).state == "cancelled"
    assert entry(rig, close.seq).why == f"replaced by a newer grabber command from strategy (seq {opened.seq})"
    assert entry(rig, opened.seq).state == "done" and rig.robot.drive.grabber == 1.0
    # an e-stop cancels everything at once, the grabber included
    both = rig.command(rotate_deg=360, grabber="close", lease_ms=3000)
    rig.run(0.1)
    rig.command(source="panic", priority=PRIORITY_ESTOP, stop=True, lease_ms=500)
    rig.run(0.8)
    for part in ("drive", "grabber"):
        e = entry(rig, both.seq, part)
        assert e.state == "cancelled" and e.why == "e-stop from panic"
    assert 0.0 < rig.robot.drive.grabber < 1.0 and rig.robot.drive.power == [0] * 6
    s = rig.gw.status()
    assert s.grabber == "unknown" and len(s.primitives) <= 8

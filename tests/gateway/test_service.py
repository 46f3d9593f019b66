"""The gateway service as a process: real Zenoh through the router fixture, the host build behind a pty."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import msgpack
import pytest

from schemas import keys
from schemas.messages import PRIORITY_ESTOP, PRIORITY_TELEOP, MotionCommand, RobotStatus
from venus import bus

sys.path.insert(0, str(Path(__file__).resolve().parent))
from board import Board  # noqa: E402

ROBOT = "yellow-green"


def test_help_lists_the_flags():
    out = subprocess.run([sys.executable, "-m", "services.arduino_gateway", "--help"], capture_output=True,
                         text=True, timeout=30, cwd=Path(__file__).resolve().parents[2])
    assert out.returncode == 0
    for flag in ("--robot", "--port", "--firmware", "--calibration", "--ack-margin-ms", "--connect"):
        assert flag in out.stdout


@pytest.fixture
def rig(router, procs, tmp_path):
    board = Board("host", link=str(tmp_path / "ttyACM0"))
    gw = procs.python("-m", "services.arduino_gateway", "--robot", ROBOT, "--port", str(tmp_path / "ttyACM*"),
                      "--ack-margin-ms", "10", *router.argv(), stdout=subprocess.DEVNULL)
    node = bus.Node("gateway-test", router.options(), heartbeat=False, handle_signals=False)
    node.__enter__()
    try:
        status = node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        cmds = node.publisher(keys.ROBOT_CMD, robot=ROBOT)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not (status.poll() and status.msg.link_up):
            time.sleep(0.05)
        assert status.msg is not None and status.msg.link_up, "gateway did not come up"
        yield board, node, cmds, status, gw
    finally:
        node.close()
        board.stop()


def publish_for(cmds, seconds, *msgs):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for m in msgs:
            cmds.put(m)
        time.sleep(1 / 30)
    return time.monotonic()


def fresh_status(status, pred, timeout=2.0) -> RobotStatus:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = status.wait(0.2)
        if m is not None and pred(m):
            return m
    raise AssertionError(f"no status like that: {status.msg}")


def test_sources_hand_over_and_motors_stop_when_the_last_goes_quiet(rig):
    board, node, cmds, status, gw = rig
    strategy = MotionCommand(source="strategy", speed=0.3)
    teleop = MotionCommand(source="teleop", priority=PRIORITY_TELEOP, speed=1.5, direction=3.14159265)
    # (the powers follow the board's ack: a status may go out between a line's write and its ack,
    # with the new source in control and the powers it had)
    publish_for(cmds, 0.5, strategy)
    s = fresh_status(status, lambda m: m.source_in_control == "strategy" and any(m.motor_powers))
    assert s.motor_powers[:4] == [34, -34, -34, 34] and s.firmware == "venus" and s.line_check == "crc8"
    publish_for(cmds, 0.5, strategy, teleop)
    s = fresh_status(status, lambda m: m.source_in_control == "teleop" and m.motor_powers[0] < 0)
    assert s.motor_powers[:4] == [-100, 100, 100, -100] and "priority" in s.control_reason
    assert s.saturated and s.command_scale == pytest.approx(0.99 / 1.5, abs=0.01)  # 1.5 m/s: beyond the robot
    assert board.wait_for("motor", pred=lambda e: e[2] == ("0", "-100"))
    # teleop hands control back at once (its lease would hold it 300 ms more): acknowledged
    cmds.put(MotionCommand(source="teleop", priority=PRIORITY_TELEOP, release=True, seq=77))
    publish_for(cmds, 0.15, strategy)
    s = fresh_status(status, lambda m: m.source_in_control == "strategy")
    assert s.released.get("teleop") == 77 and "teleop released control" in s.control_reason
    publish_for(cmds, 0.5, strategy)
    s = fresh_status(status, lambda m: m.source_in_control == "strategy")
    stops = len(board.events("stopall"))
    quiet = publish_for(cmds, 0.2, strategy)
    assert board.wait_for("stopall", count=stops + 1, timeout=1.0)
    stopped = board.arrived[board.events().index(board.events("stopall")[stops])]
    assert stopped - quiet < 0.3, f"motors stopped {stopped - quiet:.3f} s after the last command"
    # (a status may go out between the lapse and the stop's ack: the powers follow the ack)
    s = fresh_status(status, lambda m: m.source_in_control == "" and not any(m.motor_powers))
    assert s.motor_powers == [0] * 6 and "lapsed" in s.control_reason and s.acks > 10


def test_estop_and_bad_input_are_counted_and_never_reach_the_board(rig):
    board, node, cmds, status, gw = rig
    before = len(board.motor_events())
    raw = node.session.declare_publisher(keys.ROBOT_CMD.key(node.namespace, robot=ROBOT))
    for payload in (b"not msgpack", b"\x81\xa5speed\xcb\x40\x59\x00\x00\x00\x00\x00\x00"):
        raw.put(payload)
    # issue #11: thirty `{}` made a source called "unknown" take control; partial payloads too
    for payload in [{}] * 30 + [{"stamp_ns": time.time_ns(), "speed": 0.3}, {"source": "me", "speed": 0.3}]:
        raw.put(msgpack.packb(payload))
    cmds.put(MotionCommand(source="x", priority=PRIORITY_ESTOP, speed=0.3))  # e-stop with motion
    cmds.put(MotionCommand(source="", speed=0.3))
    s = fresh_status(status, lambda m: m.rejected_commands >= 36)
    assert s.refused["undecodable"] == 1 and s.refused["missing_field"] == 32 and s.refused["invalid"] == 3
    assert s.link_up and gw.poll() is None and s.source_in_control == ""
    time.sleep(0.2)
    assert board.motor_events()[before:] == []
    publish_for(cmds, 0.3, MotionCommand(source="panic", priority=PRIORITY_ESTOP, stop=True, lease_ms=2000),
                MotionCommand(source="teleop", priority=PRIORITY_TELEOP, speed=0.5))
    s = fresh_status(status, lambda m: m.source_in_control == "panic")
    assert "e-stop" in s.control_reason and s.motor_powers == [0] * 6
    raw.undeclare()


def test_ball_sensor_is_polled_and_published(rig):
    board, node, cmds, status, gw = rig
    board.order("light 250")
    fresh_status(status, lambda m: m.ball_sensor, timeout=3.0)
    board.order("light 5")
    cmds.put(MotionCommand(source="strategy", seq=3, query_ball=True))
    s = fresh_status(status, lambda m: not m.ball_sensor, timeout=3.0)
    assert s.ball_sensor_stamp_ns > 0

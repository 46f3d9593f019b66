"""`--port sim`: a real gateway process takes its port from a real simulator (sim/board/<robot>),
drives the simulated robot, and follows the port to a restarted simulator."""
from __future__ import annotations

import math
import signal
import subprocess
import time

import pytest

from schemas import keys
from schemas.messages import MotionCommand, SimBoard
from services.arduino_gateway.__main__ import sim_port
from tests.conftest import wait_for
from venus import bus


ROBOT = "yellow-green"




def test_the_port_to_follow_from_a_sim_board_message():
    assert sim_port(None, ROBOT) is None
    assert sim_port(SimBoard(robot=ROBOT, port="/tmp/x/yellow-green", pty="/dev/pts/7"), ROBOT) == "/tmp/x/yellow-green"
    assert sim_port(SimBoard(robot=ROBOT, pty="/dev/pts/7"), ROBOT) == "/dev/pts/7"
    assert sim_port(SimBoard(robot=ROBOT, firmware="none"), ROBOT) == ""
    with pytest.raises(ValueError):
        sim_port(SimBoard(robot="blue-pink", port="/tmp/x/blue-pink"), ROBOT)


def test_port_sim_drives_the_simulated_robot_and_follows_a_restarted_simulator(router, procs, tmp_path):
    def start_sim(link_dir):
        return procs.python("-m", "services.sim", "--start", "--fast-firmware", "--no-render",
                            "--link-dir", str(link_dir), *router.argv(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    sim = start_sim(tmp_path / "a")
    procs.python("-m", "services.arduino_gateway", "--robot", ROBOT, "--port", "sim", "--ack-margin-ms", "10",
                 *router.argv(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with bus.Node("gateway-sim-test", router.options(), heartbeat=False, handle_signals=False) as node:
        status = node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        truth = node.latest(keys.TRUTH)
        cmds = node.publisher(keys.ROBOT_CMD, robot=ROBOT)

        def me():
            t = truth.poll()
            return None if t is None else next(r for r in t.robots if r.robot_id == ROBOT)

        def drive_and_measure(port: str) -> float:
            """Link up on `port`, then 0.6 s of forward drive: how far the simulated robot went."""
            wait_for(lambda: (m := status.poll()) is not None and m.link_up and m.port == port, 20.0)
            start = wait_for(me)
            start_xy = (start.x, start.y)
            end = time.monotonic() + 0.6
            while time.monotonic() < end:
                cmds.put(MotionCommand(source="strategy", speed=0.3))
                time.sleep(1 / 30)
            s = wait_for(lambda: (m := status.wait(0.5)) is not None and m)
            assert s.firmware == "venus" and s.line_check == "crc8" and s.acks > 0
            time.sleep(0.1)
            now = me()
            return math.hypot(now.x - start_xy[0], now.y - start_xy[1])

        assert drive_and_measure(str(tmp_path / "a" / ROBOT)) > 0.1

        def rates(cmd: MotionCommand) -> tuple[float, float, float]:
            """Send `cmd` at 30 Hz for 1.1 s; speed [m/s], direction of travel relative to the
            heading [rad] and turn rate [rad/s] of the simulated robot over its last 0.6 s."""
            track = []
            end = time.monotonic() + 1.1
            while time.monotonic() < end:
                cmds.put(cmd)
                t = truth.wait(1 / 30)
                if t is not None and time.monotonic() > end - 0.6:
                    r = next(r for r in t.robots if r.robot_id == ROBOT)
                    track.append((t.sim_time_s, r.x, r.y, r.heading))
            (t0, x0, y0, h0), (t1, x1, y1, h1) = track[0], track[-1]
            turned = sum(math.remainder(b[3] - a[3], math.tau) for a, b in zip(track, track[1:]))
            moved = math.atan2(y1 - y0, x1 - x0) - (h0 + turned / 2)
            return math.hypot(x1 - x0, y1 - y0) / (t1 - t0), math.remainder(moved, math.tau), turned / (t1 - t0)

        # issue #11: 0.30 m/s straight ahead did 0.44-0.47 m/s, 1.0 rad/s did 1.74-1.9 rad/s
        for direction in (0.0, math.pi / 4, -math.pi / 2):
            speed, moved, _ = rates(MotionCommand(source="strategy", speed=0.3, direction=direction))
            assert speed == pytest.approx(0.3, rel=0.10) and abs(moved - direction) < math.radians(5)
        _, _, turn = rates(MotionCommand(source="strategy", turn_rate=1.0))
        assert turn == pytest.approx(1.0, rel=0.10)
        cmds.put(MotionCommand(source="strategy", release=True))

        # the simulator restarts elsewhere: the gateway follows the newly published path
        sim.send_signal(signal.SIGTERM)
        sim.wait(10)
        wait_for(lambda: (m := status.wait(0.5)) is not None and not m.link_up, 5.0)
        truth.msg = None
        start_sim(tmp_path / "b")
        assert drive_and_measure(str(tmp_path / "b" / ROBOT)) > 0.1
        s = status.poll()
        assert s.reconnects >= 1

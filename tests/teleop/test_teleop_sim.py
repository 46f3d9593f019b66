"""Teleop driving a simulated robot: tmux -> teleop -> Zenoh -> gateway -> pty -> firmware in
simavr -> the simulator's physics, every part real and in its own process."""
from __future__ import annotations

import math
import time

import pytest

from schemas import keys
from tests.conftest import PY, ROOT
from tests.teleop.tmux import Tmux
from venus import bus

ROBOT = "yellow-green"


@pytest.fixture
def stack(procs, router, tmp_path):
    """The simulator (simavr boards), our robot's gateway, and teleop in a terminal."""
    subprocess_make = __import__("subprocess").run(["make", "-s", "-C", "firmware", "avr", "simavr"], cwd=ROOT)
    assert subprocess_make.returncode == 0
    link_dir = tmp_path / "ports"
    procs.python("-m", "services.sim", "--start", "--link-dir", str(link_dir), "--fps", "30", *router.argv())
    procs.python("-m", "services.arduino_gateway", "--robot", ROBOT, "--port", str(link_dir / ROBOT),
                 *router.argv())
    term = Tmux([PY, "-m", "services.teleop", "--robot", ROBOT, *router.argv()], cwd=str(ROOT))
    yield term
    term.kill()


def robot_of(truth):
    return next(r for r in truth.robots if r.team == "yellow" and r.marker == "green")


def speed_of(truth):
    r = robot_of(truth)
    return math.hypot(r.vx, r.vy)


def hold(term, key, seconds, every_s=0.04):
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        term.keys(key)
        time.sleep(every_s)


def test_drive_a_simulated_robot_by_hand(router, stack):
    term = stack
    with bus.Node("watcher", router.options(), heartbeat=False) as node:
        truth = node.latest(keys.TRUTH)
        status = node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        deadline = time.monotonic() + 60
        while not (status.poll() and status.msg.link_up):
            assert time.monotonic() < deadline, "the gateway's link never came up"
            time.sleep(0.1)
        term.wait_for("link: up", timeout_s=20)
        assert truth.wait(10) is not None
        start = robot_of(truth.poll())

        # hold `i`: the robot drives forward, along its heading
        hold(term, "i", 1.5)
        moved = robot_of(truth.poll())
        dx, dy = moved.x - start.x, moved.y - start.y
        assert math.hypot(dx, dy) > 0.10
        along = math.atan2(dy, dx) - start.heading
        assert abs(math.atan2(math.sin(along), math.cos(along))) < math.radians(15)
        assert speed_of(truth.poll()) > 0.05
        term.wait_for("in control: teleop")

        # let go: stopped within the deadman, the gateway's line and the motors' run-down
        released = time.monotonic()
        while speed_of(truth.poll()) > 0.02:
            assert time.monotonic() - released < 0.8, "still moving after the key was let go"
            time.sleep(0.01)
        rest = robot_of(truth.poll())
        time.sleep(0.5)
        still = robot_of(truth.poll())
        assert math.hypot(still.x - rest.x, still.y - rest.y) < 0.01

        # strafe left with shift: sideways relative to the robot
        before = robot_of(truth.poll())
        hold(term, "J", 1.2)
        after = robot_of(truth.poll())
        way = math.atan2(after.y - before.y, after.x - before.x) - before.heading
        assert math.hypot(after.x - before.x, after.y - before.y) > 0.05
        assert abs(math.atan2(math.sin(way - math.pi / 2), math.cos(way - math.pi / 2))) < math.radians(20)
        time.sleep(0.8)

        # exit while moving: teleop sends stop on its way out
        hold(term, "i", 0.6)
        term.keys("C-c")
        exited = time.monotonic()
        while speed_of(truth.poll()) > 0.02:
            assert time.monotonic() - exited < 0.5, "exit did not stop the robot"
            time.sleep(0.01)

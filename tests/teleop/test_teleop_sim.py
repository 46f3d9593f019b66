"""Teleop driving a simulated robot: tmux -> teleop -> Zenoh -> gateway -> pty -> firmware in
simavr -> the simulator's physics, every part real and in its own process."""
from __future__ import annotations

import math
import time

import pytest

from schemas import keys
from schemas.messages import SimControl
from tests.conftest import PY, ROOT, wait_for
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

        # issue #11: `:f 30` moved 9 cm and `:c 90` turned 55 degrees (teleop's holding stop cut them)
        control = node.publisher(keys.SIM_CONTROL)
        for line, check in (("f 30", "forward"), ("c 90", "clockwise")):
            control.put(SimControl(action="place_robot", robot=ROBOT, x=-0.7, y=-0.45, heading=0.3))
            wait_for(lambda: (t := truth.poll()) and abs(robot_of(t).x + 0.7) < 1e-3 and speed_of(t) < 1e-3)
            time.sleep(0.2)
            before = robot_of(truth.wait(1.0))
            track = [before]
            term.keys(":")
            term.keys(line, literal=True)
            term.keys("Enter")
            # run to its end: moving, then still for half a second
            deadline = time.monotonic() + 8.0
            while not (len(track) > 20 and max(abs(r.omega) + math.hypot(r.vx, r.vy) for r in track[-15:]) < 1e-3
                       and (track[-1].x, track[-1].heading) != (before.x, before.heading)):
                assert time.monotonic() < deadline, f"{line}: the robot did not stop"
                if (m := truth.wait(0.2)) is not None:
                    track.append(robot_of(m))
            after = track[-1]
            turned = sum(math.remainder(b.heading - a.heading, math.tau) for a, b in zip(track, track[1:]))
            if check == "forward":
                moved = math.hypot(after.x - before.x, after.y - before.y)
                way = math.atan2(after.y - before.y, after.x - before.x) - before.heading
                assert moved == pytest.approx(0.30, abs=0.02), f"{line}: moved {moved * 100:.1f} cm"
                assert abs(math.remainder(way, math.tau)) < math.radians(5)
            else:
                assert math.degrees(turned) == pytest.approx(-90, abs=5), f"{line}: turned {math.degrees(turned):.1f} deg"
            term.wait_for("in control: teleop")

        # exit while moving: teleop sends stop on its way out
        hold(term, "i", 0.6)
        term.keys("C-c")
        exited = time.monotonic()
        while speed_of(truth.poll()) > 0.02:
            assert time.monotonic() - exited < 0.5, "exit did not stop the robot"
            time.sleep(0.01)

"""Teleop in a real terminal (tmux), publishing over real Zenoh to a subscriber in this test."""
from __future__ import annotations

import os
import threading
import time

import pytest

from schemas import keys
from tests.conftest import PY, ROOT
from tests.teleop.tmux import Tmux
from venus import bus

ROBOT = "blue-pink"


class Recorder:
    def __init__(self) -> None:
        self.cmds = []
        self.lock = threading.Lock()

    def __call__(self, msg, key):
        with self.lock:
            self.cmds.append((time.monotonic(), msg))

    def since(self, t0):
        with self.lock:
            return [(t, c) for t, c in self.cmds if t >= t0]

    def wait(self, pred, timeout_s=5.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                found = [c for t, c in self.cmds if pred(c)]
            if found:
                return found[-1]
            time.sleep(0.02)
        raise TimeoutError("no such command")


@pytest.fixture
def teleop(router):
    term = Tmux([PY, "-m", "services.teleop", "--robot", ROBOT, *router.argv()], cwd=str(ROOT))
    yield term
    term.kill()


def test_keys_become_commands_and_exit_sends_stop(router, teleop):
    rec = Recorder()
    with bus.Node("listener", router.options(), heartbeat=False) as node:
        node.subscribe(keys.ROBOT_CMD, rec, robot=ROBOT)
        teleop.wait_for("Venus teleop: robot blue-pink")
        time.sleep(1.0)  # the subscription reaches the teleop's session
        teleop.keys("i")
        fwd = rec.wait(lambda c: c.speed > 0 and abs(c.direction) < 1e-9)
        assert fwd.source == "teleop" and fwd.priority == 50
        teleop.keys("L")  # shift: strafe right
        rec.wait(lambda c: c.speed > 0 and c.direction < -1.5)
        teleop.keys("q")
        teleop.wait_for("speed 0.33 m/s")
        teleop.keys(":", "f 30", "Enter")
        rec.wait(lambda c: c.move_cm == 30.0)
        teleop.keys(":", "c 90", "Enter")
        rec.wait(lambda c: c.rotate_deg == -90.0)
        teleop.keys(":", "ee", "Enter")
        rec.wait(lambda c: c.kick == "clockwise")
        teleop.wait_for("spin kick")
        teleop.keys("r")  # hand control back: an explicit release
        assert rec.wait(lambda c: c.release).source == "teleop"
        screen = teleop.wait_for("control released")
        assert "release: control handed back" in screen and "seen: no fresh sight" in screen  # no vision here
        teleop.keys("i")
        rec.wait(lambda c: c.speed > 0)
        t_exit = time.monotonic()
        teleop.keys("C-c")
        deadline = time.monotonic() + 5
        while teleop.alive() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not teleop.alive()
        time.sleep(0.2)
        after = rec.since(t_exit)
        assert after and after[-1][1].stop


def test_a_held_key_keeps_moving_and_letting_go_stops_within_the_deadman(router, teleop):
    rec = Recorder()
    with bus.Node("listener", router.options(), heartbeat=False) as node:
        node.subscribe(keys.ROBOT_CMD, rec, robot=ROBOT)
        teleop.wait_for("Venus teleop")
        time.sleep(1.0)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.5:  # hold `i`: a key every 40 ms, as auto-repeat sends
            teleop.keys("i")
            time.sleep(0.04)
        released = time.monotonic()
        time.sleep(0.8)
        cmds = rec.since(t0)
        moving = [(t, c) for t, c in cmds if not c.stop]
        stops = [(t, c) for t, c in cmds if c.stop]
        assert len(moving) > 20
        assert not [t for t, c in stops if t < moving[-1][0]]  # no stop while the key is held
        first_stop = min(t for t, c in stops if t > moving[-1][0])
        assert first_stop - moving[-1][0] < 0.35  # the 200 ms deadman, plus scheduling slack
        assert first_stop < released + 0.35


def test_a_lost_terminal_sends_stop(router, teleop):
    rec = Recorder()
    with bus.Node("listener", router.options(), heartbeat=False) as node:
        node.subscribe(keys.ROBOT_CMD, rec, robot=ROBOT)
        teleop.wait_for("Venus teleop")
        time.sleep(1.0)
        teleop.keys("j")
        rec.wait(lambda c: c.turn_rate > 0)
        pid = teleop.pane_pid()
        t_kill = time.monotonic()
        teleop.kill()  # the terminal goes away: SIGHUP
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and not [c for t, c in rec.since(t_kill) if c.stop]:
            time.sleep(0.01)
        stops = [t for t, c in rec.since(t_kill) if c.stop]
        assert stops and stops[0] - t_kill < 0.5  # sooner than the 600 ms first lease would lapse
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            raise AssertionError("teleop did not exit when its terminal went away")

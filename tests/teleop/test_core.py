"""Teleop's core fed synthetic key sequences at the nominal time step, no terminal, no Zenoh."""
from __future__ import annotations

import math

import pytest

from schemas.messages import PRIORITY_STRATEGY, PRIORITY_TELEOP
from services.teleop.core import MOVE_KEYS, Teleop, TeleopConfig


def run_keys(core, presses, until_s, step_s=0.02):
    """presses: {time_s: key}; returns [(time_s, cmd)] of everything sent."""
    sent, t, pending = [], 0.0, dict(presses)
    while t <= until_s + 1e-9:
        for when in sorted(k for k in pending if k <= t + 1e-9):
            sent += [(t, c) for c in core.on_key(pending.pop(when), t)]
        sent += [(t, c) for c in core.tick(t)]
        t = round(t + step_s, 6)
    return sent


@pytest.mark.parametrize("key,direction,turn_sign", [
    ("i", 0.0, 0), (",", math.pi, 0), ("j", 0.0, 1), ("l", 0.0, -1), ("u", 0.0, 1), ("o", 0.0, -1),
    ("J", math.pi / 2, 0), ("L", -math.pi / 2, 0), ("U", math.pi / 4, 0), ("O", -math.pi / 4, 0),
    ("M", 3 * math.pi / 4, 0), (">", -3 * math.pi / 4, 0), ("<", math.pi, 0), ("I", 0.0, 0),
])
def test_keys_give_directions_relative_to_the_robot(key, direction, turn_sign):
    core = Teleop()
    (cmd,) = core.on_key(key, 0.0)
    fwd, left, rot = MOVE_KEYS[key]
    assert cmd.source == "teleop" and cmd.priority == PRIORITY_TELEOP > PRIORITY_STRATEGY
    assert not cmd.stop
    if fwd or left:
        assert math.isclose(cmd.direction, direction, abs_tol=1e-9)
        assert cmd.speed == pytest.approx(core.speed)
    else:
        assert cmd.speed == 0.0
    assert math.copysign(1, cmd.turn_rate) == turn_sign if turn_sign else cmd.turn_rate == 0.0


def test_tab_makes_lower_case_keys_strafe():
    core = Teleop()
    core.on_key("\t", 0.0)
    (cmd,) = core.on_key("j", 0.1)
    assert cmd.direction == pytest.approx(math.pi / 2) and cmd.turn_rate == 0.0


def test_speed_keys_scale_by_ten_percent():
    core = Teleop(TeleopConfig(speed=1.0, turn=1.0))
    core.on_key("q", 0)
    assert core.speed == pytest.approx(1.1) and core.turn == pytest.approx(1.1)
    core.on_key("z", 0)
    assert core.speed == pytest.approx(0.99)
    core.on_key("w", 0)
    core.on_key("c", 0)
    assert core.speed == pytest.approx(1.089) and core.turn == pytest.approx(0.891)
    assert not core.on_key("q", 0)  # no command sent for a scale change


@pytest.mark.parametrize("key", ["k", " ", "a", "~", "<258>"])
def test_stop_and_unbound_keys_send_stop(key):
    core = Teleop()
    core.on_key("i", 0.0)
    (cmd,) = core.on_key(key, 0.1)
    assert cmd.stop and core.motion == (0, 0, 0)


def test_a_held_key_keeps_moving_and_letting_go_stops_within_the_deadman():
    core = Teleop()
    # a press, the terminal's repeat delay (0.5 s), then repeats every 33 ms until 2.0 s
    presses = {0.0: "i"}
    t = 0.5
    while t <= 2.0:
        presses[round(t, 2)] = "i"
        t += 0.033
    sent = run_keys(core, presses, until_s=3.0)
    moving = [(t, c) for t, c in sent if not c.stop]
    stops = [(t, c) for t, c in sent if c.stop]
    assert moving[0][1].lease_ms == 600  # the first press covers the repeat delay
    assert all(c.lease_ms == 200 for t, c in moving[1:])
    # leases cover every instant from the press to the last repeat: no gap, no stop in between
    covered_until = 0.0
    for t, c in moving:
        assert t <= covered_until + 1e-9 or t == 0.0
        covered_until = max(covered_until, t + c.lease_ms / 1000)
    assert not [t for t, c in stops if t < moving[-1][0]]
    last_key = max(presses)
    first_stop = min(t for t, c in stops if t > last_key)
    assert first_stop - last_key <= 0.2 + 0.021


def test_holding_control_refreshes_a_stop_until_released():
    core = Teleop()
    sent = run_keys(core, {0.0: "k", 1.0: "r"}, until_s=2.0)
    holds = [t for t, c in sent if c.stop and t < 1.0]
    assert len(holds) >= 4  # refreshed at 5 Hz
    gaps = [b - a for a, b in zip(holds, holds[1:])]
    assert max(gaps) <= core.config.hold_lease_s
    release = [c for t, c in sent if t == 1.0]
    assert release and release[0].release and not release[0].stop and not release[0].speed
    assert not [t for t, c in sent if t > 1.0]  # then silent: the strategy gets the robot back


@pytest.mark.parametrize("line,field,value", [
    ("f 30", "move_cm", 30.0), ("f -12.5", "move_cm", -12.5), ("c 90", "rotate_deg", -90.0),
    ("o", "grabber", "open"), ("g", "grabber", "close"), ("ee", "kick", "clockwise"),
    ("ee ccw", "kick", "anticlockwise"), ("query_ball", "query_ball", True), ("s", "stop", True),
])
def test_operator_commands_of_the_original_prompt(line, field, value):
    core = Teleop()
    (cmd,) = core.operator(line, 0.0)
    assert getattr(cmd, field) == value
    assert cmd.priority == PRIORITY_TELEOP and cmd.lease_ms >= 200


@pytest.mark.parametrize("line, seconds", [("f 30", 4.0), ("c 90", 3.0), ("f -200", 21.0), ("ee", 5.0), ("o", 1.0)])
def test_a_primitive_runs_to_its_end_without_a_holding_stop(line, seconds):
    """Issue #11: `:f 30` moved 9 cm and `:c 90` turned 55 degrees: teleop's own holding stop,
    sent 200 ms later, cancelled the move. Its lease now outlasts it, and nothing is sent meanwhile."""
    core = Teleop()
    (cmd,) = core.operator(line, 0.0)
    assert cmd.lease_ms == pytest.approx(seconds * 1000, abs=1) and not cmd.stop
    sent = run_keys(core, {}, until_s=seconds + 0.5)
    assert sent and all(t >= seconds for t, _ in sent) and all(c.stop for _, c in sent)  # then it holds


def test_a_key_during_a_primitive_replaces_it():
    core = Teleop()
    core.operator("f 100", 0.0)
    sent = run_keys(core, {0.5: "k"}, until_s=1.5)
    assert sent[0][0] == 0.5 and sent[0][1].stop
    assert len(sent) >= 4  # the holding refresh is back


def test_each_primitive_has_its_own_seq():
    core = Teleop()
    a = core.operator("f 10", 0.0)[0]
    b = core.operator("f 10", 0.1)[0]
    assert b.seq == a.seq + 1


@pytest.mark.parametrize("line", ["f", "f ten", "c 1e9", "fly 3", "o now", "'unclosed"])
def test_bad_operator_commands_stop_and_say_why(line):
    core = Teleop()
    cmds = core.operator(line, 0.0)
    assert all(c.stop for c in cmds)
    assert core.message


def test_the_screen_shows_what_vision_sees_the_robot_do():
    """Issue #11: the screen's speeds were not the robot's. Asked speeds are true m/s now, and
    the screen also shows the speed and turn rate vision measures."""
    from schemas.messages import Robot, WorldState
    from services.teleop.__main__ import seen_line

    world = WorldState(stamp_ns=1, robots=[Robot(team="yellow", marker="green", x=0.5, y=-0.25, heading=0.5,
                                                 vx=0.18, vy=0.24, omega=-1.25, visible=True)])
    assert seen_line("yellow-green", world, True) == \
        "seen: 0.30 m/s, turning -1.25 rad/s at (+0.50, -0.25) m, heading +29 deg"
    assert seen_line("yellow-green", world, False).startswith("seen: no fresh sight")
    assert seen_line("blue-pink", world, True).startswith("seen: no fresh sight")

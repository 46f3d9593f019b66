"""The gateway core at a nominal time step, over the link to the fake board: no I/O."""
from __future__ import annotations

import sys
from pathlib import Path

from schemas.messages import PRIORITY_ESTOP, PRIORITY_TELEOP, MotionCommand
from services.arduino_gateway.core import Gateway
from services.arduino_gateway.link import Link
from services.arduino_gateway.primitives import Calibration

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fakeboard import FakeBoard  # noqa: E402
from test_link import Wire  # noqa: E402


def rig():
    link = Link(firmware="venus", confirm="never")
    w = Wire(link, FakeBoard())
    w.up()
    gw = Gateway("yellow-green", Calibration(ball_poll_hz=0, watchdog_ms=0), link)
    return gw, w

def run(gw, w, seconds, feed=None, dt=0.005):
    t_end = w.now + seconds
    while w.now < t_end:
        if feed:
            feed(w.now)
        gw.step(w.now)
        w.run(dt)


def lines(w, letter):
    return [l for l in w.board.executed if l.startswith(letter.encode())]


def test_motors_stop_within_300ms_of_the_last_source_going_quiet():
    gw, w = rig()
    last = {"t": None}

    def feed(now):
        if now < 0.5:
            gw.offer(MotionCommand(source="strategy", speed=0.3, lease_ms=300), now)
            last["t"] = now

    stop_at = None
    run(gw, w, 0.5, feed)
    assert gw.powers[:4] == [34, -34, -34, 34] and gw.in_control == "strategy"
    while stop_at is None and w.now < 2.0:
        run(gw, w, 0.005)
        if lines(w, "S"):
            stop_at = w.now
    assert stop_at is not None and stop_at - last["t"] < 0.3
    assert gw.powers == [0] * 6 and gw.in_control == "" and "lapsed" in gw.status().control_reason


def test_priority_hand_over_between_two_sources():
    gw, w = rig()

    def both(now):
        gw.offer(MotionCommand(source="strategy", speed=1.5), now)
        if now < 0.3:
            gw.offer(MotionCommand(source="teleop", priority=PRIORITY_TELEOP, speed=1.5, direction=3.14159265), now)

    run(gw, w, 0.25, both)
    assert gw.in_control == "teleop" and gw.powers[:4] == [-100, 100, 100, -100] and gw.status().saturated
    run(gw, w, 0.4, both)
    assert gw.in_control == "strategy" and gw.powers[:4] == [100, -100, -100, 100]
    gw.offer(MotionCommand(source="panic", priority=PRIORITY_ESTOP, stop=True, lease_ms=1000), w.now)
    run(gw, w, 0.1, both)
    assert gw.in_control == "panic" and gw.powers == [0] * 6 and lines(w, "S")


def test_primitives_run_once_per_seq():
    gw, w = rig()
    for _ in range(5):
        gw.offer(MotionCommand(source="strategy", seq=7, move_cm=10, grabber="open", lease_ms=2000), w.now)
        run(gw, w, 0.02)
    # the fake board's R ends at once, and its stop-all stops the grabber: the rest of the
    # grabber's time goes again once, never the whole move a second time
    assert len(lines(w, "R")) == 1 and [int(m.split()[3]) for m in lines(w, "M")][:1] == [600]
    assert len(lines(w, "M")) <= 2 and gw.status().primitives[0].seq == 7
    gw.offer(MotionCommand(source="strategy", seq=8, kick="clockwise", lease_ms=2000), w.now)
    run(gw, w, 0.05)
    kick = [int(v) for v in lines(w, "R")[-1].split()[4:]]  # R seq chk units (m p)...: any order
    assert len(lines(w, "R")) == 2 and dict(zip(kick[0::2], kick[1::2])) == {0: -100, 1: -100, 2: -100, 3: -100}


def test_bad_commands_are_refused_counted_and_never_sent():
    gw, w = rig()
    bad = [MotionCommand(source="", speed=0.1), MotionCommand(source="x", lease_ms=0, speed=0.1),
           MotionCommand(source="x", priority=PRIORITY_ESTOP, speed=0.3),
           MotionCommand(source="x", speed=0.2, move_cm=10), MotionCommand(source="x", speed=float("nan"))]
    for c in bad:
        assert gw.offer(c, w.now) is not None
    run(gw, w, 0.1)
    assert gw.rejected == len(bad) and w.board.executed == [] and gw.status().rejected_commands == len(bad)


def test_a_release_hands_control_back_at_once_and_is_acknowledged():
    """Issue #11: handing control back was undocumented and `lease_ms: 0` was refused."""
    gw, w = rig()
    strategy = lambda now: gw.offer(MotionCommand(source="strategy", speed=0.3), now)
    gw.offer(MotionCommand(source="teleop", priority=PRIORITY_TELEOP, lease_ms=5000, stop=True, seq=3), w.now)
    run(gw, w, 0.2, strategy)
    assert gw.in_control == "teleop" and gw.powers[:4] == [0, 0, 0, 0]
    assert gw.offer(MotionCommand(source="teleop", priority=PRIORITY_TELEOP, release=True, seq=4), w.now) is None
    run(gw, w, 0.05, strategy)  # well inside teleop's 5 s lease
    s = gw.status()
    assert gw.in_control == "strategy" and s.released == {"teleop": 4}
    assert "teleop released control" in s.control_reason and any(gw.powers[:4])
    # lease_ms 0 is the same release; with nobody left the motors stop
    assert gw.offer(MotionCommand(source="strategy", lease_ms=0, seq=9), w.now) is None
    run(gw, w, 0.05)
    s = gw.status()
    assert gw.in_control == "" and gw.powers == [0] * 6 and s.released == {"teleop": 4, "strategy": 9}
    assert "strategy released control" in s.control_reason
    # a source that sends again takes part again: its release is no longer reported
    run(gw, w, 0.05, strategy)
    assert gw.in_control == "strategy" and gw.status().released == {"teleop": 4}


def test_a_release_cannot_carry_motion():
    gw, w = rig()
    for c in (MotionCommand(source="x", release=True, speed=0.2), MotionCommand(source="x", lease_ms=0, stop=True),
              MotionCommand(source="x", release=True, move_cm=5)):
        assert "release" in gw.offer(c, w.now)
    assert gw.status().refused["invalid"] == 3


def test_refusals_are_counted_by_reason_and_outranked_commands_as_lower_priority():
    gw, w = rig()
    gw.offer(MotionCommand(source="x", speed=float("inf")), w.now)
    feed = lambda now: (gw.offer(MotionCommand(source="strategy", speed=0.3), now),
                        gw.offer(MotionCommand(source="teleop", priority=PRIORITY_TELEOP, speed=0.3), now))
    run(gw, w, 0.1, feed)  # 20 steps, one command of each a step
    s = gw.status({"undecodable": 2, "missing_field": 3})
    assert s.refused == {"undecodable": 2, "missing_field": 3, "invalid": 1, "stale": 0, "lower_priority": 20}
    assert s.rejected_commands == 6 and gw.in_control == "teleop"


def test_velocity_is_refreshed_for_the_watchdog_and_restored_after_a_reset():
    gw, w = rig()
    w.link.probe_period_s = 0.05
    feed = lambda now: gw.offer(MotionCommand(source="s", speed=0.3, turn_rate=0.8), now)
    run(gw, w, 0.5, feed)
    n = len(lines(w, "V"))
    assert 5 <= n <= 8  # once, then every refresh_s (0.08 s)
    w.board.reset()
    run(gw, w, 0.2, feed)
    assert w.link.stats.resets_detected == 1 and w.board.crc
    assert lines(w, "V")[-1].endswith(b"3 43")  # 0.3 m/s ahead with 0.8 rad/s: 0.28 m/s at wheel 3

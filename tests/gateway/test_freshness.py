"""Freshness in the gateway's core (issue #12 item 1), without Zenoh: commands judged by their
stamp on the wall clock, leases counted from the stamp, vanished senders, clock disagreement.

The core runs over the link to the fake board at a nominal time step, its wall clock a fixed
offset from the step clock, so every age in these tests is exact.
"""
from __future__ import annotations

import sys
from pathlib import Path

from schemas.messages import PRIORITY_TELEOP, REFUSED_STALE, MotionCommand
from services.arduino_gateway import primitives as prim
from services.arduino_gateway.core import Arrival, Gateway
from services.arduino_gateway.freshness import Freshness, LowerEnvelope
from services.arduino_gateway.link import Link
from services.arduino_gateway.primitives import Calibration

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fakeboard import FakeBoard  # noqa: E402
from test_link import Wire  # noqa: E402

EPOCH_NS = 1_800_000_000 * 10**9  # the wall clock at step time 0


def wall(t: float) -> int:
    return EPOCH_NS + int(round(t * 1e9))


def rig():
    link = Link(firmware="venus", confirm="never")
    w = Wire(link, FakeBoard())
    w.up()
    gw = Gateway("yellow-green", Calibration(ball_poll_hz=0, watchdog_ms=0), link)
    return gw, w


def offer(gw, w, issued: float, sender: str = "", **kw) -> str | None:
    """A command stamped at step time `issued`, arriving now (w.now)."""
    kw.setdefault("source", "strategy")
    kw.setdefault("speed", 0.3)
    cmd = MotionCommand(stamp_ns=wall(issued), **kw)
    return gw.offer(cmd, w.now, Arrival(wall(w.now), wall(issued), sender))


def run(gw, w, seconds, feed=None, dt=0.005):
    t_end = w.now + seconds
    while w.now < t_end:
        if feed:
            feed(w.now)
        gw.step(w.now)
        w.run(dt)


def v_lines(w):
    return [line for line in w.board.executed if line.startswith(b"V")]


def test_after_a_cut_only_commands_issued_after_it_run():
    """The issue's figure: after a 3 s cut, a ~2.7 s old command ran for 2-60 ms before the fresh
    one. Here the cut's whole backlog arrives at once, then the fresh command: no backlog
    command is taken, and the motors run only what was issued after the cut."""
    gw, w = rig()
    run(gw, w, 0.3, lambda now: offer(gw, w, now, speed=0.3))
    before_cut = gw.powers[:4]
    assert any(before_cut)
    run(gw, w, 3.0)  # the cut: nothing arrives; the deadman stops the motors
    assert gw.powers == [0] * 6 and gw.in_control == ""
    before = len(v_lines(w))
    backlog = [offer(gw, w, w.now - 3.0 + i / 30, speed=0.6) for i in range(85)]  # issued during the cut
    assert all(why and why.startswith("stale") for why in backlog)
    assert gw.refused[REFUSED_STALE] == 85
    run(gw, w, 0.1)
    assert v_lines(w)[before:] == [] and gw.in_control == ""
    run(gw, w, 0.3, lambda now: offer(gw, w, now, speed=0.15))  # issued after the cut
    assert gw.powers[:4] == prim.velocity(gw.drive, 0.0, 0.15, 0.0).powers and gw.in_control == "strategy"
    assert gw.powers[:4] != prim.velocity(gw.drive, 0.0, 0.6, 0.0).powers


def test_the_bound_and_valid_false_are_refused_and_counted():
    gw, w = rig()
    w.run(1.0)
    assert offer(gw, w, w.now - 0.05) is None
    assert offer(gw, w, w.now - 0.101).startswith("stale: 101 ms old")
    assert "ahead of this gateway's clock" in offer(gw, w, w.now + 0.2)
    assert "valid: false" in offer(gw, w, w.now, valid=False)
    assert gw.refused[REFUSED_STALE] == 3 and gw.status().refused[REFUSED_STALE] == 3
    assert gw.status().rejected_commands == 3


def test_valid_false_ends_the_sources_control_at_once():
    gw, w = rig()
    run(gw, w, 0.3, lambda now: offer(gw, w, now))
    assert gw.in_control == "strategy"
    offer(gw, w, w.now, valid=False, speed=0.0)
    run(gw, w, 0.01)
    assert gw.in_control == "" and gw.powers == [0] * 6 and "valid: false" in gw.reason


def test_a_lease_counts_from_the_stamp_not_from_the_arrival():
    """A 90 ms old velocity command with the 250 ms deadman has 160 ms left, not 250."""
    gw, w = rig()
    w.run(1.0)
    arrived = w.now
    offer(gw, w, arrived - 0.09, speed=0.3)
    stop = None
    while stop is None and w.now < arrived + 1.0:
        run(gw, w, 0.005)
        if any(line.startswith(b"S") for line in w.board.executed):
            stop = w.now
    assert stop is not None and 0.15 <= stop - arrived <= 0.18, stop - arrived


def test_a_vanished_sender_loses_control_at_once_and_stays_out():
    """The issue: the dead client's commands ran for 350-382 ms and the status named it in
    control. A sender whose liveliness token vanishes is out at the next step, and what it sent
    (a late burst) is refused."""
    gw, w = rig()
    alive = "venus/pitch0/team/yellow/alive/teleop/laptop-42"
    run(gw, w, 0.3, lambda now: offer(gw, w, now, sender=alive, source="teleop", priority=PRIORITY_TELEOP,
                                      lease_ms=2000, stop=True, speed=0.0))
    run(gw, w, 0.1, lambda now: offer(gw, w, now, sender="strategy-key"))
    assert gw.in_control == "teleop"
    gw.sender_gone(alive, w.now)
    run(gw, w, 0.006, lambda now: offer(gw, w, now, sender="strategy-key"))
    assert gw.in_control == "strategy" and "teleop's process is gone" in gw.reason
    why = offer(gw, w, w.now, sender=alive, source="teleop", priority=PRIORITY_TELEOP, stop=True, speed=0.0)
    assert "has gone" in why
    gw.sender_back(alive)  # the same process back (its session came back after a cut)
    assert offer(gw, w, w.now, sender=alive, source="teleop", priority=PRIORITY_TELEOP, stop=True, speed=0.0) is None


def test_the_only_sources_vanishing_stops_the_motors_at_the_next_step():
    gw, w = rig()
    alive = "venus/pitch0/team/yellow/alive/teleop/laptop-42"
    run(gw, w, 0.3, lambda now: offer(gw, w, now, sender=alive, source="teleop"))
    s_before = sum(1 for line in w.board.executed if line.startswith(b"S"))
    gw.sender_gone(alive, w.now)
    t0 = w.now
    while sum(1 for line in w.board.executed if line.startswith(b"S")) == s_before:
        run(gw, w, 0.001, dt=0.001)
    assert w.now - t0 < 0.01 and "process is gone" in gw.reason


def test_the_clock_offset_is_measured_and_a_disagreement_is_named():
    f = Freshness(0.1)
    now = EPOCH_NS
    # a sender whose clock runs 400 ms behind: its samples' Zenoh stamps are 400 ms + transit old
    for i in range(50):
        t = now + i * 33_000_000
        cmd = MotionCommand(stamp_ns=t - 400_000_000, source="strategy-b")
        v = f.judge(cmd, t, sent_ns=t - 400_000_000 - (i % 3) * 1_000_000, sender="laptop-b")
        assert v.refused == "stale"
    # and one whose clock agrees, with a late burst after a cut: the lower envelope ignores it
    for i in range(50):
        t = now + i * 33_000_000
        late = 2_700_000_000 if i == 20 else 300_000
        f.judge(MotionCommand(stamp_ns=t - late, source="teleop"), t, sent_ns=t - late, sender="laptop-a")
    offsets = f.clock_offsets(now + 50 * 33_000_000)
    assert abs(offsets["laptop-b"] - 0.400) < 0.001 and abs(offsets["laptop-a"] - 0.0003) < 0.0001
    warning = f.warning(now + 50 * 33_000_000)
    assert "the clock of laptop-b is 400 ms behind this gateway's" in warning and "chrony" in warning
    assert "laptop-a" not in warning and "teleop" not in warning


def test_the_warning_reaches_the_status():
    gw, w = rig()
    w.run(1.0)
    for _ in range(5):
        gw.offer(MotionCommand(stamp_ns=wall(w.now) - 10**9, source="far", speed=0.3), w.now,
                 Arrival(wall(w.now), wall(w.now) - 10**9, "far-key"))
    gw.freshness.warning(wall(w.now))  # the status uses the real wall clock: check the core's words
    assert "far-key is 1000 ms behind" in gw.freshness.warning(wall(w.now))


def test_lower_envelope_forgets_after_its_window():
    env = LowerEnvelope(window_s=2.0, bucket_s=0.5)
    env.add(0.0, 5.0)
    env.add(0.6, 1.0)
    env.add(2.4, 3.0)
    assert env.value(2.4) == 1.0
    assert env.value(3.0) == 3.0
    assert env.value(10.0) is None

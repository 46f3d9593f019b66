"""venus play's clock: recorded time to wall time through pauses, steps and rate changes."""
from __future__ import annotations

import math

import pytest

from venus.bag.play import PlayClock

S = 1_000_000_000


def test_gaps_scale_with_the_rate():
    c = PlayClock(rate=4.0)
    c.start(10 * S, now=100.0)
    assert c.due(10 * S) == 100.0 and c.due(14 * S) == 101.0
    assert c.now_bag(100.5) == 12 * S


def test_a_pause_holds_time_and_resuming_goes_on_from_there():
    c = PlayClock(rate=1.0)
    c.start(0, now=0.0)
    c.pause(now=2.0)
    assert c.paused and math.isinf(c.due(3 * S)) and c.now_bag(50.0) == 2 * S
    c.resume(now=10.0)
    assert c.due(3 * S) == 11.0  # one recorded second after the pause point


def test_steps_while_paused_move_the_paused_time_to_the_message():
    c = PlayClock(rate=2.0, paused=True)
    c.start(5 * S, now=0.0)
    assert math.isinf(c.due(5 * S))
    c.stepped(7 * S)
    assert c.now_bag(99.0) == 7 * S
    c.toggle(now=100.0)
    assert not c.paused and c.due(8 * S) == 100.5


def test_rate_changes_keep_the_current_position():
    c = PlayClock(rate=1.0)
    c.start(0, now=0.0)
    c.set_rate(2.0, now=4.0)  # at recorded 4 s
    assert c.due(6 * S) == 5.0
    c.set_rate(0.0, now=4.0)  # refused
    assert c.rate == 2.0
    with pytest.raises(ValueError):
        PlayClock(rate=0)

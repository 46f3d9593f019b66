"""Table 2: one test per row, each on a hand-built world where that row's trigger holds and no
higher row's does; then the order itself over seeded random worlds."""
from __future__ import annotations

import math

import numpy as np
import pytest

from venus.strategy.states import STATES, TABLE, pick
from tests.strategy.worlds import facts_of, in_mouth, world

PI = math.pi


def state_of(w, **kw) -> str:
    _, facts = facts_of(w, **kw)
    return pick(facts).state


def test_the_table_is_table_2():
    assert [r.priority for r in TABLE] == list(range(1, 12))
    assert STATES == ("ATTACK_GOAL", "ATTACK_PASS", "ENEMY1_BALL_TAKE_GOAL", "ENEMY2_BALL_TAKE_GOAL",
                      "ENEMY_BALL_TAKE_PASS", "FREE_BALL_YOURS", "RECEIVE_PASS", "FREE_BALL_NONE_GOALSIDE",
                      "FREE_BALL_1_GOALSIDE", "FREE_BALL_2_GOALSIDE", "FREE_BALL_BOTH_GOALSIDE")


def test_row_1_attack_goal_venus_has_the_ball_and_the_shot_is_safe():
    w = world(ball=in_mouth(0.6, 0.0), yellow_green=(0.6, 0.0, 0.0))
    assert state_of(w, sensor_reading=True) == "ATTACK_GOAL"
    # an enemy standing in the shot: not safe any more (and no pass to make): not row 1
    w = world(ball=in_mouth(0.6, 0.0), yellow_green=(0.6, 0.0, 0.0), blue_green=(1.0, 0.02, PI))
    assert state_of(w, sensor_reading=True) != "ATTACK_GOAL"


def test_row_2_attack_pass_no_safe_shot_but_a_safe_pass():
    w = world(ball=in_mouth(-0.5, 0.0), yellow_green=(-0.5, 0.0, 0.0), yellow_pink=(0.5, 0.3, 0.0))
    assert state_of(w, sensor_reading=True) == "ATTACK_PASS"  # too far to shoot, the team mate is free
    w = world(ball=in_mouth(-0.5, 0.0), yellow_green=(-0.5, 0.0, 0.0), yellow_pink=(0.5, 0.3, 0.0),
              blue_green=(0.0, 0.16, PI))
    assert state_of(w, sensor_reading=True) != "ATTACK_PASS"  # an enemy in the pass's way


def test_row_3_enemy1_has_the_ball_and_venus_is_closer_to_goal():
    w = world(ball=in_mouth(0.0, 0.0, PI), blue_green=(0.0, 0.0, PI), yellow_green=(-0.7, 0.05, 0.0),
              yellow_pink=(-0.5, 0.8, 0.0))
    assert state_of(w) == "ENEMY1_BALL_TAKE_GOAL"


def test_row_4_enemy2_has_the_ball_and_venus_is_closer_to_goal():
    w = world(ball=in_mouth(0.0, 0.0, PI), blue_pink=(0.0, 0.0, PI), yellow_green=(-0.7, 0.05, 0.0),
              yellow_pink=(-0.5, 0.8, 0.0))
    assert state_of(w) == "ENEMY2_BALL_TAKE_GOAL"


def test_row_5_enemy_has_the_ball_and_the_team_mate_is_closer_to_goal():
    for holder in ("blue_green", "blue_pink"):
        w = world(ball=in_mouth(0.0, 0.0, PI), **{holder: (0.0, 0.0, PI)}, yellow_green=(-0.5, 0.8, 0.0),
                  yellow_pink=(-0.7, 0.05, 0.0))
        assert state_of(w) == "ENEMY_BALL_TAKE_PASS"


def test_row_6_free_ball_yours_when_venus_gets_there_first():
    w = world(ball=(0.3, 0.3), yellow_green=(0.0, 0.0, 0.0))
    assert state_of(w) == "FREE_BALL_YOURS"
    # the team mate nearer: not Venus's ball
    w = world(ball=(0.3, 0.3), yellow_green=(-1.0, -0.8, 0.0), yellow_pink=(0.1, 0.2, 0.0))
    assert state_of(w) != "FREE_BALL_YOURS"
    # as close as each other: the one already fetching keeps it
    w = world(ball=(0.0, 0.4), yellow_green=(-0.3, 0.4, 0.0), yellow_pink=(0.3, 0.4, PI))
    assert state_of(w) == "FREE_BALL_YOURS"  # yellow-green < yellow-pink when neither fetches
    assert state_of(w, mate_fetching=True) != "FREE_BALL_YOURS"


def test_row_7_receive_pass_when_the_team_mate_has_the_ball_and_its_pass_is_safe():
    w = world(ball=in_mouth(0.2, 0.0), yellow_pink=(0.2, 0.0, 0.0), yellow_green=(0.8, 0.4, 0.0))
    assert state_of(w) == "RECEIVE_PASS"
    w = world(ball=in_mouth(0.2, 0.0), yellow_pink=(0.2, 0.0, 0.0), yellow_green=(0.8, 0.4, 0.0),
              blue_green=(0.5, 0.2, PI))
    assert state_of(w) != "RECEIVE_PASS"  # an enemy on the pass's line


CHANNEL = dict(ball=(-0.2, 0.3), yellow_green=(0.8, 0.0, 0.0), yellow_pink=(-0.4, 0.0, 0.0))  # mate fetches


@pytest.mark.parametrize("e1,e2,state", [
    ((0.2, -0.6), (0.4, 0.7), "FREE_BALL_NONE_GOALSIDE"),  # row 8: both in the channel
    ((1.1, -0.6), (0.4, 0.7), "FREE_BALL_1_GOALSIDE"),  # row 9: enemy 1 outside it
    ((0.2, -0.6), (1.1, 0.7), "FREE_BALL_2_GOALSIDE"),  # row 10: enemy 2 outside it
    ((1.1, -0.6), (-0.9, 0.7), "FREE_BALL_BOTH_GOALSIDE"),  # row 11: both outside
])
def test_rows_8_to_11_by_the_enemies_goalside(e1, e2, state):
    w = world(**CHANNEL, blue_green=(*e1, PI), blue_pink=(*e2, PI))
    assert state_of(w) == state


def test_rows_are_tried_in_priority_order_and_one_always_holds():
    """Over seeded random worlds: the state picked is the first row whose trigger holds, and
    some row always holds."""
    rng = np.random.default_rng(11)
    seen = set()
    for _ in range(600):
        poses = {rid: (float(rng.uniform(-1.2, 1.2)), float(rng.uniform(-0.9, 0.9)), float(rng.uniform(-PI, PI)))
                 for rid in ("yellow_green", "yellow_pink", "blue_green", "blue_pink")}
        holder = rng.integers(0, 5)
        if holder < 4:
            x, y, h = list(poses.values())[holder]
            ball = in_mouth(x, y, h)
        else:
            ball = (float(rng.uniform(-1.2, 1.2)), float(rng.uniform(-0.9, 0.9)))
        _, facts = facts_of(world(ball=ball, **poses), sensor_reading=bool(holder == 0) if rng.random() < 0.5 else None,
                            hold_s=float(rng.uniform(0, 5)))
        holding = [r for r in TABLE if r.trigger(facts)]
        assert holding, facts
        assert pick(facts) is holding[0]
        seen.add(holding[0].state)
    assert len(seen) >= 9  # the random worlds reach most rows

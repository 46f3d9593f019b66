"""The four predicates of 3.4.1 on hand-built worlds with known answers."""
from __future__ import annotations

import math

import pytest

from venus.strategy.predicates import (distance_to_line, goalside_robots, has_ball_in_range, in_channel,
                                          is_closer_to_goal, is_safe_kick, venus_has_ball)

DEG = math.pi / 180


def test_is_safe_kick_takes_the_angle_as_a_parameter():
    source, target = (0.0, 0.0), (1.0, 0.0)
    defender = (0.5, 0.5 * math.tan(20 * DEG))  # 20 degrees off the trajectory
    assert is_safe_kick(source, target, [defender], 15 * DEG)
    assert not is_safe_kick(source, target, [defender], 25 * DEG)
    assert is_safe_kick(source, target, [], 25 * DEG)
    # every defender counts: one clear and one in the way is not safe
    assert not is_safe_kick(source, target, [(0.5, 0.9), (0.6, 0.01)], 10 * DEG)


def test_is_safe_kick_with_a_clearance_rules_out_a_robot_close_to_the_path():
    source, target = (0.0, 0.0), (1.0, 0.0)
    near = (0.3, 0.3 * math.tan(13 * DEG))  # 13 degrees off, but only 7 cm from the path
    assert is_safe_kick(source, target, [near], 12 * DEG)
    assert not is_safe_kick(source, target, [near], 12 * DEG, clearance=0.14)
    assert is_safe_kick(source, target, [(0.8, 0.3)], 12 * DEG, clearance=0.14)


def test_is_safe_kick_ignores_defenders_behind_the_kicker_or_past_the_target():
    source, target = (0.0, 0.0), (1.0, 0.0)
    assert is_safe_kick(source, target, [(-0.4, 0.0)], 30 * DEG)  # behind
    assert is_safe_kick(source, target, [(1.6, 0.05)], 30 * DEG)  # beyond the target
    assert not is_safe_kick(source, target, [(0.95, 0.05)], 30 * DEG)  # just before it
    assert not is_safe_kick(source, source, [], 10 * DEG)  # no trajectory


def test_is_closer_to_goal_by_perpendicular_distance_to_the_goal_attacker_line():
    goal, attacker = (-1.37, 0.0), (0.0, 0.0)
    venus, mate = (-0.7, 0.1), (-0.5, 0.3)
    assert distance_to_line(venus, goal, attacker) == pytest.approx(0.1)
    assert distance_to_line(mate, goal, attacker) == pytest.approx(0.3)
    assert is_closer_to_goal(venus, mate, goal, attacker)
    assert not is_closer_to_goal(mate, venus, goal, attacker)


def test_is_closer_to_goal_uses_the_distance_to_the_attacker_when_not_alongside():
    goal, attacker = (-1.37, 0.0), (0.0, 0.0)
    beyond = (0.5, 0.05)  # past the attacker: 0.05 off the line, but 0.502 from the attacker
    assert distance_to_line(beyond, goal, attacker) == pytest.approx(math.hypot(0.5, 0.05))
    alongside = (-0.3, 0.4)
    assert not is_closer_to_goal(beyond, alongside, goal, attacker)
    assert is_closer_to_goal(alongside, beyond, goal, attacker)
    assert is_closer_to_goal(beyond, None, goal, attacker)  # no team mate: Venus defends


def test_has_ball_in_range_is_15_cm_and_the_light_sensor_overrides_it():
    robot = (0.0, 0.0)
    assert has_ball_in_range(robot, (0.149, 0.0))
    assert has_ball_in_range(robot, (0.1, 0.1))  # 14.1 cm
    assert not has_ball_in_range(robot, (0.12, 0.1))  # 15.6 cm
    assert venus_has_ball(robot, (0.5, 0.5), sensor=True)  # hidden or misplaced: the sensor knows
    assert not venus_has_ball(robot, (0.13, 0.0), sensor=False)
    assert venus_has_ball(robot, (0.13, 0.0), sensor=None)  # no fresh reading: the distance


def test_goalside_robots_are_those_outside_the_channel_between_the_team_mates():
    venus, mate = (0.5, 0.0), (-0.5, 0.0)
    in_between, out_ahead, out_behind, on_edge = (0.0, 0.6), (0.9, 0.1), (-0.8, -0.2), (0.5, -0.4)
    assert in_channel(venus, mate, in_between) and in_channel(venus, mate, on_edge)
    assert goalside_robots(venus, mate, [in_between, out_ahead]) == (False, True)
    assert goalside_robots(venus, mate, [out_behind, None]) == (True, False)
    assert goalside_robots(venus, None, [in_between, out_ahead]) == (True, True)
    # a slanted channel
    assert goalside_robots((0.0, 0.0), (1.0, 1.0), [(1.0, 0.0), (1.5, 1.5)]) == (False, True)

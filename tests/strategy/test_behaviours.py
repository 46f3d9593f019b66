"""The behaviours on hand-built worlds: the spin kick's way round by the quarter of the pitch's y
and its aim, the pass, the interception of a moving ball, facing the ball with the grabber open
on a satisfactory block, and the kick-off places."""
from __future__ import annotations

import math

import pytest

from services.strategy.core import Strategy, kickoff_pose
from venus.strategy import plans as P
from venus.strategy.config import StrategyConfig
from venus.strategy.kick import HOLD_X, KICK_TURN_DEG, bearing, spin_for, wrap
from tests.strategy.worlds import GEOMETRY, facts_of, in_mouth, inputs, world

CFG = StrategyConfig()
HW = GEOMETRY.half_width


def swept_sines(kick: str, h0: float) -> list[float]:
    """sin of the ball's direction along the spin, from the start heading to the release."""
    s = 1.0 if kick == "anticlockwise" else -1.0
    rel = math.radians(CFG.kick_release_deg)
    return [math.sin(h0 + s * rel * k / 8) for k in range(9)]


@pytest.mark.parametrize("y,heading", [(0.8, 0.0), (0.7, 2.5), (0.6, -2.0)])
def test_the_spin_kick_in_the_top_quarter_sweeps_the_ball_below_the_robot(y, heading):
    scene, _ = facts_of(world(yellow_green=(0.5, y, heading)))
    assert y > HW / 2
    kick, h0 = spin_for(scene, scene.their_goal, CFG)
    assert kick == "anticlockwise" and max(swept_sines(kick, h0)) < 0.0  # away from the top wall


@pytest.mark.parametrize("y,heading", [(-0.8, 0.0), (-0.7, -2.5), (-0.6, 2.0)])
def test_the_spin_kick_in_the_bottom_quarter_sweeps_the_ball_above_the_robot(y, heading):
    scene, _ = facts_of(world(yellow_green=(0.5, y, heading)))
    kick, h0 = spin_for(scene, scene.their_goal, CFG)
    assert kick == "clockwise" and min(swept_sines(kick, h0)) > 0.0  # away from the bottom wall


@pytest.mark.parametrize("y", [0.3, 0.0, -0.3])
def test_the_spin_kick_in_the_middle_quarters_takes_the_smaller_turn(y):
    for heading in (1.9, -1.9):
        scene, _ = facts_of(world(yellow_green=(0.4, y, heading)))
        kick, h0 = spin_for(scene, scene.their_goal, CFG)
        # the two ways round start from mirror headings (about +-100 degrees for a shot ahead):
        # facing up, the clockwise spin's start is the near one; facing down, the anticlockwise
        assert kick == ("clockwise" if heading > 0 else "anticlockwise")
        assert abs(wrap(h0 - heading)) < math.pi / 4


@pytest.mark.parametrize("pose,target", [((0.5, 0.8, 0.0), (1.37, 0.0)), ((-0.3, -0.1, 1.0), (1.37, 0.2)),
                                         ((0.0, 0.0, 0.0), (0.8, 0.6))])
def test_the_spin_kick_releases_the_ball_at_its_target(pose, target):
    """From the start heading, the ball leaves kick_release_deg round, from the mouth KICK_TURN_DEG
    round: that ray passes through the target."""
    scene, _ = facts_of(world(yellow_green=pose))
    kick, h0 = spin_for(scene, target, CFG)
    s = 1.0 if kick == "anticlockwise" else -1.0
    turned = h0 + s * math.radians(KICK_TURN_DEG)
    origin = (pose[0] + HOLD_X * math.cos(turned), pose[1] + HOLD_X * math.sin(turned))
    leaves = h0 + s * math.radians(CFG.kick_release_deg)
    assert abs(wrap(bearing(origin, target) - leaves)) < math.radians(1.0)


def test_a_held_ball_with_a_free_team_mate_ahead_is_passed_to_where_the_mate_is_going():
    c = Strategy(CFG, GEOMETRY)
    c.cmd.grabber = "close"
    w = world(ball=in_mouth(-0.5, 0.0), yellow_green=(-0.5, 0.0, 0.0), yellow_pink=(0.5, 0.3, 0.0))
    w.robots[1].vx = 0.3  # the team mate runs on: the pass leads it
    out = c.tick(inputs(w))
    assert out.status.state == "ATTACK_PASS" and out.status.action.startswith("pass")
    assert (out.status.target_x, out.status.target_y) == pytest.approx((0.59, 0.3))
    kick = c.brain.behaviour
    assert kick is not None and kick.name == "kick" and kick.what == "pass"


def test_a_moving_ball_is_met_where_it_will_be():
    """FREE_BALL_YOURS with the ball rolling: the field attracts to the point where the robot,
    at top speed, meets the ball, not to where the ball is now."""
    w = world(ball=(0.0, 0.5), ball_v=(0.0, -0.8), yellow_green=(0.6, -0.2, math.pi))
    scene, facts = facts_of(w)
    plan = P.plan_for("FREE_BALL_YOURS", scene, facts, CFG, P.PlanMemory())
    assert plan.action == "attracted to the moving ball"
    meet = plan.target
    assert meet[0] == pytest.approx(0.0, abs=0.03) and meet[1] < 0.1  # down the ball's path
    t_robot = math.dist(scene.me.xy, meet) / CFG.max_speed_mps
    assert math.dist(P.ball_at(scene, t_robot), meet) < 0.06  # the ball gets there when the robot does
    _, force = plan.at(scene.me.xy)
    to_meet = (meet[0] - scene.me.x, meet[1] - scene.me.y)
    assert force[0] * to_meet[0] + force[1] * to_meet[1] > 0


def test_a_satisfactory_block_faces_the_ball_with_the_grabber_open():
    """ENEMY1_BALL_TAKE_GOAL on the goal-enemy line (potential under -14): no travel, turn to the
    ball, grabber open."""
    enemy = (0.0, 0.0, math.pi)
    ball = in_mouth(*enemy)
    c = Strategy(CFG, GEOMETRY)
    me = (-0.7, 0.0, 1.2)  # on the line from our goal to the enemy, facing away
    out = c.tick(inputs(world(ball=ball, blue_green=enemy, yellow_green=me, yellow_pink=(-0.4, 0.8, 0.0))))
    assert out.status.state == "ENEMY1_BALL_TAKE_GOAL" and out.status.potential <= CFG.goal_block_potential
    assert "satisfied" in out.status.action
    cmd = out.commands[-1]
    assert cmd.speed == 0.0 and cmd.turn_rate < 0  # turning right, towards the ball
    assert cmd.grabber == "open"


def test_receiving_the_kick_off_the_pair_stands_between_the_ball_and_our_goal():
    for robot in ("yellow-green", "yellow-pink"):
        cfg = StrategyConfig(robot=robot)
        x, y, h = kickoff_pose(cfg, GEOMETRY, -1.0, "blue")
        assert y == 0.0 and -GEOMETRY.half_length < x < -0.3 and h == 0.0
    green = kickoff_pose(StrategyConfig(robot="yellow-green"), GEOMETRY, -1.0, "blue")
    pink = kickoff_pose(StrategyConfig(robot="yellow-pink"), GEOMETRY, -1.0, "blue")
    assert pink[0] < green[0]  # pink nearer the goal
    ours = kickoff_pose(StrategyConfig(robot="yellow-green"), GEOMETRY, -1.0, "yellow")
    assert ours == (-0.22, 0.0, 0.0)

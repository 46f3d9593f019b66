"""Strategy as processes: the router, the simulator (the firmware's host build behind a pty for
each robot), four gateways and four strategy instances (our pair against two chasers), every
part real and in its own process, over Zenoh on loopback. A goal is scored."""
from __future__ import annotations

import math
import time

from schemas import keys
from schemas.messages import SimControl, now_ns
from tests.conftest import wait_for
from venus import bus

ROBOTS = ("yellow-green", "yellow-pink", "blue-green", "blue-pink")


def start_match(procs, router, tmp_path, strategy_args=()):
    link_dir = tmp_path / "ports"
    procs.python("-m", "services.sim", "--start", "--firmware", "host", "--no-render", "--link-dir", str(link_dir),
                 *router.argv())
    for rid in ROBOTS:
        procs.python("-m", "services.arduino_gateway", "--robot", rid, "--port", str(link_dir / rid),
                     "--log-level", "WARNING", *router.argv())
    for rid in ROBOTS:
        behaviour = "venus" if rid.startswith("yellow") else "chaser"
        procs.python("-m", "services.strategy", "--robot", rid, "--behaviour", behaviour, "--input", "truth",
                     "--log-level", "WARNING", *strategy_args, *router.argv())


def test_four_strategy_processes_play_and_a_goal_is_scored(procs, router, tmp_path):
    start_match(procs, router, tmp_path)
    with bus.Node("watcher", router.options(), heartbeat=False) as node:
        statuses = {rid: node.latest(keys.STRATEGY_STATUS, robot=rid) for rid in ROBOTS}
        gateways = {rid: node.latest(keys.ROBOT_STATUS, robot=rid) for rid in ROBOTS}
        referee = node.latest(keys.REFEREE)
        truth = node.latest(keys.TRUTH)
        control = node.publisher(keys.SIM_CONTROL)

        # every gateway's link up, every strategy in play and in control of its robot
        wait_for(lambda: all(g.poll() is not None and g.msg.link_up for g in gateways.values()), 60)
        wait_for(lambda: all(s.poll() is not None and s.msg.valid and s.msg.state not in ("STOPPED", "WAITING")
                             for s in statuses.values()), 60)
        wait_for(lambda: all(g.poll().source_in_control == f"strategy-{r}" for r, g in gateways.items()), 30)
        assert referee.poll().phase in ("kickoff", "play")
        assert {statuses[r].poll().state for r in ROBOTS[2:]} <= {"CHASE", "DRIVE_GRAB", "KICK", "CARRY", "KICKOFF"}

        # the ball in front of blue's goal: our pair fetches it and scores (the chasers are far)
        wait_for(lambda: referee.poll().phase == "play", 30)
        assert control.wait_matched(10)

        def placed() -> bool:
            for rid, (x, y) in zip(ROBOTS, ((0.45, 0.1), (-0.8, 0.3), (-0.4, -0.6), (-0.9, -0.3))):
                control.put(SimControl(stamp_ns=now_ns(), action="place_robot", robot=rid, x=x, y=y, heading=0.0))
            control.put(SimControl(stamp_ns=now_ns(), action="place_ball", x=0.85, y=0.05))
            seen = truth.wait(1.0)
            return seen is not None and seen.ball.x > 0.6 and seen.robots[0].x > 0.3 and referee.poll().phase == "play"

        # (on a loaded host the match may have run for a while already, a goal or two included:
        # what counts is the next goal after the placement)
        wait_for(placed, 30, period_s=0.5)
        before = referee.poll()
        goals = before.score_yellow + before.score_blue
        ref = wait_for(lambda: (r := referee.poll()) is not None and r.score_yellow + r.score_blue > goals and r, 60)
        assert ref.score_yellow == before.score_yellow + 1 and ref.last_goal_team == "yellow"
        # the strategies follow the referee: stopped while the ball sits in the net (2 s)
        wait_for(lambda: all(s.poll().state == "WAITING" for s in statuses.values()), 3)
        assert all("goal" in s.msg.action for s in statuses.values())

"""The fieldmap's core: which robots' strategies run, and each one's field map. No I/O.

    mapper = FieldMapper(StrategyConfig())          # the settings every strategy instance runs with
    mapper.on_status(status, now)                   # each StrategyStatus (10 Hz a robot)
    for robot, msg in mapper.maps(world, referee, now):
        ...                                         # a FieldMap for fieldmap/<robot>, 2 Hz

A robot is mapped while its strategy's status keeps coming (`STATUS_TIMEOUT_S`). Its map is the
potential and force of the state the status names, built by the strategy's own plans on the
latest world (venus.fieldmap.grid); a state without fields (a chaser's CHASE, STOPPED,
KICKOFF, ...) gets a FieldMap with no grid and `valid` false that names it. The fields the
strategy's local-minimum timer has dropped (its status says which) are left out, as it does.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable

from schemas.messages import FieldMap, Referee, StrategyStatus, WorldState
from venus.fieldmap.grid import (DEFAULT_RESOLUTION_M, Grid, NotComposable, field_over, geometry_for, no_fields,
                                 side_for, state_plan, to_message)
from venus.strategy import plans as P
from venus.strategy.config import ROBOTS, StrategyConfig, apply

log = logging.getLogger("venus.fieldmap")
STATUS_TIMEOUT_S = 1.0  # ten of the strategy's status periods: its instance has stopped


@dataclass
class Followed:
    cfg: StrategyConfig
    status: StrategyStatus
    seen: float  # when its last status arrived (the caller's clock, seconds)
    memory: P.PlanMemory = field(default_factory=P.PlanMemory)  # a receiver's side, as the strategy keeps it


@dataclass
class Outcome:
    """One robot's turn: its map, or why it has none this time."""

    robot: str
    msg: FieldMap | None
    problem: str = ""


class FieldMapper:
    def __init__(self, base: StrategyConfig | None = None, resolution: float = DEFAULT_RESOLUTION_M,
                 robots: tuple[str, ...] | None = None) -> None:
        self.base = base or StrategyConfig()
        self.resolution = resolution
        self.robots = robots  # only these (None: every robot whose strategy runs)
        self.followed: dict[str, Followed] = {}
        Grid.over(geometry_for(self.base, None), resolution)  # a bad resolution fails here, at start

    def config_for(self, robot: str) -> StrategyConfig:
        """The base settings for this robot (its team mate and opponents follow from its id
        unless the settings name them)."""
        return apply(self.base, {"robot": robot}) if robot != self.base.robot else self.base

    def on_status(self, status: StrategyStatus, now: float) -> None:
        robot = status.robot
        if robot not in ROBOTS or (self.robots is not None and robot not in self.robots):
            return
        seen = self.followed.get(robot)
        if seen is None:
            self.followed[robot] = Followed(self.config_for(robot), status, now)
        else:
            seen.status, seen.seen = status, now

    def running(self, now: float) -> list[str]:
        return sorted(r for r, f in self.followed.items() if now - f.seen <= STATUS_TIMEOUT_S)

    def maps(self, world: WorldState | None, referee: Referee | None, now: float,
             watched: Callable[[str], bool] | None = None) -> list[Outcome]:
        """The maps of the robots whose strategy runs; with `watched`, only of those it is true for
        (the service: someone subscribes to that robot's map; a map nobody reads is not computed)."""
        out = []
        for robot in self.running(now):
            if watched is not None and not watched(robot):
                continue
            f = self.followed[robot]
            state = f.status.state
            if state not in P.PLANS or not f.status.valid:
                out.append(Outcome(robot, no_fields(robot, state, f.status.stamp_ns)))
                continue
            if world is None:
                out.append(Outcome(robot, None, "no world state"))
                continue
            geometry = geometry_for(f.cfg, referee)
            try:
                plan = state_plan(state, world, f.cfg, geometry, side_for(f.cfg, referee), memory=f.memory,
                                  dropped=f.status.dropped)
            except NotComposable as exc:
                out.append(Outcome(robot, None, str(exc)))
                continue
            grid = Grid.over(geometry, self.resolution)
            u, force = field_over(plan, grid)
            out.append(Outcome(robot, to_message(robot, plan.state, grid, u, force, world.stamp_ns)))
        return out

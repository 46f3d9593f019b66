"""A state's fields over a grid of the pitch: the grid, the state's plan for one robot on one
world, the potential and force at every cell (one vectorised pass of the strategy's own
`plans.evaluate`), and the `FieldMap` message both ways.

    grid = Grid.over(geometry)                                 # ~2 cm cells over the pitch
    plan = state_plan("FREE_BALL_YOURS", world, cfg, geometry, side=-1.0)
    u, f = field_over(plan, grid)                              # (rows, cols), (rows, cols, 2)
    msg = to_message(cfg.robot, plan.state, grid, u, f, stamp_ns=world.stamp_ns)

Cell (i, j) is at x = x0 + j * resolution, y = y0 + i * resolution (FieldMap's layout): row 0
is the bottom of the pitch (y < 0), column 0 its left end. The cell centres stay inside the
walls, symmetric about the centre spot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from schemas.messages import FieldMap, Referee, WorldState
from venus.strategy import plans as P
from venus.strategy import scene as S
from venus.strategy.config import StrategyConfig
from venus.strategy.geometry import Geometry, defended_side
from venus.strategy.states import STATES, pick

DEFAULT_RESOLUTION_M = 0.02
FIELD_STATES = tuple(s for s in STATES if s in P.PLANS)  # Table 2's states, in its order


class NotComposable(ValueError):
    """A state whose fields cannot be built on this world (a robot it needs is not on the
    pitch, or the state has no fields): the message says which, for the user."""


@dataclass(frozen=True)
class Grid:
    x0: float
    y0: float
    resolution: float
    rows: int
    cols: int

    @staticmethod
    def over(geometry: Geometry, resolution: float = DEFAULT_RESOLUTION_M) -> "Grid":
        """Cells of `resolution` metres covering the pitch, their centres inside the walls."""
        return _grid_over(geometry, resolution)

    @classmethod
    def _over(cls, geometry: Geometry, resolution: float) -> "Grid":
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be a positive number of metres, not {resolution!r}")
        cols = max(1, int(math.floor(geometry.length / resolution + 1e-9)))
        rows = max(1, int(math.floor(2 * geometry.half_width / resolution + 1e-9)))
        return cls(-(cols - 1) * resolution / 2, -(rows - 1) * resolution / 2, resolution, rows, cols)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    def points(self) -> np.ndarray:
        """The cell centres, (rows, cols, 2), pitch frame [m] (cached; do not write to it)."""
        return _points(self)

    def xy(self, i: int, j: int) -> tuple[float, float]:
        return (self.x0 + j * self.resolution, self.y0 + i * self.resolution)

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """The (row, column) of the cell nearest to (x, y), clipped to the grid."""
        i = int(round((y - self.y0) / self.resolution))
        j = int(round((x - self.x0) / self.resolution))
        return min(max(i, 0), self.rows - 1), min(max(j, 0), self.cols - 1)


@lru_cache(maxsize=8)
def _grid_over(geometry: Geometry, resolution: float) -> Grid:
    return Grid._over(geometry, resolution)


@lru_cache(maxsize=8)
def _points(grid: Grid) -> np.ndarray:
    xs = grid.x0 + grid.resolution * np.arange(grid.cols)
    ys = grid.y0 + grid.resolution * np.arange(grid.rows)
    pts = np.empty((grid.rows, grid.cols, 2))
    pts[..., 0] = xs[None, :]
    pts[..., 1] = ys[:, None]
    pts.flags.writeable = False
    return pts


# --------------------------------------------------------------------------- the state's plan


def geometry_for(cfg: StrategyConfig, referee: Referee | None) -> Geometry:
    """The pitch the strategy plays on: the referee's, else the configuration's pitch."""
    base = _calibrated(cfg.pitch)
    if referee is not None and referee.pitch.length_m > 0 and referee.pitch.width_m > 0:
        return Geometry.from_message(referee.pitch, base)
    return base


@lru_cache(maxsize=None)
def _calibrated(pitch: int) -> Geometry:
    return Geometry.load(pitch)  # reads the calibration files and fits the camera: once


def side_for(cfg: StrategyConfig, referee: Referee | None) -> float:
    """The end cfg.robot defends (-1 left, +1 right): `defend:` if it names one, else the
    referee's sides, else its team's default (yellow left), as the strategy decides it."""
    if cfg.defend in ("left", "right"):
        return -1.0 if cfg.defend == "left" else 1.0
    if referee is not None:
        return defended_side(referee.yellow_attacks if cfg.team == "yellow" else referee.blue_attacks)
    return -1.0 if cfg.team == "yellow" else 1.0


def state_plan(state: str, world: WorldState, cfg: StrategyConfig, geometry: Geometry, side: float,
               sensor: bool | None = None, memory: P.PlanMemory | None = None,
               dropped: tuple[str, ...] | list[str] = ()) -> P.Plan:
    """The plan (its fields, `plan.terms`) the strategy of cfg.robot builds for `state` on this
    world, without the fields its local-minimum timer has `dropped` (StrategyStatus.dropped).
    `state` "auto" is the one Table 2 picks. Raises NotComposable, with the reason."""
    scene = S.build(world, cfg, geometry, side, sensor)
    if scene is None:
        raise NotComposable(f"{cfg.robot} is not on the pitch in this world")
    facts = S.facts(scene, cfg)
    if state == "auto":
        state = pick(facts).state
    if state not in P.PLANS:
        raise NotComposable(f"{state} is not a state with fields (those are: {', '.join(FIELD_STATES)})")
    try:
        plan = P.plan_for(state, scene, facts, cfg, memory if memory is not None else P.PlanMemory())
    except (AttributeError, TypeError) as exc:  # a robot the state needs is None: not on the pitch
        on = ", ".join(sorted(S.bodies(world))) or "nobody"
        raise NotComposable(f"{state} needs a robot that is not on the pitch (on the pitch: {on}): {exc}") from None
    if dropped:
        plan.terms = [t for t in plan.terms if t.name not in dropped]
        plan.dropped = list(dropped)
    return plan


def field_over(plan: P.Plan, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """The plan's potential (rows, cols) and force (rows, cols, 2) at every cell: the strategy's
    own sum of its terms, over the whole grid at once."""
    return P.evaluate(plan.terms, grid.points())


# --------------------------------------------------------------------------- the message


def to_message(robot: str, state: str, grid: Grid, potential: np.ndarray, force: np.ndarray,
               stamp_ns: int) -> FieldMap:
    if potential.shape != grid.shape or force.shape != grid.shape + (2,):
        raise ValueError(f"arrays of shape {potential.shape}, {force.shape} for a {grid.rows}x{grid.cols} grid")
    return FieldMap(stamp_ns=stamp_ns, robot=robot, state=state, x0=grid.x0, y0=grid.y0, resolution=grid.resolution,
                    rows=grid.rows, cols=grid.cols, potential=potential.ravel().tolist(),
                    force_x=force[..., 0].ravel().tolist(), force_y=force[..., 1].ravel().tolist())


def no_fields(robot: str, state: str, stamp_ns: int) -> FieldMap:
    """What a robot whose state drives without fields (a chaser, stopped, kick-off) gets: no
    grid, `valid` false, the state named."""
    return FieldMap(stamp_ns=stamp_ns, valid=False, robot=robot, state=state, rows=0, cols=0)


def from_message(msg: FieldMap) -> tuple[Grid, np.ndarray, np.ndarray]:
    """A FieldMap's grid, potential (rows, cols) and force (rows, cols, 2). Raises ValueError
    when its arrays do not fit its rows and columns."""
    n = msg.rows * msg.cols
    if n == 0 or not (len(msg.potential) == len(msg.force_x) == len(msg.force_y) == n):
        raise ValueError(f"a {msg.rows}x{msg.cols} field map with {len(msg.potential)}, {len(msg.force_x)}, "
                         f"{len(msg.force_y)} values")
    grid = Grid(msg.x0, msg.y0, msg.resolution, msg.rows, msg.cols)
    u = np.asarray(msg.potential, dtype=np.float64).reshape(grid.shape)
    f = np.stack((np.asarray(msg.force_x, dtype=np.float64), np.asarray(msg.force_y, dtype=np.float64)),
                 axis=-1).reshape(grid.shape + (2,))
    return grid, u, f

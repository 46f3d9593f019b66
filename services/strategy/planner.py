"""The two planners of 3.4: how a plan's field becomes motion.

- Venus 2.0 (`venus2`): the direction is the force at the robot, sent as a velocity command at
  every world update (priority 10, a short lease), so the direction changes as sharply as the
  field does; the speed comes from a look-ahead along that force (the potential at a few points
  ahead, in the same closed-form call), so the robot slows where the potential stops falling
  instead of overshooting; the heading turns towards what the plan faces.
- Venus 1.0 (`venus1`): the robot as an automaton on a grid of `grid_m` squares, moving square
  to square by calibrated moves (the gateway's `rotate_deg` then `move_cm`) to the neighbouring
  square of lowest potential, waiting for each move to finish.
"""
from __future__ import annotations

import math

import numpy as np

from services.strategy.behaviours import Context, Pending, bearing, ctx_turn, move_time, rotate_time, wrap
from venus.strategy.plans import Plan, evaluate

LOOK_AHEAD_M = np.array([0.02, 0.05, 0.1, 0.2])  # points along the force where the potential is looked at
HORIZON_S = 0.25  # reach the best of them in about this long
APPROACH_SLOW = (0.12, 1.2, 0.22)  # near the ball: speed <= a + b * (distance - c) [m/s, 1/s, m]
NEIGHBOURS = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], dtype=float)  # (0, 0) included


def face_error(ctx: Context, plan: Plan) -> float:
    me = ctx.scene.me
    return wrap(bearing(me.xy, plan.face) - me.heading) if plan.face is not None else 0.0


class Venus2:
    name = "venus2"

    def __init__(self) -> None:
        self.potential = 0.0

    def drive(self, ctx: Context, plan: Plan, hold: bool) -> float:
        """One velocity command along the force; returns the potential at the robot."""
        me, cfg = ctx.scene.me, ctx.cmd.cfg
        u0, f0 = plan.at(me.xy)
        turn = ctx_turn(face_error(ctx, plan), cfg)
        fx, fy = float(f0[0]), float(f0[1])
        mag = math.hypot(fx, fy)
        speed, direction = 0.0, 0.0
        if not hold and plan.kind == "field" and mag > 1e-9:
            ux, uy = fx / mag, fy / mag
            ahead = np.column_stack((me.x + ux * LOOK_AHEAD_M, me.y + uy * LOOK_AHEAD_M))
            u_ahead, _ = evaluate(plan.terms, ahead)
            best = int(np.argmin(u_ahead))
            if u_ahead[best] < u0:
                speed = min(cfg.max_speed_mps, float(LOOK_AHEAD_M[best]) / HORIZON_S)
            if plan.approach is not None:
                a, b, c = APPROACH_SLOW
                d = math.hypot(plan.approach[0] - me.x, plan.approach[1] - me.y)
                speed = min(speed, max(0.0, a + b * (d - c)))
            # the world is a frame old by the time the command acts: lead the heading by it
            direction = math.atan2(uy, ux) - (me.heading + me.omega * 0.5 / cfg.world_rate_hz)
        ctx.cmd.velocity(ctx.stamp_ns, ctx.now, direction, speed, turn, grabber=plan.grabber)
        return u0


class Venus1:
    """The grid automaton: one calibrated move at a time, to the best neighbouring square."""

    name = "venus1"

    def __init__(self) -> None:
        self.pending: Pending | None = None

    def drive(self, ctx: Context, plan: Plan, hold: bool) -> float:
        me, cfg = ctx.scene.me, ctx.cmd.cfg
        g = cfg.grid_m
        u0 = plan.at(me.xy)[0]
        if self.pending is not None:
            if not self.pending.done(ctx.now, me, ctx.status, ctx.status_t):
                return u0
            self.pending = None
        cell = np.round(np.array(me.xy) / g) * g
        squares = cell + NEIGHBOURS * g
        u, _ = evaluate(plan.terms, squares)
        best = squares[int(np.argmin(u))]
        here = np.allclose(best, cell) and math.hypot(cell[0] - me.x, cell[1] - me.y) < g / 3
        if hold or plan.kind != "field" or here:
            err = math.degrees(face_error(ctx, plan))
            if abs(err) > 10.0:
                self._rotate(ctx, err)
            elif ctx.cmd.grabber != plan.grabber and plan.grabber != "none":
                ctx.cmd.velocity(ctx.stamp_ns, ctx.now, 0.0, 0.0, 0.0, grabber=plan.grabber)
            return u0
        err = math.degrees(wrap(bearing(me.xy, (best[0], best[1])) - me.heading))
        if abs(err) > 8.0:
            self._rotate(ctx, err)
        else:
            cm = round(100.0 * math.hypot(best[0] - me.x, best[1] - me.y))
            ctx.cmd.primitive(ctx.stamp_ns, ctx.now, move_cm=float(cm),
                              grabber=plan.grabber if plan.grabber != "none" else "none")
            self.pending = Pending(ctx.now, 0.12, move_time(cm))
        return u0

    def _rotate(self, ctx: Context, err_deg: float) -> None:
        q = 5.0 * round(err_deg / 5.0)
        ctx.cmd.primitive(ctx.stamp_ns, ctx.now, rotate_deg=q)
        self.pending = Pending(ctx.now, 0.12, rotate_time(q))


PLANNERS = {"venus2": Venus2, "venus1": Venus1}

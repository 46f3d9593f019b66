"""The behaviours: commands for one robot (velocity and the gateway's primitives), the grab,
the spin kick (a shot or a pass), and the check that a primitive move has finished.

Units are the schema's: direction [rad, from the robot's front, anticlockwise], speed [m/s],
turn rate [rad/s], `move_cm` [cm], `rotate_deg` [deg]; the gateway's calibration turns them
into powers and encoder units. Times are seconds of the world's clock (capture stamps).

Two facts of the gateway and the firmware shape these sequences:
- a command without motion when the robot was moving is a stop (S), and S stops every motor,
  the grabber's too; so is the end of any primitive move (R). The grabber (a timed M, no end
  switch) takes ~0.45 s to travel: `Commander` remembers when it was last sent and sends it
  again after a stop that cut it short;
- a primitive runs once per (source, seq) and keeps the lease it asked for, so a behaviour
  sends a primitive once and then waits, sending nothing, until the move has finished.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from schemas.messages import PRIORITY_STRATEGY, MotionCommand, RobotStatus
from venus.strategy.config import StrategyConfig
from venus.strategy.kick import HOLD_X, bearing, spin_for, wrap  # noqa: F401 (bearing, wrap: also for core, planner)
from venus.strategy.scene import Body, Point, Scene

GRABBER_TRAVEL_S = 0.45  # open <-> closed, the M's run at full power
MOUTH = (0.085, 0.18, 0.055)  # the ball's centre is in the mouth: lx in [a, b], |ly| <= c [m]
KICK_SPIN_S = 0.5  # the kick's spin, after the command, before the robot is free again


def local(body: Body, p: Point) -> tuple[float, float]:
    """A point in the robot's frame: (ahead, left) [m]."""
    c, s = math.cos(body.heading), math.sin(body.heading)
    dx, dy = p[0] - body.x, p[1] - body.y
    return c * dx + s * dy, -s * dx + c * dy


def in_mouth(body: Body, ball: Point) -> bool:
    lx, ly = local(body, ball)
    return MOUTH[0] <= lx <= MOUTH[1] and abs(ly) <= MOUTH[2]


# --------------------------------------------------------------------------- commands


@dataclass
class Commander:
    """Makes this instance's MotionCommands: source, priority, seq, lease, the world's stamp."""

    cfg: StrategyConfig
    source: str = ""  # strategy-<robot> unless given
    seq: int = 0
    moving: bool = False  # the last command asked for motion (the gateway is in velocity mode)
    grabber: str = "unknown"  # open | close | unknown: the last grabber command
    grabber_t: float = -1e9
    grabber_cut: bool = False  # a stop cut the grabber's travel short: send it again
    out: list[MotionCommand] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.source = self.source or f"strategy-{self.cfg.robot}"

    def _cmd(self, stamp_ns: int, lease_ms: int, **kw) -> MotionCommand:
        self.seq += 1
        cmd = MotionCommand(stamp_ns=stamp_ns, source=self.source, priority=PRIORITY_STRATEGY, lease_ms=lease_ms,
                            seq=self.seq, **kw)
        self.out.append(cmd)
        return cmd

    def grabber_settled(self, now: float) -> bool:
        return now - self.grabber_t >= GRABBER_TRAVEL_S and not self.grabber_cut

    def _grabber_field(self, want: str, now: float) -> str:
        """The grabber value to put on a command: a change, or a cut travel sent again."""
        if want in ("open", "close") and (want != self.grabber or self.grabber_cut):
            self.grabber, self.grabber_t, self.grabber_cut = want, now, False
            return want
        return "none"

    def velocity(self, stamp_ns: int, now: float, direction: float, speed: float, turn_rate: float,
                 grabber: str = "none") -> MotionCommand:
        speed = min(max(speed, 0.0), self.cfg.max_speed_mps)
        turn_rate = max(-self.cfg.max_turn_rps, min(self.cfg.max_turn_rps, turn_rate))
        moving = speed > 1e-3 or abs(turn_rate) > 1e-3
        if not moving:
            speed, turn_rate = 0.0, 0.0
        stopping = self.moving and not moving  # the gateway makes this an S, which stops the grabber too
        if stopping and not self.grabber_settled(now):
            self.grabber_cut = True  # ... cut short: send it again with the next command
        want = grabber if grabber != "none" else (self.grabber if self.grabber_cut else "none")
        g = "none" if stopping else self._grabber_field(want, now)
        self.moving = moving
        # the short lease even with the grabber on it: the gateway starts the M at once, and a
        # velocity must lapse soon if this instance goes quiet
        return self._cmd(stamp_ns, self.cfg.lease_ms, direction=wrap(direction), speed=speed, turn_rate=turn_rate,
                         grabber=g)

    def primitive(self, stamp_ns: int, now: float, **kw) -> MotionCommand:
        """move_cm, rotate_deg or kick (one at a time), optionally with the grabber."""
        if "grabber" in kw:
            kw["grabber"] = self._grabber_field(kw["grabber"], now)
        if kw.get("kick", "none") != "none":
            self.grabber, self.grabber_t, self.grabber_cut = "open", now, False  # the kick opens it
        elif not self.grabber_settled(now) and kw.get("grabber", "none") == "none":
            self.grabber_cut = True  # the move ends with a stop-all, which may cut the grabber short
        self.moving = False
        return self._cmd(stamp_ns, self.cfg.primitive_lease_ms, **kw)

    def stop(self, stamp_ns: int, now: float) -> MotionCommand:
        if self.moving and not self.grabber_settled(now):
            self.grabber_cut = True
        self.moving = False
        return self._cmd(stamp_ns, self.cfg.lease_ms, stop=True)

    def take(self) -> list[MotionCommand]:
        out, self.out = self.out, []
        return out


@dataclass
class Pending:
    """A primitive move on its way: finished when the gateway says its drive motors are
    stopped (a status newer than the command), or the robot has come to rest, or it timed out."""

    sent: float
    min_s: float
    max_s: float

    def done(self, now: float, me: Body, status: RobotStatus | None, status_t: float | None) -> bool:
        age = now - self.sent
        if age >= self.max_s:
            return True
        if age < self.min_s:
            return False
        if status is not None and status_t is not None and status_t > self.sent + 0.03 \
                and not any(status.motor_powers[:4]):
            return True
        return age >= self.min_s + 0.1 and me.speed < 0.04 and abs(me.omega) < 0.3


def rotate_time(deg: float) -> float:
    return 0.5 + abs(math.radians(deg)) / 2.0


def move_time(cm: float) -> float:
    return 0.5 + abs(cm) / 30.0


# --------------------------------------------------------------------------- behaviours


@dataclass
class Context:
    """What a behaviour sees at one world update."""

    scene: Scene
    now: float
    stamp_ns: int
    status: RobotStatus | None
    status_t: float | None
    cmd: Commander
    enemy_has_ball: bool = False


class Behaviour:
    """A sequence over several world updates; `step` returns True while it runs."""

    name = "behaviour"
    action = ""
    target: Point = (0.0, 0.0)
    ok: bool | None = None  # set when it ends: succeeded or not

    def step(self, ctx: Context) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def end(self, ok: bool, why: str) -> bool:
        self.ok, self.action = ok, why
        return False


class Grab(Behaviour):
    """The grab of 3.4.2: at the satisfactory potential, quantised angle and distance motions
    on the encoders (rotate_deg to 5 degrees, move_cm to 1 cm), the grabber open before and
    closed after. Gives up if the ball moves away or an enemy takes it."""

    name = "grab"

    def __init__(self, ctx: Context) -> None:
        self.start_ball = ctx.scene.ball.xy
        self.phase = "open"
        self.pending: Pending | None = None
        self.tries = 0
        self.t0 = ctx.now
        self.target = self.start_ball
        self.action = "grab: opening the grabber"

    def _ball_left(self, ctx: Context) -> bool:
        b = ctx.scene.ball
        return math.hypot(b.x - self.start_ball[0], b.y - self.start_ball[1]) > 0.08 or b.speed > 0.35

    def step(self, ctx: Context) -> bool:
        me, ball, cmd, now = ctx.scene.me, ctx.scene.ball, ctx.cmd, ctx.now
        if self.pending is not None:
            if not self.pending.done(now, me, ctx.status, ctx.status_t):
                return True
            self.pending = None
        if ctx.enemy_has_ball:
            return self.end(False, "grab: an enemy has the ball")
        if self.phase != "check" and self._ball_left(ctx) and not in_mouth(me, ball.xy):
            return self.end(False, "grab: the ball moved away")
        if now - self.t0 > 6.0:
            return self.end(False, "grab: took too long")
        if self.phase == "open":
            if cmd.moving:
                cmd.velocity(ctx.stamp_ns, now, 0.0, 0.0, 0.0)  # come to a stop (S) first
                return True
            if cmd.grabber != "open" or cmd.grabber_cut:
                cmd.velocity(ctx.stamp_ns, now, 0.0, 0.0, 0.0, grabber="open")
                return True
            if not cmd.grabber_settled(now):
                return True
            self.phase = "rotate"
        if self.phase == "rotate":
            err = math.degrees(wrap(bearing(me.xy, ball.xy) - me.heading))
            quantised = 5.0 * round(err / 5.0)
            if abs(err) > 6.0 and self.tries < 3:
                self.tries += 1
                cmd.primitive(ctx.stamp_ns, now, rotate_deg=quantised)
                self.pending = Pending(now, 0.12, rotate_time(quantised))
                self.action = f"grab: rotate {quantised:+.0f} deg"
                return True
            self.phase = "move"
        if self.phase == "move":
            lx, ly = local(me, ball.xy)
            cm = round((lx - (HOLD_X + 0.015)) * 100.0)
            if cm >= 2 and abs(ly) < 0.06:
                cmd.primitive(ctx.stamp_ns, now, move_cm=float(cm))
                self.pending = Pending(now, 0.12, move_time(cm))
                self.action = f"grab: forward {cm} cm"
                self.phase = "close"
                return True
            self.phase = "close"
        if self.phase == "close":
            cmd.velocity(ctx.stamp_ns, now, 0.0, 0.0, 0.0, grabber="close")
            self.action = "grab: closing the grabber"
            self.phase, self.t_close = "check", now
            return True
        if self.phase == "check":
            if now - self.t_close < 0.35:
                return True
            if ctx.scene.sensor or in_mouth(me, ball.xy):
                return self.end(True, "grab: got the ball")
            return self.end(False, "grab: missed")
        return True


class DriveGrab(Behaviour):
    """Drive in with the grabber open and close it when the ball is in the mouth (a moving ball,
    or `grab: drive`, and the chaser's way)."""

    name = "drive_grab"

    def __init__(self, ctx: Context, speed: float = 0.5) -> None:
        self.t0 = ctx.now
        self.speed = speed
        self.phase = "drive"
        self.target = ctx.scene.ball.xy
        self.action = "grab: driving in, grabber open"

    def step(self, ctx: Context) -> bool:
        me, ball, cmd, now = ctx.scene.me, ctx.scene.ball, ctx.cmd, ctx.now
        self.target = ball.xy
        if ctx.enemy_has_ball:
            return self.end(False, "grab: an enemy has the ball")
        if self.phase == "check":
            if now - self.t_close < 0.35:
                cmd.velocity(ctx.stamp_ns, now, 0.0, 0.08, 0.0)  # keep it pressed into the mouth
                return True
            ok = bool(ctx.scene.sensor) or in_mouth(me, ball.xy)
            return self.end(ok, "grab: got the ball" if ok else "grab: missed")
        dist = math.hypot(ball.x - me.x, ball.y - me.y)
        if now - self.t0 > 4.0 or dist > 0.9:
            return self.end(False, "grab: the ball got away")
        if (ctx.scene.sensor or in_mouth(me, ball.xy)) and cmd.grabber == "open" and cmd.grabber_settled(now):
            cmd.velocity(ctx.stamp_ns, now, 0.0, 0.08, 0.0, grabber="close")
            self.phase, self.t_close = "check", now
            self.action = "grab: closing the grabber"
            return True
        lx, ly = local(me, ball.xy)
        aim = (ball.x + ball.vx * 0.15, ball.y + ball.vy * 0.15)
        face = wrap(bearing(me.xy, aim) - me.heading)
        ready = cmd.grabber == "open" and cmd.grabber_settled(now)
        speed = min(self.speed, 0.08 + 1.2 * max(0.0, dist - 0.16)) if ready else min(0.25, max(0.0, dist - 0.3))
        speed *= max(0.0, math.cos(face))
        cmd.velocity(ctx.stamp_ns, now, bearing(me.xy, aim) - me.heading, speed, ctx_turn(face, cmd.cfg),
                     grabber="open")
        return True


def ctx_turn(err: float, cfg: StrategyConfig) -> float:
    """The heading controller: turn rate [rad/s] for a heading error [rad]."""
    return max(-cfg.max_turn_rps, min(cfg.max_turn_rps, cfg.heading_gain * err))


class Kick(Behaviour):
    """The spin kick: turn (holding the ball) to the heading `spin_for` gives, then `kick`."""

    name = "kick"

    def __init__(self, ctx: Context, target: Point, what: str) -> None:
        self.target, self.what = target, what
        self.direction, self.h0 = spin_for(ctx.scene, target, ctx.cmd.cfg)
        self.phase = "aim"
        self.t0 = ctx.now
        self.lost = 0
        self.action = f"{what}: aiming ({self.direction})"

    def step(self, ctx: Context) -> bool:
        me, cmd, now, cfg = ctx.scene.me, ctx.cmd, ctx.now, ctx.cmd.cfg
        if self.phase == "spin":
            if now - self.t_kick < KICK_SPIN_S:
                return True
            return self.end(True, f"{self.what}: kicked")
        holding = bool(ctx.scene.sensor) or in_mouth(me, ctx.scene.ball.xy)
        self.lost = 0 if holding else self.lost + 1
        if self.lost >= 3:
            return self.end(False, f"{self.what}: lost the ball")
        self.direction, self.h0 = spin_for(ctx.scene, self.target, cfg)
        err = wrap(self.h0 - me.heading)
        if (abs(err) <= math.radians(cfg.aim_tolerance_deg) and abs(me.omega) < 1.5) or now - self.t0 > 3.0:
            cmd.primitive(ctx.stamp_ns, now, kick=self.direction)
            self.phase, self.t_kick = "spin", now
            self.action = f"{self.what}: spin kick {self.direction}"
            return True
        cmd.velocity(ctx.stamp_ns, now, 0.0, 0.0, ctx_turn(err, cfg))
        return True


class PushShot(Behaviour):
    """Close in front of the goal and facing it: drive at the goal, open the grabber, and drive
    through the ball, which leaves at the robot's speed with the robot behind it."""

    name = "push"

    def __init__(self, ctx: Context, target: Point) -> None:
        self.target = target
        self.t0 = ctx.now
        self.action = "shot: push the ball in"

    def step(self, ctx: Context) -> bool:
        me, cmd, now, cfg = ctx.scene.me, ctx.cmd, ctx.now, ctx.cmd.cfg
        t = now - self.t0
        if t > 1.2:
            return self.end(True, "shot: pushed")
        err = wrap(bearing(me.xy, self.target) - me.heading)
        cmd.velocity(ctx.stamp_ns, now, bearing(me.xy, self.target) - me.heading, cfg.max_speed_mps,
                     ctx_turn(err, cfg), grabber="open" if t >= 0.15 else "none")
        return True

"""The strategy's core: one robot's decisions, world update by world update. No I/O.

    core = Strategy(load_config(...))
    out = core.tick(Inputs(now_ns=..., world=world, referee=ref, robot_status=status))
    out.commands      # MotionCommands for robot/<id>/cmd (none while the input is bad)
    out.status        # StrategyStatus for strategy/<id>/status
    out.changed       # the state changed at this update (publish the status now)

What every instance does, whichever behaviour set it runs (`venus`: Table 2 over the fields;
`chaser`: the simple opponent):
- the input: a world older than `stale_frames` at its nominal rate, a world that says it is
  not valid, or our robot not visible: no command at all (the lease lapses and the gateway
  stops the motors), the status says why, and it resumes by itself with good data; the
  behaviour in hand is dropped only when bad input lasts FORGET_AFTER_S (a late world is a blip);
- the referee: `play` plays; `kickoff` takes the kick-off place; `pre_game`, `goal`, `paused`
  and `ended` stop the robot;
- the sides and the pitch: `defend: left|right`, or `auto`: the referee's `yellow_attacks` /
  `blue_attacks` (with no referee: the end our team stands in when first seen, as before a
  kick-off; yellow left until then); the geometry is the referee's `pitch` once it publishes one, else `pitch:`'s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from schemas.messages import MotionCommand, Referee, RobotStatus, StrategyStatus, VisionControl, WorldState
from venus.strategy import plans as P
from venus.strategy import predicates as pr
from venus.strategy import scene as S
from services.strategy.behaviours import (GRABBER_TRAVEL_S, Behaviour, Commander, Context, DriveGrab, Grab, Kick,
                                          PushShot, bearing, ctx_turn, in_mouth, wrap)
from venus.strategy.config import StrategyConfig
from venus.strategy.geometry import Geometry, defended_side
from services.strategy.planner import PLANNERS
from venus.strategy.states import pick

STATUS_PERIOD_S = 0.1  # StrategyStatus at 10 Hz, and at every state change
UNDISTORT_EVERY_S = 5.0  # asking vision for undistortion, at most this often
GRAB_RETRY_S = 0.5
PROGRESS_M = 0.05  # a plan with no satisfactory potential that moves the robot less than this in
# local_minimum_s is stuck in a local minimum (see VenusBrain._progress)
FORGET_AFTER_S = 0.5  # bad input this long (15 worlds) is an outage: the behaviour in hand is dropped
SENSOR_SEES_M = 0.08  # the light sensor's "ball" is believed with the seen ball this close to the mouth  # after a missed grab, the field drives this long before the next try


@dataclass
class Inputs:
    now_ns: int  # the clock the stamps use (time.time_ns() in the service)
    world: WorldState | None = None
    world_recv_ns: int | None = None  # when the world arrived (same clock); None: use its stamp only
    referee: Referee | None = None
    robot_status: RobotStatus | None = None  # our robot's gateway (the light sensor)
    mate_status: StrategyStatus | None = None  # our team mate's strategy


@dataclass
class Output:
    commands: list[MotionCommand]
    status: StrategyStatus
    changed: bool
    vision_control: VisionControl | None = None
    publish_status: bool = True


@dataclass
class Decision:
    state: str
    action: str
    potential: float = 0.0
    target: tuple[float, float] = (0.0, 0.0)
    dropped: tuple[str, ...] = ()  # the plan's fields the local-minimum timer has dropped


def kickoff_pose(cfg: StrategyConfig, geometry: Geometry, side: float, kickoff_team: str) -> tuple[float, float, float]:
    """Our robot's kick-off place (x, y, heading), everyone facing the other goal, each team in
    its own half. Kicking off, the green robot stands just off the centre spot and the pink one
    upfield; receiving, the pair stands on the line from the ball to our goal, the green robot
    in the way of a carried ball and the pink one in front of the goal (the kick-off's 1 s is
    enough to get there from where the simulator's referee puts them)."""
    first = cfg.robot.endswith("-green")
    hl, hw = geometry.half_length, geometry.half_width
    if cfg.team == kickoff_team:
        x, y = (0.22, 0.0) if first else (0.55 * hl, 0.45 * hw)
    else:
        x, y = (0.4 * hl, 0.0) if first else (0.8 * hl, 0.0)
    return side * x, y, 0.0 if side < 0 else math.pi


class Strategy:
    def __init__(self, cfg: StrategyConfig, geometry: Geometry | None = None) -> None:
        self.cfg = cfg
        self.geometry = geometry or Geometry.load(cfg.pitch)
        self.cmd = Commander(cfg)
        self.side = {"left": -1.0, "right": 1.0}.get(cfg.defend, -1.0 if cfg.team == "yellow" else 1.0)
        self._side_seen = False
        self.brain = ChaserBrain(self) if cfg.behaviour == "chaser" else VenusBrain(self)
        self.state = ""
        self.state_since = 0.0
        self._next_status = -1e9
        self._last_undistort = -1e9
        self._bad_since: float | None = None  # since when the input has been bad (None: it is good)
        self.ticks = 0

    # ------------------------------------------------------------------ the update

    def tick(self, inp: Inputs) -> Output:
        self.ticks += 1
        now = inp.now_ns * 1e-9
        phase = inp.referee.phase if inp.referee is not None else "play"
        world = inp.world
        if inp.referee is not None:
            self._from_referee(inp.referee)
        if world is not None and self.cfg.defend == "auto" and inp.referee is None and not self._side_seen:
            self._learn_side(world)
        why = self._bad_input(inp, now)
        vision = None
        if why is not None:
            # no command on bad input; the plan in hand (a grab, a kick, the local-minimum timers) is
            # forgotten only when the bad input lasts: a late world or two on a busy machine (one in
            # ten, 150 ms old, ended every grab and kick half done: 0 goals in 4 minutes, 11 without)
            if self._bad_since is None:
                self._bad_since = now
            if now - self._bad_since >= FORGET_AFTER_S:
                self.brain.reset()
            decision = Decision("STOPPED", f"stopped: {why}")
        elif phase != "play":
            self._bad_since = None
            self.brain.reset()
            decision = self._referee(inp, phase, now)
        else:
            self._bad_since = None
            scene = S.build(world, self.cfg, self.geometry, self.side, self._sensor(inp.robot_status, now, world))
            decision, precise = self.brain.decide(scene, inp, now)
            if precise and not world.undistorted and now - self._last_undistort >= UNDISTORT_EVERY_S:
                self._last_undistort = now
                vision = VisionControl(stamp_ns=world.stamp_ns, undistort=True)
        changed = decision.state != self.state
        if changed:
            self.state, self.state_since = decision.state, now
        publish = changed or now >= self._next_status
        if now >= self._next_status:  # on a schedule, so 30 Hz updates still give 10 Hz on average
            self._next_status += STATUS_PERIOD_S
            if self._next_status <= now:
                self._next_status = now + STATUS_PERIOD_S
        stamp = world.stamp_ns if world is not None else inp.now_ns
        status = StrategyStatus(stamp_ns=stamp, valid=why is None, robot=self.cfg.robot, state=decision.state,
                                potential=float(decision.potential), action=decision.action,
                                target_x=float(decision.target[0]), target_y=float(decision.target[1]),
                                dropped=list(decision.dropped))
        return Output(self.cmd.take(), status, changed, vision, publish)

    # ------------------------------------------------------------------ checks

    def _bad_input(self, inp: Inputs, now: float) -> str | None:
        w = inp.world
        if w is None:
            return "no world state yet"
        if not w.valid:
            return "the world state is not valid"
        age = inp.now_ns - w.stamp_ns
        if inp.world_recv_ns is not None:
            age = max(age, inp.now_ns - inp.world_recv_ns)
        if age * 1e-9 > self.cfg.stale_after_s:
            return f"the world state is {age * 1e-6:.0f} ms old (more than {self.cfg.stale_frames:g} frames)"
        if not S.visible(w, self.cfg.robot):
            return f"{self.cfg.robot} is not visible"
        return None

    def _sensor(self, status: RobotStatus | None, now: float, world: WorldState) -> bool | None:
        """The light sensor's reading, if fresh (hasBallInRange's override). A white line under
        the sensor reads much like a ball: "ball" while the camera sees the ball well away from
        the mouth is not believed."""
        if status is None or not status.valid or not status.ball_sensor_stamp_ns:
            return None
        read_at = status.ball_sensor_stamp_ns * 1e-9
        if now - read_at > self.cfg.sensor_max_age_s:
            return None
        if read_at < self.cmd.grabber_t + GRABBER_TRAVEL_S:
            return None  # read before the grabber last moved: it says nothing about now
        if status.ball_sensor and world.ball.visible:
            me = next(r for r in world.robots if r.robot_id == self.cfg.robot)
            mx, my = me.x + 0.14 * math.cos(me.heading), me.y + 0.14 * math.sin(me.heading)
            if math.hypot(world.ball.x - mx, world.ball.y - my) > SENSOR_SEES_M:
                return False
        return bool(status.ball_sensor)

    def _from_referee(self, ref: Referee) -> None:
        """The sides and the pitch the referee publishes (Referee.yellow_attacks, .pitch)."""
        if self.cfg.defend == "auto":
            attacks = ref.yellow_attacks if self.cfg.team == "yellow" else ref.blue_attacks
            self.side = defended_side(attacks)
        p = ref.pitch
        if p.length_m > 0 and p.width_m > 0 and (p.length_m / 2, p.width_m / 2) != (self.geometry.half_length,
                                                                                self.geometry.half_width):
            self.geometry = Geometry.from_message(p, self.geometry)

    def _learn_side(self, world: WorldState) -> None:
        """No referee: the end our team stands in when it first shows up (before a kick-off)."""
        xs = [r.x for r in world.robots if r.team == self.cfg.team and r.visible and not r.ghost]
        if xs and abs(sum(xs) / len(xs)) > 0.1:
            self.side = -1.0 if sum(xs) < 0 else 1.0
            self._side_seen = True

    # ------------------------------------------------------------------ the referee

    def _referee(self, inp: Inputs, phase: str, now: float) -> Decision:
        stamp = inp.world.stamp_ns
        if phase != "kickoff":
            self.cmd.stop(stamp, now)
            return Decision("WAITING", f"stopped: the referee says {phase}")
        x, y, h = kickoff_pose(self.cfg, self.geometry, self.side, inp.referee.kickoff_team)
        me = S.bodies(inp.world)[self.cfg.robot]
        d = math.hypot(x - me.x, y - me.y)
        turn = ctx_turn(wrap(h - me.heading), self.cfg)
        if d < 0.05 and abs(wrap(h - me.heading)) < 0.1:
            if self.cmd.grabber != "open":  # ready for the ball: the grabber takes half a second
                self.cmd.velocity(stamp, now, 0.0, 0.0, 0.0, grabber="open")
            else:
                self.cmd.stop(stamp, now)
        else:
            self.cmd.velocity(stamp, now, bearing(me.xy, (x, y)) - me.heading, min(self.cfg.max_speed_mps, 2.0 * d), turn,
                              grabber="open")
        return Decision("KICKOFF", "take the kick-off place, grabber open", 0.0, (x, y))


def _context(core: Strategy, scene: S.Scene, inp: Inputs, now: float, enemy_has: bool = False) -> Context:
    st = inp.robot_status
    return Context(scene, now, inp.world.stamp_ns, st, st.stamp_ns * 1e-9 if st is not None else None, core.cmd,
                   enemy_has)


def holding(core: Strategy, scene: S.Scene) -> bool:
    """The ball is ours to kick: the grabber closed on it (the light sensor, or it sits in the mouth)."""
    return core.cmd.grabber == "close" and (bool(scene.sensor) or in_mouth(scene.me, scene.ball.xy))


@dataclass
class VenusBrain:
    """Table 2 over the fields of 3.4.2, with the behaviours of behaviours.py."""

    core: Strategy
    memory: P.PlanMemory = field(default_factory=P.PlanMemory)
    behaviour: Behaviour | None = None
    state: str = ""
    plan_key: str = ""  # the plan the memory and the timers belong to (the state, or CARRY)
    unsatisfied_since: float | None = None
    retry_at: float = 0.0
    has_since: float | None = None
    progress_xy: tuple[float, float] | None = None  # where the robot was when it last made headway, and when
    progress_t: float = 0.0

    def __post_init__(self) -> None:
        self.planner = PLANNERS[self.core.cfg.planner]()

    def reset(self) -> None:
        self.behaviour = None
        self.has_since = None
        self.planner = PLANNERS[self.core.cfg.planner]()

    def decide(self, scene: S.Scene, inp: Inputs, now: float) -> tuple[Decision, bool]:
        cfg = self.core.cfg
        mate_fetching = inp.mate_status is not None and inp.mate_status.state == "FREE_BALL_YOURS" \
            and inp.mate_status.valid and (inp.now_ns - inp.mate_status.stamp_ns) * 1e-9 < 0.5
        has = pr.venus_has_ball(scene.me.xy, scene.ball.xy, scene.sensor, cfg.ball_range_m)
        self.has_since = (self.has_since if self.has_since is not None else now) if has else None
        facts = S.facts(scene, cfg, mate_fetching, now - self.has_since if self.has_since is not None else 0.0)
        row = pick(facts)
        # rows 8-11 holding the ball are one plan (the carry out of the goal's shadows, every
        # enemy's shadow in it): the goal-side set flickering between them (self-play: every few
        # frames by the end wall) must not reset its local-minimum timers
        plan_key = "CARRY" if facts.venus_has_ball and row.state in P.POSITION_STATES else row.state
        if row.state != self.state:
            self.state = row.state
        if plan_key != self.plan_key:
            self.plan_key, self.memory.dropped, self.unsatisfied_since = plan_key, 0, None
            self.progress_xy = None
        ctx = _context(self.core, scene, inp, now, any(facts.enemy_has_ball))
        plan = P.plan_for(row.state, scene, facts, cfg, self.memory)
        if self.behaviour is None:
            self.behaviour = self._start(ctx, plan, facts, now)
        if self.behaviour is not None:
            b = self.behaviour
            running = b.step(ctx)
            if not running:
                self.behaviour = None
                if b.name in ("grab", "drive_grab") and not b.ok:
                    self.retry_at = now + GRAB_RETRY_S
            u = plan.at(scene.me.xy)[0]
            return Decision(row.state, b.action, u, b.target, tuple(plan.dropped)), True
        if holding(self.core, scene) and plan.grabber == "open":
            plan.grabber = "none"  # never let go of the ball but to kick it
        hold = plan.satisfied is not None and self._satisfied(plan, scene, now)
        if plan.satisfied is None:
            self._progress(plan, scene, now)
        u = self.planner.drive(ctx, plan, hold)
        what = plan.action + (" (satisfied)" if hold else "")
        if plan.dropped:
            what += f" (dropped {', '.join(plan.dropped)})"
        return Decision(row.state, what, u, plan.target, tuple(plan.dropped)), False

    def _satisfied(self, plan: P.Plan, scene: S.Scene, now: float) -> bool:
        """Whether the potential is satisfactory; the local-minimum timer drops a field when it
        has not been for `local_minimum_s`."""
        u = plan.at(scene.me.xy)[0]
        if u <= plan.satisfied:
            self.unsatisfied_since = None
            return True
        if self.unsatisfied_since is None:
            self.unsatisfied_since = now
        elif now - self.unsatisfied_since >= self.core.cfg.local_minimum_s and plan.droppable \
                and self.memory.dropped < len(plan.droppable):
            self.memory.dropped += 1
            self.unsatisfied_since = now
        return False

    def _progress(self, plan: P.Plan, scene: S.Scene, now: float) -> None:
        """The local-minimum timer of a plan with no satisfactory potential (carrying the ball out
        of the goal's shadows): one that has not moved the robot PROGRESS_M in `local_minimum_s`
        sits in a local minimum (self-play: a goal shadow pinned the holder against the end wall,
        driving into it, for the 20 s until its kick timer fired), so its least important field
        is dropped, as `_satisfied` drops one of an unsatisfied plan."""
        xy = scene.me.xy
        if self.progress_xy is None or math.dist(xy, self.progress_xy) > PROGRESS_M:
            self.progress_xy, self.progress_t = xy, now
        elif now - self.progress_t >= self.core.cfg.local_minimum_s and plan.droppable \
                and self.memory.dropped < len(plan.droppable):
            self.memory.dropped += 1
            self.progress_xy, self.progress_t = xy, now

    def _start(self, ctx: Context, plan: P.Plan, facts: S.Facts, now: float) -> Behaviour | None:
        """A behaviour the plan calls for now, if any."""
        scene, cfg = ctx.scene, self.core.cfg
        held = holding(self.core, scene)
        if plan.kind in ("kick", "push") or (facts.venus_has_ball and not held):
            if held and plan.kind == "push":
                return PushShot(ctx, plan.kick_target)
            if held:
                return Kick(ctx, plan.kick_target, "shot" if plan.state == "ATTACK_GOAL" else "pass")
            if facts.venus_has_ball and now >= self.retry_at:
                return DriveGrab(ctx)  # in range but not yet held: take it
            return None
        if plan.state != "FREE_BALL_YOURS" or now < self.retry_at:
            return None
        dist = math.hypot(scene.ball.x - scene.me.x, scene.ball.y - scene.me.y)
        pressed = any(math.hypot(e[0] - scene.ball.x, e[1] - scene.ball.y) < 0.8 for e in scene.enemy_points)
        if scene.ball.speed > 0.25 or cfg.grab == "drive" or (cfg.grab == "auto" and pressed):
            return DriveGrab(ctx) if dist < 0.45 else None
        u = plan.at(scene.me.xy)[0]
        if u <= plan.satisfied and dist < 0.6:
            return Grab(ctx)
        return None


@dataclass
class ChaserBrain:
    """The opponent: drive at the ball, grab it, carry it into range, turn to the goal, kick."""

    core: Strategy
    behaviour: Behaviour | None = None
    retry_at: float = 0.0

    def reset(self) -> None:
        self.behaviour = None

    def decide(self, scene: S.Scene, inp: Inputs, now: float) -> tuple[Decision, bool]:
        cfg, cmd = self.core.cfg, self.core.cmd
        me, ball, goal = scene.me, scene.ball, scene.their_goal
        ctx = _context(self.core, scene, inp, now)
        if self.behaviour is None:
            dist = math.hypot(ball.x - me.x, ball.y - me.y)
            if holding(self.core, scene):
                if math.hypot(goal[0] - me.x, goal[1] - me.y) <= cfg.kick_range_m:
                    self.behaviour = Kick(ctx, goal, "shot")
                else:
                    spot = (goal[0] + scene.side * 1.0, 0.0)
                    face = bearing(me.xy, goal)
                    cmd.velocity(ctx.stamp_ns, now, bearing(me.xy, spot) - me.heading, cfg.max_speed_mps * 0.7,
                                 ctx_turn(wrap(face - me.heading), cfg))
                    return Decision("CARRY", "carry the ball towards the goal", 0.0, spot), False
            elif dist < 0.4 and now >= self.retry_at:
                self.behaviour = DriveGrab(ctx, speed=cfg.max_speed_mps)
            else:
                err = wrap(bearing(me.xy, ball.xy) - me.heading)
                speed = cfg.max_speed_mps * max(0.0, math.cos(err))
                cmd.velocity(ctx.stamp_ns, now, bearing(me.xy, ball.xy) - me.heading, speed, ctx_turn(err, cfg),
                             grabber="open" if dist < P.GRAB_OPEN_M else "none")
                return Decision("CHASE", "drive at the ball", 0.0, ball.xy), False
        b = self.behaviour
        if not b.step(ctx):
            self.behaviour = None
            if not b.ok:
                self.retry_at = now + GRAB_RETRY_S
        return Decision(b.name.upper(), b.action, 0.0, b.target), True

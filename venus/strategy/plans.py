"""Each state's action as a plan: the fields to descend (3.4.2), its satisfactory potential,
what to face and what the grabber does.

A plan's `terms` are venus.fields functions bound to this scene; `evaluate` sums them at
points (the robot's position for a decision: one point, closed form). `droppable` lists the
terms the local-minimum timer may remove, least important first (the furthest robot blocking
the goal first).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial
from typing import Callable

import numpy as np

from venus import fields as F
from venus.strategy.config import StrategyConfig
from venus.strategy.kick import spin_for
from venus.strategy.scene import Body, Facts, Point, Scene

BALL_FRICTION = 0.35  # rolling deceleration of the ball on carpet [m/s^2] (for prediction)
GRAB_OPEN_M = 0.6  # open the grabber this close to the ball


@dataclass
class Term:
    name: str
    fn: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass
class Plan:
    state: str
    action: str
    terms: list[Term] = field(default_factory=list)
    satisfied: float | None = None  # the satisfactory potential: done when U <= it
    face: Point | None = None  # turn towards this point
    grabber: str = "none"  # open | close | none (leave it)
    target: Point = (0.0, 0.0)  # for the status
    kind: str = "field"  # field | kick | hold
    kick_target: Point | None = None
    approach: Point | None = None  # slow down near this point (the ball)
    droppable: list[str] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    _at: dict = field(default_factory=dict, repr=False)

    def at(self, point: Point) -> tuple[float, np.ndarray]:
        """The potential and force at one point (the robot's), computed once per plan."""
        if point not in self._at:
            u, f = evaluate(self.terms, point)
            self._at[point] = (float(u), f)
        return self._at[point]


def evaluate(terms: list[Term], p: object) -> tuple[np.ndarray, np.ndarray]:
    """The summed potential and force of `terms` at points p (..., 2)."""
    p = F.points(p)
    u = np.zeros(p.shape[:-1])
    f = np.zeros(p.shape)
    for t in terms:
        du, df = t.fn(p)
        u = u + du
        f = f + df
    return u, f


# --------------------------------------------------------------------------- the terms


def base_terms(scene: Scene, cfg: StrategyConfig, robots: list[Body] | None = None) -> list[Term]:
    """Walls, the defence boxes the configuration names, and every other robot."""
    g, fp = scene.geometry, cfg.fields
    terms = [Term("walls", partial(F.walls, half_length=g.half_length, half_width=g.half_width,
                                   amp=fp.wall_amp, soft=fp.wall_soft))]
    boxes = {"none": (), "ours": (scene.side,), "theirs": (-scene.side,), "both": (-1.0, 1.0)}[cfg.boxes]
    for side in boxes:
        terms.append(Term("box", partial(F.penalty_box, front_x=g.box_front(side), half_width=g.box_half_width,
                                         side=side, amp=fp.box_amp, soft=fp.box_soft)))
    others = scene.others if robots is None else robots
    if others:
        centres = np.array([b.xy for b in others])
        terms.append(Term("robots", partial(F.radial, centres=centres, amp=fp.robot_amp, soft=fp.robot_soft,
                                            radius=fp.robot_radius)))
    return terms


def ball_term(point: Point, cfg: StrategyConfig) -> Term:
    fp = cfg.fields
    return Term("ball", partial(F.radial, centres=point, amp=fp.ball_amp, soft=fp.ball_soft))


def block_term(name: str, a: Point, b: Point, amp: float, cfg: StrategyConfig) -> Term:
    return Term(name, partial(F.axial, a=a, b=b, amp=amp, soft=cfg.fields.block_soft))


def shadow_term(name: str, source: Point, blocker: Point, scene: Scene, cfg: StrategyConfig) -> Term:
    fp = cfg.fields
    return Term(name, partial(F.shadow, sources=source, blockers=blocker, length=fp.shadow_lengths * scene.geometry.length,
                              amp=fp.shadow_amp, soft=fp.shadow_soft))


def anchor_term(point: Point, cfg: StrategyConfig) -> Term:
    fp = cfg.fields
    return Term("anchor", partial(F.radial, centres=point, amp=fp.anchor_amp, soft=fp.anchor_soft))


# --------------------------------------------------------------------------- prediction


def ball_at(scene: Scene, t: float) -> Point:
    """Where the ball will be in t seconds, rolling with friction (walls ignored), kept on the
    pitch."""
    b = scene.ball
    v = b.speed
    if v < 1e-3:
        return b.xy
    t_stop = v / BALL_FRICTION
    tt = min(t, t_stop)
    s = v * tt - 0.5 * BALL_FRICTION * tt * tt
    return scene.geometry.clamp(b.x + b.vx / v * s, b.y + b.vy / v * s, 0.03)


def intercept(scene: Scene, body: Body, speed: float) -> Point:
    """The point where `body`, at `speed`, can meet the moving ball (three fixed-point steps)."""
    p = scene.ball.xy
    if scene.ball.speed < 0.1:
        return p
    for _ in range(3):
        t = math.hypot(p[0] - body.x, p[1] - body.y) / speed
        p = ball_at(scene, t)
    return p


# --------------------------------------------------------------------------- one plan per state


def plan_for(state: str, scene: Scene, facts: Facts, cfg: StrategyConfig, memory: "PlanMemory") -> Plan:
    build = PLANS[state]
    plan = build(scene, facts, cfg, memory)
    if memory.dropped and plan.droppable:
        plan.dropped = plan.droppable[:memory.dropped]
        plan.terms = [t for t in plan.terms if t.name not in plan.dropped]
    return plan


@dataclass
class PlanMemory:
    """What plans keep between world updates: how many fields the local-minimum timer has
    dropped, and which side of the pitch a receiver waits on."""

    dropped: int = 0
    receive_side: float = 1.0


PUSH_RANGE_M = 0.75  # from their goal line: close enough to push the ball in rather than spin-kick it


def push_spot(scene: Scene) -> Point:
    """Where a push shot starts: in front of the goal's middle, PUSH_RANGE_M out."""
    return (scene.their_goal[0] + scene.side * (PUSH_RANGE_M - 0.15), max(-0.12, min(0.12, scene.me.y)))


def can_push(scene: Scene) -> bool:
    """Near enough their goal, in front of its mouth, and facing it: drive the ball in."""
    me, goal, g = scene.me, scene.their_goal, scene.geometry
    ahead = abs(goal[0] - me.x)
    facing = abs(math.atan2(math.sin(math.atan2(goal[1] - me.y, goal[0] - me.x) - me.heading),
                            math.cos(math.atan2(goal[1] - me.y, goal[0] - me.x) - me.heading)))
    return ahead <= PUSH_RANGE_M and abs(me.y) < g.goal_half - 0.08 and facing < math.radians(20)


def attack(scene: Scene, facts: Facts, cfg: StrategyConfig, memory: PlanMemory) -> Plan:
    goal = facts.goal_aim
    if can_push(scene):
        return Plan("ATTACK_GOAL", "shoot: push the ball in", base_terms(scene, cfg), kind="push",
                    kick_target=scene.their_goal, target=scene.their_goal, face=scene.their_goal)
    return Plan("ATTACK_GOAL", "shoot: spin kick at the goal", base_terms(scene, cfg), kind="kick",
                kick_target=goal, target=goal, face=goal)


def attack_pass(scene: Scene, facts: Facts, cfg: StrategyConfig, memory: PlanMemory) -> Plan:
    mate = scene.mate
    lead = (mate.x + 0.3 * mate.vx, mate.y + 0.3 * mate.vy)
    return Plan("ATTACK_PASS", "pass: spin kick to the team mate", base_terms(scene, cfg), kind="kick",
                kick_target=lead, target=lead, face=lead)


def _block(state: str, a: Point, b: Point, amp: float, threshold: float, what: str, scene: Scene,
           cfg: StrategyConfig) -> Plan:
    terms = base_terms(scene, cfg) + [block_term("block", a, b, amp, cfg)]
    return Plan(state, what, terms, satisfied=threshold, face=scene.ball.xy, grabber="open",
                target=((a[0] + b[0]) / 2, (a[1] + b[1]) / 2))


def take_goal(k: int) -> Callable:
    def build(scene: Scene, facts: Facts, cfg: StrategyConfig, memory: PlanMemory) -> Plan:
        enemy = scene.enemies[k]
        return _block(f"ENEMY{k + 1}_BALL_TAKE_GOAL", scene.own_goal, enemy.xy, cfg.fields.goal_block_amp,
                      cfg.goal_block_potential, f"block the goal from enemy {k + 1}", scene, cfg)
    return build


def take_pass(scene: Scene, facts: Facts, cfg: StrategyConfig, memory: PlanMemory) -> Plan:
    k = 0 if facts.enemy_has_ball[0] else 1
    holder, other = scene.enemies[k], scene.enemies[1 - k]
    if other is None:  # no one to pass to: the goal is what needs blocking
        return _block("ENEMY_BALL_TAKE_PASS", scene.own_goal, holder.xy, cfg.fields.goal_block_amp,
                      cfg.goal_block_potential, f"block the goal from enemy {k + 1} (no pass to block)", scene, cfg)
    return _block("ENEMY_BALL_TAKE_PASS", holder.xy, other.xy, cfg.fields.pass_block_amp, cfg.pass_block_potential,
                  f"block the pass from enemy {k + 1} to enemy {2 - k}", scene, cfg)


def free_ball(scene: Scene, facts: Facts, cfg: StrategyConfig, memory: PlanMemory) -> Plan:
    point = intercept(scene, scene.me, cfg.max_speed_mps)
    near = math.hypot(point[0] - scene.me.x, point[1] - scene.me.y) < GRAB_OPEN_M
    moving = scene.ball.speed > 0.15
    what = "attracted to the moving ball" if moving else "fetch the ball"
    return Plan("FREE_BALL_YOURS", what, base_terms(scene, cfg) + [ball_term(point, cfg)],
                satisfied=cfg.grab_potential, face=scene.ball.xy, grabber="open" if near else "none",
                target=point, approach=point)


def receive(scene: Scene, facts: Facts, cfg: StrategyConfig, memory: PlanMemory) -> Plan:
    mate = scene.mate
    return Plan("RECEIVE_PASS", "wait for the pass, grabber open", base_terms(scene, cfg), kind="hold",
                face=mate.xy, grabber="open", target=scene.me.xy)


def receive_spot(scene: Scene, memory: PlanMemory) -> Point:
    """Where a receiver waits: in the attacking half, on the other side from the ball."""
    g, b = scene.geometry, scene.ball
    if abs(b.y) > 0.15:
        memory.receive_side = -1.0 if b.y > 0 else 1.0
    return (-scene.side * 0.4 * g.half_length, memory.receive_side * 0.45 * g.half_width)


def shield_heading(scene: Scene) -> float:
    """The heading that keeps the ball away from the nearest enemies (which then push on our
    back), leaning towards their goal, never with the ball towards our own goal line, nor into
    a wall (a held ball against a wall stops its holder: self-play pinned a holder facing the
    wall in its own corner, the enemies waiting, until its kick timer fired)."""
    me, g = scene.me, scene.geometry
    near = [e for e in scene.enemies if e is not None and math.dist(me.xy, e.xy) < 0.8]
    away = [math.atan2(me.y - e.y, me.x - e.x) for e in near]
    forward = math.atan2(scene.their_goal[1] - me.y, scene.their_goal[0] - me.x)
    best, score = forward, -1e9
    for k in range(16):
        h = -math.pi + k * math.pi / 8
        s = 0.6 * math.cos(h - forward) + sum(math.cos(h - a) for a in away)
        mouth_x = me.x + 0.25 * math.cos(h)
        mouth_y = me.y + 0.25 * math.sin(h)
        if abs(mouth_x - scene.own_goal[0]) < 0.35 and abs(mouth_y) < 0.5:
            s -= 3.0  # the ball over our own goal line: never
        if abs(mouth_x) > g.half_length - 0.05 or abs(mouth_y) > g.half_width - 0.05:
            s -= 3.0  # the ball into a wall, which holds us where we are
        if s > score:
            best, score = h, s
    return best


def threatened(scene: Scene) -> bool:
    """The ball is in our half, or rolling towards our end: no time to wait for a pass."""
    b = scene.ball
    return b.x * scene.side > 0.0 or b.vx * scene.side > 0.3


def position(state: str) -> Callable:
    """Rows 8-11, optimising position: the shadows enemies cast on a pass (those in the channel
    between the team mates) and on the goal (the goal-side ones). Holding the ball with no safe
    kick, Venus carries it out of the goal's shadows instead, towards a shooting spot. With the
    free ball in our half, Venus guards the goal against the ball (the goal block's field)
    rather than wait upfield for a pass."""
    def build(scene: Scene, facts: Facts, cfg: StrategyConfig, memory: PlanMemory) -> Plan:
        me, goal = scene.me, scene.their_goal
        enemies = [(k, e) for k, e in enumerate(scene.enemies) if e is not None]
        by_distance = sorted(enemies, key=lambda ke: -math.hypot(ke[1].x - me.x, ke[1].y - me.y))
        if facts.venus_has_ball:
            terms = base_terms(scene, cfg) + [shadow_term(f"goal_shadow{k + 1}", goal, e.xy, scene, cfg)
                                              for k, e in enemies]
            spot = (goal[0] + scene.side * 0.7, max(-0.3, min(0.3, me.y)))
            terms.append(anchor_term(spot, cfg))
            # holonomic: travel towards the goal already turned the way the spin kick starts, the
            # ball (and the enemies chasing it) on the far side from the goal
            _, h0 = spin_for(scene, goal, cfg)
            what = "carry the ball out of the goal's shadows, turned for the kick"
            if abs(me.x - scene.own_goal[0]) < 0.9:
                h0, what = shield_heading(scene), "shield the ball: enemies on our back push us on"
            face = (me.x + math.cos(h0), me.y + math.sin(h0))
            return Plan(state, what, terms, face=face, grabber="close", target=spot,
                        droppable=[f"goal_shadow{k + 1}" for k, _ in by_distance])
        if threatened(scene):
            terms = base_terms(scene, cfg) + [block_term("block", scene.own_goal, scene.ball.xy, cfg.fields.goal_block_amp, cfg)]
            return Plan(state, "guard the goal: the free ball is in our half", terms, satisfied=cfg.goal_block_potential,
                        face=scene.ball.xy, grabber="open", target=scene.ball.xy)
        passer = scene.mate.xy if scene.mate is not None else scene.ball.xy
        terms = base_terms(scene, cfg)
        for k, e in enemies:
            if facts.goalside[k]:
                terms.append(shadow_term(f"goal_shadow{k + 1}", goal, e.xy, scene, cfg))
            else:
                terms.append(shadow_term(f"pass_shadow{k + 1}", passer, e.xy, scene, cfg))
        spot = receive_spot(scene, memory)
        terms.append(anchor_term(spot, cfg))
        droppable = [f"goal_shadow{k + 1}" for k, _ in by_distance if facts.goalside[k]] + \
                    [f"pass_shadow{k + 1}" for k, _ in by_distance if not facts.goalside[k]]
        return Plan(state, "find the best place to receive a pass", terms, satisfied=cfg.receive_potential,
                    face=passer, grabber="none", target=spot, droppable=droppable)
    return build


POSITION_STATES = ("FREE_BALL_NONE_GOALSIDE", "FREE_BALL_1_GOALSIDE", "FREE_BALL_2_GOALSIDE",
                   "FREE_BALL_BOTH_GOALSIDE")  # rows 8-11: one `position` plan

PLANS: dict[str, Callable[[Scene, Facts, StrategyConfig, PlanMemory], Plan]] = {
    "ATTACK_GOAL": attack,
    "ATTACK_PASS": attack_pass,
    "ENEMY1_BALL_TAKE_GOAL": take_goal(0),
    "ENEMY2_BALL_TAKE_GOAL": take_goal(1),
    "ENEMY_BALL_TAKE_PASS": take_pass,
    "FREE_BALL_YOURS": free_ball,
    "RECEIVE_PASS": receive,
    **{state: position(state) for state in POSITION_STATES},
}

"""Seeded random scenes: four robots and a ball placed apart on the pitch, as GroundTruth; and
seeded sequences of play (`play_sequence`: robots parked, roaming, chasing the ball, following
a moving point), through the simulator's physics.

For tests and benchmarks that render frames or check physics over many layouts. Positions in
pitch metres, headings in radians; the same seed gives the same scene.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from schemas.messages import Ball, GroundTruth, Robot

PLATES = (("yellow", "green"), ("yellow", "pink"), ("blue", "green"), ("blue", "pink"))


def random_truth(rng: np.random.Generator, n: int = 4, half: tuple[float, float] = (1.2, 0.9),
                 robot_gap_m: float = 0.32, ball_gap_m: float = 0.2) -> GroundTruth:
    """n robots (plates in PLATES order) at least robot_gap_m apart within +-half, and the ball
    at least ball_gap_m from every robot centre."""
    robots: list[Robot] = []
    while len(robots) < n:
        x, y = rng.uniform(-half[0], half[0]), rng.uniform(-half[1], half[1])
        if all(math.hypot(x - r.x, y - r.y) > robot_gap_m for r in robots):
            team, marker = PLATES[len(robots)]
            robots.append(Robot(team=team, marker=marker, x=x, y=y, heading=rng.uniform(-math.pi, math.pi)))
    while True:
        bx, by = rng.uniform(-half[0], half[0]), rng.uniform(-half[1], half[1])
        if all(math.hypot(bx - r.x, by - r.y) > ball_gap_m for r in robots):
            return GroundTruth(ball=Ball(x=bx, y=by), robots=robots)


# --------------------------------------------------------------------------- sequences

@dataclass(frozen=True)
class Role:
    """What one robot does over a sequence (`play_sequence`).

    kind: "park" (stands still at `at`, heading `heading`), "roam" (fast, to random waypoints,
    turning and spinning at random), "chase" (drives at the ball and through it) or "follow"
    (keeps to `path(t)`, a point that moves: a hot spot of the camera, say). `speed` is the drive
    power (0..100), `spin` the largest turn power; "park" robots may wake and move off to a new
    place for `move_s` every `wake_s` (0: never)."""

    kind: str
    at: tuple[float, float] | None = None
    heading: float = 0.0
    speed: float = 80.0
    spin: float = 60.0
    path: Callable[[float], tuple[float, float]] | None = None
    wake_s: float = 0.0
    move_s: float = 1.5


def play_sequence(seed: int, seconds: float, roles: dict[str, Role], fps: float = 30.0,
                  ball: tuple[float, float, float, float] | None = None, pitch=None,
                  keep_clear_of_ball: bool = False) -> list[GroundTruth]:
    """A seeded stretch of play: the simulator's physics (robots, ball, walls; no referee), each
    robot driven by its Role, the truth taken every 1/fps seconds (`sim_time_s` from 0, the
    ball's `visible` from the camera of `pitch`, pitch 0's by default). `ball`: (x, y, vx, vy)
    at the start (default: a random place, at rest). With `keep_clear_of_ball`, roaming robots
    steer round the ball as round other robots (so a ball at rest stays at rest)."""
    from services.sim.engine import Simulation, SimConfig
    from services.sim.field import Field
    from services.sim.motors import MotorParams
    from venus.pitch import default_pitch

    pitch = pitch if pitch is not None else default_pitch()
    rng = np.random.default_rng(seed)
    f = Field.from_pitch(pitch)
    sim = Simulation(SimConfig(field=f, motors=MotorParams(), seed=seed), pitch=pitch)
    hl, hw = f.half_length - 0.2, f.half_width - 0.2
    state: dict[str, dict] = {}
    placed: list[tuple[float, float]] = []
    ball_at = [(ball[0], ball[1])] if ball is not None else []
    for rid in sim.robot_ids:
        role = roles.get(rid, Role("roam"))
        if role.at is not None:
            x, y = role.at
        elif role.path is not None:
            x, y = role.path(0.0)
        else:
            while True:
                x, y = rng.uniform(-hl, hl), rng.uniform(-hw, hw)
                if all(math.hypot(x - a, y - b) > 0.45 for a, b in placed + [r.at for r in roles.values() if r.at]) \
                        and all(math.hypot(x - a, y - b) > 0.3 for a, b in ball_at):
                    break
        placed.append((x, y))
        sim.place_robot(rid, x, y, role.heading if role.at is not None else rng.uniform(-math.pi, math.pi))
        state[rid] = {"target": (x, y), "until": 0.0, "turn": 0.0, "turn_until": 0.0, "awake_until": -1.0,
                      "next_wake": role.wake_s if role.wake_s else math.inf}
    if ball is None:
        while True:
            bx, by = rng.uniform(-hl, hl), rng.uniform(-hw, hw)
            if all(math.hypot(bx - a, by - b) > 0.3 for a, b in placed):
                break
        ball = (bx, by, 0.0, 0.0)
    sim.place_ball(*ball)

    def waypoint() -> tuple[float, float]:
        return float(rng.uniform(-hl, hl)), float(rng.uniform(-hw, hw))

    def controller(sim) -> None:
        t = sim.time_s
        b = sim.world.ball
        for rid in sim.robot_ids:
            role, st, r = roles.get(rid, Role("roam")), state[rid], sim.robot(rid)
            if role.kind == "park":
                if t >= st["next_wake"]:
                    st["awake_until"], st["next_wake"] = t + role.move_s, t + role.wake_s
                    st["target"] = waypoint()
                if t >= st["awake_until"]:
                    sim.drive(rid, 0.0, 0.0, 0.0)
                    continue
                tx, ty = st["target"]
            elif role.kind == "chase":
                tx, ty = b.x, b.y
            elif role.kind == "follow":
                tx, ty = role.path(t)
            else:  # roam
                if t >= st["until"] or math.hypot(st["target"][0] - r.x, st["target"][1] - r.y) < 0.1:
                    st["target"], st["until"] = waypoint(), t + rng.uniform(2.0, 5.0)
                tx, ty = st["target"]
            if t >= st["turn_until"]:
                st["turn"] = float(rng.uniform(-role.spin, role.spin)) if rng.random() < 0.6 else 0.0
                st["turn_until"] = t + rng.uniform(0.5, 2.0)
            ux, uy = tx - r.x, ty - r.y
            dist = math.hypot(ux, uy)
            ux, uy = (ux / dist, uy / dist) if dist > 1e-6 else (0.0, 0.0)
            # steer round the other robots (and the ball, if asked), harder the nearer they are
            obstacles = [(o.x, o.y, 0.5) for o in sim.world.robots if o.robot_id != rid and not o.lifted]
            if keep_clear_of_ball and role.kind != "chase":
                obstacles.append((b.x, b.y, 0.3))
            for ox, oy, reach in obstacles:
                dx, dy = r.x - ox, r.y - oy
                d = math.hypot(dx, dy)
                if 1e-6 < d < reach:
                    push = 2.0 * (reach - d) / reach
                    ux, uy = ux + push * dx / d, uy + push * dy / d
            n = math.hypot(ux, uy)
            if n < 1e-6 or (role.kind == "follow" and dist < 0.03):
                sim.drive(rid, 0.0, 0.0, st["turn"] if role.kind != "follow" else 0.0)
                continue
            power = role.speed * min(1.0, 0.3 + dist / 0.3) if role.kind != "chase" else role.speed
            direction = math.atan2(uy, ux) - r.heading
            sim.drive(rid, direction, power, st["turn"] if role.kind != "follow" else 0.0)

    out: list[GroundTruth] = []
    n = int(round(seconds * fps))
    step = 1.0 / fps
    for i in range(n):
        sim.run(step if i else 0.0, controller, control_hz=60.0)
        truth = sim.truth()
        truth.sim_time_s = i * step
        truth.stamp_ns = int(round(i * step * 1e9))
        out.append(truth)
    return out


def parked_scene(seed: int, seconds: float, dim_at: tuple[float, float], fps: float = 30.0) -> list[GroundTruth]:
    """A robot parked in the dim corner `dim_at` (blue-green), one parked by the top wall with
    the ball at rest against its side (yellow-pink, its pink corners a few centimetres from the
    ball), and two fast robots roaming and spinning round them (their plates comb)."""
    hw = 1.035 - 0.26
    return play_sequence(seed, seconds, {
        "blue-green": Role("park", at=(0.9 * dim_at[0], 0.9 * dim_at[1]), heading=0.7),
        "yellow-pink": Role("park", at=(0.3, hw), heading=2.0),
        "yellow-green": Role("roam", speed=100, spin=90),
        "blue-pink": Role("roam", speed=100, spin=90)}, fps=fps, ball=(0.3, hw - 0.135, 0.0, 0.0),
        keep_clear_of_ball=True)


def washed_scene(seed: int, seconds: float, hot_path: Callable[[float], tuple[float, float]],
                 fps: float = 30.0) -> list[GroundTruth]:
    """A robot keeping to a moving point `hot_path(t)` (yellow-green: under a hot spot of the
    camera, its plate washed out), two chasing the ball and one roaming fast."""
    return play_sequence(seed, seconds, {
        "yellow-green": Role("follow", path=hot_path), "blue-pink": Role("chase"),
        "yellow-pink": Role("chase", speed=90), "blue-green": Role("roam", speed=100, spin=90)}, fps=fps)

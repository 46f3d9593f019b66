"""The headless simulator: physics, motors, sensors and referee behind one step API.

No Zenoh, no rendering, no wall clock: a strategy can be evaluated over many simulated minutes
inside a test or a benchmark.

    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors(), seed=3))
    sim.start_match()
    sim.drive("yellow-green", direction=0.0)        # the specification's matrix, full power
    events = sim.run(5.0)                           # five simulated seconds
    truth = sim.truth()                             # a schemas GroundTruth
    ref = sim.referee_message()                   # a schemas Referee, the pitch in metres

Motors are either driven here (`set_powers`, `drive`, `spin`, `grabber`) or, in the service,
by each robot's firmware through the board driver (boards.py), which calls the same setters
and takes `take_encoder_counts` / `light_reading` back.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field
from typing import Callable

import numpy as np

from schemas.messages import Ball as BallMsg, GroundTruth, Referee as RefereeMsg, Robot as RobotMsg, robot_id as make_id
from services.sim.field import Field
from services.sim.motors import GRABBER, Drive, MotorParams, spec_powers
from services.sim.physics import BALL_RADIUS, ROBOT_HALF, Ball, Robot, World
from services.sim.referee import Referee
from services.sim.render import hidden_from
from venus.pitch import BALL_CENTRE_HEIGHT_M, PLATE_HEIGHT_M, default_pitch

IDENTITIES = (("yellow", "green"), ("yellow", "pink"), ("blue", "green"), ("blue", "pink"))
ROBOT_IDS = tuple(make_id(t, m) for t, m in IDENTITIES)


@dataclass(frozen=True)
class LightParams:
    """Readings (0..255) of the light sensor looking down into the grabber's mouth."""

    carpet: float = 35.0
    ball: float = 200.0
    line: float = 130.0  # a white line: often below a ball threshold, sometimes above it
    noise: float = 6.0
    line_noise: float = 40.0


@dataclass
class SimConfig:
    field: Field = dc_field(default_factory=Field)
    motors: MotorParams = dc_field(default_factory=MotorParams)
    dt: float = 1.0 / 200.0  # physics step [s]; the encoder board was polled every 5 ms
    seed: int = 0
    match_s: float = 600.0
    left_team: str = "yellow"  # which team defends the left goal (x < 0)
    light: LightParams = dc_field(default_factory=LightParams)


class Simulation:
    """The whole simulated match, stepped by the caller."""

    def __init__(self, config: SimConfig | None = None, pitch=None) -> None:
        self.config = config or SimConfig()
        self.pitch = pitch  # a venus.pitch.Pitch: only to fill in truth pixels
        self.rng = np.random.default_rng(self.config.seed)
        robots = [Robot(make_id(t, m), t, m, Drive(self.config.motors.for_robot(make_id(t, m)), self.rng))
                  for t, m in IDENTITIES]
        self.world = World(field=self.config.field, robots=robots, ball=Ball())
        self.referee = Referee(match_s=self.config.match_s, left_team=self.config.left_team)
        self.robot_ids = ROBOT_IDS
        self.place_kickoff(self.referee.kickoff_team)

    # ------------------------------------------------------------------ time

    @property
    def time_s(self) -> float:
        return self.world.time_s

    def step(self, dt: float | None = None) -> str | None:
        """One physics step (dt defaults to the config's); returns the referee's event, if any."""
        dt = self.config.dt if dt is None else dt
        self.world.step(dt)
        b = self.world.ball
        event = self.referee.update(dt, self.world.ball_in_goal(), (b.x, b.y))
        if event == "kickoff":
            self.place_kickoff(self.referee.kickoff_team)
        elif event == "no_progress":
            self.place_ball(*self.neutral_spot())
        return event

    def run(self, seconds: float, controller: Callable[["Simulation"], None] | None = None,
            control_hz: float = 30.0) -> list[tuple[float, str]]:
        """Step for `seconds` of simulated time, calling `controller(sim)` at `control_hz`.

        Returns the referee's events as (sim time, event)."""
        events = []
        dt = self.config.dt
        steps = int(round(seconds / dt))
        every = max(1, int(round(1.0 / (control_hz * dt))))
        for i in range(steps):
            if controller is not None and i % every == 0:
                controller(self)
            ev = self.step(dt)
            if ev:
                events.append((self.time_s, ev))
        return events

    # ------------------------------------------------------------------ motors

    def robot(self, robot_id: str) -> Robot:
        return self.world.robot(robot_id)

    def set_powers(self, robot_id: str, powers) -> None:
        """Motor powers -100..100 for motors 0.. (as many as given)."""
        self.robot(robot_id).drive.set_powers(powers)

    def set_motor(self, robot_id: str, motor: int, power: float) -> None:
        self.robot(robot_id).drive.set_power(motor, power)

    def float_motor(self, robot_id: str, motor: int) -> None:
        self.robot(robot_id).drive.float_motor(motor)

    def stop_all(self, robot_id: str) -> None:
        self.robot(robot_id).drive.stop_all()

    def drive(self, robot_id: str, direction: float, power: float = 100.0, turn: float = 0.0) -> None:
        """Drive at `direction` [rad, anticlockwise from the robot's front] with the spec's matrix
        scaled to `power`, plus `turn` (-100..100, anticlockwise) on every wheel, rescaled so no
        motor exceeds 100."""
        p = [v + turn for v in spec_powers(direction, power)] if power else [turn] * 4
        peak = max(100.0, max(abs(v) for v in p))
        self.set_powers(robot_id, [v * 100.0 / peak for v in p])

    def spin(self, robot_id: str, power: float) -> None:
        self.set_powers(robot_id, [power] * 4)

    def grabber(self, robot_id: str, opening: bool, power: float = 100.0) -> None:
        """Run the grabber motor to open (or close) it; it stops itself at the end stops."""
        self.set_motor(robot_id, GRABBER, power if opening else -power)

    def take_encoder_counts(self, robot_id: str) -> list[int]:
        return self.robot(robot_id).drive.take_encoder_counts()

    def light_reading(self, robot_id: str) -> int:
        """The light sensor's reading now: the ball in the mouth, a white line, or carpet."""
        r, lp = self.robot(robot_id), self.config.light
        if r.lifted:
            v = self.rng.normal(lp.carpet / 2, lp.noise)
        elif self.world.ball_in_grabber(r):
            v = self.rng.normal(lp.ball, lp.noise)
        elif self.world.sensor_on_line(r):
            v = self.rng.normal(lp.line, lp.line_noise)
        else:
            v = self.rng.normal(lp.carpet, lp.noise)
        return int(max(0, min(255, round(v))))

    # ------------------------------------------------------------------ the operator's hands

    def lift(self, robot_id: str) -> None:
        """Take a robot off the pitch (it keeps its motors and firmware, and touches nothing)."""
        r = self.robot(robot_id)
        r.lifted = True
        r.vx = r.vy = r.omega = 0.0
        if self.world.ball.held_by == robot_id:
            self.world.ball.held_by = None
            self.world.ball.vx = self.world.ball.vy = 0.0

    def put_back(self, robot_id: str, x: float | None = None, y: float | None = None,
                 heading: float | None = None) -> None:
        """Put a lifted robot back where it was, or at the pose given."""
        r = self.robot(robot_id)
        r.lifted = False
        r.drive.stop_wheels()
        if x is not None:
            r.x = x
        if y is not None:
            r.y = y
        if heading is not None:
            r.heading = heading

    def place_robot(self, robot_id: str, x: float, y: float, heading: float = 0.0) -> None:
        r = self.robot(robot_id)
        r.x, r.y, r.heading = x, y, heading
        r.vx = r.vy = r.omega = 0.0
        r.drive.stop_wheels()

    def place_ball(self, x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> None:
        b = self.world.ball
        b.x, b.y, b.vx, b.vy, b.held_by = x, y, vx, vy, None

    def neutral_spots(self) -> list[tuple[float, float]]:
        """Where a referee puts the ball after a lack of progress: the centre and a spot in the
        middle of each quarter of the pitch."""
        f = self.world.field
        x, y = 0.5 * f.half_length, 0.5 * f.half_width
        return [(0.0, 0.0), (-x, -y), (-x, y), (x, -y), (x, y)]

    def neutral_spot(self) -> tuple[float, float]:
        """The neutral spot nearest the ball that no robot stands on (the centre if all are)."""
        b = self.world.ball
        clear = ROBOT_HALF * math.sqrt(2) + 0.05
        free = [p for p in self.neutral_spots()
                if all(r.lifted or math.hypot(r.x - p[0], r.y - p[1]) > clear for r in self.world.robots)]
        return min(free, key=lambda p: math.hypot(p[0] - b.x, p[1] - b.y)) if free else (0.0, 0.0)

    def kickoff_poses(self, kickoff_team: str) -> dict[str, tuple[float, float, float]]:
        """Kick-off places: each team in its own half, the kicking team's first robot at the
        centre circle facing the ball, everyone facing the other goal."""
        f = self.world.field
        poses = {}
        for team in ("yellow", "blue"):
            side = -1.0 if self.referee.defending(team) == "left" else 1.0
            heading = 0.0 if side < 0 else math.pi
            ids = [make_id(team, m) for m in ("green", "pink")]
            if team == kickoff_team:
                poses[ids[0]] = (side * (ROBOT_HALF + 0.12), 0.0, heading)
                poses[ids[1]] = (side * 0.55 * f.half_length, 0.45 * f.half_width, heading)
            else:
                poses[ids[0]] = (side * 0.45 * f.half_length, -0.35 * f.half_width, heading)
                poses[ids[1]] = (side * 0.75 * f.half_length, 0.3 * f.half_width, heading)
        return poses

    def place_kickoff(self, kickoff_team: str) -> None:
        for rid, (x, y, h) in self.kickoff_poses(kickoff_team).items():
            r = self.robot(rid)
            if not r.lifted:
                self.place_robot(rid, x, y, h)
        self.place_ball(0.0, 0.0)

    def start_match(self, kickoff_team: str = "yellow") -> None:
        self.referee.start(kickoff_team)
        self.place_kickoff(kickoff_team)

    def reset(self) -> None:
        """Everything back to before the match: robots on the pitch and stopped, score 0."""
        for r in self.world.robots:
            r.lifted = False
            r.drive.stop_all()
            r.drive.grabber = 0.0
        self.referee = Referee(match_s=self.config.match_s, left_team=self.config.left_team)
        self.place_kickoff(self.referee.kickoff_team)

    # ------------------------------------------------------------------ truth

    def ball_visible(self) -> bool:
        """Whether the overhead camera sees the ball: on the pitch (or in a goal), inside the
        frame, and not hidden behind a robot on the pitch (render.hidden_from). Without a pitch
        given, the camera is pitch 0's."""
        b, world = self.world.ball, self.world
        if not world.on_pitch(b.x, b.y):
            return False
        pitch = self.pitch if self.pitch is not None else default_pitch()
        if self.pitch is not None:
            (u, v), (w, h) = pitch.pitch_to_pixel([[b.x, b.y]], BALL_CENTRE_HEIGHT_M)[0], pitch.camera.size
            if not (0 <= u < w and 0 <= v < h):
                return False
        poses = [(r.x, r.y, r.heading) for r in world.robots if not r.lifted]
        return not hidden_from(pitch.camera.centre_m, b.x, b.y, BALL_CENTRE_HEIGHT_M, poses)

    def referee_message(self, stamp_ns: int = 0) -> RefereeMsg:
        """The referee's Referee message, with who attacks which goal and this pitch's geometry."""
        return self.referee.message(stamp_ns, self.world.field.message())

    def truth(self, stamp_ns: int = 0) -> GroundTruth:
        """The exact world: every pose (lifted robots `ghost`, not `visible`), the ball's exact
        position whether or not the camera sees it (`visible`: `ball_visible()`)."""
        b = self.world.ball
        robots = [RobotMsg(team=r.team, marker=r.marker, x=r.x, y=r.y, heading=r.heading, vx=r.vx, vy=r.vy,
                           omega=r.omega, visible=not r.lifted, ghost=r.lifted) for r in self.world.robots]
        ball = BallMsg(x=b.x, y=b.y, vx=b.vx, vy=b.vy, visible=self.ball_visible())
        if self.pitch is not None:
            px = self.pitch.pitch_to_pixel([[r.x, r.y] for r in robots], PLATE_HEIGHT_M)
            for r, (u, v) in zip(robots, px):
                r.px, r.py = float(u), float(v)
            ball.px, ball.py = (float(v) for v in self.pitch.pitch_to_pixel([[b.x, b.y]], BALL_CENTRE_HEIGHT_M)[0])
        grabbing = [b.held_by] if b.held_by else []
        return GroundTruth(stamp_ns=stamp_ns, sim_time_s=self.world.time_s, ball=ball, robots=robots,
                           grabbing=grabbing)


__all__ = ["Simulation", "SimConfig", "LightParams", "MotorParams", "ROBOT_IDS", "IDENTITIES", "BALL_RADIUS"]

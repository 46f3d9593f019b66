"""Headless matches: the simulator's physics, the gateway's own core per robot, any players.

Used by tests/strategy and bench/strategy.py. No Zenoh, no wall clock: everything runs on the
simulation's clock, as fast as the host allows.

Each robot's MotionCommands go through the real `services.arduino_gateway.core.Gateway` (its
arbiter, leases and deadman, its calibration and `primitives`, i.e. venus/holonomic.py's
mixing), which submits protocol requests to a `DirectLink`; the link hands them, one line at a
time, to a `Firmware`: a stand-in for the board that does with V, R, M, S, I, Y, A and W what
firmware/src does (motor modes, R's encoder goal on the sum of the four drive wheels and its
stop-all, M's timed float, the V watchdog, the light sensor's threshold), on the simulated
motors, encoders and light sensor. It is a stand-in, and says so: the real firmware behind a
pty runs in the real-process test (tests/strategy/test_service.py) and in `make run`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import cv2
import numpy as np

from schemas.messages import RobotStatus, WorldState
from services.arduino_gateway.core import Arrival, Gateway
from services.arduino_gateway.link import LinkStats, Request
from services.arduino_gateway.primitives import ROBOTS_DIR, Calibration
from services.arduino_gateway.protocol import load_spec
from services.sim.engine import ROBOT_IDS, SimConfig, Simulation

SPEC = load_spec()
IDLE, FOREVER, TIMED, ROTARY = range(4)
LINE_S = 0.0035  # one line and its ack on the wire at 115200 baud (arduino_gateway/README.md)


class Firmware:
    """What firmware/src does with the gateway's commands, on one simulated robot."""

    def __init__(self, sim: Simulation, robot: str) -> None:
        self.sim, self.robot = sim, robot
        self.mode = [IDLE] * SPEC.motor_count
        self.deadline = [0.0] * SPEC.motor_count
        self.rotary_goal: float | None = None
        self.progress = 0.0
        self.watchdog_s = SPEC.watchdog_default_ms / 1000.0
        self.fed = 0.0

    def _set(self, motor: int, power: int, mode: int, deadline: float = 0.0) -> None:
        if power == 0:
            self.sim.float_motor(self.robot, motor)
            self.mode[motor] = IDLE
        else:
            self.sim.set_motor(self.robot, motor, power)
            self.mode[motor] = mode
        self.deadline[motor] = deadline

    def _stop_all(self) -> None:
        self.sim.stop_all(self.robot)
        self.mode = [IDLE] * SPEC.motor_count
        self.rotary_goal = None

    def execute(self, letter: str, params: tuple[int, ...], now: float) -> str:
        """Run one checked command; returns the reply's name ('done', 'no')."""
        pairs = list(zip(params[1::2], params[2::2])) if letter in ("R", "M") else list(zip(params[::2], params[1::2]))
        if letter == "V":
            for m, p in pairs:
                self._set(m, p, FOREVER)
        elif letter == "M":
            for m, p in pairs:
                self._set(m, p, TIMED, now + params[0] / 1000.0)
        elif letter == "R":
            for m, p in pairs:
                self._set(m, p, ROTARY)
            self.rotary_goal, self.progress = float(params[0] * len(SPEC.drive_motors)), 0.0
        elif letter == "S":
            self._stop_all()
        elif letter == "I":
            return "done" if all(m == IDLE for m in self.mode) else "no"
        elif letter == "Y":
            return "done" if self.mode[params[0]] == IDLE else "no"
        elif letter == "A":
            return "done" if self.sim.light_reading(self.robot) > params[0] else "no"
        elif letter == "W":
            self.watchdog_s = params[0] / 1000.0
        if letter in ("V", "M", "R", "S", "W", "H"):
            self.fed = now
        return "done"

    def step(self, now: float) -> None:
        """The firmware's loop between physics steps: encoders, timed motors, the watchdog."""
        counts = self.sim.take_encoder_counts(self.robot)
        if self.rotary_goal is not None:
            if not any(self.mode[m] == ROTARY for m in SPEC.drive_motors):
                self.rotary_goal = None
            else:
                self.progress += sum(abs(c) for c in counts[:len(SPEC.drive_motors)])
                if self.progress >= self.rotary_goal:
                    self._stop_all()
        for m, mode in enumerate(self.mode):
            if mode == TIMED and now >= self.deadline[m]:
                self.sim.float_motor(self.robot, m)
                self.mode[m] = IDLE
        if self.watchdog_s > 0 and now - self.fed > self.watchdog_s and any(
                self.mode[m] == FOREVER for m in SPEC.drive_motors):
            for m in SPEC.drive_motors:
                if self.mode[m] == FOREVER:
                    self.sim.float_motor(self.robot, m)
                    self.mode[m] = IDLE


class DirectLink:
    """The gateway's Link, duck-typed: requests go to the Firmware one at a time, a line's
    wire time (LINE_S) apart, and are answered on a later step (never inside submit)."""

    def __init__(self, firmware: Firmware) -> None:
        self.firmware = firmware
        self.spec = SPEC
        self.up = True
        self.generation = 1
        self.detected = "venus"
        self.codec = type("Codec", (), {"crc": True})()
        self.stats = LinkStats()
        self.queue: list[Request] = []
        self._free_at = 0.0

    def submit(self, req: Request) -> Request:
        self.queue.append(req)
        return req

    def pump(self, now: float) -> None:
        while self.queue and now >= self._free_at:
            req = self.queue.pop(0)
            result = self.firmware.execute(req.letter, tuple(req.params), now)
            self.stats.acks += 1
            self._free_at = now + LINE_S
            if req.on_done is not None:
                req.on_done(result)


def sim_calibration() -> Calibration:
    """The gateway's default calibration (robots/default.yaml): its offsets were measured on the
    simulated default robot."""
    return Calibration.load(ROBOTS_DIR / "default.yaml")


@dataclass
class Robot:
    """One robot's gateway core, link and firmware stand-in."""

    robot: str
    gateway: Gateway
    link: DirectLink
    firmware: Firmware
    status: RobotStatus | None = None
    next_status: float = 0.0
    ball_stamp_ns: int = 0


def robots_for(sim: Simulation, cal: Calibration | None = None) -> dict[str, Robot]:
    cal = cal or sim_calibration()
    out = {}
    for rid in ROBOT_IDS:
        fw = Firmware(sim, rid)
        link = DirectLink(fw)
        out[rid] = Robot(rid, Gateway(rid, cal, link), link, fw)
    return out


class Player(Protocol):
    """A player: the strategy core (services.strategy.core.Strategy) or anything shaped like it."""

    def tick(self, inputs): ...


def truth_world(sim: Simulation, stamp_ns: int) -> WorldState:
    """The ground truth as a WorldState (what a perfect vision would publish)."""
    t = sim.truth(stamp_ns)
    return WorldState(stamp_ns=stamp_ns, frame_seq=0, ball=t.ball, robots=t.robots)


class VisionLoop:
    """The deployment's path: rendered frame -> JPEG bytes -> decode -> Vision.process."""

    def __init__(self, sim: Simulation, pitch, seed: int = 0, jpeg_quality: int = 80) -> None:
        from services.sim.render import RenderOptions, Renderer
        from services.vision.pipeline import Vision, VisionConfig

        self.sim, self.pitch = sim, pitch
        self.renderer = Renderer(pitch, sim.world.field, RenderOptions(seed=seed + 7))
        self.vision = Vision(VisionConfig.from_pitch(pitch))
        self.rng = np.random.default_rng(seed + 1)
        self.quality = jpeg_quality
        self.ms: list[float] = []

    def world(self, stamp_ns: int, ball_sensor: bool) -> WorldState:
        truth = self.sim.truth(stamp_ns)
        frame = self.renderer.render(truth, self.rng)
        ok, jpeg = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
        t = time.perf_counter()
        image = cv2.imdecode(np.frombuffer(jpeg.tobytes(), np.uint8), cv2.IMREAD_COLOR)
        self.vision.ball_sensor = ball_sensor
        world = self.vision.process(image, stamp_ns)
        self.ms.append((time.perf_counter() - t) * 1e3)
        return world


@dataclass
class MatchResult:
    goals: dict[str, int]
    events: list[tuple[float, str]]
    decision_ms: list[float]
    sim_s: float


@dataclass
class Match:
    """A headless match: `players` maps robot ids to players (robots without one stand still)."""

    sim: Simulation
    players: dict[str, Player]
    inputs: Callable  # (robot id, world, referee, status, statuses, now_ns) -> the player's inputs
    vision: VisionLoop | None = None
    control_hz: float = 30.0
    gateway_every: int = 2  # gateway steps every this many physics steps (10 ms)
    robots: dict[str, Robot] = field(default_factory=dict)
    statuses: dict[str, object] = field(default_factory=dict)
    decision_ms: list[float] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    on_frame: Callable | None = None  # called with (match, world) at every frame, for tests

    def __post_init__(self) -> None:
        if not self.robots:
            self.robots = robots_for(self.sim)
        self.stamp0 = 1_700_000_000 * 10**9

    def now_ns(self) -> int:
        return self.stamp0 + int(round(self.sim.time_s * 1e9))

    def frame(self) -> None:
        now = self.sim.time_s
        stamp = self.now_ns()
        ours = self.robots.get("yellow-green")
        sensor = bool(ours and ours.status and ours.status.ball_sensor)
        world = self.vision.world(stamp, sensor) if self.vision else truth_world(self.sim, stamp)
        referee = self.sim.referee_message(stamp)
        if self.on_frame is not None:
            self.on_frame(self, world)
        for rid, player in self.players.items():
            r = self.robots[rid]
            inputs = self.inputs(rid, world, referee, r.status, self.statuses, stamp)
            t = time.perf_counter()
            out = player.tick(inputs)
            self.decision_ms.append((time.perf_counter() - t) * 1e3)
            self.statuses[rid] = out.status
            for cmd in out.commands:
                why = r.gateway.offer(cmd, now, Arrival(wall_ns=stamp))
                if why is not None:
                    raise AssertionError(f"the gateway refused {rid}'s command: {why}: {cmd}")

    def step_robots(self) -> None:
        now = self.sim.time_s
        for r in self.robots.values():
            r.gateway.step(now)
            fresh = r.gateway.ball_fresh
            if now >= r.next_status or fresh:
                r.next_status = now + 0.1
                if fresh:
                    r.ball_stamp_ns = self.now_ns()
                s = r.gateway.status()  # (the simulation's clock for the stamps)
                s.stamp_ns, s.ball_sensor_stamp_ns = self.now_ns(), r.ball_stamp_ns
                r.status = s

    def run(self, seconds: float, until: Callable[["Match"], bool] | None = None) -> MatchResult:
        dt = self.sim.config.dt
        every = max(1, int(round(1.0 / (self.control_hz * dt))))
        steps = int(round(seconds / dt))
        for i in range(steps):
            if i % every == 0:
                self.frame()
            if i % self.gateway_every == 0:
                self.step_robots()
            now = self.sim.time_s
            for r in self.robots.values():
                r.link.pump(now)
                r.firmware.step(now)
            ev = self.sim.step(dt)
            if ev:
                self.events.append((self.sim.time_s, ev))
            if until is not None and until(self):
                break
        ref = self.sim.referee
        return MatchResult({"yellow": ref.score_yellow, "blue": ref.score_blue}, list(self.events),
                           self.decision_ms, self.sim.time_s)


def new_sim(seed: int = 0, match_s: float = 600.0, ideal: bool = False) -> Simulation:
    from services.sim.motors import MotorParams

    motors = MotorParams.ideal_motors() if ideal else MotorParams()
    return Simulation(SimConfig(motors=motors, seed=seed, match_s=match_s))


def strategy_inputs(rid: str, world, referee, status, statuses, now_ns: int):
    """The Inputs a strategy instance would get from the bus (its team mate's status included)."""
    from services.strategy.core import Inputs

    team, marker = rid.split("-")
    mate = f"{team}-{'pink' if marker == 'green' else 'green'}"
    return Inputs(now_ns=now_ns, world=world, referee=referee, robot_status=status, mate_status=statuses.get(mate))


def players(yellow: str = "venus", blue: str = "chaser", yellow_set: dict | None = None,
            blue_set: dict | None = None) -> dict:
    """Four strategy cores: yellow's pair and blue's pair, each running `venus` or `chaser`,
    with the configuration's defaults and the `*_set` values on top."""
    from venus.strategy.config import StrategyConfig, apply
    from services.strategy.core import Strategy
    from venus.strategy.geometry import Geometry

    out = {}
    for rid in ROBOT_IDS:
        yellow_team = rid.startswith("yellow")
        cfg = apply(StrategyConfig(robot=rid, behaviour=yellow if yellow_team else blue),
                    (yellow_set if yellow_team else blue_set) or {})
        out[rid] = Strategy(cfg, Geometry())
    return out

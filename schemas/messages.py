"""Every message Venus sends over Zenoh, as typed msgspec Structs.

Conventions (see schemas/README.md):
- SI units (metres, radians, seconds, metres per second) unless the field name says otherwise
  (`_ms`, `_cm`, `_deg`, `_px`, `_pct`, `_ns`).
- Pitch frame: origin at the centre spot, x towards the goal on the camera's right, y towards the
  top of the image, heading anticlockwise from +x.
- Every message carries `stamp_ns` (the capture time of the data it rests on, UNIX epoch
  nanoseconds, `time.time_ns()`), `valid` and `schema_version`.
- On the wire: a MessagePack map with string keys, every field present. Fields are only ever
  added (with a default); a retired field is renamed `..._deprecated`, never reused. Decoders
  ignore unknown fields, so an older reader keeps working.
"""
from __future__ import annotations

import time
from typing import Annotated, Literal

import msgspec
from msgspec import Meta, Struct, field

Team = Literal["yellow", "blue"]
Marker = Literal["green", "pink"]
Colour = Literal["red", "yellow", "blue", "green", "pink"]

Power = Annotated[int, Meta(ge=-100, le=100)]
UnitFloat = Annotated[float, Meta(ge=0.0, le=1.0)]
NonNeg = Annotated[int, Meta(ge=0)]


def now_ns() -> int:
    """The wall clock in UNIX nanoseconds, the clock every `stamp_ns` uses."""
    return time.time_ns()


class Message(Struct, kw_only=True, omit_defaults=False, forbid_unknown_fields=False):
    """Base of every message: capture time, validity and schema version."""

    # A type whose layout changes redefines this default in its own class body.
    schema_version: int = 1
    stamp_ns: NonNeg = 0
    valid: bool = True

    @classmethod
    def type_name(cls) -> str:
        return cls.__name__


# --------------------------------------------------------------------------- camera


class CameraFrame(Message, kw_only=True):
    """One image from a camera (or the simulator's renderer, or vision's annotated feed)."""

    camera_id: str = "cam0"
    seq: NonNeg = 0
    width_px: NonNeg = 0
    height_px: NonNeg = 0
    encoding: Literal["jpeg", "png", "bgr8"] = "jpeg"
    data: bytes = b""


# --------------------------------------------------------------------------- world


class Ball(Struct, kw_only=True, omit_defaults=False):
    x: float = 0.0
    y: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    visible: bool = False
    imaginary: bool = False  # placed along the heading of the robot hiding it
    px: float = 0.0  # position in the raw (distorted) image, pixels
    py: float = 0.0


class Robot(Struct, kw_only=True, omit_defaults=False):
    """One robot, identified by its plate: team (centre spot) and marker (the three corners)."""

    team: Team = "yellow"
    marker: Marker = "green"
    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0  # rad/s, anticlockwise positive
    visible: bool = False  # found in this frame (else: last known position)
    ghost: bool = False  # lifted off the pitch: strategy ignores it
    px: float = 0.0
    py: float = 0.0

    @property
    def robot_id(self) -> str:
        return robot_id(self.team, self.marker)


def robot_id(team: str, marker: str) -> str:
    """The robot id used in keys and configs, e.g. `yellow-green`."""
    return f"{team}-{marker}"


class WorldState(Message, kw_only=True):
    """What vision sees in one frame; `stamp_ns` is the frame's capture time."""

    frame_seq: NonNeg = 0
    camera_id: str = "cam0"
    latency_ns: NonNeg = 0  # capture -> publication, processing included
    undistorted: bool = True
    ball: Ball = field(default_factory=Ball)
    robots: list[Robot] = field(default_factory=list)


class GroundTruth(Message, kw_only=True):
    """The simulator's exact world at `stamp_ns` (simulated time mapped to wall time)."""

    sim_time_s: float = 0.0
    ball: Ball = field(default_factory=Ball)
    robots: list[Robot] = field(default_factory=list)
    grabbing: list[str] = field(default_factory=list)  # robot ids holding the ball


# --------------------------------------------------------------------------- control

Grabber = Literal["none", "open", "close"]
Kick = Literal["none", "clockwise", "anticlockwise"]

PRIORITY_STRATEGY = 10
PRIORITY_TELEOP = 50
PRIORITY_ESTOP = 100


class MotionCommand(Message, kw_only=True):
    """A wish to move one robot, from one source, valid for `lease_ms`.

    The gateway obeys the highest-priority source whose lease is live. A velocity command is
    `direction` (rad, relative to the robot's heading, anticlockwise from its front) with
    `speed` (m/s) and `turn_rate` (rad/s, anticlockwise). `stop` overrides motion; the
    primitive moves (`move_cm` forward, negative back; `rotate_deg` anticlockwise, negative
    clockwise), `grabber` and `kick` run once per `seq`.
    """

    source: str = "unknown"
    priority: Annotated[int, Meta(ge=0, le=255)] = PRIORITY_STRATEGY
    lease_ms: Annotated[int, Meta(ge=0, le=60_000)] = 300
    seq: NonNeg = 0
    stop: bool = False
    direction: Annotated[float, Meta(ge=-10.0, le=10.0)] = 0.0
    speed: Annotated[float, Meta(ge=0.0, le=5.0)] = 0.0
    turn_rate: Annotated[float, Meta(ge=-50.0, le=50.0)] = 0.0
    grabber: Grabber = "none"
    kick: Kick = "none"
    move_cm: Annotated[float, Meta(ge=-500.0, le=500.0)] = 0.0
    rotate_deg: Annotated[float, Meta(ge=-3600.0, le=3600.0)] = 0.0
    query_ball: bool = False


class RobotStatus(Message, kw_only=True):
    """The gateway's view of one robot's link and motors."""

    robot: str = ""
    link_up: bool = False
    port: str = ""
    firmware: str = ""  # "venus" or "original"
    line_check: Literal["sum", "crc8"] = "sum"
    rtt_s: float = 0.0
    acks: NonNeg = 0
    retries: NonNeg = 0
    timeouts: NonNeg = 0
    checksum_errors: NonNeg = 0
    reconnects: NonNeg = 0
    motor_powers: list[Power] = field(default_factory=lambda: [0] * 6)
    ball_sensor: bool = False
    ball_sensor_stamp_ns: NonNeg = 0
    source_in_control: str = ""
    control_reason: str = ""
    rejected_commands: NonNeg = 0


class StrategyStatus(Message, kw_only=True):
    robot: str = ""
    state: str = ""
    potential: float = 0.0
    action: str = ""
    target_x: float = 0.0
    target_y: float = 0.0


class FieldMap(Message, kw_only=True):
    """Potential and force over a grid of the pitch, row-major from (x0, y0).

    Cell (i, j) (row i, column j) is at x = x0 + j * resolution, y = y0 + i * resolution.
    """

    robot: str = ""
    state: str = ""
    x0: float = 0.0
    y0: float = 0.0
    resolution: Annotated[float, Meta(gt=0.0)] = 0.05
    rows: NonNeg = 0
    cols: NonNeg = 0
    potential: list[float] = field(default_factory=list)
    force_x: list[float] = field(default_factory=list)
    force_y: list[float] = field(default_factory=list)


class HsvRange(Struct, kw_only=True, omit_defaults=False):
    low: tuple[int, int, int] = (0, 0, 0)
    high: tuple[int, int, int] = (180, 255, 255)


class VisionControl(Message, kw_only=True):
    """Settings for vision; a field left None is left as it is."""

    undistort: bool | None = None
    thresholds: dict[str, list[HsvRange]] | None = None
    min_area_px: dict[str, int] | None = None
    auto_calibrate: bool | None = None
    # pitch polygon name (original pitchN.txt names: pitch, leftgoal, rightgoal, leftdefend,
    # rightdefend) -> its [x, y] points in raw pixels of the 640x480 original files; the
    # polygons given replace the current ones, the rest are kept; vision refuses a malformed set
    geometry_px: dict[str, list[tuple[int, int]]] | None = None


class Referee(Message, kw_only=True):
    phase: Literal["pre_game", "kickoff", "play", "goal", "paused", "ended"] = "pre_game"
    score_yellow: NonNeg = 0
    score_blue: NonNeg = 0
    match_time_s: float = 0.0
    remaining_s: float = 0.0
    kickoff_team: Team = "yellow"
    last_goal_team: Team | None = None


class Heartbeat(Message, kw_only=True):
    """Published by every running service instance, with its counters."""

    service: str = ""
    instance: str = ""
    host: str = ""
    pid: NonNeg = 0
    uptime_s: float = 0.0
    counters: dict[str, int] = field(default_factory=dict)


class VisionCalibration(Message, kw_only=True):
    """Vision's current calibration, published when it changes and on request (latest state).

    thresholds: HSV boxes per colour (OpenCV ranges, H 0..180); min_area_px: per colour at
    640x480; geometry_px: the pitch polygons in raw pixels (original pitchN.txt names);
    capture: camera settings (brightness, contrast, hue, saturation).
    """

    pitch: int = 0
    thresholds: dict[str, list[HsvRange]] = field(default_factory=dict)
    min_area_px: dict[str, int] = field(default_factory=dict)
    geometry_px: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    capture: dict[str, int] = field(default_factory=dict)
    undistort: bool = True
    auto_calibrate: bool = False
    source: str = ""  # "files", "auto", "operator"


# --------------------------------------------------------------------------- simulator


class SimBoard(Message, kw_only=True):
    """One simulated robot's board: the serial port its gateway opens, and the board's health.

    `port` is a stable symlink to the pty (kept across board restarts); `pty` the pty itself.
    """

    robot: str = ""
    port: str = ""
    pty: str = ""
    firmware: Literal["simavr", "host", "none"] = "none"
    pid: NonNeg = 0
    alive: bool = False
    client_open: bool = False
    restarts: NonNeg = 0
    bad_lines: NonNeg = 0


SimAction = Literal["lift", "put_back", "place_robot", "place_ball", "reset", "start", "kickoff",
                    "pause", "resume"]


class SimControl(Message, kw_only=True):
    """An order to the simulator, as the operator's hands on the pitch.

    lift / put_back / place_robot take `robot` (put_back without a pose puts it where it was);
    place_robot and put_back use x, y, heading; place_ball uses x, y, vx, vy; start and kickoff
    take `team` (who kicks off); reset puts everything back to before the match.
    """

    action: SimAction = "reset"
    robot: str = ""
    team: Team = "yellow"
    x: float | None = None
    y: float | None = None
    heading: float | None = None
    vx: float = 0.0
    vy: float = 0.0


ALL_MESSAGES: tuple[type[Message], ...] = (
    CameraFrame,
    WorldState,
    GroundTruth,
    MotionCommand,
    RobotStatus,
    StrategyStatus,
    FieldMap,
    VisionControl,
    Referee,
    Heartbeat,
    VisionCalibration,
    SimBoard,
    SimControl,
)

_BY_NAME = {m.__name__: m for m in ALL_MESSAGES}


def message_type(name: str) -> type[Message]:
    return _BY_NAME[name]



"""Every message Venus sends over Zenoh, as typed msgspec Structs.

Conventions (see schemas/README.md, which also states the control contract):
- SI units (metres, radians, seconds, metres per second, radians per second) unless the field
  name says otherwise (`_ms`, `_cm`, `_deg`, `_px`, `_pct`, `_ns`). Every field's meaning and
  unit is in its `description`, which the JSON Schemas (schemas/json/) carry.
- Pitch frame: origin at the centre spot, x towards the goal on the camera's right, y towards the
  top of the image, heading anticlockwise from +x.
- Every message carries `stamp_ns` (the capture time of the data it rests on, UNIX epoch
  nanoseconds, `time.time_ns()`), `valid` and `schema_version`.
- On the wire: a MessagePack map with string keys. A writer sends every field (this encoder
  does); a reader fills a missing field with its default, except the required ones: `stamp_ns`
  (every message: missing or 0 is refused), `MotionCommand.source` and `SimControl.action`,
  whose defaults could do harm. Fields are only ever added (with a default); a retired field is
  renamed `..._deprecated`, never reused. Decoders ignore unknown fields, so an older reader keeps
  working.
"""
import math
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


def doc(tp, text: str, **constraints):
    """A field type with its meaning and unit (the JSON Schema's `description`) and its limits."""
    return Annotated[tp, Meta(description=text, **constraints)]


def now_ns() -> int:
    """The wall clock in UNIX nanoseconds, the clock every `stamp_ns` uses."""
    return time.time_ns()


REQUIRED_ON_WIRE = ("stamp_ns",)  # besides the fields without a default (codec.decode checks)


class Message(Struct, kw_only=True, omit_defaults=False, forbid_unknown_fields=False):
    """Base of every message: capture time, validity and schema version."""

    # A type whose layout changes redefines this default in its own class body.
    schema_version: doc(int, "layout version of this message type; bumped when a field's meaning changes") = 1
    stamp_ns: doc(int, "capture time of the data this message rests on, UNIX epoch nanoseconds "
                       "(time.time_ns()); required on the wire, and > 0 (the bus stamps a message "
                       "published with 0 at publication)", ge=0) = 0
    valid: doc(bool, "false: the publisher says the content is not to be trusted (e.g. link down, no frame); "
                     "a reader keeps its last valid state") = True

    @classmethod
    def type_name(cls) -> str:
        return cls.__name__


# --------------------------------------------------------------------------- latency


class Hops(Struct, kw_only=True, omit_defaults=False):
    """Where the time of one decision went, from the camera to the robot's serial port: the wall
    clock (UNIX epoch nanoseconds, `time.time_ns()`) at each hop a frame's consequences pass, 0
    for a hop not passed (yet), or by a sender that does not say. Each hop copies what it got
    and fills in its own: a CameraFrame carries the first two, a WorldState up to
    `world_published_ns`, a MotionCommand up to `command_sent_ns` (`command_received_ns` on
    arrival), and RobotStatus the whole path of the last command the gateway wrote. The lab's
    machines keep their clocks with NTP; across machines a hop is as exact as they agree."""

    capture_ns: doc(NonNeg, "the frame's capture (its stamp_ns)") = 0
    frame_published_ns: doc(NonNeg, "the frame was put on the bus by the simulator or a camera PC (0: vision "
                                    "reads the camera itself)") = 0
    frame_received_ns: doc(NonNeg, "vision took the frame to process it") = 0
    world_published_ns: doc(NonNeg, "vision put the frame's world state on the bus") = 0
    world_received_ns: doc(NonNeg, "the command's source (a strategy, a client) got that world state") = 0
    command_sent_ns: doc(NonNeg, "the source put its command on the bus") = 0
    command_received_ns: doc(NonNeg, "the robot's gateway got the command") = 0
    serial_written_ns: doc(NonNeg, "the gateway wrote the command's line to the serial port (its first copy)") = 0


# --------------------------------------------------------------------------- camera


class CameraFrame(Message, kw_only=True):
    """One image from a camera (or the simulator's renderer, or vision's annotated feed)."""

    camera_id: doc(str, "which camera, as in the key camera/{camera}/frame") = "cam0"
    seq: doc(NonNeg, "frame counter of this camera, +1 a frame (a gap = frames lost)") = 0
    width_px: doc(NonNeg, "image width, pixels") = 0
    height_px: doc(NonNeg, "image height, pixels") = 0
    encoding: doc(Literal["jpeg", "png", "bgr8"], "jpeg or png: `data` is the file's bytes; bgr8: "
                  "height x width x 3 bytes, row-major, blue green red") = "jpeg"
    data: doc(bytes, "the image (MessagePack bin)") = b""
    hops: doc(Hops, "the frame's capture and publication, wall clock (Hops)") = field(default_factory=Hops)


# --------------------------------------------------------------------------- world


class Ball(Struct, kw_only=True, omit_defaults=False):
    """The ball in the pitch frame."""

    x: doc(float, "centre, pitch frame, metres") = 0.0
    y: doc(float, "centre, pitch frame, metres") = 0.0
    vx: doc(float, "velocity along x, m/s (vision: filtered from its positions)") = 0.0
    vy: doc(float, "velocity along y, m/s") = 0.0
    visible: doc(bool, "seen in this frame; false: x, y are the last known (or imaginary) position") = False
    imaginary: doc(bool, "not seen, and placed by vision just ahead of the robot hiding it (along that "
                         "robot's heading, where its grabber would hold it), as the original system did") = False
    px: doc(float, "centre in the raw (distorted) camera image, pixels from the left (0 when unknown)") = 0.0
    py: doc(float, "centre in the raw (distorted) camera image, pixels from the top (0 when unknown)") = 0.0


class Robot(Struct, kw_only=True, omit_defaults=False):
    """One robot, identified by its plate: team (centre spot) and marker (the three corners)."""

    team: doc(Team, "the plate's centre spot colour") = "yellow"
    marker: doc(Marker, "the colour of the plate's corner spots") = "green"
    x: doc(float, "plate centre, pitch frame, metres") = 0.0
    y: doc(float, "plate centre, pitch frame, metres") = 0.0
    heading: doc(float, "where the robot's front (its grabber) points, radians anticlockwise from +x, "
                        "-pi..pi") = 0.0
    vx: doc(float, "velocity along x, m/s") = 0.0
    vy: doc(float, "velocity along y, m/s") = 0.0
    omega: doc(float, "turn rate, rad/s, anticlockwise positive") = 0.0
    visible: doc(bool, "found in this frame (else: its last known position)") = False
    ghost: doc(bool, "lifted off the pitch, off the pitch, or not seen for a while: still listed at its "
                     "last position, but strategy ignores it (drawn in blue on vision's feed)") = False
    px: doc(float, "plate centre in the raw (distorted) camera image, pixels from the left") = 0.0
    py: doc(float, "plate centre in the raw (distorted) camera image, pixels from the top") = 0.0

    @property
    def robot_id(self) -> str:
        return robot_id(self.team, self.marker)


def robot_id(team: str, marker: str) -> str:
    """The robot id used in keys and configs, e.g. `yellow-green`."""
    return f"{team}-{marker}"


class WorldState(Message, kw_only=True):
    """What vision sees in one frame; `stamp_ns` is the frame's capture time."""

    frame_seq: doc(NonNeg, "the camera frame's seq") = 0
    camera_id: doc(str, "the camera the frame came from") = "cam0"
    latency_ns: doc(NonNeg, "capture -> publication, processing included, nanoseconds") = 0
    undistorted: doc(bool, "positions were corrected for lens distortion") = True
    ball: doc(Ball, "the ball") = field(default_factory=Ball)
    robots: doc(list[Robot], "the four robots (each identity once), found or not") = field(default_factory=list)
    hops: doc(Hops, "the frame's path up to this world state's publication, wall clock (Hops)") = \
        field(default_factory=Hops)


class GroundTruth(Message, kw_only=True):
    """The simulator's exact world at `stamp_ns` (simulated time mapped to wall time)."""

    sim_time_s: doc(float, "simulated time since the simulator started, seconds") = 0.0
    ball: doc(Ball, "the ball, exact") = field(default_factory=Ball)
    robots: doc(list[Robot], "every robot, exact; ghost: lifted off the pitch") = field(default_factory=list)
    grabbing: doc(list[str], "ids of the robots holding the ball in their grabber") = field(default_factory=list)


# --------------------------------------------------------------------------- control

Grabber = Literal["none", "open", "close"]
Kick = Literal["none", "clockwise", "anticlockwise"]

# The spin kick (MotionCommand.kick) of the default robot (robots/default.yaml: the grabber opens
# at power 100 for 600 ms and, on the next line, the four wheels spin at 100 for 200 encoder
# units), measured in the simulator through the gateway and the firmware (tests/gateway/test_kick.py
# holds the simulator to them). Angles are in the spin's sense: + for anticlockwise, - for
# clockwise. A real robot's figures depend on its grabber and floor: measure them.
KICK_BALL_SPEED_MPS = 1.08  # the ball's speed as it leaves the mouth
KICK_BALL_ANGLE_RAD = 2.06  # its direction from the robot's heading when the kick began (118 deg)
KICK_RELEASE_S = 0.145  # the command's start -> the arms let go of the ball
KICK_RELEASE_TURN_RAD = 0.52  # how far the robot has turned then (30 deg): the ball leaves from there
KICK_TURN_RAD = 2.56  # the robot's whole turn (147 deg); it ends still, the grabber open

PRIORITY_STRATEGY = 10
PRIORITY_TELEOP = 50
PRIORITY_ESTOP = 100
DEADMAN_MS = 250  # the gateway's cap on a velocity command's lease (its --deadman-ms)
# The smallest turn on the spot of the default robot (venus/robots/default.yaml): every wheel one
# power step above the motors' 5 % dead band. A smaller non-zero turn_rate turns it at this rate;
# beside a speed the turn goes in steps of one wheel's power step (about 0.022 rad/s: the mixer
# picks the whole powers whose motion is nearest the one asked). A robot with its own drive
# description has its own figure (venus.drive.DriveSpec: speed_of(min_power) / wheel_base_m).
MIN_TURN_RATE_RPS = 0.087

# Why a gateway refused a command: the keys of RobotStatus.refused (append-only).
REFUSED_UNDECODABLE = "undecodable"  # not a MessagePack map
REFUSED_MISSING_FIELD = "missing_field"  # a required field absent (stamp_ns, source)
REFUSED_INVALID = "invalid"  # a wrong type, a value out of range, or a contradiction (see check_command)
REFUSED_STALE = "stale"  # too old by its stamp_ns, or valid: false
REFUSED_LOWER_PRIORITY = "lower_priority"  # well-formed, but another source is in control
REFUSAL_REASONS = (REFUSED_UNDECODABLE, REFUSED_MISSING_FIELD, REFUSED_INVALID, REFUSED_STALE,
                   REFUSED_LOWER_PRIORITY)


class MotionCommand(Message, kw_only=True):
    """A wish to move one robot, from one source, valid for `lease_ms` (the control contract:
    schemas/README.md "Control").

    The gateway obeys the highest-priority source whose lease is live (strategy 10, teleop 50,
    e-stop >= 100, which must say `stop`); a tie goes to the most recent command. A velocity
    command is `direction` (rad, relative to the robot's front, anticlockwise) with `speed` (m/s,
    true in every direction) and `turn_rate` (rad/s, anticlockwise); its lease counts for at most
    the gateway's deadman (250 ms), so a source sends it again at 10 Hz or more. Beyond what the
    robot can do, the motion is scaled down keeping its direction and RobotStatus says
    `saturated`. `stop` holds the robot still for the lease. The primitive moves (`move_cm`,
    `rotate_deg`, `kick`) and `grabber` start once per (source, seq) and run to their end unless
    a rule of schemas/README.md "Primitives" cancels them (a grabber move: only a newer grabber
    command or kick, or an e-stop; a velocity or a stop after it leave it running);
    RobotStatus.primitives says how each ended. `release` (or `lease_ms` 0) hands control back
    at once; RobotStatus.released acknowledges it. Refused commands are counted by reason in
    RobotStatus.refused.
    """

    schema_version: doc(int, "2: source is required, direction is -pi..pi, release and lease_ms 0 added") = 2
    source: doc(str, "who sends it (e.g. strategy-yellow-green, teleop): one lease per source; required",
                min_length=1, max_length=64)
    priority: doc(int, "rank of the source: strategy 10, teleop 50, e-stop >= 100 (must say stop); "
                       "the highest live lease is obeyed", ge=0, le=255) = PRIORITY_STRATEGY
    lease_ms: doc(int, "how long this command holds control, ms; velocity commands count for at most the "
                       "gateway's deadman (250 ms); 0 releases control (as release)", ge=0, le=60_000) = 300
    seq: doc(NonNeg, "the source's command number: a primitive, grabber or kick runs once per (source, seq); "
                     "a release is acknowledged with its seq") = 0
    stop: doc(bool, "hold the robot still for the lease (motors stopped); overrides motion") = False
    direction: doc(float, "direction of travel relative to the robot's front, radians anticlockwise, -pi..pi "
                          "(wrap with math.remainder(angle, math.tau))", ge=-math.pi, le=math.pi) = 0.0
    speed: doc(float, "speed of travel over the pitch, m/s (0: turn on the spot)", ge=0.0, le=5.0) = 0.0
    turn_rate: doc(float, "turn rate, rad/s, anticlockwise positive; on the spot any non-zero value turns the "
                          "robot its way (lifted over the motors' dead band): the smallest turn is MIN_TURN_RATE_RPS, "
                          "0.087 rad/s with the default drive (a smaller value turns at that rate); beside a speed "
                          "the turn goes in steps of about 0.022 rad/s, the nearest the wheels can do",
                   ge=-50.0, le=50.0) = 0.0
    grabber: doc(Grabber, "open or close the grabber: a timed run of motor 4 (600 ms by default), once per "
                          "seq; it runs to its end whatever velocity or stop follows, and only a newer grabber "
                          "command, a kick or an e-stop cuts it short (RobotStatus.primitives)") = "none"
    kick: doc(Kick, "the spin kick, once per seq: the grabber opens (a 600 ms run of motor 4) and, on the next "
                    "line, the robot spins on the spot this way (200 encoder units at full power: about 147 degrees "
                    "in all, ending still with the grabber open). The arms let go of the ball about 0.15 s in, the "
                    "robot turned about 30 degrees, and the ball leaves the mouth at about 1.1 m/s in the direction "
                    "118 degrees (2.06 rad) round from the robot's heading when the kick began, the spin's way "
                    "(anticlockwise: behind and to the left): to send the ball along bearing b, start it facing "
                    "b - 2.06 rad (anticlockwise) or b + 2.06 rad (clockwise). Figures of the default robot: "
                    "KICK_* in schemas/messages.py") = "none"
    move_cm: doc(float, "drive straight forward (negative: back) this far, centimetres, on the encoders, once "
                        "per seq", ge=-500.0, le=500.0) = 0.0
    rotate_deg: doc(float, "rotate on the spot this far, degrees, anticlockwise positive, on the encoders, once "
                           "per seq", ge=-3600.0, le=3600.0) = 0.0
    query_ball: doc(bool, "read the light sensor now (RobotStatus.ball_sensor)") = False
    release: doc(bool, "hand control back now: this source's lease ends, the next live source (or none: "
                       "motors stopped) takes over; acknowledged in RobotStatus.released") = False
    hops: doc(Hops, "the path of the world state this command answers, up to its sending (Hops; zeros: "
                    "it rests on no frame, e.g. teleop)") = field(default_factory=Hops)


MOTOR_NAMES = ("back_right", "back_left", "front_left", "front_right", "grabber", "unused")

PrimitiveKind = Literal["move_cm", "rotate_deg", "kick", "grabber"]
PrimitivePart = Literal["drive", "grabber"]
PrimitiveState = Literal["running", "done", "cancelled"]
GrabberState = Literal["unknown", "open", "closed", "opening", "closing"]


class PrimitiveStatus(Struct, kw_only=True, omit_defaults=False):
    """One part of a primitive the gateway accepted, and what became of it (RobotStatus.primitives).

    A command's primitive has up to two parts, each on its own motors: `drive` (motors 0..3: a
    move_cm, rotate_deg or the kick's spin, on the encoders) and `grabber` (motor 4: a grabber
    command, or the kick's opening, timed). Once accepted a part runs to its end, unless one of
    the rules of schemas/README.md "Primitives" cancels it; `why` says which."""

    kind: doc(PrimitiveKind, "what the command asked: move_cm, rotate_deg, kick or grabber") = "grabber"
    part: doc(PrimitivePart, "drive (motors 0..3, on the encoders) or grabber (motor 4, timed)") = "grabber"
    source: doc(str, "the command's source") = ""
    seq: doc(NonNeg, "the command's seq") = 0
    action: doc(str, "what this part does, e.g. 'close', 'open', 'forward 30 cm', 'rotate -90 deg', "
                     "'spin anticlockwise'") = ""
    state: doc(PrimitiveState, "running; done: it ran to its end; cancelled: a rule stopped it (why)") = "running"
    why: doc(str, "how it ended, in words (empty while running)") = ""
    started_ns: doc(NonNeg, "when the gateway accepted it, UNIX nanoseconds") = 0
    ended_ns: doc(NonNeg, "when it ended, UNIX nanoseconds (0 while running)") = 0


class RobotStatus(Message, kw_only=True):
    """The gateway's view of one robot's link, motors and control (published at 10 Hz)."""

    robot: doc(str, "robot id, e.g. yellow-green") = ""
    link_up: doc(bool, "the board answers on its serial port") = False
    port: doc(str, "the serial port in use") = ""
    firmware: doc(str, "the board's firmware: venus or original (empty before the handshake)") = ""
    line_check: doc(Literal["sum", "crc8"], "the serial lines' check: the original checksum or CRC-8") = "sum"
    rtt_s: doc(float, "median ack round trip of the last 16 state-changing lines, seconds") = 0.0
    acks: doc(NonNeg, "lines acknowledged by the board") = 0
    retries: doc(NonNeg, "copies of lines sent again (timeout or damaged-line reply)") = 0
    timeouts: doc(NonNeg, "lines whose ack did not come in time") = 0
    checksum_errors: doc(NonNeg, "lines the board refused as damaged") = 0
    reconnects: doc(NonNeg, "times the serial port was opened again") = 0
    motor_powers: doc(list[Power], "power in force on motors 0..5, -100..100 percent: 0 back-right, 1 "
                                   "back-left, 2 front-left, 3 front-right (drive; positive alone would "
                                   "spin the robot anticlockwise), 4 grabber (positive opens), 5 unused") = \
        field(default_factory=lambda: [0] * 6)
    ball_sensor: doc(bool, "the light sensor sees the ball in the grabber") = False
    ball_sensor_stamp_ns: doc(NonNeg, "when ball_sensor was read, UNIX nanoseconds") = 0
    source_in_control: doc(str, "the source whose command is obeyed (empty: none, motors stopped)") = ""
    control_reason: doc(str, "why that source is in control, or why none is, in words") = ""
    rejected_commands: doc(NonNeg, "commands refused since the gateway started (the sum of refused but "
                                   "lower_priority)") = 0
    refused: doc(dict[str, NonNeg], "commands refused since the gateway started, by reason: undecodable "
                                    "(not a MessagePack map), missing_field (stamp_ns or source absent), "
                                    "invalid (wrong type, out of range, contradictory), stale (too old by "
                                    "its stamp_ns, or valid false), lower_priority (well-formed but another "
                                    "source is in control); every reason is listed, 0 when none") = \
        field(default_factory=lambda: dict.fromkeys(REFUSAL_REASONS, 0))
    saturated: doc(bool, "the velocity command in force asks more than the robot can do: it is scaled "
                         "down by command_scale, keeping its direction and its turn-to-speed ratio") = False
    command_scale: doc(float, "the factor the velocity command in force is scaled by (1: done as asked)",
                       ge=0.0, le=1.0) = 1.0
    released: doc(dict[str, NonNeg], "sources that released control -> the seq of the release, as "
                                     "acknowledgement") = field(default_factory=dict)
    clock_warning: doc(str, "the lab's clocks disagree with this gateway's by more than the freshness bound "
                            "(measured from the samples' Zenoh timestamps), or a source's every command "
                            "arrives older than it: who, by how much and what to do; empty when all is well") = ""
    hops: doc(Hops, "the whole path of the last command written to the serial port that carried one, from "
                    "its frame's capture to the write (Hops; zeros before the first)") = field(default_factory=Hops)
    primitives: doc(list[PrimitiveStatus], "the primitive parts running now and the last ones that ended (8 "
                                           "at most), oldest first: did my grabber command (source, seq) run "
                                           "to its end, and if not, what cancelled it") = field(default_factory=list)
    grabber: doc(GrabberState, "the grabber as the gateway knows it: open / closed after a complete timed run, "
                               "opening / closing while one runs, unknown before the first and after one was "
                               "cut short (e-stop, board reset)") = "unknown"


class StrategyStatus(Message, kw_only=True):
    """What one robot's strategy is doing."""

    robot: doc(str, "robot id") = ""
    state: doc(str, "the state machine's state, e.g. FREE_BALL_YOURS") = ""
    potential: doc(float, "the potential field's value at the robot (dimensionless)") = 0.0
    action: doc(str, "what the state does now, e.g. grab, kick") = ""
    target_x: doc(float, "the point it heads for, pitch frame, metres") = 0.0
    target_y: doc(float, "the point it heads for, pitch frame, metres") = 0.0
    dropped: doc(list[str], "the fields of the state's potential that the local-minimum timer has dropped "
                            "(specification 3.4.2), by name (e.g. goal_shadow2), least important first; empty: "
                            "none") = field(default_factory=list)


class FieldMap(Message, kw_only=True):
    """Potential and force over a grid of the pitch, row-major from (x0, y0).

    Cell (i, j) (row i, column j) is at x = x0 + j * resolution, y = y0 + i * resolution.
    """

    robot: doc(str, "robot id whose fields these are") = ""
    state: doc(str, "the strategy state the fields are for") = ""
    x0: doc(float, "x of cell (0, 0), pitch frame, metres") = 0.0
    y0: doc(float, "y of cell (0, 0), pitch frame, metres") = 0.0
    resolution: doc(float, "cell size, metres", gt=0.0) = 0.05
    rows: doc(NonNeg, "cells along y") = 0
    cols: doc(NonNeg, "cells along x") = 0
    potential: doc(list[float], "rows * cols values, row-major (dimensionless)") = field(default_factory=list)
    force_x: doc(list[float], "rows * cols x components of the force (minus the gradient, per metre)") = \
        field(default_factory=list)
    force_y: doc(list[float], "rows * cols y components of the force") = field(default_factory=list)


class HsvRange(Struct, kw_only=True, omit_defaults=False):
    """One HSV box, OpenCV ranges (H 0..180, S and V 0..255), bounds included."""

    low: doc(tuple[int, int, int], "lowest H, S, V") = (0, 0, 0)
    high: doc(tuple[int, int, int], "highest H, S, V") = (180, 255, 255)


class VisionControl(Message, kw_only=True):
    """Settings for vision; a field left None is left as it is."""

    undistort: doc(bool | None, "correct lens distortion") = None
    thresholds: doc(dict[str, list[HsvRange]] | None, "colour name -> its HSV boxes (red has two)") = None
    min_area_px: doc(dict[str, int] | None, "colour name -> smallest spot area, pixels at 640x480") = None
    auto_calibrate: doc(bool | None, "let vision re-tune its thresholds from the frames") = None
    geometry_px: doc(dict[str, list[tuple[int, int]]] | None,
                     "pitch polygon name (the original pitchN.txt names: pitch, leftgoal, rightgoal, "
                     "leftdefend, rightdefend) -> its [x, y] points in raw pixels of the 640x480 original "
                     "files; the polygons given replace the current ones, the rest are kept; vision refuses "
                     "a malformed set") = None


class Pitch(Struct, kw_only=True, omit_defaults=False):
    """The pitch's geometry in metres, in the pitch frame: walls at x = +-length_m/2 and
    y = +-width_m/2, a goal centred on y = 0 in each end wall (left: x < 0, right: x > 0), each
    defence area a box against its end wall. 0 everywhere: the publisher does not know."""

    length_m: doc(float, "end wall to end wall, along x, metres", ge=0.0) = 0.0
    width_m: doc(float, "side wall to side wall, along y, metres", ge=0.0) = 0.0
    goal_width_m: doc(float, "the opening in each end wall, along y, metres", ge=0.0) = 0.0
    goal_depth_m: doc(float, "the goal box behind the opening, along x, metres", ge=0.0) = 0.0
    defence_depth_m: doc(float, "defence area, from the end wall inwards along x, metres", ge=0.0) = 0.0
    defence_width_m: doc(float, "defence area, along the end wall (y), metres", ge=0.0) = 0.0


Side = Literal["left", "right"]


class Referee(Message, kw_only=True):
    """The match: phase, score, clock, who attacks which goal, and the pitch (10 Hz)."""

    phase: doc(Literal["pre_game", "kickoff", "play", "goal", "paused", "ended"],
               "pre_game -> kickoff -> play -> goal -> kickoff ... -> ended; paused stops the clock; robots "
               "stay in their half at kickoff") = "pre_game"
    score_yellow: doc(NonNeg, "goals scored by yellow") = 0
    score_blue: doc(NonNeg, "goals scored by blue") = 0
    match_time_s: doc(float, "match clock, seconds played") = 0.0
    remaining_s: doc(float, "seconds left to play") = 0.0
    kickoff_team: doc(Team, "who kicks off (next, or at this kickoff)") = "yellow"
    last_goal_team: doc(Team | None, "who scored last (null: nobody yet)") = None
    yellow_attacks: doc(Side, "the goal yellow scores in: right is the end wall at x = +length_m/2, left "
                              "at x = -length_m/2") = "right"
    blue_attacks: doc(Side, "the goal blue scores in (the other one)") = "left"
    pitch: doc(Pitch, "the pitch's geometry in metres") = field(default_factory=Pitch)
    resumes: doc(NonNeg, "times the match was taken back up after its simulator restarted (score, clock and "
                         "kick-off kept, play going on from a kick-off); 0: never interrupted") = 0


class Heartbeat(Message, kw_only=True):
    """Published by every running service instance once a second, with its counters."""

    service: doc(str, "service name, as in alive/{service}/{instance}") = ""
    instance: doc(str, "instance name") = ""
    host: doc(str, "host name") = ""
    pid: doc(NonNeg, "process id") = 0
    uptime_s: doc(float, "seconds since the instance started") = 0.0
    counters: doc(dict[str, int], "'<topic>.received', '<topic>.dropped', '<topic>.errors', '<topic>.sent' "
                                  "per topic, and received / dropped / errors totals") = field(default_factory=dict)
    publishes: doc(list[str], "the keys this instance has publishers on (`venus topic list` shows them as live "
                              "publishers)") = field(default_factory=list)


class VisionCalibration(Message, kw_only=True):
    """Vision's current calibration, published when it changes and on request (latest state)."""

    pitch: doc(int, "the pitch number (0, 1: the original files' N)") = 0
    thresholds: doc(dict[str, list[HsvRange]], "colour name -> its HSV boxes (OpenCV ranges, H 0..180)") = \
        field(default_factory=dict)
    min_area_px: doc(dict[str, int], "colour name -> smallest spot area, pixels at 640x480") = \
        field(default_factory=dict)
    geometry_px: doc(dict[str, list[tuple[int, int]]], "the pitch polygons in raw pixels (original pitchN.txt "
                                                     "names)") = field(default_factory=dict)
    capture: doc(dict[str, int], "camera settings: brightness, contrast, hue, saturation") = field(default_factory=dict)
    undistort: doc(bool, "lens distortion is corrected") = True
    auto_calibrate: doc(bool, "vision re-tunes its thresholds from the frames") = False
    source: doc(str, "where the calibration came from: files, auto, operator") = ""


# --------------------------------------------------------------------------- simulator


class SimBoard(Message, kw_only=True):
    """One simulated robot's board: the serial port its gateway opens, and the board's health."""

    robot: doc(str, "robot id") = ""
    port: doc(str, "stable symlink to the pty, kept across board restarts: what a gateway opens") = ""
    pty: doc(str, "the pty itself") = ""
    firmware: doc(Literal["simavr", "host", "none"], "what runs the firmware: the AVR image in simavr, the host "
                                                     "build, or no board") = "none"
    pid: doc(NonNeg, "the board process's pid") = 0
    alive: doc(bool, "the board process runs") = False
    client_open: doc(bool, "a gateway has the port open") = False
    restarts: doc(NonNeg, "times the board was started again") = 0
    bad_lines: doc(NonNeg, "malformed side-channel lines from the board") = 0


SimAction = Literal["lift", "put_back", "place_robot", "place_ball", "reset", "start", "kickoff",
                    "pause", "resume"]


class SimControl(Message, kw_only=True):
    """An order to the simulator, as the operator's hands on the pitch.

    lift / put_back / place_robot take `robot` (put_back without a pose puts it where it was);
    place_robot and put_back use x, y, heading; place_ball uses x, y, vx, vy; start and kickoff
    take `team` (who kicks off); reset puts everything back to before the match.
    """

    schema_version: doc(int, "2: action is required") = 2
    action: doc(SimAction, "the order; required (a missing action is refused, never taken as reset)")
    robot: doc(str, "robot id, for lift, put_back and place_robot") = ""
    team: doc(Team, "who kicks off, for start and kickoff") = "yellow"
    x: doc(float | None, "pitch frame, metres (place_robot, put_back, place_ball)") = None
    y: doc(float | None, "pitch frame, metres") = None
    heading: doc(float | None, "radians anticlockwise from +x (place_robot, put_back)") = None
    vx: doc(float, "ball velocity along x, m/s (place_ball)") = 0.0
    vy: doc(float, "ball velocity along y, m/s (place_ball)") = 0.0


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



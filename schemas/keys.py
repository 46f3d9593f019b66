"""The one registry of key expressions: every topic, its message type, rate and publisher.

A key is `<namespace>/<relative key>`. The namespace defaults to `venus/<pitch>` (`venus/pitch0`)
and is set per deployment or per team with `--namespace` (or `VENUS_NAMESPACE`). Relative keys
may hold `{placeholders}` (a robot id, a camera id, a service name), filled in by `Topic.key`.
Services take every key from here; none types a key string.

Two kinds of keys, so that a shared lab's router can keep teams apart by key alone:
- **shared** keys (the world, the camera frames, vision's feed and settings, the referee, the
  simulator) sit right under the namespace, `venus/pitch0/world`; everyone may read them;
- **team** keys sit in one team's subtree, `<namespace>/team/<team>/...`: a robot's commands and
  status, its strategy's state and field map (team = the robot id's colour, `yellow-green` ->
  `yellow`, derived by `Topic.key` from the `robot` placeholder), and every service instance's
  heartbeat and liveliness token (team = the identity it logged in as, `lab` when it did not).
  The lab router (compose/zenoh/router-lab.json5) lets a team read and write its own subtree
  only: `venus/*/team/yellow/**`.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from schemas import messages as m

DEFAULT_PITCH = "pitch0"
DEFAULT_NAMESPACE = f"venus/{DEFAULT_PITCH}"
NAMESPACE_ENV = "VENUS_NAMESPACE"

_SEGMENT = re.compile(r"^[a-z0-9_\-.]+$")
_PLACEHOLDER = re.compile(r"\{([a-z_]+)\}")

TEAM = "team"  # the placeholder of a team subtree: `team/{team}/...`
TEAM_PREFIX = "team/{team}/"
LAB_TEAM = "lab"  # the team of a service that did not log in (one laptop, the lab's own machines)


def team_of(robot: str) -> str:
    """The team a robot id belongs to: its colour, `yellow-green` -> `yellow`."""
    return check_segment(str(robot), "robot").split("-", 1)[0]


def default_namespace() -> str:
    return os.environ.get(NAMESPACE_ENV) or DEFAULT_NAMESPACE


def check_namespace(ns: str) -> str:
    """A namespace is one or more plain key segments, e.g. `venus/pitch1` or `lab/team3`."""
    ns = ns.strip("/")
    parts = ns.split("/")
    if not ns or not all(_SEGMENT.match(p) for p in parts):
        raise ValueError(f"bad namespace {ns!r}: use lowercase segments like 'venus/pitch0'")
    return ns


def check_segment(value: str, what: str) -> str:
    if not _SEGMENT.match(value):
        raise ValueError(f"bad {what} {value!r}: a key segment of [a-z0-9_-.]")
    return value


@dataclass(frozen=True)
class Topic:
    name: str  # the registry name, also usable on the command line (`venus topic echo world`)
    rel: str  # key relative to the namespace, with {placeholders}
    type: type[m.Message]
    rate_hz: float  # nominal rate; 0 for sporadic (events, settings)
    publisher: str  # who publishes it
    doc: str
    latest_only: bool = True  # state (keep the newest) rather than events (keep every one)
    # the placeholders a caller fills in (a team that follows from the robot id is not one)
    params: tuple[str, ...] = field(init=False)
    placeholders: tuple[str, ...] = field(init=False)  # every placeholder of `rel`

    def __post_init__(self) -> None:
        found = tuple(_PLACEHOLDER.findall(self.rel))
        object.__setattr__(self, "placeholders", found)
        derived = TEAM in found and "robot" in found
        object.__setattr__(self, "params", tuple(p for p in found if not (derived and p == TEAM)))

    @property
    def team_scoped(self) -> bool:
        """The key sits in a team's subtree (`team/{team}/...`), not in the shared space."""
        return self.rel.startswith(TEAM_PREFIX)

    @property
    def short_rel(self) -> str:
        """The relative key without its team subtree (`robot/{robot}/cmd`): what people type."""
        return self.rel[len(TEAM_PREFIX):] if self.team_scoped else self.rel

    def _with_team(self, params: dict[str, str]) -> dict[str, str]:
        """`team` derived from `robot` when the topic has both and only the robot is given; a
        team that contradicts the robot's colour is refused."""
        if TEAM in self.placeholders and "robot" in self.placeholders and params.get("robot") not in (None, "*"):
            team = team_of(params["robot"])
            if params.get(TEAM, team) not in (team, "*"):
                raise ValueError(f"robot {params['robot']!r} belongs to team {team!r}, not {params[TEAM]!r}")
            params = {**params, TEAM: team}
        return params

    def key(self, namespace: str, **params: str) -> str:
        """The concrete key, e.g. `WORLD.key(ns)` or `ROBOT_CMD.key(ns, robot='blue-pink')`
        (-> `<ns>/team/blue/robot/blue-pink/cmd`: a robot's team comes from its id)."""
        params = self._with_team(params)
        missing = set(self.placeholders) - params.keys()
        if missing:
            raise KeyError(f"topic {self.name} needs {sorted(missing)}")
        values = {k: check_segment(str(v), k) for k, v in params.items()}
        return f"{check_namespace(namespace)}/{self.rel.format(**values)}"

    def pattern(self, namespace: str, **params: str) -> str:
        """A key expression for every instance: unfilled placeholders become `*`
        (`ROBOT_CMD.pattern(ns)` -> `<ns>/team/*/robot/*/cmd`)."""
        params = self._with_team(params)
        values = {p: params.get(p, "*") for p in self.placeholders}
        return f"{check_namespace(namespace)}/{self.rel.format(**values)}"

    def stale_after_s(self, periods: float = 5.0) -> float:
        """How old the newest sample may be before the input counts as stale."""
        return periods / self.rate_hz if self.rate_hz > 0 else float("inf")

    def match(self, namespace: str, key: str) -> dict[str, str] | None:
        """The placeholder values if `key` is an instance of this topic, else None. A team
        derived from the robot id is checked (a robot in another team's subtree is no
        instance) and left out, so the values give the same key back through `key()`."""
        found = _match(self.rel, namespace, key)
        if found is None:
            return None
        derived = TEAM in found and "robot" in found
        if derived and found[TEAM] != found["robot"].split("-", 1)[0]:
            return None
        if derived:
            del found[TEAM]
        return found


def _match(rel: str, namespace: str, key: str) -> dict[str, str] | None:
    parts = []
    for i, chunk in enumerate(_PLACEHOLDER.split(rel)):
        parts.append(f"(?P<{chunk}>[^/]+)" if i % 2 else re.escape(chunk))
    regex = "^" + re.escape(check_namespace(namespace) + "/") + "".join(parts) + "$"
    found = re.match(regex, key)
    return found.groupdict() if found else None


CAMERA_FRAME = Topic("camera_frame", "camera/{camera}/frame", m.CameraFrame, 30.0, "sim, camera",
                     "raw frames for vision (JPEG), from the simulator's renderer or a camera")
WORLD = Topic("world", "world", m.WorldState, 30.0, "vision",
              "the ball and four robots in pitch coordinates, every frame")
FEED = Topic("feed", "vision/feed", m.CameraFrame, 10.0, "vision",
             "annotated JPEG for monitors: spots circled, robots numbered, ghosts in blue")
VISION_CONTROL = Topic("vision_control", "vision/control", m.VisionControl, 0.0, "strategy, operator",
                       "undistort flag, thresholds, minimum areas, pitch geometry", latest_only=False)
TRUTH = Topic("truth", "sim/truth", m.GroundTruth, 30.0, "sim",
              "the simulator's exact poses, for accuracy checks")
REFEREE = Topic("referee", "referee", m.Referee, 10.0, "sim, referee",
                "score, match time and phase")
ROBOT_CMD = Topic("robot_cmd", "team/{team}/robot/{robot}/cmd", m.MotionCommand, 30.0, "strategy, teleop",
                  "motion commands for one robot; the gateway arbitrates by priority and lease",
                  latest_only=False)
ROBOT_STATUS = Topic("robot_status", "team/{team}/robot/{robot}/status", m.RobotStatus, 10.0, "arduino_gateway",
                     "link, counters, motor powers, ball sensor and who is in control")
STRATEGY_STATUS = Topic("strategy_status", "team/{team}/strategy/{robot}/status", m.StrategyStatus, 10.0,
                        "strategy", "state name, potential and action of one robot's strategy")
FIELD_MAP = Topic("field_map", "team/{team}/fieldmap/{robot}", m.FieldMap, 2.0, "fieldmap",
                  "potential and force over the pitch for one robot's current state")
HEARTBEAT = Topic("heartbeat", "team/{team}/heartbeat/{service}/{instance}", m.Heartbeat, 1.0, "every service",
                  "liveness and counters (received, dropped, errors) of one service instance")

VISION_CALIBRATION = Topic("vision_calibration", "vision/calibration", m.VisionCalibration, 0.0, "vision",
                           "vision's current thresholds, minimum areas and pitch geometry (set them with vision_control)")

SIM_BOARD = Topic("sim_board", "sim/board/{robot}", m.SimBoard, 1.0, "sim",
                  "one simulated robot's serial port (pty) for its gateway, and its board's health")
SIM_CONTROL = Topic("sim_control", "sim/control", m.SimControl, 0.0, "operator, tests",
                    "orders to the simulator: lift / put back / place a robot, place the ball, reset, kick-off",
                    latest_only=False)

TOPICS: tuple[Topic, ...] = (
    CAMERA_FRAME, WORLD, FEED, VISION_CONTROL, TRUTH, REFEREE,
    ROBOT_CMD, ROBOT_STATUS, STRATEGY_STATUS, FIELD_MAP, HEARTBEAT,
    VISION_CALIBRATION, SIM_BOARD, SIM_CONTROL,
)

# Liveliness tokens are not messages: one per running service instance, in the subtree of the
# team it logged in as (like its heartbeat).
ALIVE_REL = TEAM_PREFIX + "alive/{service}/{instance}"


def alive_key(namespace: str, service: str, instance: str, team: str = LAB_TEAM) -> str:
    return (f"{check_namespace(namespace)}/"
            + ALIVE_REL.format(team=check_segment(team, "team"), service=check_segment(service, "service"),
                               instance=check_segment(instance, "instance")))


def alive_pattern(namespace: str, team: str = "*") -> str:
    return f"{check_namespace(namespace)}/{ALIVE_REL.format(team=team, service='*', instance='*')}"


def parse_alive(namespace: str, key: str) -> dict[str, str] | None:
    """team, service and instance of a liveliness token's key, or None."""
    return _match(ALIVE_REL, namespace, key)


def team_pattern(namespace: str, team: str) -> str:
    """Every key in one team's subtree: what the lab router lets that team read and write."""
    return f"{check_namespace(namespace)}/{TEAM_PREFIX.format(team=check_segment(team, 'team'))}**"


def by_name(name: str) -> Topic:
    for t in TOPICS:
        if t.name == name:
            return t
    raise KeyError(name)


def resolve(namespace: str, key_or_name: str) -> tuple[Topic, str, dict[str, str]] | None:
    """A registry name (`world`), a relative key (`robot/blue-pink/cmd`, with or without its
    `team/blue/` subtree) or a full key -> topic.

    Returns (topic, key expression, placeholder values), or None when nothing matches.
    A name whose topic has placeholders resolves to the pattern over all its instances.
    """
    for t in TOPICS:
        if key_or_name == t.name:
            return t, t.pattern(namespace), {}
    ns = check_namespace(namespace)
    for candidate in (key_or_name, f"{ns}/{key_or_name.strip('/')}"):
        for t in TOPICS:
            params = t.match(namespace, candidate)
            if params is not None:
                return t, candidate, params
    for t in TOPICS:  # a team key typed without its subtree: the team follows from the robot id
        if t.team_scoped and TEAM not in t.params:
            params = _match(t.short_rel, namespace, f"{ns}/{key_or_name.strip('/')}")
            if params is not None:
                wild = any("*" in v or "$" in v for v in params.values())
                try:
                    return t, (t.pattern if wild else t.key)(namespace, **params), params
                except ValueError:
                    return None
    return None

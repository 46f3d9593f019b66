"""One strategy instance's configuration: a YAML file, then flags on top of it.

    robot: yellow-green          # team-marker of the robot this instance drives
    teammate: yellow-pink        # default: the other robot of the same team
    opponents: [blue-green, blue-pink]   # enemy 1 and enemy 2 of Table 2 (default: the other team)
    behaviour: venus             # venus (the state machine) or chaser (the simple opponent)
    planner: venus2              # venus2 (force at the robot -> velocity) or venus1 (grid automaton)
    defend: auto                 # left, right, or auto: the referee's sides, else the kick-off
    fields: {ball_amp: -0.36}    # any venus.fields.FieldParams value

Every key of `StrategyConfig` may be given; unknown keys, wrong types and out-of-range values
are refused with a one-line `ConfigError` that names the file and the key.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from venus.fields import FieldParams

TEAMS = ("yellow", "blue")
MARKERS = ("green", "pink")
ROBOTS = tuple(f"{t}-{m}" for t in TEAMS for m in MARKERS)


class ConfigError(ValueError):
    """A configuration that cannot be used; its message is one line for the user."""


@dataclass(frozen=True)
class StrategyConfig:
    robot: str = "yellow-green"
    teammate: str = ""  # "" = the other robot of the same team; "none" = playing alone
    opponents: tuple[str, ...] = ()  # () = the other team, green first
    behaviour: str = "venus"  # venus | chaser
    planner: str = "venus2"  # venus2 | venus1
    # quantised: rotate_deg / move_cm / grabber, as 3.4.2; drive: drive in and close; auto:
    # quantised unless an enemy is near the ball (no time for it)
    grab: str = "auto"
    defend: str = "auto"  # left | right | auto
    pitch: int = 0  # whose geometry (venus/pitches)
    boxes: str = "none"  # defence boxes with a field: none | ours | theirs | both (where rules forbid them)
    # predicates and thresholds (3.4.1, 3.4.2)
    safe_kick_deg: float = 12.0  # isSafeKick's angle for a shot
    safe_pass_deg: float = 12.0  # ... for a pass
    ball_range_m: float = 0.15  # hasBallInRange
    sensor_max_age_s: float = 0.5  # the light sensor's reading counts this long
    grab_potential: float = -4.0
    pass_block_potential: float = -12.0
    goal_block_potential: float = -14.0
    receive_potential: float = 6.0
    local_minimum_s: float = 2.0  # unsatisfied this long: the least important field goes
    # input checks
    world_rate_hz: float = 30.0  # the world's nominal rate
    stale_frames: float = 3.0  # older than this many frames: stop commanding
    # motion (schema units: m/s, rad/s)
    max_speed_mps: float = 1.0  # the robot's top speed straight ahead; the gateway scales down what it cannot do
    max_turn_rps: float = 3.0
    heading_gain: float = 4.0  # turn rate per radian of heading error [1/s]
    lease_ms: int = 250
    primitive_lease_ms: int = 3000
    grid_m: float = 0.2  # venus1: the squares
    # the spin kick as the robots do it (tests/strategy/test_calibration.py measures the sim's)
    kick_release_deg: float = 117.5  # ball's departure from the heading the spin started at
    kick_speed_mps: float = 1.1
    kick_range_m: float = 1.0  # shoot from no further than this from the goal
    aim_tolerance_deg: float = 6.0
    # holding the ball this long without a safe shot: a riskier one (twice as long: any kick; by our
    # own goal three times as long). Long: a held ball is carried to a shot, and a shot from afar only
    # gives the ball away (services/strategy/README.md, Figures)
    hold_shoot_s: float = 10.0
    fields: FieldParams = field(default_factory=FieldParams)

    def __post_init__(self) -> None:
        check(self)

    @property
    def team(self) -> str:
        return self.robot.split("-")[0]

    @property
    def mate(self) -> str | None:
        if self.teammate == "none":
            return None
        if self.teammate:
            return self.teammate
        marker = self.robot.split("-")[1]
        return f"{self.team}-{MARKERS[1 - MARKERS.index(marker)]}"

    @property
    def enemies(self) -> tuple[str, str]:
        if self.opponents:
            return tuple(self.opponents)  # type: ignore[return-value]
        other = TEAMS[1 - TEAMS.index(self.team)]
        return (f"{other}-green", f"{other}-pink")

    @property
    def stale_after_s(self) -> float:
        return self.stale_frames / self.world_rate_hz


CHOICES = {"behaviour": ("venus", "chaser"), "planner": ("venus2", "venus1"), "grab": ("auto", "quantised", "drive"),
           "defend": ("auto", "left", "right"), "boxes": ("none", "ours", "theirs", "both"), "pitch": (0, 1)}
POSITIVE = ("ball_range_m", "sensor_max_age_s", "local_minimum_s", "world_rate_hz", "stale_frames",
            "max_speed_mps", "max_turn_rps", "heading_gain", "lease_ms", "primitive_lease_ms", "grid_m",
            "kick_speed_mps", "kick_range_m", "aim_tolerance_deg", "hold_shoot_s")


def check(cfg: StrategyConfig) -> None:
    if cfg.robot not in ROBOTS:
        raise ConfigError(f"robot {cfg.robot!r} is not one of {', '.join(ROBOTS)}")
    if cfg.teammate not in ("", "none") and cfg.teammate not in ROBOTS:
        raise ConfigError(f"teammate {cfg.teammate!r} is not one of {', '.join(ROBOTS)} (or none)")
    if cfg.mate == cfg.robot:
        raise ConfigError("teammate is the robot itself")
    if cfg.opponents and (len(cfg.opponents) != 2 or any(o not in ROBOTS for o in cfg.opponents)):
        raise ConfigError(f"opponents must be two of {', '.join(ROBOTS)}, not {list(cfg.opponents)}")
    if cfg.robot in cfg.enemies or (cfg.mate and cfg.mate in cfg.enemies):
        raise ConfigError("opponents include the robot or its teammate")
    for name, allowed in CHOICES.items():
        if getattr(cfg, name) not in allowed:
            raise ConfigError(f"{name} must be one of {', '.join(map(str, allowed))}, not {getattr(cfg, name)!r}")
    for name in POSITIVE:
        value = getattr(cfg, name)
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{name} must be a positive number, not {value!r}")
    if not 0 < cfg.safe_kick_deg < 90 or not 0 < cfg.safe_pass_deg < 90:
        raise ConfigError("safe_kick_deg and safe_pass_deg must be between 0 and 90")
    if cfg.max_speed_mps > 5.0 or cfg.max_turn_rps > 50.0:
        raise ConfigError("max_speed_mps must be <= 5 and max_turn_rps <= 50 (MotionCommand's ranges)")


def _coerce(name: str, value: Any, default: Any, where: str) -> Any:
    """A YAML or flag value as the type of the field's default."""
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                return value.lower() in ("1", "true", "yes", "on")
            return bool(value)
        if isinstance(default, int) and not isinstance(default, bool):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            return int(value)
        if isinstance(default, float):
            if isinstance(value, bool):
                raise ValueError
            return float(value)
        if isinstance(default, tuple):
            if isinstance(value, str):
                value = [v.strip() for v in value.split(",") if v.strip()]
            if not isinstance(value, (list, tuple)):
                raise ValueError
            return tuple(str(v) for v in value)
        if isinstance(default, str):
            if not isinstance(value, (str, int)):
                raise ValueError
            return str(value)
    except (TypeError, ValueError):
        pass
    else:
        return value
    kind = type(default).__name__ if not isinstance(default, tuple) else "list"
    raise ConfigError(f"{where}{name}: expected {kind}, got {value!r}")


def _unknown(name: str, known: list[str], where: str) -> ConfigError:
    close = difflib.get_close_matches(name, known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ConfigError(f"{where}unknown key {name!r}{hint}")


def apply(cfg: StrategyConfig, values: dict[str, Any], where: str = "") -> StrategyConfig:
    """A copy of cfg with `values` (keys of StrategyConfig, `fields` a dict of FieldParams)."""
    known = {f.name: f for f in fields(StrategyConfig)}
    changes: dict[str, Any] = {}
    for name, value in values.items():
        name = str(name)
        if name.startswith("fields."):  # --set fields.ball_amp=-0.4
            value, name = {name[len("fields."):]: value}, "fields"
        if name not in known:
            raise _unknown(name, list(known), where)
        if name == "fields":
            if not isinstance(value, dict):
                raise ConfigError(f"{where}fields: expected a mapping of {', '.join(f.name for f in fields(FieldParams))}")
            fknown = {f.name for f in fields(FieldParams)}
            base = changes.get("fields", cfg.fields)
            fvals = {}
            for k, v in value.items():
                if k not in fknown:
                    raise _unknown(f"fields.{k}", [f"fields.{n}" for n in fknown], where)
                fvals[k] = _coerce(f"fields.{k}", v, getattr(base, k), where)
            changes["fields"] = dataclasses.replace(base, **fvals)
            continue
        changes[name] = _coerce(name, value, getattr(cfg, name), where)
    try:
        return dataclasses.replace(cfg, **changes)
    except ConfigError as exc:
        raise ConfigError(f"{where}{exc}") from None


def load(path: str | Path | None, overrides: dict[str, Any] | None = None) -> StrategyConfig:
    """The defaults, then the file (if any), then `overrides` (flags). Raises ConfigError."""
    cfg = StrategyConfig()
    if path:
        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text())
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read it: {exc.strerror or exc}") from None
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            at = f" at line {mark.line + 1}" if mark is not None else ""
            raise ConfigError(f"{p}: not valid YAML{at}: {getattr(exc, 'problem', None) or exc}") from None
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f"{p}: expected a mapping of settings, got {type(data).__name__}")
        cfg = apply(cfg, data, f"{p}: ")
    if overrides:
        cfg = apply(cfg, overrides)
    return cfg


def parse_set(items: list[str] | None) -> dict[str, Any]:
    """`--set key=value` items -> a dict (values parsed as YAML scalars)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            out[key.strip()] = value
    return out

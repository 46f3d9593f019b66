"""Keyboard teleop's pure core: keys and operator commands -> MotionCommands, with a deadman.

The key layout is teleop_twist_keyboard's, so a ROS user is at home::

    u i o        forward-left, forward, forward-right   (turning)
    j k l        turn left, stop, turn right
    m , .        back-right, back, back-left
    U I O / J K L / M < >   the same with shift: holonomic strafing instead of turning
    q/z  all speeds x1.1 / x0.9   w/x  linear only   e/c  angular only
    tab  toggle holonomic mode for the lower-case keys
    space or k   stop          r  release control (hand the robot back)
    :    an operator command of the original prompt (f CM, c DEG, o, g, ee, query_ball, s)

Terminals report no key release, so a moving command carries a lease: long enough for the first
press to reach the terminal's auto-repeat (`first_lease_s`), then `repeat_lease_s` (about 200 ms)
refreshed by every repeat. When the keys stop, the lease lapses at the gateway, and the core
also sends an explicit stop. While it holds control it refreshes a stop at `hold_period_s`, so
a lower-priority source (the strategy) cannot move the robot until the operator releases it
(`r` sends an explicit release, acknowledged in RobotStatus.released).
An operator primitive (`:f 30`, `:c 90`, a kick, the grabber) runs to its end: its lease covers
the longest it can take (`primitive_lease_s`), and no holding stop is sent meanwhile; any key
pressed in between (a move, a stop, another command) replaces it at once.
Units: speeds in m/s and turn rates in rad/s, true ones (the gateway mixes through the robot's
drive description), times in seconds of a monotonic clock.
"""
from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, field

from schemas.messages import PRIORITY_TELEOP, MotionCommand, now_ns

# (forward, left, turn): forward/back, strafe left/right, anticlockwise turn, each -1..1
MOVE_KEYS: dict[str, tuple[int, int, int]] = {
    "i": (1, 0, 0), "o": (1, 0, -1), "j": (0, 0, 1), "l": (0, 0, -1),
    "u": (1, 0, 1), ",": (-1, 0, 0), ".": (-1, 0, 1), "m": (-1, 0, -1),
    "I": (1, 0, 0), "O": (1, -1, 0), "J": (0, 1, 0), "L": (0, -1, 0),
    "U": (1, 1, 0), "<": (-1, 0, 0), ">": (-1, -1, 0), "M": (-1, 1, 0),
}
# In holonomic mode the lower-case keys strafe as their shifted forms do.
HOLONOMIC = {k: MOVE_KEYS[k.upper() if k.isalpha() else {",": "<", ".": ">"}[k]] for k in "uiojlm,."}
SPEED_KEYS: dict[str, tuple[float, float]] = {
    "q": (1.1, 1.1), "z": (0.9, 0.9), "w": (1.1, 1.0), "x": (0.9, 1.0), "e": (1.0, 1.1), "c": (1.0, 0.9),
}
STOP_KEYS = {"k", " "}
RELEASE_KEY = "r"
MODE_KEY = "\t"
COMMAND_KEY = ":"
HELP_KEYS = {"h", "?"}

HELP = __doc__.split("::", 1)[1].split("Terminals report", 1)[0].rstrip()

OPERATOR_HELP = """operator commands (after `:`):
  f CM      forward CM centimetres (negative: back)    c DEG   rotate DEG degrees clockwise
  o         open the grabber                            g       grab (close the grabber)
  ee        spin kick (ee ccw: anticlockwise)           query_ball   ask the ball sensor
  s         stop"""


@dataclass
class TeleopConfig:
    source: str = "teleop"
    priority: int = PRIORITY_TELEOP
    speed: float = 0.3  # m/s at full key deflection
    turn: float = 1.5  # rad/s
    max_speed: float = 1.5
    max_turn: float = 6.0
    first_lease_s: float = 0.6  # covers the terminal's auto-repeat delay
    repeat_lease_s: float = 0.2  # the deadman once keys repeat
    hold_period_s: float = 0.2  # refresh of the holding stop
    hold_lease_s: float = 0.4
    primitive_lease_s: float = 1.0  # a primitive's lease: this, plus the time its amount can take
    primitive_slowest_mps: float = 0.1  # at the very least (the default robot does 0.78 m/s)
    primitive_slowest_dps: float = 45.0  # degrees a second, at the very least (it does 270)

    def primitive_lease(self, move_cm: float = 0.0, rotate_deg: float = 0.0) -> float:
        """How long a primitive may take at the very slowest, so its lease outlasts it [s]."""
        return (self.primitive_lease_s + abs(move_cm) / 100.0 / self.primitive_slowest_mps
                + abs(rotate_deg) / self.primitive_slowest_dps)


@dataclass
class Teleop:
    config: TeleopConfig = field(default_factory=TeleopConfig)
    speed: float = 0.0
    turn: float = 0.0
    holonomic: bool = False
    in_control: bool = False
    motion: tuple[int, int, int] = (0, 0, 0)
    last_key_s: float = -math.inf
    lease_until_s: float = -math.inf
    last_sent_s: float = -math.inf
    seq: int = 0
    message: str = ""
    primitive_until_s: float = -math.inf  # a primitive runs until then (no holding stop before)

    def __post_init__(self) -> None:
        self.speed = self.config.speed
        self.turn = self.config.turn

    # -- commands
    def _cmd(self, now_s: float, lease_s: float, **fields) -> MotionCommand:
        self.seq += 1
        self.last_sent_s = now_s
        self.primitive_until_s = -math.inf  # whatever is sent replaces a running primitive
        return MotionCommand(stamp_ns=now_ns(), source=self.config.source, priority=self.config.priority,
                             lease_ms=int(round(lease_s * 1000)), seq=self.seq, **fields)

    def stop(self, now_s: float, lease_s: float | None = None) -> MotionCommand:
        self.motion = (0, 0, 0)
        self.lease_until_s = -math.inf
        return self._cmd(now_s, self.config.hold_lease_s if lease_s is None else lease_s, stop=True)

    def _move(self, now_s: float, lease_s: float) -> MotionCommand:
        fwd, left, rot = self.motion
        self.lease_until_s = now_s + lease_s
        direction = math.atan2(left, fwd) if (fwd or left) else 0.0
        speed = self.speed * min(1.0, math.hypot(fwd, left))
        return self._cmd(now_s, lease_s, direction=direction, speed=speed, turn_rate=self.turn * rot)

    # -- input
    def on_key(self, key: str, now_s: float) -> list[MotionCommand]:
        """One key press (or auto-repeat); returns the commands to publish."""
        self.message = ""
        if key in MOVE_KEYS:
            motion = (HOLONOMIC if self.holonomic and key in HOLONOMIC else MOVE_KEYS)[key]
            repeat = motion == self.motion and now_s <= self.lease_until_s
            self.motion = motion
            self.in_control = True
            self.last_key_s = now_s
            return [self._move(now_s, self.config.repeat_lease_s if repeat else self.config.first_lease_s)]
        if key in SPEED_KEYS:
            ks, kt = SPEED_KEYS[key]
            self.speed = min(self.config.max_speed, self.speed * ks)
            self.turn = min(self.config.max_turn, self.turn * kt)
            self.message = f"speed {self.speed:.2f} m/s, turn {self.turn:.2f} rad/s"
            return []
        if key == MODE_KEY:
            self.holonomic = not self.holonomic
            self.message = "holonomic mode" if self.holonomic else "turning mode"
            return []
        if key in HELP_KEYS:
            self.message = "help"
            return []
        if key == RELEASE_KEY:
            return self.release(now_s)
        # k, space, and any key that is not bound: stop (as teleop_twist_keyboard does)
        self.in_control = True
        if key not in STOP_KEYS:
            self.message = f"unbound key {key!r}: stop"
        return [self.stop(now_s)]

    def release(self, now_s: float) -> list[MotionCommand]:
        """Hand control back at once (MotionCommand.release): the next live source takes over,
        or, with none, the robot stops."""
        if not self.in_control:
            return []
        self.in_control = False
        self.motion = (0, 0, 0)
        self.lease_until_s = -math.inf
        self.message = "control released"
        return [self._cmd(now_s, 0.0, release=True)]

    def _primitive(self, now_s: float, spin_deg: float = 0.0, **fields) -> MotionCommand:
        """A primitive with a lease that outlasts it (spin_deg: the turn it makes besides rotate_deg)."""
        lease = self.config.primitive_lease(fields.get("move_cm", 0.0), fields.get("rotate_deg", 0.0) + spin_deg)
        cmd = self._cmd(now_s, lease, **fields)
        self.primitive_until_s = now_s + lease
        return cmd

    def tick(self, now_s: float) -> list[MotionCommand]:
        """Call often (every 20 ms or so): the deadman and the holding refresh."""
        if self.motion != (0, 0, 0) and now_s > self.lease_until_s:
            return [self.stop(now_s)]  # keys stopped repeating: the deadman
        if now_s < self.primitive_until_s:
            return []  # a primitive runs to its end under its own lease
        if self.in_control and self.motion == (0, 0, 0) and now_s - self.last_sent_s >= self.config.hold_period_s:
            return [self._cmd(now_s, self.config.hold_lease_s, stop=True)]
        return []

    def operator(self, line: str, now_s: float) -> list[MotionCommand]:
        """An operator command of the original prompt; a bad one gets a message and a stop."""
        try:
            words = shlex.split(line)
        except ValueError as exc:
            words, self.message = [], f"bad command: {exc}"
        if not words:
            return []
        verb, args = words[0].lower(), words[1:]
        self.in_control = True
        self.motion = (0, 0, 0)
        try:
            if verb == "f" and len(args) == 1:
                cm = float(args[0])
                if not -500 <= cm <= 500:
                    raise ValueError("between -500 and 500 cm")
                self.message = f"forward {cm:g} cm"
                return [self._primitive(now_s, move_cm=cm)]
            if verb == "c" and len(args) == 1:
                deg = float(args[0])
                if not -3600 <= deg <= 3600:
                    raise ValueError("between -3600 and 3600 degrees")
                self.message = f"rotate {deg:g} degrees clockwise"
                return [self._primitive(now_s, rotate_deg=-deg)]  # the message's angles are anticlockwise
            if verb in ("o", "open") and not args:
                self.message = "open the grabber"
                return [self._primitive(now_s, grabber="open")]
            if verb in ("g", "grab") and not args:
                self.message = "grab"
                return [self._primitive(now_s, grabber="close")]
            if verb in ("ee", "kick") and len(args) <= 1:
                way = "anticlockwise" if args and args[0] in ("ccw", "acw", "anticlockwise", "left") else "clockwise"
                self.message = f"spin kick {way}"
                return [self._primitive(now_s, spin_deg=180.0, kick=way)]  # ~200 encoder units of spin
            if verb == "query_ball" and not args:
                self.message = "asking the ball sensor"
                return [self._cmd(now_s, self.config.hold_lease_s, stop=True, query_ball=True)]
            if verb in ("s", "stop") and not args:
                self.message = "stop"
                return [self.stop(now_s)]
        except ValueError as exc:
            self.message = f"bad command {line!r}: {exc}; stop"
            return [self.stop(now_s)]
        self.message = f"unknown command {line!r}; stop (`:help` lists them)" if verb != "help" else "help"
        return [self.stop(now_s)]

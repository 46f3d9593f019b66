"""The serial protocol's line codec: command lines out, one-byte replies in.

Everything the codec knows about the protocol (command letters, which carry seq and checksum,
parameter ranges, reply codes, the CRC-8 line check) comes from schemas/protocol/protocol.json;
there is no second copy here.

Two wire formats:
- the original (SDP 2016): `CMD seq checksum params...\r`, checksum = sum of |params after it|;
- Venus CRC mode (switched on with `H 1`): the same line plus ` *HH`, a CRC-8/SMBUS of the line
  body before the space in front of the `*`.

The CRC-8 catches every single changed byte, but a *dropped* byte (a lost `-` flips a power's
sign and leaves the original checksum intact) escapes it one time in 256. So `encode` hardens
each CRC line: among equivalent spellings (motor pairs in another order, one or two leading
spaces) it picks one whose every sign-flipping deletion (one or two `-` lost, with or without a
leading space lost too) changes the CRC. Those lines are then rejected by the board for certain.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import schemas

PROTOCOL_JSON = Path(schemas.__file__).resolve().parent / "protocol" / "protocol.json"


class ProtocolError(ValueError):
    """A command that the protocol cannot carry (unknown letter, wrong count, out of range)."""


@dataclass(frozen=True)
class CommandSpec:
    letter: str
    name: str
    seq: str  # "required", "none" or "optional"
    params: tuple[str, ...]  # value kinds of the fixed parameters
    pairs: bool
    last_optional: bool

    @property
    def state_changing(self) -> bool:
        return self.seq == "required"


@dataclass(frozen=True)
class Spec:
    """protocol.json, typed."""

    baud: int
    bits_per_byte: int
    line_max: int
    seq_modulo: int
    commands: dict[str, CommandSpec]
    values: dict[str, tuple[int, int]]
    replies: dict[str, str]  # code -> name
    pair_min: int
    pair_max: int
    crc_poly: int
    crc_init: int
    crc_check: int
    drive_motors: tuple[int, ...]
    grabber_motor: int
    motor_count: int
    watchdog_default_ms: int

    def reply(self, name: str) -> bytes:
        for code, n in self.replies.items():
            if n == name:
                return code.encode()
        raise KeyError(name)


@lru_cache(maxsize=None)
def load_spec(path: str | None = None) -> Spec:
    raw = json.loads(Path(path or PROTOCOL_JSON).read_text())
    framing = raw["serial"]["framing"]  # e.g. "8N1": start bit + data + stop bits
    bits = 1 + int(framing[0]) + int(framing[2]) + (0 if framing[1] == "N" else 1)
    commands = {
        c["letter"]: CommandSpec(c["letter"], c["name"], c["seq"], tuple(c["params"]), bool(c["pairs"]),
                                 bool(c.get("last_optional", False)))
        for c in raw["commands"]
    }
    values = {k: (v["min"], v["max"]) for k, v in raw["values"].items()}
    values["motor"] = values.get("motor", (0, raw["motors"]["count"] - 1))
    return Spec(
        baud=int(raw["serial"]["baud"]), bits_per_byte=bits, line_max=int(raw["line"]["max_chars"]),
        seq_modulo=int(raw["seq"]["modulo"]), commands=commands, values=values,
        replies={r["code"]: r["name"] for r in raw["replies"]},
        pair_min=int(raw["pair"]["min"]), pair_max=int(raw["pair"]["max"]),
        crc_poly=int(raw["crc"]["poly"]), crc_init=int(raw["crc"]["init"]), crc_check=int(raw["crc"]["check"]),
        drive_motors=tuple(raw["motors"]["drive"]), grabber_motor=int(raw["motors"]["grabber"]),
        motor_count=int(raw["motors"]["count"]), watchdog_default_ms=int(raw["watchdog"]["default_ms"]),
    )


# --------------------------------------------------------------------------- CRC-8


@lru_cache(maxsize=None)
def _crc_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


def crc8(data: bytes, poly: int = 0x07, init: int = 0) -> int:
    """CRC-8 (MSB first, no reflection, no final xor); CRC-8/SMBUS with the defaults."""
    table = _crc_table(poly)
    crc = init
    for b in data:
        crc = table[crc ^ b]
    return crc


# --------------------------------------------------------------------------- lines


@dataclass(frozen=True)
class Line:
    """One encoded line and what it means."""

    data: bytes  # with the terminator
    letter: str
    seq: int | None  # None for queries and the handshake
    params: tuple[int, ...]  # after seq and checksum
    state_changing: bool

    def wire_s(self, spec: Spec) -> float:
        """Time the line takes on the wire, seconds."""
        return len(self.data) * spec.bits_per_byte / spec.baud


class Codec:
    """Encode commands for one board, in the original format or in CRC mode."""

    def __init__(self, spec: Spec | None = None, crc: bool = False, harden: bool = True) -> None:
        self.spec = spec or load_spec()
        self.crc = crc
        self.harden = harden

    # -- checks
    def check(self, letter: str, params: tuple[int, ...], seq: int | None) -> CommandSpec:
        """Raise ProtocolError unless the board would accept this command as it stands."""
        spec = self.spec
        cmd = spec.commands.get(letter)
        if cmd is None:
            raise ProtocolError(f"unknown command letter {letter!r}")
        if not all(isinstance(p, int) and not isinstance(p, bool) for p in params):
            raise ProtocolError(f"{letter}: parameters must be integers, not {params!r}")
        nfixed = len(cmd.params)
        fixed = params[:nfixed]
        if cmd.pairs:
            rest = params[nfixed:]
            if len(rest) % 2 or not spec.pair_min <= len(rest) // 2 <= spec.pair_max:
                raise ProtocolError(f"{letter}: needs {nfixed} parameters and "
                                    f"{spec.pair_min}..{spec.pair_max} (motor power) pairs, got {params!r}")
            motors = rest[0::2]
            if len(set(motors)) != len(motors):
                raise ProtocolError(f"{letter}: motor listed twice in {params!r}")
            for m, p in zip(rest[0::2], rest[1::2]):
                self._range("motor", m, letter)
                self._range("power", p, letter)
        elif len(params) != nfixed and not (cmd.last_optional and len(params) == nfixed - 1):
            raise ProtocolError(f"{letter}: needs {nfixed} parameters, got {params!r}")
        for kind, v in zip(cmd.params, fixed):
            self._range(kind, v, letter)
        if cmd.seq == "required" and seq is None:
            raise ProtocolError(f"{letter}: changes state and needs a seq")
        if seq is not None:
            if cmd.seq == "none":
                raise ProtocolError(f"{letter}: carries no seq")
            self._range("seq", seq, letter)
        return cmd

    def _range(self, kind: str, v: int, letter: str) -> None:
        lo, hi = self.spec.values[kind]
        if not lo <= v <= hi:
            raise ProtocolError(f"{letter}: {kind} {v} outside {lo}..{hi}")

    # -- encoding
    def encode(self, letter: str, params: tuple[int, ...] = (), seq: int | None = None,
               crc: bool | None = None) -> Line:
        """The line for a command; `crc` overrides the codec's mode for this one line (the
        handshake carries its token whatever mode the board is in)."""
        params = tuple(params)
        cmd = self.check(letter, params, seq)
        use_crc = self.crc if crc is None else crc
        if seq is not None:
            head = (seq, sum(abs(p) for p in params))
        else:
            head = ()
        bodies = [_body(letter, head, params)]
        if use_crc and self.harden:
            bodies = self._candidates(letter, head, params, cmd)
        data = None
        for body in bodies:
            data = body
            if not use_crc or not self.harden or self._hard(body):
                break
        if use_crc:
            data = data + b" *%02X" % crc8(data, self.spec.crc_poly, self.spec.crc_init)
        data += b"\r"
        if len(data) - 1 > self.spec.line_max:
            raise ProtocolError(f"{letter}: line of {len(data) - 1} characters, the board takes {self.spec.line_max}")
        return Line(data, letter, seq, params, cmd.state_changing)

    def _candidates(self, letter: str, head: tuple, params: tuple[int, ...], cmd: CommandSpec):
        nfixed = len(cmd.params)
        fixed, rest = params[:nfixed], params[nfixed:]
        pairs = list(zip(rest[0::2], rest[1::2])) if cmd.pairs else []
        orders = itertools.islice(itertools.permutations(pairs), 24) if len(pairs) > 1 else [pairs]
        for lead in (b"", b" ", b"  "):
            for order in orders if lead == b"" else [pairs]:
                flat = fixed + tuple(v for pair in order for v in pair)
                yield lead + _body(letter, head, flat)

    def _hard(self, body: bytes) -> bool:
        """True if every sign-flipping deletion of one or two bytes changes the CRC."""
        minus = [i for i, b in enumerate(body) if b == 0x2D]
        if not minus:
            return True
        lead = [i for i, b in enumerate(body) if b == 0x20 and i < len(body) - len(body.lstrip(b" ")) ]
        poly, init = self.spec.crc_poly, self.spec.crc_init
        good = crc8(body, poly, init)
        drops = [(i,) for i in minus] + list(itertools.combinations(minus, 2))
        drops += [(j, i) for j in lead for i in minus]
        for drop in drops:
            mutated = bytes(b for k, b in enumerate(body) if k not in drop)
            if crc8(mutated, poly, init) == good:
                return False
        return True


def _body(letter: str, head: tuple, params: tuple[int, ...]) -> bytes:
    return " ".join([letter, *map(str, head), *map(str, params)]).encode("ascii")


def reply_name(spec: Spec, byte: int) -> str | None:
    """The reply's name ('done', 'no', ...) or None for a byte that is no reply code."""
    return spec.replies.get(chr(byte)) if byte < 128 else None

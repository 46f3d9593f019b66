"""The serial protocol's line codec: command lines out, one-byte replies in.

Everything the codec knows about the protocol (command letters, which carry seq and checksum,
parameter ranges, reply codes, the CRC-8 line check) comes from schemas/protocol/protocol.json;
there is no second copy here.

Two wire formats:
- the original (SDP 2016): `CMD seq checksum params...\r`, checksum = sum of |params after it|;
- Venus CRC mode (switched on with `H 1`): the same line plus ` *HH`, a CRC-8/SMBUS of the line
  body before the space in front of the `*`.

The legacy checksum cannot see a sign (|-50| = |50|), so a dropped `-` is caught by the CRC-8
alone, and any second change that leaves the command as it was (a doubled space, "0" doubled,
a leading space lost or doubled, a `-` turned into `0`) or one digit of the ` *HH` token changed
to match gave a flipped sign a 1-in-256 (or 1-in-46,000) chance to run: 1.5 copies in 10^6
under 5 % byte drops, 1 % corruption and 1 % doubled bytes, one wrong command in about 10^4 over
such a radio. Two things close that:
- in CRC mode the board refuses (`C`) a line not spelt canonically (one space between tokens,
  at most two in front, numbers without a zero in front): a change of spacing or of a number's
  spelling is damage, not the same command;
- `encode` spells each CRC line, among equivalent spellings (motor pairs in another order, one
  or two leading spaces), as one whose likely sign flips (any set of lost `-`, with or without
  a leading space lost or doubled) all change the CRC, and change both of its hex digits, so no
  single changed token digit can mend it (`sign_flip_risk`: the least risk wins, the first
  spelling with none at once).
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
        data, risk = None, None
        for body in bodies:
            r = sign_flip_risk(body, self.spec.crc_poly, self.spec.crc_init) if use_crc and self.harden else 0.0
            if risk is None or r < risk:
                data, risk = body, r
            if not r:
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


# The radio the spelling is chosen for (the fault bench's model): a byte lost, changed, doubled.
P_DROP, P_CORRUPT, P_DUP = 0.05, 0.01, 0.01
LEAD_MAX = 2  # leading spaces a canonical line may have (the board refuses more in CRC mode)
FLIPS_MAX = 3  # lost '-' considered together (4 at 5 %: 6e-6, below the rest)
# A changed token digit mends a CRC whose change is confined to that digit: it must be changed
# (P_CORRUPT) into the one right character (of 255; a letter counts in either case).
P_MEND = P_CORRUPT * 1.5 / 255


def sign_flip_risk(body: bytes, poly: int = 0x07, init: int = 0) -> float:
    """Relative chance that damage flipping a sign of this CRC line's body passes its CRC-8.

    Every set of lost `-` (up to FLIPS_MAX), alone or with a leading space lost or doubled (the
    only changes a canonical line survives), weighted by its probability: all of it if the CRC
    comes out the same, P_MEND of it if it differs in one hex digit only; 0 means every likely
    sign flip is refused for certain."""
    minus = [i for i, b in enumerate(body) if b == 0x2D]
    if not minus:
        return 0.0
    lead = len(body) - len(body.lstrip(b" "))
    leads = [(b"", 1.0)]
    if lead:
        leads.append((b"-", P_DROP))  # one leading space lost
        if lead < LEAD_MAX:
            leads.append((b"+", P_DUP))  # one doubled
    table = _crc_table(poly)
    prefix = [init]  # prefix[i]: the CRC of body[:i]
    for b in body:
        prefix.append(table[prefix[-1] ^ b])
    good = prefix[-1]
    risk = 0.0
    for k in range(1, min(len(minus), FLIPS_MAX) + 1):
        for drop in itertools.combinations(minus, k):
            for change, p_lead in leads:
                if change == b"+":  # a space doubled in front: nothing of the prefix is shared
                    crc, start, skip = table[init ^ 0x20], 0, drop
                elif change == b"-":  # the first space lost, as if it were one more deletion
                    crc, start, skip = init, 1, drop
                else:
                    crc, start, skip = prefix[drop[0]], drop[0], drop
                for i in range(start, len(body)):
                    if i not in skip:
                        crc = table[crc ^ body[i]]
                diff = crc ^ good
                if diff == 0:
                    risk += P_DROP ** k * p_lead
                elif not diff & 0x0F or not diff & 0xF0:
                    risk += P_DROP ** k * p_lead * P_MEND
    return risk


def _body(letter: str, head: tuple, params: tuple[int, ...]) -> bytes:
    return " ".join([letter, *map(str, head), *map(str, params)]).encode("ascii")


def reply_name(spec: Spec, byte: int) -> str | None:
    """The reply's name ('done', 'no', ...) or None for a byte that is no reply code."""
    return spec.replies.get(chr(byte)) if byte < 128 else None

"""The serial protocol between the PC and the robot's Arduino, as data.

protocol.json (commands, reply codes, value ranges, CRC parameters) and vectors.json (shared
test vectors) are the one source of truth: the firmware's reply-code header is generated from
protocol.json and checked against it, and its gtest runner plays vectors.json, as the Python
tests do. This module only loads them.

    from schemas import protocol
    protocol.REPLIES["D"]          -> "done"
    protocol.REPLY["too_long"]     -> b"L"
    protocol.COMMANDS["M"]["seq"]  -> "required"
    protocol.crc8(b"123456789")    -> 0xF4
    protocol.with_crc("S 3 0")     -> "S 3 0 *F0"   (CRC-8/SMBUS of the body, see README.md)
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
PROTOCOL_PATH = HERE / "protocol.json"
VECTORS_PATH = HERE / "vectors.json"

PROTOCOL: dict[str, Any] = json.loads(PROTOCOL_PATH.read_text())
VECTORS: dict[str, Any] = json.loads(VECTORS_PATH.read_text())

REPLIES: dict[str, str] = {r["code"]: r["name"] for r in PROTOCOL["replies"]}
REPLY: dict[str, bytes] = {r["name"]: r["code"].encode() for r in PROTOCOL["replies"]}
COMMANDS: dict[str, dict[str, Any]] = {c["letter"]: c for c in PROTOCOL["commands"]}
VALUES: dict[str, tuple[int, int]] = {k: (v["min"], v["max"]) for k, v in PROTOCOL["values"].items()}
LINE_MAX: int = PROTOCOL["line"]["max_chars"]
JOB_SLOTS: int = PROTOCOL["jobs"]["slots"]
WATCHDOG_DEFAULT_MS: int = PROTOCOL["watchdog"]["default_ms"]


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS (poly 0x07, init 0, MSB first, no final xor) of data."""
    crc = PROTOCOL["crc"]["init"]
    poly = PROTOCOL["crc"]["poly"]
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def with_crc(body: str) -> str:
    """The line body with its CRC token appended (no terminator)."""
    return "%s *%02X" % (body, crc8(body.encode("latin-1")))


def line(letter: str, seq: int | None = None, *params: int, crc: bool = False) -> str:
    """A command line without terminator: `CMD seq checksum params...`, or `CMD params...` when
    seq is None (queries). checksum = sum of |params|."""
    if seq is None:
        text = " ".join([letter, *map(str, params)])
    else:
        text = " ".join([letter, str(seq), str(sum(abs(p) for p in params)), *map(str, params)])
    return with_crc(text) if crc else text

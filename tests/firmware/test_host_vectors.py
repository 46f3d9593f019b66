"""The shared protocol vectors (schemas/protocol/vectors.json) against the real venus_host, through
its pty with pyserial and its side channel, at real time (--speed 1).

The firmware's gtest plays the same vectors on the core with an exact clock; this test proves the
host shell (pty, side channel, emulated boards) adds nothing and loses nothing. Every step's
events must match exactly: an empty list means nothing may happen."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "host"))
from host_board import BUS_WORDS, HostBoard, build_host  # noqa: E402

from schemas import protocol  # noqa: E402

QUIET_S = 0.03   # after the expected events: time for an unexpected extra one to show up


@pytest.fixture(scope="module", autouse=True)
def built():
    build_host()


class Robot:
    """venus_host with its port open, boot done, events counted from a mark."""

    def __init__(self) -> None:
        self.board = HostBoard().start()
        mark = self.board.mark()
        self.port = self.board.open_serial(timeout_s=1.0)
        self.board.wait_event("reset", since=mark)
        self.board.wait_event("i2c", lambda e: e.args[0] == "57", since=mark)
        self.mark = self.board.mark()

    def take(self, n_expected: int, timeout_s: float = 1.0) -> list[str]:
        got = self.board.wait_count(BUS_WORDS, n_expected, self.mark, timeout_s)
        if len(got) <= n_expected:
            time.sleep(QUIET_S)
        got = self.board.since(self.mark, BUS_WORDS)
        self.mark += len(self.board.since(self.mark))
        return [e.text for e in got]

    def close(self) -> None:
        self.board.stop()


@pytest.fixture
def robot():
    r = Robot()
    yield r
    r.close()


CASES = protocol.VECTORS["cases"]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_shared_vector(robot, case):
    for i, step in enumerate(case["steps"]):
        where = f"{case['name']} step {i}: {step}"
        want = step["events"]
        if "send" in step:
            robot.port.write(step["send"].encode("latin-1"))
            reply = robot.port.read(len(step["reply"])) if step["reply"] else b""
            time.sleep(QUIET_S if not step["reply"] else 0)
            reply += robot.port.read(robot.port.in_waiting)
            assert reply.decode("latin-1") == step["reply"], where
        elif "wait_ms" in step:
            time.sleep(step["wait_ms"] / 1000)
        elif "enc" in step:
            robot.board.send("enc " + " ".join(str(c) for c in step["enc"]))
            time.sleep(0.02)
        elif "light" in step:
            robot.board.send(f"light {step['light']}")
            time.sleep(0.05)   # stdin and the pty are two channels: let the order settle
        else:
            pytest.fail(f"unknown step {step}")
        assert robot.take(len(want)) == want, where


def test_every_reply_code_and_command_is_covered():
    """The vectors exercise every reply the firmware can give on the host and every command."""
    replies = set("".join(s["reply"] for c in CASES for s in c["steps"] if "send" in s))
    # E needs a silent I2C device; venus_host's boards always answer (gtest covers E).
    assert replies == set(protocol.REPLIES) - {"E"}
    letters = {s["send"].split()[0] for c in CASES for s in c["steps"]
               if "send" in s and s["send"].strip() and s["reply"] in ("D", "N", "X")}
    assert set(protocol.COMMANDS) <= letters


def test_firmware_reply_header_matches_protocol_json():
    """firmware/src/proto_codes.h is generated from protocol.json; fail when they drift."""
    import subprocess

    gen = ROOT / "firmware" / "tools" / "gen_protocol.py"
    header = ROOT / "firmware" / "src" / "proto_codes.h"
    r = subprocess.run([sys.executable, str(gen), "check", str(header)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = header.read_text()
    for rep in protocol.PROTOCOL["replies"]:
        assert f"#define PROTO_REPLY_{rep['name'].upper()} '{rep['code']}'" in text

"""The link as the PCs see it through venus_host: the original PC software driving it unchanged,
duplicates, garbage, bursts, and CRC mode."""
from __future__ import annotations

import random
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "host"))
from host_board import HostBoard, build_host  # noqa: E402

from schemas import protocol  # noqa: E402

REPLY_CODES = set(protocol.REPLIES)


@pytest.fixture(scope="module", autouse=True)
def built():
    build_host()


@pytest.fixture
def robot():
    board = HostBoard().start()
    board.open_serial(timeout_s=1.0)
    board.wait_event("i2c", lambda e: e.args[0] == "57")
    yield board
    board.stop()


class OriginalPc:
    """The SDP 2016 PC side: clear the input, write the line, wait 0.3 s for D or N, resend the
    same line until one comes. drop_first_replies simulates replies lost on the radio."""

    def __init__(self, port, drop_first_replies: int = 0) -> None:
        self.port = port
        self.seq = 0
        self.drop = drop_first_replies
        self.writes = 0

    def _exchange(self, line: str) -> str:
        while True:
            self.port.reset_input_buffer()
            self.port.write((line + "\r").encode())
            self.writes += 1
            self.port.timeout = 0.3
            got = self.port.read(1).decode()
            if got and self.drop > 0:
                self.drop -= 1
                continue
            if got in ("D", "N"):
                return got

    def command(self, letter: str, *params: int) -> str:
        self.seq = (self.seq + 1) % 10
        return self._exchange(protocol.line(letter, self.seq, *params))

    def query(self, letter: str, *params: int) -> str:
        return self._exchange(protocol.line(letter, None, *params))


def test_the_original_pc_software_drives_it_unchanged(robot):
    """What the original PC relied on (issue #12 item 7): its wait for a move's end (it resends I
    every 0.3 s until a D comes: the board stays silent while a motor runs, and each I feeds the
    watchdog), S, power 0 written as a run at 0, queries."""
    pc = OriginalPc(robot.port)
    mark = robot.mark()
    assert pc.query("H") == "D"
    assert pc.command("M", 1000, 0, 50, 1, 50) == "D"
    t0 = time.monotonic()
    assert pc.query("I") == "D"          # blocks until the move has ended, as on the original
    assert time.monotonic() - t0 >= 0.9 and pc.writes >= 2 + 3
    floats = robot.since(mark, {"float"})
    assert [e.args for e in floats] == [["0"], ["1"]]
    writes = pc.writes
    assert pc.command("T", 42) == "D"
    robot.send("light 90")
    time.sleep(0.05)   # stdin and the pty are two channels: let the order settle
    assert pc.query("A", 50) == "D"
    assert pc.query("A", 95) == "N"
    assert pc.command("V", 2, 30, 3, 0) == "D"
    assert pc.query("Y", 3) == "D"       # power 0: stopped
    assert pc.command("S") == "D"
    assert pc.query("Y", 2) == "D"
    robot.wait_event("stopall", since=mark)   # the reply comes first, the motor order right after
    texts = [e.text for e in robot.since(mark, {"motor", "float", "stopall", "i2c"})]
    assert texts == ["motor 0 50", "motor 1 50", "float 0", "float 1", "i2c 69 2a",
                     "motor 2 30", "motor 3 0", "stopall"]
    assert pc.writes - writes == 7   # one write per exchange once nothing runs: nothing was resent


def test_lost_replies_make_the_original_pc_resend_and_each_command_runs_once(robot):
    pc = OriginalPc(robot.port, drop_first_replies=2)
    mark = robot.mark()
    assert pc.command("V", 0, 40) == "D"
    assert pc.writes == 3
    pc.drop = 1
    assert pc.command("V", 0, -40) == "D"
    robot.wait_event("motor", lambda e: e.args == ["0", "-40"], since=mark)   # after the reply
    texts = [e.text for e in robot.since(mark, {"motor", "float", "stopall"})]
    assert texts == ["motor 0 40", "motor 0 -40"]   # the resends were acked, not run again


def test_every_line_gets_exactly_one_reply_even_garbage(robot):
    rng = random.Random(1234)
    lines = []
    for _ in range(300):
        kind = rng.random()
        if kind < 0.3:
            n = rng.randint(1, 120)
            text = "".join(chr(rng.randint(0x21, 0x7E)) for _ in range(n))
        elif kind < 0.6:
            letter = rng.choice(list(protocol.COMMANDS) + ["Q", "Z"])
            text = " ".join([letter] + [str(rng.randint(-200, 200)) for _ in range(rng.randint(0, 18))])
        else:
            text = rng.choice(["I", "Y 3", "H", "A 10", "Y 9", "S 0", "M 1 2 3", "V x"])
        lines.append(text.replace("\r", "").replace("\n", ""))
    replies = b""
    for k in range(0, len(lines), 10):   # ten lines a write: the host has no 64-byte RX limit
        chunk = "".join(t + rng.choice(["\r", "\n", "\r\n"]) for t in lines[k:k + 10])
        robot.port.write(chunk.encode())
        replies += robot.port.read(10)
    time.sleep(0.05)
    assert len(replies) == len(lines), "one reply per line"
    assert robot.port.in_waiting == 0
    assert set(replies.decode()) <= REPLY_CODES
    for text, r in zip(lines, replies.decode()):
        if len(text) > protocol.LINE_MAX:
            assert r == "L", text
    robot.port.write(b"S 1 0\rI\r")
    assert robot.port.read(2) == b"DD"


def test_crc_mode_end_to_end(robot):
    port = robot.port
    mark = robot.mark()
    port.write(b"H 1\r")
    assert port.read(1) == b"D"
    port.write((protocol.line("V", 1, 0, 50, 1, 50) + "\r").encode())
    assert port.read(1) == b"C"                              # no CRC token: refused
    good = protocol.line("V", 1, 0, 50, 1, 50, crc=True)
    corruptions = [
        good.replace("0 50 1", "0 -50 1"),                   # sign flip, same legacy sum
        good.replace("V 1", "M 1"),                          # changed letter
        protocol.with_crc(protocol.line("V", 2, 0, 60)).replace("V 2", "V 1"),  # seq -> last one
        good.replace("0 50 1 50", "1 50 0 50"),              # swapped pairs
    ]
    port.write((good + "\r").encode())
    assert port.read(1) == b"D"
    for bad in corruptions:
        port.write((bad + "\r").encode())
        assert port.read(1) == b"C", bad
    port.write((protocol.line("S", 3, crc=True) + "\r").encode())
    assert port.read(1) == b"D"
    time.sleep(0.05)
    texts = [e.text for e in robot.since(mark, {"motor", "float", "stopall"})]
    assert texts == ["motor 0 50", "motor 1 50", "stopall"]
    port.write(b"H\rH 0\rI\r")                # in CRC mode a bare H is refused like any line
    assert port.read(3) == b"CCC"
    port.write((protocol.with_crc("H") + "\rI\r").encode())   # back to the original protocol
    assert port.read(2) == b"DD"


def test_every_single_byte_corruption_of_a_crc_line_is_refused(robot):
    port = robot.port
    port.write(b"H 1\r")
    assert port.read(1) == b"D"
    mark = robot.mark()
    good = protocol.line("M", 4, 1000, 0, 50, 1, -50, crc=True)
    rng = random.Random(7)
    bad_lines = []
    for i in range(len(good)):
        for _ in range(3):
            c = chr(rng.randint(0x20, 0x7E))
            if c != good[i]:
                bad_lines.append(good[:i] + c + good[i + 1:])
    for k in range(0, len(bad_lines), 8):
        chunk = bad_lines[k:k + 8]
        port.write("".join(b + "\r" for b in chunk).encode())
        got = port.read(len(chunk)).decode()
        assert len(got) == len(chunk)
        assert "D" not in got and "N" not in got, chunk
    time.sleep(0.05)
    assert robot.since(mark, {"motor", "float", "stopall", "i2c"}) == []

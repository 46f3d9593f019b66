"""The gateway's link against the real firmware behind real ptys: the host build and simavr.

What ran is read from the board's side channel (firmware/SIDE_CHANNEL.md), never from the
gateway's own belief.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest
import serial

from schemas.messages import MotionCommand
from services.arduino_gateway.core import Gateway
from services.arduino_gateway.link import Link, Request
from services.arduino_gateway.primitives import Calibration
from services.arduino_gateway.protocol import PROTOCOL_JSON, load_spec, reply_name
from services.arduino_gateway.serial_link import SerialDriver

sys.path.insert(0, str(Path(__file__).resolve().parent))
from board import Board  # noqa: E402

VECTORS = PROTOCOL_JSON.parent / "vectors.json"
KINDS = ["host", "simavr"]


@pytest.fixture
def boards():
    made: list[Board] = []

    def make(kind="host", **kw) -> Board:
        b = Board(kind, **kw)
        made.append(b)
        return b

    yield make
    for b in made:
        b.stop()


def pump(driver: SerialDriver, until, timeout: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        driver.turn()
        if until():
            return True
    return False


def events_after(board: Board, word: str, start: int):
    return [(w, a) for _, w, a in board.events()[start:] if w == word]


def test_shared_vectors_replayed_on_the_host_build(boards):
    """Every shared vector, through a real pty: the replies are codes the gateway knows, as listed."""
    spec = load_spec()
    speed = 2.0
    board = boards("host", extra=["--speed", str(speed)])
    cases = json.loads(VECTORS.read_text())["cases"]
    for case in cases:
        resets = len(board.events("reset"))
        with serial.Serial(board.pty, 115200, timeout=0.5) as port:
            assert board.wait_for("reset", count=resets + 1, timeout=2.0)
            time.sleep(0.02)
            port.reset_input_buffer()
            mark = len(board.events())
            for step in case["steps"]:
                if "send" in step:
                    port.write(step["send"].encode("latin-1"))
                    got = port.read(len(step["reply"]))
                    assert got == step["reply"].encode(), (case["name"], step)
                    assert all(reply_name(spec, b) for b in got), (case["name"], got)
                elif "wait_ms" in step:
                    time.sleep(step["wait_ms"] / 1000.0 / speed)
                elif "enc" in step:
                    board.order("enc " + " ".join(map(str, step["enc"])))
                    time.sleep(0.03)
                elif "light" in step:
                    board.order(f"light {step['light']}")
                    time.sleep(0.01)
                # reply first, then its motor orders: wait for the events expected, then a
                # quiet moment for any unexpected one
                bus_events = lambda: [" ".join((w,) + a) for _, w, a in board.events()[mark:]
                                      if w in ("motor", "float", "stopall", "i2c")]
                until = time.monotonic() + 1.0
                while len(bus_events()) < len(step["events"]) and time.monotonic() < until:
                    time.sleep(0.001)
                time.sleep(0.003)
                got_events = bus_events()
                mark = len(board.events())
                assert got_events == step["events"], (case["name"], step)
        board.wait_for("close", count=cases.index(case) + 1, timeout=2.0)


@pytest.mark.parametrize("kind", KINDS)
def test_every_command_path_through_the_link(kind, boards):
    board = boards(kind)
    link = Link(firmware="auto")
    driver = SerialDriver(link, board.pty, tick=lambda now: None)
    assert pump(driver, lambda: link.up) and link.detected == "venus" and link.codec.crc
    results = {}

    def ask(name, letter, params=()):
        results.pop(name, None)
        link.submit(Request(letter, params, on_done=lambda r: results.__setitem__(name, r)))
        assert pump(driver, lambda: name in results), name
        return results[name]

    n = len(board.events())
    assert ask("V", "V", (0, 40, 1, -40, 2, -40, 3, 40)) == "done"
    assert board.wait_for("motor", pred=lambda e: e[2] == ("3", "40"))
    assert ask("I busy", "I") == "no" and ask("Y", "Y", (0,)) == "no"
    assert ask("S", "S") == "done" and board.wait_for("stopall", count=2)
    assert ask("I idle", "I") == "done"
    assert ask("M", "M", (100, 4, -70)) == "done" and board.wait_for("float", pred=lambda e: e[2] == ("4",))
    assert ask("W", "W", (300,)) == "done"
    assert ask("R", "R", (50, 0, 30, 1, 30, 2, 30, 3, 30)) == "done"
    board.order("enc 60 60 60 60 0")
    assert board.wait_for("stopall", count=3, timeout=3.0)
    board.order("light 200")
    time.sleep(0.05)
    assert ask("A ball", "A", (100,)) == "done"
    board.order("light 10")
    time.sleep(0.05)
    assert ask("A none", "A", (100,)) == "no"
    assert link.stats.retries == 0 and link.stats.checksum_errors == 0
    assert events_after(board, "motor", n)[:4] == [("motor", ("0", "40")), ("motor", ("1", "-40")),
                                                   ("motor", ("2", "-40")), ("motor", ("3", "40"))] or \
        sorted(events_after(board, "motor", n)[:4]) == sorted([("motor", ("0", "40")), ("motor", ("1", "-40")),
                                                               ("motor", ("2", "-40")), ("motor", ("3", "40"))])
    driver.close(time.monotonic())


def test_original_wire_format(boards):
    """`--firmware original`: plain H, no CRC token, the original checksum only."""
    board = boards("host")
    link = Link(firmware="original")
    driver = SerialDriver(link, board.pty, tick=lambda now: None)
    assert pump(driver, lambda: link.up) and not link.codec.crc
    done = []
    link.submit(Request("V", (0, 25, 1, -25), on_done=done.append))
    assert pump(driver, lambda: done) and done == ["done"]
    assert board.wait_for("motor", pred=lambda e: e[2] == ("1", "-25"))
    driver.close(time.monotonic())


def test_unplug_and_replug_under_a_new_name(boards, tmp_path):
    first = boards("host", link=str(tmp_path / "ttyACM0"))
    link = Link(firmware="venus", margin_s=0.01)
    gw = Gateway("yellow-green", Calibration(ball_poll_hz=0), link)
    driver = SerialDriver(link, str(tmp_path / "ttyACM*"), tick=gw.step, reopen_s=0.05)
    keep = lambda: gw.offer(MotionCommand(source="strategy", speed=0.3), time.monotonic())
    assert pump(driver, lambda: keep() or gw.powers[:4] == [34, -34, -34, 34])
    first.stop()  # unplugged: the pty and its name vanish
    assert pump(driver, lambda: keep() or not link.up, timeout=2.0)
    second = boards("host", link=str(tmp_path / "ttyACM1"))
    assert pump(driver, lambda: keep() or ("motor", ("3", "34")) in events_after(second, "motor", 0), timeout=5.0)
    assert driver.path.endswith("ttyACM1") and driver.opens == 2 and link.up
    driver.close(time.monotonic())


def test_board_reset_mid_command_is_found_and_the_state_restored(boards):
    board = boards("host")
    link = Link(firmware="venus", probe_period_s=0.05)
    gw = Gateway("yellow-green", Calibration(ball_poll_hz=0), link)
    driver = SerialDriver(link, board.pty, tick=gw.step)
    keep = lambda: gw.offer(MotionCommand(source="strategy", speed=0.3, direction=1.5707963), time.monotonic())
    assert pump(driver, lambda: keep() or gw.powers[:4] == [-34, -34, 34, 34])  # strafing left
    resets = len(board.events("reset"))
    board.order("reset")
    assert board.wait_for("reset", count=resets + 1)
    n = len(board.events())
    assert pump(driver, lambda: keep() or link.stats.resets_detected == 1, timeout=2.0)
    assert pump(driver, lambda: keep() or ("motor", ("3", "34")) in events_after(board, "motor", n), timeout=2.0)
    assert ("i2c", ()) not in events_after(board, "motor", n)
    driver.close(time.monotonic())


def test_fault_relay_every_command_once_and_no_corrupted_one():
    """Thousands of commands through drops, corruption, duplicates and delays, both ways."""
    from faults import run
    r = run(1500, drop=0.03, corrupt=0.01, dup=0.005, delay_ms=1.0, margin_s=0.005, seed=11)
    assert r.executed_exactly_once == r.commands, vars(r)
    assert r.corrupted_executed == 0 and r.in_order, vars(r)
    assert r.link["checksum_errors"] > 100 and r.link["retries"] > 1000  # the faults did happen


def test_shipped_defaults_lose_nothing_on_a_noisy_wire():
    """Issue #12 item 3: the link exactly as the service ships it (firmware auto, 20 ms ack
    margin, the reset probe every 0.25 s, --retries 30) under the benchmark's faults. A fixed
    count of copies lost about one command in nine to exhausted retries and re-handshakes, and a
    doubled D after H made auto-detection decide "original"; now a board that answers gets its
    line again, and two probes must agree."""
    from faults import run
    r = run(80, drop=0.05, corrupt=0.01, dup=0.01, delay_ms=1.0, shipped=True, seed=12)
    assert r.executed_exactly_once == r.commands and r.never_executed == 0, vars(r)
    assert r.corrupted_executed == 0 and r.failed == 0 and r.in_order, vars(r)
    assert r.link["handshakes"] == 1 and r.link["retries"] > 200, vars(r)


@pytest.mark.parametrize("kind", KINDS)
def test_no_single_bit_flip_of_the_probe_leaves_crc_mode(kind, boards):
    """The link's bare probe `I` with each of its 16 bits flipped on the way to the real board:
    the board stays in CRC mode and keeps its seq (no reset is seen, no second handshake), and
    the commands around it each run once. Before protocol 3 the flip I -> H left CRC mode."""
    board = boards(kind)
    link = Link(firmware="venus", probe_period_s=0.01, margin_s=0.05, confirm="never")  # a loaded host delays replies
    with serial.Serial(board.pty, 115200, timeout=0) as port:
        flips = list(range(16))
        flipped = []
        done: list[str | None] = []

        def turn(now: float) -> None:
            out = link.poll(now)
            if out == b"I\r" and link.up and flips and len(done) == len(flipped) + 1:
                bit = flips.pop(0)
                out = bytearray(out)
                out[bit // 8] ^= 1 << (bit % 8)
                out = bytes(out)
                flipped.append(out)
            if out:
                port.write(out)
            data = port.read(64)
            if data:
                link.feed(data, time.monotonic())

        link.opened(time.monotonic())
        deadline = time.monotonic() + 20.0
        n = 0
        while time.monotonic() < deadline and (flips or len(done) < 17 or link.busy):
            turn(time.monotonic())
            if link.up and not link.busy and len(done) == len(flipped) and n < 17:
                n += 1
                link.submit(Request("V", (0, n, 1, -n), on_done=done.append))
            time.sleep(0.0005)
        assert not flips and len(flipped) == 16 and done == ["done"] * 17, (flipped, done, link.stats)
        assert link.stats.resets_detected == 0 and link.stats.handshakes == 1 and link.generation == 1
        assert link.codec.crc and link.up
        assert board.wait_for("motor", pred=lambda e: e[2] == ("1", "-17"))
        runs = [a for w, a in board.motor_events() if w == "motor" and a[0] == "0"]
        assert runs == [("0", str(i)) for i in range(1, 18)]  # each command once, nothing else ran


@pytest.mark.parametrize("kind", KINDS)
def test_rtt_is_the_ack_round_trip_of_the_state_changing_lines(kind, boards):
    """RobotStatus.rtt_s: from the first byte of a V written to its reply byte read, smoothed.
    On simavr's 115200 wire a V alone takes ~3 ms, far more than the probe `I` (0.26 ms) whose
    replies come in between; on the host build (not paced) it is well under a millisecond or
    two but still positive."""
    board = boards(kind)
    link = Link(firmware="venus", probe_period_s=0.005, confirm="never")
    gw = Gateway("yellow-green", Calibration(ball_poll_hz=0), link)
    driver = SerialDriver(link, board.pty, tick=gw.step)
    assert pump(driver, lambda: link.up)
    spec = load_spec()
    wire = []
    for i in range(12):
        done = []
        req = Request("V", (0, 10 + i, 1, -10 - i, 2, 10 + i, 3, -10 - i), on_done=done.append)
        link.submit(req)
        assert pump(driver, lambda: done == ["done"])
        wire.append(req.line.wire_s(spec) + spec.bits_per_byte / spec.baud)  # line + reply byte
        probes = link.stats.acks
        pump(driver, lambda: False, timeout=0.03)  # probes run in between
    assert link.stats.acks == probes and link.stats.checksum_errors == 0
    rtt = gw.status().rtt_s
    assert rtt == link.stats.rtt_s > 0
    if kind == "simavr":
        assert min(wire) < rtt < max(wire) + 0.005, (rtt, wire)
    else:
        assert rtt < 0.005, rtt
    driver.close(time.monotonic())

"""venus_simavr on its own test sketch (firmware/simavr/testfw): the pty, hold and reset,
wire pacing, the I2C boards and the side channel orders. See firmware/SIDE_CHANNEL.md."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from venus import measure

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "firmware" / "simavr"))
from simavr_board import TESTFW_ELF, SimavrBoard, build_harness  # noqa: E402

BYTE_S = 10 / 115200  # one byte on the wire, 8N1


@pytest.fixture(scope="module", autouse=True)
def built():
    build_harness(testfw=True)


@pytest.fixture
def board():
    b = SimavrBoard(TESTFW_ELF).start()
    yield b
    b.stop()


def ask(port, line: bytes) -> bytes:
    port.write(line + b"\n")
    reply = port.readline()
    assert reply.endswith(b"\n"), f"no reply to {line!r}: {reply!r}"
    return reply.rstrip(b"\n")


def booted(board: SimavrBoard):
    port = board.open_serial()
    assert port.readline() == b"boot\n"
    return port


def test_held_in_reset_until_a_client_opens(board):
    assert board.pty.startswith("/dev/pts/")
    assert board.events[0].us == 0 and board.events[0].word == "ready"
    time.sleep(0.3)
    assert board.events_of("reset") == []
    port = board.open_serial()
    assert board.wait_event("open").us == 0
    assert board.wait_event("reset").us == 0
    assert port.readline() == b"boot\n"


def test_reset_each_time_the_port_opens_after_a_close(board):
    port = booted(board)
    time.sleep(0.2)
    port.close()
    closed = board.wait_event("close")
    assert closed.us > 150_000  # the board ran in the meantime
    mark = board.mark()
    time.sleep(0.1)
    assert board.events_of("reset", mark) == []  # closing does not reset, as on an Uno
    port = booted(board)
    assert board.wait_event("open", since=mark).us > closed.us
    assert board.wait_event("reset", since=mark).us == 0
    assert ask(port, b"t").startswith(b"ms ")


def test_no_hold_runs_at_once_and_first_open_does_not_reset():
    with SimavrBoard(TESTFW_ELF, hold=False) as board:
        board.wait_event("reset")
        time.sleep(0.1)
        port = board.open_serial()
        board.wait_event("open")
        assert len(board.events_of("reset")) == 1
        ms = int(ask(port, b"t").split()[1])
        assert ms >= 50  # it kept its clock (slept 100 ms; a loaded host may lose some)
        port.close()
        board.wait_event("close")
        booted(board)
        # the serial port and the side channel are two channels: the reset line may come second
        assert len(board.wait_count({"reset"}, 2, since=0, timeout_s=2.0)) == 2


def test_uart_both_ways(board):
    port = booted(board)
    assert ask(port, b"hello robot") == b"echo hello robot"
    assert ask(port, b"x" * 100) == b"echo " + b"x" * 100


def test_input_is_paced_at_wire_speed(board):
    """On the board's own clock: 120 bytes after the first take 120 byte times, not less."""
    port = booted(board)
    for _ in range(3):
        reply = ask(port, b"p" + b"x" * 119)
        us = int(reply.split()[1])
        assert 0.99 * 120 * BYTE_S * 1e6 <= us <= 1.03 * 120 * BYTE_S * 1e6


def test_round_trip_takes_the_wire_time(board):
    """And on the wall clock, loosely (a loaded host's late wakeups are caught up)."""
    port = booted(board)
    line = b"x" * 120
    t0 = time.monotonic()
    reply = ask(port, line)
    dt = time.monotonic() - t0
    wire = (len(line) + 1 + len(reply) + 1) * BYTE_S
    assert wire * 0.7 < dt < wire * 1.5 + 0.02


def test_bytes_sent_while_the_sketch_is_busy_overflow_its_64_byte_buffer(board):
    port = booted(board)
    port.write(b"d 300\n" + b"y" * 100 + b"\n")
    assert port.readline() == b"slept\n"
    port.write(b"\n")
    reply = port.readline()
    # HardwareSerial's ring holds 63 bytes; the newline and 36 more 'y' were lost
    assert reply == b"echo " + b"y" * 63 + b"\n"


def test_motor_board_writes_are_decoded(board):
    port = booted(board)
    mark = board.mark()
    for cmd in (b"m 0 50", b"m 3 -100", b"m 5 0", b"m 1 1", b"f 4", b"s"):
        assert ask(port, cmd) == b"ok"
    board.wait_event("stopall", since=mark)  # the side channel and the pty are two pipes
    got = [(e.word, *e.args) for e in board.events[mark:] if e.word in ("motor", "float", "stopall")]
    assert got == [("motor", "0", "50"), ("motor", "3", "-100"), ("motor", "5", "0"),
                   ("motor", "1", "1"), ("float", "4"), ("stopall",)]


def test_every_power_round_trips_through_the_motor_byte(board):
    port = booted(board)
    mark = board.mark()
    powers = list(range(-100, 101, 9)) + [100, -1, 1]
    for p in powers:
        port.write(b"m 2 %d\n" % p)
        assert port.readline() == b"ok\n"
    got = [int(e.args[1]) for e in board.wait_count({"motor"}, len(powers), since=mark, timeout_s=2.0)]
    assert got == powers


def test_other_writes_are_reported_raw(board):
    port = booted(board)
    mark = board.mark()
    assert ask(port, b"w 69 7 255") == b"ok 0"
    assert board.wait_event("i2c", since=mark).args == ["69", "07", "ff"]
    assert ask(port, b"w 4 99") == b"ok 0"  # not a motor board command
    assert board.wait_event("i2c", since=mark, pred=lambda e: e.args[0] == "4").args == ["4", "63"]


def test_encoder_counts_are_fed_clamped_and_kept_pending(board):
    port = booted(board)
    assert ask(port, b"r") == b"enc 0 0 0 0 0 n=5"
    board.send("enc 10 -20 300 0 5")
    board.send("enc 0 0 0 -200 0")
    time.sleep(0.05)
    assert ask(port, b"r") == b"enc 10 -20 127 -128 5 n=5"
    assert ask(port, b"r") == b"enc 0 0 127 -72 0 n=5"
    assert ask(port, b"r") == b"enc 0 0 46 0 0 n=5"
    assert ask(port, b"r") == b"enc 0 0 0 0 0 n=5"


def test_light_sensor_setup_and_value(board):
    port = booted(board)
    mark = board.mark()
    assert ask(port, b"l") == b"light 0"
    assert board.wait_event("i2c", since=mark).args == ["57", "43", "18", "03"]
    board.send("light 200")
    time.sleep(0.05)
    assert ask(port, b"l") == b"light 200"


def test_malformed_orders_are_reported_and_ignored(board):
    port = booted(board)
    board.send("enc 1 2")
    board.wait_stderr("malformed line: enc 1 2")
    board.send("light 300")
    board.send("bogus")
    board.wait_stderr("malformed line: bogus")
    board.send("light 9")
    time.sleep(0.05)
    assert ask(port, b"l") == b"light 9"


def test_reset_order(board):
    port = booted(board)
    time.sleep(0.1)
    mark = board.mark()
    board.send("reset")
    assert board.wait_event("reset", since=mark).us == 0
    assert port.readline() == b"boot\n"


def test_board_clock_tracks_wall_time_when_paced(board):
    port = booted(board)
    t0, ms0 = time.monotonic(), int(ask(port, b"t").split()[1])
    time.sleep(1.0)
    t1, ms1 = time.monotonic(), int(ask(port, b"t").split()[1])
    assert abs((ms1 - ms0) - (t1 - t0) * 1000) < 40


def test_freerun_is_faster_than_real_time():
    with SimavrBoard(TESTFW_ELF, freerun=True) as board:
        port = booted(board)
        t0, ms0 = time.monotonic(), int(ask(port, b"t").split()[1])
        time.sleep(0.5)
        t1, ms1 = time.monotonic(), int(ask(port, b"t").split()[1])
        assert (ms1 - ms0) > 1.2 * (t1 - t0) * 1000  # 5.5x here when the host is idle


def test_no_whole_core_when_idle(board):
    c0 = measure.cpu_s(board.pid)
    time.sleep(0.5)
    held = measure.cpu_s(board.pid) - c0
    assert held < 0.05  # held in reset: nothing runs
    booted(board)
    c0 = measure.cpu_s(board.pid)
    time.sleep(1.0)
    running = measure.cpu_s(board.pid) - c0
    assert running < 0.7  # paced 16 MHz: about a quarter of a core here


@pytest.mark.parametrize("how", ["quit", "eof", "sigterm", "sigint"])
def test_ends_cleanly_and_removes_its_link(tmp_path, how):
    link = tmp_path / "ttyACM0"
    board = SimavrBoard(TESTFW_ELF, link=link).start()
    try:
        assert os.readlink(link) == board.pty
        booted(board)
        if how == "quit":
            board.send("quit")
        elif how == "eof":
            board.proc.stdin.close()
        else:
            os.kill(board.pid, {"sigterm": 15, "sigint": 2}[how])
        assert board.proc.wait(3) == 0
        assert not link.exists() and not link.is_symlink()
    finally:
        board.stop()


def test_link_opens_like_the_real_port(tmp_path):
    link = tmp_path / "ttyACM0"
    with SimavrBoard(TESTFW_ELF, link=link) as board:
        import serial
        port = serial.Serial(str(link), 115200, timeout=2)
        try:
            assert port.readline() == b"boot\n"
            assert ask(port, b"via link") == b"echo via link"
        finally:
            port.close()


def test_refuses_a_missing_elf(tmp_path):
    from simavr_board import BINARY
    r = subprocess.run([str(BINARY), str(tmp_path / "nope.elf")], capture_output=True, text=True,
                       timeout=5)
    assert r.returncode == 2 and r.stdout == ""


def test_the_avr_watchdog_resets_through_the_same_path(board):
    port = booted(board)
    time.sleep(0.1)
    mark = board.mark()
    assert ask(port, b"z") == b"hanging"
    reset = board.wait_event("reset", since=mark)
    assert reset.us == 0
    assert port.readline() == b"boot\n"
    assert int(ask(port, b"t").split()[1]) < 100  # millis() restarted with the board


def test_reset_order_while_held_powers_the_board_up(board):
    board.send("reset")
    assert board.wait_event("reset").us == 0
    time.sleep(0.1)
    port = board.open_serial()
    board.wait_event("open")
    assert int(ask(port, b"t").split()[1]) >= 50  # the open did not reset it again
    assert len(board.events_of("reset")) == 1

"""venus_host as SIDE_CHANNEL.md describes it: pty, hold until open, reset on open, --link,
--no-hold, --speed, side-channel orders, clean exit."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "host"))
from host_board import VENUS_HOST, HostBoard, build_host  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def built():
    build_host()


def test_ready_line_names_the_pty_and_the_board_waits_for_a_client():
    with HostBoard() as board:
        ready = board.events[0]
        assert ready.word == "ready" and ready.us == 0
        assert board.pty.startswith("/dev/pts/") and os.path.exists(board.pty)
        time.sleep(0.2)
        assert [e.word for e in board.events] == ["ready"]   # held in reset: nothing runs
        board.open_serial()
        board.wait_event("open")
        reset = board.wait_event("reset")
        assert reset.us < 1000   # the board's clock starts again at the reset (the event is stamped
        #                          a few microseconds later, after the I2C boards' power cycle)


def test_boot_stops_every_motor_first_then_sets_up_the_light_sensor():
    with HostBoard() as board:
        board.open_serial()
        board.wait_event("i2c", lambda e: e.args[0] == "57")
        words = [e.text for e in board.events if e.word not in ("ready", "open", "reset")]
        assert words == ["stopall", "i2c 57 43 18 03"]
        stop = board.wait_event("stopall")
        assert stop.us < 50_000


def test_reopening_the_port_resets_the_board_and_stops_the_motors():
    with HostBoard() as board:
        port = board.open_serial()
        board.wait_event("reset")
        port.write(b"V 1 50 0 50\r")
        assert port.read(1) == b"D"
        board.wait_event("motor")
        port.close()
        board.wait_event("close")
        mark = board.mark()
        port = board.open_serial()
        board.wait_event("open", since=mark)
        board.wait_event("reset", since=mark)
        board.wait_event("stopall", since=mark)
        # a fresh board: seq forgotten, so the same line runs again
        mark = board.mark()
        port.write(b"V 1 50 0 50\r")
        assert port.read(1) == b"D"
        board.wait_event("motor", since=mark)


def test_no_hold_runs_at_once_and_the_first_open_does_not_reset():
    with HostBoard("--no-hold") as board:
        board.wait_event("reset")
        board.wait_event("stopall")
        n_resets = sum(e.word == "reset" for e in board.events)
        time.sleep(0.1)
        board.open_serial()
        board.wait_event("open")
        time.sleep(0.1)
        assert sum(e.word == "reset" for e in board.events) == n_resets == 1
        board.port.close()
        board.wait_event("close")
        mark = board.mark()
        board.open_serial()
        board.wait_event("reset", since=mark)   # later opens do reset, like DTR


def test_link_is_a_symlink_to_the_pty_and_is_removed_at_exit(tmp_path):
    link = tmp_path / "ttyVENUS"
    board = HostBoard("--link", str(link)).start()
    try:
        assert os.path.realpath(link) == os.path.realpath(board.pty)
        import serial

        with serial.Serial(str(link), 115200, timeout=1) as port:
            board.wait_event("reset")
            port.write(b"I\r")
            assert port.read(1) == b"D"
    finally:
        assert board.stop() == 0
    assert not os.path.lexists(link)


def test_speed_runs_the_board_clock_faster():
    with HostBoard("--speed", "10") as board:
        port = board.open_serial()
        board.wait_event("stopall")
        mark = board.mark()
        t0 = time.monotonic()
        port.write(b"M 1 1250 1200 0 50\r")                 # within the 1.5 s watchdog
        assert port.read(1) == b"D"
        start = board.wait_event("motor", since=mark)
        end = board.wait_event("float", since=mark, timeout_s=2)
        real = time.monotonic() - t0
        assert 1_190_000 <= end.us - start.us <= 1_300_000   # 1.2 s of board time
        assert real < 0.8                                    # in about 0.12 s of ours


def test_reset_order_reboots_and_quit_ends_cleanly():
    with HostBoard() as board:
        port = board.open_serial()
        board.wait_event("stopall")
        port.write(b"V 1 50 0 50\r")
        assert port.read(1) == b"D"
        mark = board.mark()
        board.send("reset")
        board.wait_event("reset", since=mark)
        board.wait_event("stopall", since=mark)
        assert board.stop() == 0


def test_malformed_side_channel_lines_are_reported_and_ignored():
    with HostBoard() as board:
        port = board.open_serial()
        board.wait_event("stopall")
        for bad in ["enc 1 2 3", "enc a b c d e", "light 300", "light", "fly 1", "reset now"]:
            board.send(bad)
            board.wait_stderr(bad)
        board.send("light 77")
        time.sleep(0.05)   # stdin and the pty are two channels: let the order settle
        port.write(b"A 76\rA 77\r")
        assert port.read(2) == b"DN"
        assert sum(e.word == "reset" for e in board.events) == 1   # only the reset of the first open


def test_stdin_closing_ends_the_process():
    proc = subprocess.Popen([str(VENUS_HOST)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL)
    try:
        assert proc.stdout.readline().split()[1] == b"ready"
        proc.stdin.close()
        assert proc.wait(timeout=3) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()


def test_bad_arguments_are_refused():
    for args in (["--speed", "0"], ["--speed", "x"], ["--frobnicate"], ["--link"]):
        r = subprocess.run([str(VENUS_HOST), *args], capture_output=True, timeout=5)
        assert r.returncode == 2 and b"usage" in r.stderr

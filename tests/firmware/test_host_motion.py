"""Motion through the real venus_host: M stops on time, R stops on encoder counts fed through
`enc` lines, the V watchdog, the job buffer. Timings are read off the board's own clock in the
side channel and asserted loosely (the benchmarks measure speed)."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "host"))
from host_board import HostBoard, build_host  # noqa: E402

from schemas import protocol  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def built():
    build_host()


@pytest.fixture
def robot():
    board = HostBoard().start()
    port = board.open_serial(timeout_s=1.0)
    board.wait_event("i2c", lambda e: e.args[0] == "57")

    def ask(text: str, timeout_s: float = 1.0) -> str:
        """Write a line, read its reply byte ("" after timeout_s: a silent query)."""
        port.timeout = timeout_s
        port.write(text.encode() + b"\r")
        return port.read(1).decode()

    board.ask = ask
    yield board
    board.stop()


def test_m_stops_each_motor_after_its_ms(robot):
    mark = robot.mark()
    assert robot.ask(protocol.line("M", 1, 300, 0, 30, 1, -30)) == "D"
    assert robot.ask(protocol.line("M", 2, 600, 4, 100)) == "D"
    robot.wait_event("motor", lambda e: e.args[0] == "4", since=mark)   # written after the reply
    starts = {e.args[0]: e.us for e in robot.since(mark, {"motor"})}
    f0 = robot.wait_event("float", lambda e: e.args == ["0"], since=mark)
    f1 = robot.wait_event("float", lambda e: e.args == ["1"], since=mark)
    f4 = robot.wait_event("float", lambda e: e.args == ["4"], since=mark, timeout_s=2)
    assert 295_000 <= f0.us - starts["0"] <= 350_000
    assert 295_000 <= f1.us - starts["1"] <= 350_000
    assert 595_000 <= f4.us - starts["4"] <= 650_000
    assert robot.ask("I") == "D"


def test_r_stops_when_the_mean_of_drive_counts_reaches_the_target(robot):
    mark = robot.mark()
    assert robot.ask(protocol.line("R", 1, 300, 0, 40, 1, -40, 2, 40, 3, -40, 4, 60)) == "D"
    fed = 0
    while fed < 400 and not robot.since(mark, {"stopall"}):
        robot.send("enc 4 -4 4 -4 9")   # a wheel at speed, about 4 units per 5 ms poll
        fed += 4
        time.sleep(0.005)
    robot.wait_event("stopall", since=mark, timeout_s=1)
    assert 300 <= fed <= 340          # stopped at 300 units, within a few polls
    assert robot.ask("I") == "D"      # stop-all stopped the grabber too


def test_r_ignores_the_grabber_channel_and_counts_absolute_values(robot):
    mark = robot.mark()
    assert robot.ask(protocol.line("R", 1, 100, 0, -40, 1, -40, 2, -40, 3, -40)) == "D"
    robot.send("enc 0 0 0 0 120")
    robot.send("enc -60 -60 -60 -60 0")
    time.sleep(0.1)
    assert not robot.since(mark, {"stopall"})
    assert robot.ask("I", 0.2) == ""   # the original format: no reply while a motor runs
    robot.send("enc -40 -40 -40 -40 0")
    robot.wait_event("stopall", since=mark)


def test_v_watchdog_stops_the_motors_after_its_default(robot):
    """1.5 s in the original format (the original PC's timed sequences), 250 ms in CRC mode."""
    mark = robot.mark()
    assert robot.ask(protocol.line("V", 1, 0, 50, 1, 50)) == "D"
    start = robot.wait_event("motor", since=mark)
    stop = robot.wait_event("stopall", since=mark, timeout_s=3)
    assert 1_495_000 <= stop.us - start.us <= 1_560_000
    assert robot.ask("I") == "D"
    assert robot.ask(protocol.line("H", None, 1, crc=True)) == "D"
    mark = robot.mark()
    assert robot.ask(protocol.line("V", 2, 0, 50, crc=True)) == "D"
    start = robot.wait_event("motor", since=mark)
    stop = robot.wait_event("stopall", since=mark, timeout_s=2)
    assert 245_000 <= stop.us - start.us <= 310_000


def test_v_refreshed_in_time_keeps_running(robot):
    mark = robot.mark()
    t_end = time.monotonic() + 1.5
    seq = 0
    while time.monotonic() < t_end:
        seq = (seq + 1) % 10
        assert robot.ask(protocol.line("V", seq, 0, 50 + seq % 2)) == "D"
        time.sleep(0.15)
    assert not robot.since(mark, {"stopall"})
    assert robot.ask("I", 0.2) == ""


def test_w_sets_the_watchdog_time(robot):
    mark = robot.mark()
    assert robot.ask(protocol.line("W", 1, 1200)) == "D"
    assert robot.ask(protocol.line("V", 2, 3, 70)) == "D"
    start = robot.wait_event("motor", since=mark)
    stop = robot.wait_event("stopall", since=mark, timeout_s=3)
    assert 1_195_000 <= stop.us - start.us <= 1_300_000


def test_queries_feed_the_watchdog_and_duplicates_do_not(robot):
    """The original PC waits for a move's end by resending I: that keeps the move going; a host
    stuck resending one line does not."""
    mark = robot.mark()
    assert robot.ask(protocol.line("M", 1, 3000, 0, 50)) == "D"
    start = robot.wait_event("motor", since=mark)
    t_end = time.monotonic() + 2.0
    while time.monotonic() < t_end:
        assert robot.ask("I", 0.05) == ""
        time.sleep(0.25)
    assert not robot.since(mark, {"stopall", "float"})
    fed = robot.wait_event("float", since=mark, timeout_s=3)   # M ends on its own
    assert 2_990_000 <= fed.us - start.us <= 3_100_000
    mark = robot.mark()
    assert robot.ask(protocol.line("V", 2, 0, 50)) == "D"
    start = robot.wait_event("motor", since=mark)
    while not robot.since(mark, {"stopall"}):
        assert robot.ask(protocol.line("V", 2, 0, 50)) == "D"   # a duplicate: not fed
        time.sleep(0.05)
    stop = robot.wait_event("stopall", since=mark)
    assert stop.us - start.us <= 1_560_000


def test_job_buffer_runs_a_path_then_takes_twenty_then_says_full(robot):
    mark = robot.mark()
    assert robot.ask(protocol.line("J", 1, 0, 200, 0, 50, 1, 50)) == "D"
    assert robot.ask(protocol.line("J", 2, 1, 100, 0, 30, 1, 30, 2, 30, 3, 30)) == "D"
    assert robot.ask(protocol.line("P", 3, 100)) == "D"
    assert robot.ask(protocol.line("J", 4, 0, 150, 4, 100)) == "D"
    robot.wait_event("motor", lambda e: e.args == ["3", "30"], since=mark)
    robot.send("enc 100 100 100 100 0")
    robot.wait_event("float", lambda e: e.args == ["4"], since=mark, timeout_s=2)
    texts = [e.text for e in robot.since(mark, {"motor", "float", "stopall"})]
    assert texts == ["motor 0 50", "motor 1 50",
                     "motor 0 30", "motor 1 30", "motor 2 30", "motor 3 30",
                     "float 0", "float 1", "float 2", "float 3",
                     "motor 4 100", "float 4"]
    assert robot.ask("I") == "D"
    replies = [robot.ask(protocol.line("J", i % 10, 0, 60000, 5, 20)) for i in range(5, 5 + 21)]
    assert replies == ["D"] * protocol.JOB_SLOTS + ["X"]
    assert robot.ask(protocol.line("S", 9)) == "D"
    assert robot.ask("I") == "D"

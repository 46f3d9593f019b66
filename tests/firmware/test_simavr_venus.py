"""End to end: the real firmware (firmware/build/venus.elf) in venus_simavr, through its pty
and side channel, as the gateway and the simulator will drive it.

The shared protocol vectors (schemas/protocol/vectors.json) run here at real time, each on a
freshly started board; the firmware's gtest runs the same vectors on the core with an exact
clock. The timing tests below read the board's own clock off the side channel, so they measure
the firmware, not the host's scheduling."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "simavr"))
from simavr_board import VENUS_ELF, SimavrBoard, build_firmware, build_harness  # noqa: E402

VECTORS = json.loads((ROOT / "schemas" / "protocol" / "vectors.json").read_text())
# every side channel word a vector's events can hold: the I2C events, not the port's
BUS_WORDS = {"motor", "float", "stopall", "i2c"}
SETTLE_S = 0.012  # after a reply: the I2C writes that follow it (each well under 1 ms)
BOOT_S = 0.12     # after the reset: setup() and its stop-all and light-sensor writes


@pytest.fixture(scope="module", autouse=True)
def built():
    build_firmware()
    build_harness(testfw=False)


class Robot:
    """venus.elf on a fresh board with its port open and boot done."""

    def __init__(self) -> None:
        self.board = SimavrBoard(VENUS_ELF).start()
        self.port = self.board.open_serial(timeout_s=1.0)
        self.board.wait_event("reset")
        time.sleep(BOOT_S)
        self.port.reset_input_buffer()
        self.mark = self.board.mark()

    def close(self) -> None:
        self.board.stop()

    def bus_events(self, since: int | None = None) -> list[str]:
        start = self.mark if since is None else since
        with self.board._cond:
            evs = self.board.events[start:]
        return [" ".join([e.word, *e.args]) for e in evs if e.word in BUS_WORDS]

    def take_events(self, n_expected: int = 0, timeout_s: float = 1.0) -> list[str]:
        # A line's motor-board writes follow its reply byte: wait for the ones expected.
        deadline = time.monotonic() + timeout_s
        while len(self.bus_events()) < n_expected and time.monotonic() < deadline:
            time.sleep(0.002)
        got = self.bus_events()
        self.mark = self.board.mark()
        return got

    def send(self, data: bytes, expect_len: int) -> bytes:
        self.port.write(data)
        reply = self.port.read(expect_len) if expect_len else b""
        time.sleep(SETTLE_S if expect_len else 0.03)
        return reply + self.port.read(self.port.in_waiting)

    def ask(self, line: str) -> str:
        return self.send(line.encode() + b"\r", 1).decode("latin-1")


@pytest.fixture
def robot():
    r = Robot()
    yield r
    r.close()


@pytest.mark.parametrize("case", VECTORS["cases"], ids=[c["name"] for c in VECTORS["cases"]])
def test_shared_vector(robot, case):
    for i, step in enumerate(case["steps"]):
        where = f"step {i} {step}"
        if "send" in step:
            reply = robot.send(step["send"].encode("latin-1"), len(step["reply"]))
            assert reply.decode("latin-1") == step["reply"], where
        elif "wait_ms" in step:
            time.sleep(step["wait_ms"] / 1000)
        elif "enc" in step:
            robot.board.send("enc " + " ".join(str(c) for c in step["enc"]))
            time.sleep(0.020)
        elif "light" in step:
            robot.board.send(f"light {step['light']}")
            time.sleep(0.005)
        else:
            pytest.fail(f"unknown step {step}")
        assert robot.take_events(len(step["events"])) == step["events"], where


def test_boot_stops_the_motors_and_sets_up_the_light_sensor():
    with SimavrBoard(VENUS_ELF) as board:
        board.open_serial()
        reset = board.wait_event("reset")
        first = board.wait_event("stopall")
        light = board.wait_event("i2c", lambda e: e.args[0] == "57")
        assert light.args == ["57", "43", "18", "03"]
        assert first.us < 100_000  # fail silent: the first thing on the bus, early
        assert reset.us == 0


def test_reopening_the_port_reboots_into_stop_all(robot):
    assert robot.ask("V 1 50 0 50") == "D"
    robot.board.wait_event("motor", since=robot.mark)
    robot.port.close()
    robot.board.wait_event("close")
    mark = robot.board.mark()
    robot.port = robot.board.open_serial(timeout_s=1.0)
    robot.board.wait_event("reset", since=mark)
    robot.board.wait_event("stopall", since=mark)


def test_m_stops_on_time(robot):
    assert robot.ask("M 1 330 300 0 30") == "D"
    start = robot.board.wait_event("motor", since=robot.mark)
    end = robot.board.wait_event("float", since=robot.mark, timeout_s=2)
    assert end.args == ["0"]
    # board clock, us; millis() ticks by 1.024 ms and the motor event is the end of its write
    assert 295_000 <= end.us - start.us <= 310_000


def test_v_watchdog_stops_within_its_time(robot):
    assert robot.ask("V 1 50 0 50") == "D"
    start = robot.board.wait_event("motor", since=robot.mark)
    stop = robot.board.wait_event("stopall", since=robot.mark, timeout_s=3)
    assert 1_495_000 <= stop.us - start.us <= 1_530_000   # the original format's 1.5 s
    assert robot.ask("I") == "D"


def test_v_refreshed_keeps_running(robot):
    t_end = time.monotonic() + 1.2
    seq = 1
    while time.monotonic() < t_end:
        seq = seq % 9 + 1
        assert robot.ask(f"V {seq} {50 + seq % 2} 0 {50 + seq % 2}") == "D"
        time.sleep(0.2)
    assert robot.bus_events().count("stopall") == 0
    assert robot.ask("S 1 0") == "D"


def test_r_stops_on_counts_streamed_like_a_turning_wheel(robot):
    """Feed the four drive encoders 3 units per 5 ms poll, as a wheel at speed would."""
    assert robot.ask("R 1 466 300 0 40 1 -40 2 40 3 -40") == "D"
    mark = robot.mark
    fed = 0
    while fed < 400 and not robot.board.events_of("stopall", mark):
        robot.board.send("enc 3 -3 3 -3 0")
        fed += 3
        time.sleep(0.005)
    stop = robot.board.wait_event("stopall", since=mark, timeout_s=1)
    assert 300 <= fed <= 330  # it stopped at 300 units, within a few polls
    assert stop.word == "stopall"
    assert robot.ask("I") == "D"


def test_the_job_buffer_takes_twenty_then_says_full(robot):
    replies = [robot.ask(f"J {seq % 10} {60000 + 50} 0 60000 0 50") for seq in range(21)]
    assert replies == ["D"] * 20 + ["X"]  # the running job counts among the 20
    assert robot.ask("S 1 0") == "D"
    assert robot.ask("I") == "D"


def test_harness_keeps_up_with_back_to_back_lines(robot):
    """Stop-and-wait V lines: each answered, none lost, at near wire speed."""
    t0 = time.monotonic()
    n = 60
    for i in range(n):
        seq = (i + 1) % 10
        p = 50 + i % 2
        assert robot.ask(f"V {seq} {6 + 4 * p} 0 {p} 1 {p} 2 {p} 3 {p}") == "D"
    per_cmd = (time.monotonic() - t0 - n * SETTLE_S) / n
    wire = (len(f"V 1 206 0 50 1 50 2 50 3 50\r") + 1) * 10 / 115200
    assert per_cmd < 3 * wire

"""The board sleeps between events and the harness skips the sleeping cycles (#13 item 1): an
idle venus.elf is asleep most of its time and costs the host a wake-up per event, while a
sketch that never sleeps is simulated cycle by cycle; a line that arrives while the board
sleeps enters at the moment it arrives (not earlier, at the cycle the sleep began), so the
wire's timing is what it was. The side channel's `stats` order reports the cycles."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "firmware" / "simavr"))
from simavr_board import TESTFW_ELF, VENUS_ELF, SimavrBoard, build_firmware, build_harness  # noqa: E402

BYTE_S = 10 / 115200  # 8N1 at the PC's baud rate


@pytest.fixture(scope="module", autouse=True)
def built():
    build_firmware()
    build_harness(testfw=True)


def stats(board) -> dict[str, int]:
    mark = board.mark()
    board.send("stats")
    ev = board.wait_event("stats", since=mark)
    return {k: int(v) for k, v in (a.split("=") for a in ev.args)}


def window(board, seconds: float) -> tuple[float, float]:
    """(share of the AVR's cycles asleep, host waits a second of wall time) over `seconds`."""
    a, t0 = stats(board), time.monotonic()
    time.sleep(seconds)
    b, t1 = stats(board), time.monotonic()
    run = b["cycles"] - a["cycles"]
    assert run > 0.5 * 16e6 * (t1 - t0)  # the board ran (paced, near real time)
    return (b["asleep"] - a["asleep"]) / run, (b["waits"] - a["waits"]) / (t1 - t0)


def test_an_idle_board_sleeps_and_its_sleep_is_not_simulated():
    with SimavrBoard(VENUS_ELF) as board:
        board.open_serial(timeout_s=1.0)
        board.wait_event("reset")
        time.sleep(0.3)
        asleep, waits = window(board, 1.0)
        # awake: the millis() tick's pass, and the encoder board's read every 5 ms (Wire waits
        # for its bytes awake)
        assert asleep > 0.7, asleep
        assert waits < 3000  # about one wake-up an event (the tick at 1 kHz, the transfers)


def test_a_sketch_that_never_sleeps_is_simulated_cycle_by_cycle():
    with SimavrBoard(TESTFW_ELF) as board:
        board.open_serial(timeout_s=1.0)
        board.wait_event("reset")
        time.sleep(0.2)
        asleep, _ = window(board, 0.5)
        assert asleep < 0.01


def test_a_line_that_comes_while_the_board_sleeps_is_answered_no_sooner_than_the_wire_allows():
    """Bytes enter at the cycle they arrive at: were they put in at the cycle the board fell
    asleep, the board would answer before the line could have crossed the wire."""
    with SimavrBoard(VENUS_ELF) as board:
        port = board.open_serial(timeout_s=1.0)
        board.wait_event("reset")
        time.sleep(0.3)
        port.write(b"H\r")  # the original format, no CRC: plain lines
        assert port.read(1) == b"D"
        rtts = []
        for i in range(30):
            time.sleep(0.0137 * (1 + i % 5))  # land at every phase of the board's sleep
            params = (0, 30 + i % 3, 1, -30)
            line = f"V {i % 10} {sum(map(abs, params))} {' '.join(map(str, params))}\r".encode()
            t0 = time.monotonic()
            port.write(line)
            reply = port.read(1)
            rtts.append(time.monotonic() - t0)
            assert reply == b"D", reply
        wire = (len(line) + 1) * BYTE_S  # the line, then its reply byte (the board's 117647 baud: shorter)
        assert min(rtts) > wire - 0.0003, (min(rtts), wire)  # the harness's output may lead by a slice

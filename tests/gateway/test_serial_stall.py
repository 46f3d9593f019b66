"""The serial driver on a host that stalls: a real pty, the test playing the board byte by byte.

The link waits out a late copy's reply in wall time (the settle). A gateway that stalled past it
then wrote the next line and read the bytes that had waited meanwhile as its answer: a late `D`
to the last line's second copy acked a line the board had not answered, and a command was lost
(once in 10^4 of bench/gateway.py's host-build fault phase at a load of 18-24). Bytes already
waiting are now read before anything is written.
"""
from __future__ import annotations

import os
import time
import tty

from services.arduino_gateway.link import Link, Request
from services.arduino_gateway.serial_link import SerialDriver


def read_lines(fd: int, timeout_s: float = 0.05) -> list[bytes]:
    import select
    data = b""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if select.select([fd], [], [], 0.005)[0]:
            data += os.read(fd, 4096)
    return [line for line in data.split(b"\r") if line]


def turn_until(driver: SerialDriver, pred, timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        driver.turn()
        if pred():
            return True
    return False


def test_a_late_reply_that_waited_through_a_stall_acks_nothing():
    master, slave = os.openpty()
    tty.setraw(master)
    tty.setraw(slave)
    link = Link(firmware="venus", confirm="never", probe_period_s=0, margin_s=0.005)
    driver = SerialDriver(link, os.ttyname(slave), tick=lambda now: None)
    try:
        # the handshake: H 1 *HH -> D, then the bare probe I -> C (CRC mode)
        def board_handshake() -> bool:
            for line in read_lines(master, 0.005):
                os.write(master, b"D" if line.startswith(b"H") else b"C")
            return link.up
        assert turn_until(driver, lambda: board_handshake())
        results: dict[str, str | None] = {}
        link.submit(Request("V", (0, 50, 1, -50), on_done=lambda r: results.setdefault("a", r)))
        copies = []
        assert turn_until(driver, lambda: copies.extend(read_lines(master, 0.002)) or len(copies) >= 2)
        os.write(master, b"D")  # the first copy's reply, late: A is done, the link settles
        assert turn_until(driver, lambda: "a" in results) and results["a"] == "done"
        os.write(master, b"D")  # the second copy's (a duplicate's) reply
        link.submit(Request("V", (0, 20, 1, -20), on_done=lambda r: results.setdefault("b", r)))
        time.sleep(0.1)  # the host stalls past the settle: the D waits in the port
        end = time.monotonic() + 0.05
        got = []
        while time.monotonic() < end:
            driver.turn()
            got += read_lines(master, 0.001)
        assert any(b"V" in line and b" 20 " in line for line in got), "B never went"
        assert "b" not in results, "a late D of A's copy acked B"
        os.write(master, b"D")
        assert turn_until(driver, lambda: "b" in results) and results["b"] == "done"
        assert link.stats.stray_bytes >= 1
    finally:
        driver.close(time.monotonic())
        os.close(master)
        os.close(slave)

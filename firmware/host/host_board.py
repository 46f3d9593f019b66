"""Drive firmware/build/venus_host from Python: its pty as a pyserial port, its side channel
(stdin orders, stdout events) per firmware/SIDE_CHANNEL.md, through venus.sidechannel.

    with HostBoard() as board:
        port = board.open_serial()          # opening the port resets the board
        board.wait_event("stopall")         # boot: every motor stopped
        port.write(b"V 1 50 0 50\\r"); port.read(1)
        board.send("enc 10 10 10 10 0")

Used by tests/firmware/test_host_*.py.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

from venus.sidechannel import BUS_WORDS, BoardProcess, Event, pid_alive  # noqa: F401  (re-exported)

FIRMWARE = Path(__file__).resolve().parents[1]
VENUS_HOST = FIRMWARE / "build" / "venus_host"


def build_host() -> Path:
    """Build venus_host if needed (a few seconds at most); return its path."""
    subprocess.run(["make", "-s", "-C", str(FIRMWARE), "host"], check=True)
    return VENUS_HOST


class HostBoard(BoardProcess):
    """One venus_host process: `HostBoard("--no-hold", "--speed", "4")`."""

    def __init__(self, *args: str, binary: Path = VENUS_HOST) -> None:
        super().__init__([str(binary), *args])

    def open_serial(self, timeout_s: float = 1.0):
        return super().open_serial(timeout_s)

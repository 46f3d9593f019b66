"""Drive venus_simavr from Python: start it, read its side channel, open its serial port.

Used by tests/firmware/test_simavr_*.py and bench/firmware.py, through venus.sidechannel. The
process is always ended by its own pid (quit, SIGTERM, then SIGKILL after a grace period).

    with SimavrBoard(elf) as board:
        port = board.open_serial()          # releases the board from reset, as an Uno
        board.wait_event("reset")
        port.write(b"H\\r")
        board.send("enc 10 10 10 10 0")
        board.wait_event("motor", lambda e: e.args == ["0", "50"])
"""
from __future__ import annotations

import subprocess
from pathlib import Path

from venus.sidechannel import BoardProcess, Event  # noqa: F401  (re-exported)

FIRMWARE = Path(__file__).resolve().parents[1]
BUILD = FIRMWARE / "build"
BINARY = BUILD / "venus_simavr"
TESTFW_ELF = BUILD / "simavr_testfw.elf"
VENUS_ELF = BUILD / "venus.elf"


def build_harness(testfw: bool = True) -> None:
    """make -C firmware/simavr [testfw]; raises CalledProcessError with make's output."""
    targets = ["all", "testfw"] if testfw else ["all"]
    subprocess.run(["make", "-s", "-C", str(FIRMWARE / "simavr"), *targets],
                   check=True, capture_output=True, text=True)


def build_firmware() -> None:
    """make -C firmware all: the real venus.elf (and, through it, the harness)."""
    subprocess.run(["make", "-s", "-C", str(FIRMWARE), "all"],
                   check=True, capture_output=True, text=True)


class SimavrBoard(BoardProcess):
    """One venus_simavr process running an AVR image, and its side channel."""

    def __init__(self, elf: Path | str, *, hold: bool = True, freerun: bool = False,
                 link: Path | str | None = None, binary: Path | str = BINARY) -> None:
        argv = [str(binary)]
        if link:
            argv += ["--link", str(link)]
        if not hold:
            argv.append("--no-hold")
        if freerun:
            argv.append("--freerun")
        super().__init__([*argv, str(elf)])

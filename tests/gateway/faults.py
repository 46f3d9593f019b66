"""Fault runs shared by the tests and bench/gateway.py: many distinct commands through the fault
relay, then the board's own record of what it ran, matched against what was asked.

Command i is a V with four (motor power) pairs whose powers are a function of i alone, with both
signs and never 0, so every execution leaves four `motor M P` events that name exactly one i. A
set of four powers that is no command's is a corrupted command that the board ran.
"""
from __future__ import annotations

import json
import random
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from board import Board  # noqa: E402
from services.arduino_gateway.link import Link, Request  # noqa: E402
from services.arduino_gateway.serial_link import SerialDriver  # noqa: E402


def powers_for(i: int) -> tuple[int, int, int, int]:
    rng = random.Random(i * 7919 + 17)
    return tuple(rng.choice((-1, 1)) * rng.randint(1, 100) for _ in range(4))


def command(i: int) -> tuple[int, ...]:
    p = powers_for(i)
    return (0, p[0], 1, p[1], 2, p[2], 3, p[3])


@dataclass
class FaultResult:
    commands: int
    acked: int
    failed: int
    executed_exactly_once: int
    executed_twice_or_more: int
    never_executed: int
    corrupted_executed: int
    in_order: bool
    seconds: float
    link: dict = field(default_factory=dict)
    relay: str = ""
    seed: int = 0
    corrupted_runs: list = field(default_factory=list)  # what ran that no command asked for


def match(board: Board, n: int, details: list | None = None) -> tuple[Counter, int, bool]:
    """How often each command ran, how many runs were of no command, whether in order.
    `details` gets one dict per such run: the board's clock, the motors and powers, the command
    before it."""
    motors = [(us, int(a[0]), int(a[1])) for us, w, a in board.events() if w == "motor"]
    return match_events(motors, n, details)


def match_events(motors: list[tuple[int, int, int]], n: int, details: list | None = None) -> tuple[Counter, int, bool]:
    """`match` over (clock_us, motor, power) events. A command's run is four events, motors 0..3
    in its line's order; the events are read four at a time, but a run that is no command's is
    cut short where a command's own four begin within it, so one stray event (a damaged line with
    fewer motors, a motor twice) costs one corrupted run and never shifts every later group (it
    did: one such event turned the 1,818 of 2,000 original-format commands run once into 420)."""
    want = {powers_for(i): i for i in range(n)}

    def known(at: int) -> int | None:
        group = motors[at:at + 4]
        if len(group) < 4 or sorted(m for _, m, _ in group) != [0, 1, 2, 3]:
            return None
        return want.get(tuple(p for _, p in sorted((m, p) for _, m, p in group)))

    runs: Counter = Counter()
    corrupted = 0
    order_ok = True
    last = -1
    at = 0
    while at < len(motors):
        i = known(at)
        if i is not None:
            runs[i] += 1
            order_ok = order_ok and i > last
            last = i
            at += 4
            continue
        size = next((j for j in range(1, 4) if known(at + j) is not None), min(4, len(motors) - at))
        corrupted += 1
        if details is not None:
            group = motors[at:at + size]
            details.append({"us": group[0][0], "motors": [[m, p] for _, m, p in group], "after": last,
                            "next_asked": powers_for(last + 1) if last + 1 < n else None})
        at += size
    return runs, corrupted, order_ok


def shipped_link() -> Link:
    """The link exactly as `python -m services.arduino_gateway` builds it with no flags."""
    from services.arduino_gateway.__main__ import build_parser, make_link
    return make_link(build_parser().parse_args([]))


def run(n: int, drop: float, corrupt: float, dup: float = 0.0, delay_ms: float = 0.0, firmware: str = "venus",
        kind: str = "host", margin_s: float = 0.003, seed: int = 1, timeout_s: float = 600.0,
        confirm: str = "noisy", shipped: bool = False, keep: Path | None = None) -> FaultResult:
    """`shipped`: the gateway's own link on its defaults (firmware auto, ack margin, retries,
    confirm, the reset probe), instead of the tuned one the other arguments describe.
    `keep`: a folder for the board's event log (`board_events.txt`: clock in us, word, args),
    the relay's byte trace (`relay_trace.txt`, see `board_bytes`) and the result
    (`result.json`), so that a failure can be looked at and replayed."""
    board = Board(kind)
    argv = [sys.executable, "-m", "services.arduino_gateway.fault_relay", "--board", board.pty,
            "--drop", str(drop), "--corrupt", str(corrupt), "--dup", str(dup),
            "--delay-ms", str(delay_ms), "--seed", str(seed)]
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
        argv += ["--trace", str(keep / "relay_trace.txt")]
    relay = subprocess.Popen(argv, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        pty = relay.stdout.readline().split("=", 1)[1].strip()
        if shipped:
            link = shipped_link()
            driver = SerialDriver(link, pty, tick=lambda now: None)
        else:
            link = Link(firmware=firmware, margin_s=margin_s, retries=500, confirm=confirm, probe_period_s=0)
            driver = SerialDriver(link, pty, tick=lambda now: None, stuck_s=30.0)
        results: list[str | None] = []
        t0 = time.monotonic()
        while not link.up and time.monotonic() - t0 < 30:
            driver.turn()
        t0 = time.monotonic()
        i = 0
        while len(results) < n and time.monotonic() - t0 < timeout_s:
            if i < n and not link.busy and link.up:
                link.submit(Request("V", command(i), on_done=results.append))
                i += 1
            driver.turn()
        seconds = time.monotonic() - t0
        driver.close(time.monotonic())
        time.sleep(0.3)
        details: list = []
        runs, corrupted, in_order = match(board, n, details)
        relay.send_signal(15)
        out, _ = relay.communicate(timeout=5)
        stats = link.stats
        result = FaultResult(
            commands=n, acked=sum(r == "done" for r in results), failed=sum(r is None for r in results),
            executed_exactly_once=sum(1 for i in range(n) if runs[i] == 1),
            executed_twice_or_more=sum(1 for i in range(n) if runs[i] > 1),
            never_executed=sum(1 for i in range(n) if runs[i] == 0), corrupted_executed=corrupted,
            in_order=in_order, seconds=seconds,
            link={k: v for k, v in vars(stats).items() if k != "rtts"}, relay=out.strip().splitlines()[-1] if out else "",
            seed=seed, corrupted_runs=details)
        if keep is not None:
            with open(keep / "board_events.txt", "w") as f:
                for us, word, args in board.events():
                    f.write(" ".join((str(us), word, *args)) + "\n")
            lost = [i for i in range(n) if runs[i] == 0]
            (keep / "result.json").write_text(json.dumps({**vars(result), "lost": lost}, indent=1))
        return result
    finally:
        if relay.poll() is None:
            relay.kill()
            relay.wait()
        board.stop()


def board_bytes(trace: Path) -> bytes:
    """What the board was given, in order, from a relay's `--trace` file: replay it to a board
    (or through the firmware's parser) to see a failure again byte for byte."""
    out = bytearray()
    for row in Path(trace).read_text().splitlines():
        _, mark, data = row.split(" ", 2)
        if mark == ">":
            out += bytes.fromhex(data)
    return bytes(out)


def replay(trace: Path, n: int) -> dict:
    """A kept run's board-bound bytes through the board's own line check (venus_linecheck, CRC
    mode): seconds instead of the run's minutes. Every V line the board would take, matched to
    the commands 0..n-1 by its powers: `unasked` lists those that are no command's (offset in
    the bytes, seq, pairs), `taken` counts the commands' own lines."""
    linecheck = ROOT / "firmware" / "build" / "venus_linecheck"
    subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), "host"], check=True)
    out = subprocess.run([str(linecheck)], input=board_bytes(trace), capture_output=True, check=True).stdout
    want = {tuple(sorted(zip(command(i)[0::2], command(i)[1::2]))) for i in range(n)}
    taken, unasked = 0, []
    for row in out.decode().splitlines():
        off, letter, seq, *nums = row.split()
        if letter != "V":
            continue
        pairs = tuple(sorted(zip(map(int, nums[0::2]), map(int, nums[1::2]))))
        if pairs in want:
            taken += 1
        else:
            unasked.append((int(off), int(seq), pairs))
    return {"taken": taken, "unasked": unasked}


if __name__ == "__main__":
    import json
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    fw = sys.argv[2] if len(sys.argv) > 2 else "venus"
    r = run(n, 0.05, 0.01, firmware=fw, delay_ms=float(sys.argv[3]) if len(sys.argv) > 3 else 0.0)
    print(json.dumps(vars(r), indent=1))

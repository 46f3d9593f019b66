"""A fault-injecting relay between a gateway and a board: a pty pair in the middle.

    python -m services.arduino_gateway.fault_relay --board /dev/pts/7 --drop 0.05 --corrupt 0.01

It opens the board's port as a client would, makes a new pty for the gateway, and copies bytes
both ways, each byte independently dropped, corrupted (xor with a random non-zero byte),
duplicated or delayed (0..--delay-ms, order kept) at the given rates. It prints
`ready pty=PATH` on stdout once the gateway may open PATH, and on SIGTERM or stdin closing a last
line `stats {json}` with what it did to how many bytes, each way. A radio link is the model:
noise eats and garbles bytes, never reorders them.

Each way has its own random stream, seeded from `--seed` and the direction, so what happens to
the k-th byte each way depends on the seed and k alone, not on how the two ways' reads
interleave: a run replays exactly as long as the gateway sends the same bytes. `--trace FILE`
writes what each side was given, as it was given (`TIME > HEX` to the board, `TIME < HEX` to the
gateway, monotonic seconds), so a failure can be replayed byte for byte (tests/gateway/faults.py
`board_bytes` reads it back).
"""
from __future__ import annotations

import argparse
import json
import os
import random
import select
import signal
import sys
import termios
import time
import tty
from collections import deque


def _raw(fd: int) -> None:
    tty.setraw(fd)
    attrs = termios.tcgetattr(fd)
    attrs[4] = attrs[5] = termios.B115200
    termios.tcsetattr(fd, termios.TCSANOW, attrs)


class Direction:
    def __init__(self, name: str, rng: random.Random, drop: float, corrupt: float, dup: float, delay_s: float):
        self.name = name
        self.rng = rng
        self.drop, self.corrupt, self.dup, self.delay_s = drop, corrupt, dup, delay_s
        self.queue: deque[tuple[float, int]] = deque()
        self.last_release = 0.0
        self.stats = {"bytes": 0, "dropped": 0, "corrupted": 0, "duplicated": 0, "delayed": 0}

    def take(self, data: bytes, now: float) -> None:
        rng = self.rng
        for b in data:
            self.stats["bytes"] += 1
            if rng.random() < self.drop:
                self.stats["dropped"] += 1
                continue
            if rng.random() < self.corrupt:
                b ^= rng.randrange(1, 256)
                self.stats["corrupted"] += 1
            copies = 2 if rng.random() < self.dup else 1
            self.stats["duplicated"] += copies - 1
            delay = rng.random() * self.delay_s if self.delay_s else 0.0
            if delay:
                self.stats["delayed"] += 1
            release = max(now + delay, self.last_release)
            self.last_release = release
            for _ in range(copies):
                self.queue.append((release, b))

    def due(self, now: float) -> bytes:
        out = bytearray()
        while self.queue and self.queue[0][0] <= now:
            out.append(self.queue.popleft()[1])
        return bytes(out)

    def next_release(self) -> float | None:
        return self.queue[0][0] if self.queue else None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.arduino_gateway.fault_relay", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--board", required=True, help="the board's serial port (a pty path)")
    p.add_argument("--drop", type=float, default=0.0, help="probability a byte is lost")
    p.add_argument("--corrupt", type=float, default=0.0, help="probability a byte is changed")
    p.add_argument("--dup", type=float, default=0.0, help="probability a byte arrives twice")
    p.add_argument("--delay-ms", type=float, default=0.0, help="each byte held 0..this long (order kept)")
    p.add_argument("--seed", type=int, default=1, help="the faults' random streams (one each way)")
    p.add_argument("--trace", help="write every chunk each side was given to this file")
    p.add_argument("--both-ways", action=argparse.BooleanOptionalAction, default=True,
                   help="faults on replies too (default: yes)")
    args = p.parse_args(argv)

    rates = (args.drop, args.corrupt, args.dup, args.delay_ms / 1000.0)
    to_board = Direction("to_board", random.Random(f"{args.seed}:to_board"), *rates)
    to_gateway = Direction("to_gateway", random.Random(f"{args.seed}:to_gateway"),
                           *(rates if args.both_ways else (0.0, 0.0, 0.0, 0.0)))
    trace = open(args.trace, "w") if args.trace else None
    board = os.open(args.board, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    _raw(board)
    master, slave = os.openpty()
    _raw(slave)
    os.set_blocking(master, False)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *a: stopping.append(1))
    signal.signal(signal.SIGINT, lambda *a: stopping.append(1))
    print(f"ready pty={os.ttyname(slave)}", flush=True)
    watch = [master, board, sys.stdin.fileno()]
    while not stopping:
        now = time.monotonic()
        releases = [t for t in (to_board.next_release(), to_gateway.next_release()) if t is not None]
        wait = max(0.0, min(releases) - now) if releases else 0.05
        try:
            ready, _, _ = select.select(watch, [], [], min(wait, 0.05))
        except InterruptedError:
            continue
        now = time.monotonic()
        if sys.stdin.fileno() in ready and not os.read(sys.stdin.fileno(), 256):
            break
        for fd, direction in ((master, to_board), (board, to_gateway)):
            if fd in ready:
                try:
                    direction.take(os.read(fd, 4096), now)
                except (BlockingIOError, OSError):
                    pass  # the gateway side between two opens: nothing to read
        for fd, direction, mark in ((board, to_board, ">"), (master, to_gateway, "<")):
            out = direction.due(now)
            if out:
                if trace is not None:
                    trace.write(f"{now:.6f} {mark} {out.hex()}\n")
                try:
                    os.write(fd, out)
                except (BlockingIOError, OSError):
                    pass  # nobody listening: the bytes are lost, as on a radio
    print("stats " + json.dumps({"to_board": to_board.stats, "to_gateway": to_gateway.stats}), flush=True)
    if trace is not None:
        trace.close()
    for fd in (master, slave, board):
        os.close(fd)
    return 0


if __name__ == "__main__":
    sys.exit(main())

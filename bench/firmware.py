"""Firmware benchmark: the AVR image in simavr behind its pty, at 115200 baud.

Measures, stop-and-wait as the gateway talks to the robot (write a line, wait for its one-byte
reply):
  - the ack round trip of a `V` line for four motors: median and p99 [ms];
  - commands per second over a run of such lines, beside the wire limit for the same lines:
    (bytes per line + the reply byte) * 10 bits / 115200 s per command (8N1);
  - the peak RSS of the simavr process.
Target: commands/s >= 85 % of the wire limit.

It builds what it needs (`make -C firmware all`, `make -C firmware/simavr`). The last line of
output is one line of JSON:
  {"ack_rtt_p50_ms": ..., "ack_rtt_p99_ms": ..., "cmds_per_s": ..., "wire_limit_cmds_per_s": ...}

    .venv/bin/python bench/firmware.py [--count N] [--elf PATH]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware" / "simavr"))
from simavr_board import TESTFW_ELF, VENUS_ELF, SimavrBoard, build_firmware, build_harness  # noqa: E402

BAUD = 115200
BITS_PER_BYTE = 10  # 8N1
TARGET = 0.85


def v_line(seq: int, power: int) -> bytes:
    """`V seq chk 0 P 1 -P 2 P 3 -P`: four drive motors; chk = sum of |params| after it."""
    pairs = [(0, power), (1, -power), (2, power), (3, -power)]
    params = [x for pair in pairs for x in pair]
    chk = sum(abs(x) for x in params)
    return ("V %d %d %s\r" % (seq, chk, " ".join(str(x) for x in params))).encode()


def peak_rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return 0


def percentile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def run(elf: Path, count: int, warmup: int) -> dict:
    with SimavrBoard(elf) as board:
        port = board.open_serial(timeout_s=1.0)
        board.wait_event("reset")
        time.sleep(0.3)  # let setup() finish and print whatever it prints
        port.reset_input_buffer()
        port.write(b"H\r")
        if port.read(1) != b"D":
            raise RuntimeError("no D to the handshake")

        rtts: list[float] = []
        lost = wrong = 0
        seq = 0
        t_start = 0.0
        for i in range(warmup + count):
            if i == warmup:
                t_start = time.perf_counter()
            seq = (seq + 1) % 10
            line = v_line(seq, 50 if i % 2 else 60)  # alternate powers: the motors are rewritten
            t0 = time.perf_counter()
            port.write(line)
            reply = port.read(1)
            t1 = time.perf_counter()
            if not reply:
                lost += 1
                continue
            if reply != b"D":
                wrong += 1
            if i >= warmup:
                rtts.append(t1 - t0)
        elapsed = time.perf_counter() - t_start
        port.write(b"S %d 0\r" % ((seq + 1) % 10))
        port.read(1)
        rss = peak_rss_kb(board.pid)

    line_bytes = len(v_line(1, 50))
    wire_s = (line_bytes + 1) * BITS_PER_BYTE / BAUD
    return {
        "elf": str(elf),
        "count": count,
        "line_bytes": line_bytes,
        "lost": lost,
        "wrong": wrong,
        "rtt_ms": [r * 1e3 for r in rtts],
        "cmds_per_s": count / elapsed,
        "wire_s": wire_s,
        "wire_limit_cmds_per_s": 1.0 / wire_s,
        "peak_rss_kb": rss,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=1000, help="V lines to time (default 1000)")
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--elf", type=Path, default=None,
                    help="AVR image (default: firmware/build/venus.elf, built first)")
    ap.add_argument("--no-floor", action="store_true",
                    help="skip the harness floor (the test sketch, which acks before its I2C)")
    args = ap.parse_args()

    try:
        if args.elf is None:
            build_firmware()
        build_harness(testfw=True)
    except subprocess.CalledProcessError as e:
        print(f"build failed: {' '.join(e.cmd)}\n{e.stdout}{e.stderr}", file=sys.stderr)
        return 1
    elf = args.elf or VENUS_ELF

    floor = None
    if not args.no_floor and elf != TESTFW_ELF:
        floor = run(TESTFW_ELF, max(200, args.count // 2), args.warmup)
    r = run(elf, args.count, args.warmup)
    rtt = r["rtt_ms"]
    p50, p99 = statistics.median(rtt), percentile(rtt, 0.99)
    share = r["cmds_per_s"] / r["wire_limit_cmds_per_s"]
    print(f"firmware benchmark: {r['elf']} in simavr, 115200 8N1, stop-and-wait")
    print(f"  line            {v_line(1, 50)!r}: {r['line_bytes']} bytes + 1 reply byte")
    print(f"  wire time       {r['wire_s'] * 1e3:7.3f} ms a command")
    print(f"  ack round trip  median {p50:7.3f} ms   p99 {p99:7.3f} ms   max {max(rtt):7.3f} ms"
          f"   ({len(rtt)} lines, {r['lost']} lost, {r['wrong']} not D)")
    print(f"  commands/s      {r['cmds_per_s']:7.1f}   wire limit {r['wire_limit_cmds_per_s']:7.1f}"
          f"   = {share * 100:5.1f} % (target >= {TARGET * 100:.0f} %: "
          f"{'met' if share >= TARGET else 'NOT met'})")
    print(f"  simavr peak RSS {r['peak_rss_kb'] / 1024:7.1f} MB")
    if floor:
        f50 = statistics.median(floor["rtt_ms"])
        print(f"  harness floor   median {f50:7.3f} ms, "
              f"{floor['cmds_per_s'] / floor['wire_limit_cmds_per_s'] * 100:5.1f} % of the wire limit "
              f"(the test sketch acks each V at once: pty, pacing and simavr without the firmware);")
        print(f"                  the firmware adds {p50 - f50:6.3f} ms a command "
              f"(parsing, and its I2C writes when they come before the ack)")
    print(json.dumps({
        "ack_rtt_p50_ms": round(p50, 3),
        "ack_rtt_p99_ms": round(p99, 3),
        "cmds_per_s": round(r["cmds_per_s"], 1),
        "wire_limit_cmds_per_s": round(r["wire_limit_cmds_per_s"], 1),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())

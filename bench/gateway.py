"""Benchmark of the Arduino gateway's link.

1. Against the AVR image in simavr at 115200 baud: back-to-back four-motor V commands through
   the gateway's link; commands per second as a fraction of the wire limit (the rate the line's
   own bytes allow at 115200 8N1), ack round trip (median, p99).
2. Through the fault relay (5 % of bytes dropped, 1 % corrupted, both ways) on the host build:
   >= 10,000 distinct commands in CRC mode, and a shorter run in the original format to show
   that its checksum alone lets corrupted commands run. Counted from the board's side channel.
Peak RSS of the processes involved. The last line is one JSON object.
"""
from __future__ import annotations

import json
import os
import resource
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "gateway"))

from board import Board, available  # noqa: E402
import faults  # noqa: E402
from services.arduino_gateway.link import Link, Request  # noqa: E402
from services.arduino_gateway.serial_link import SerialDriver  # noqa: E402

N_WIRE = int(os.environ.get("BENCH_GATEWAY_WIRE", "3000"))
N_FAULT = int(os.environ.get("BENCH_GATEWAY_FAULTS", "10000"))
N_LEGACY = int(os.environ.get("BENCH_GATEWAY_LEGACY", "2000"))


def vm_hwm_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def wire_run(kind: str, n: int) -> dict:
    board = Board(kind)
    try:
        link = Link(firmware="venus", keep_rtts=n + 100)
        driver = SerialDriver(link, board.pty, tick=lambda now: None)
        t0 = time.monotonic()
        while not link.up and time.monotonic() - t0 < 10:
            driver.turn()
        assert link.up, "no handshake with the board"
        link.stats.rtts.clear()
        done: list[str | None] = []
        i = 0
        t0 = time.monotonic()
        while len(done) < n and time.monotonic() - t0 < 120:
            if i < n and link.queued() == 0:  # one waiting in the queue, one on the wire
                link.submit(Request("V", faults.command(i), on_done=done.append))
                i += 1
            driver.turn()
        seconds = time.monotonic() - t0
        rss = vm_hwm_kb(board.proc.pid)
        driver.close(time.monotonic())
        time.sleep(0.3)
        runs, corrupted, in_order = faults.match(board, n)
        sizes = [len(link.codec.encode("V", faults.command(k), (k + 1) % 10).data) for k in range(n)]
        line_bytes = statistics.mean(sizes)
        wire_limit = link.spec.baud / link.spec.bits_per_byte / line_bytes
        cps = len(done) / seconds
        return {"board": kind, "commands": n, "acked": sum(r == "done" for r in done), "seconds": seconds,
                "cmds_per_s": cps, "line_bytes": line_bytes, "wire_limit_cmds_per_s": wire_limit,
                "wire_fraction": cps / wire_limit, "rtt_median_ms": 1e3 * statistics.median(link.stats.rtts),
                "rtt_p99_ms": 1e3 * pct(link.stats.rtts, 0.99), "line_wire_ms": 1e3 * line_bytes * 10 / 115200,
                "executed_exactly_once": sum(1 for k in range(n) if runs[k] == 1), "corrupted_executed": corrupted,
                "retries": link.stats.retries, "board_peak_rss_kb": rss}
    finally:
        board.stop()


def main() -> int:
    out: dict = {}
    kind = "simavr" if available("simavr") else "host"
    w = wire_run(kind, N_WIRE)
    out["wire"] = w
    print(f"[{kind} 115200] {w['cmds_per_s']:.1f} cmds/s, wire limit {w['wire_limit_cmds_per_s']:.1f} "
          f"({w['line_bytes']:.1f}-byte lines) -> {100 * w['wire_fraction']:.1f} % of the wire; "
          f"ack rtt median {w['rtt_median_ms']:.3f} ms p99 {w['rtt_p99_ms']:.3f} ms "
          f"(line alone {w['line_wire_ms']:.3f} ms); executed once {w['executed_exactly_once']}/{w['commands']}; "
          f"board peak RSS {w['board_peak_rss_kb']} kB", flush=True)
    runs = {}
    for name, fw, n in (("original", "original", N_LEGACY), ("venus_crc", "venus", N_FAULT)):
        r = faults.run(n, drop=0.05, corrupt=0.01, firmware=fw, margin_s=0.003, seed=5, timeout_s=1800)
        runs[name] = r
        print(f"[faults 5% drop 1% corrupt, {name}] {r.commands} commands in {r.seconds:.0f} s: executed exactly "
              f"once {r.executed_exactly_once}, twice+ {r.executed_twice_or_more}, never {r.never_executed}, "
              f"corrupted executed {r.corrupted_executed}; link {r.link}", flush=True)
        out[f"faults_{name}"] = vars(r)
    out["gateway_peak_rss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    crc = runs["venus_crc"]
    out["summary"] = {"cmds_per_s": round(w["cmds_per_s"], 1), "wire_fraction": round(w["wire_fraction"], 4),
                      "fault_commands": crc.commands, "executed_exactly_once": crc.executed_exactly_once,
                      "corrupted_executed": crc.corrupted_executed}
    Path(ROOT / "out").mkdir(exist_ok=True)
    (ROOT / "out" / "bench_gateway.json").write_text(json.dumps(out, indent=1))
    targets = w["wire_fraction"] >= 0.85 and crc.executed_exactly_once == crc.commands and crc.corrupted_executed == 0
    print("targets met" if targets else "TARGETS NOT MET", flush=True)
    print(json.dumps(out["summary"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

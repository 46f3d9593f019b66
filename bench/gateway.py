"""Benchmark of the Arduino gateway's link.

1. Against the AVR image in simavr at 115200 baud: back-to-back four-motor V commands through
   the gateway's link; commands per second as a fraction of the wire limit (the rate the line's
   own bytes allow at 115200 8N1), ack round trip (median, p99). Beside it, the floor: the same
   lines written stop-and-wait by a bare loop (os.write, select, os.read, nothing else), so
   what the gateway itself costs is the gap between the two; and both fractions counting the
   reply byte too, as bench/firmware.py does. The two run in alternating blocks, side by side,
   so that both see the same load (`of_floor` is the figure a loaded machine leaves honest).
2. Through the fault relay (5 % of bytes dropped, 1 % corrupted, both ways) on the host build:
   >= 10,000 distinct commands in CRC mode, and a shorter run in the original format to show
   that its checksum alone lets corrupted commands run. Counted from the board's side channel.
3. The shipped defaults: the service's own link (`python -m services.arduino_gateway` with no
   flags: firmware auto, 20 ms ack margin, --retries 30, the reset probe, confirm noisy) against
   the AVR image in simavr through the fault relay, 5 % drops, 1 % corruption, 1 % duplicates
   and up to 1 ms of delay on every byte, both ways: 10,000 commands, each executed exactly
   once, none corrupted executed, none lost (BENCH_GATEWAY_SHIPPED or --shipped for fewer).
   The run is kept in out/bench_gateway_shipped/ (--keep-log DIR elsewhere): the board's event
   log, the relay's byte trace and the result with what ran that no command asked for and which
   commands never ran, so a failure can be replayed (tests/gateway/faults.py `board_bytes`);
   the relay's faults follow --seed (one random stream each way: the k-th byte's fate depends on
   the seed and k alone).
Peak RSS of the processes involved. The last line is one JSON object.

    bench/gateway.py                                  # everything, the shipped defaults' seed 7
    bench/gateway.py --phases shipped --seed 8 --shipped 3000
    bench/gateway.py --phases wire                    # the wire fraction alone (about 30 s)
    bench/gateway.py --replay out/bench_gateway_shipped   # a kept run through the board's parser
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import select
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "gateway"))

import board as board_mod  # noqa: E402
from board import Board  # noqa: E402
import faults  # noqa: E402
from services.arduino_gateway.link import Link, Request  # noqa: E402
from services.arduino_gateway.serial_link import SerialDriver  # noqa: E402
from venus.measure import pct, status_kb  # noqa: E402

N_WIRE = int(os.environ.get("BENCH_GATEWAY_WIRE", "3000"))
N_FAULT = int(os.environ.get("BENCH_GATEWAY_FAULTS", "10000"))
N_LEGACY = int(os.environ.get("BENCH_GATEWAY_LEGACY", "2000"))
N_SHIPPED = int(os.environ.get("BENCH_GATEWAY_SHIPPED", "10000"))


def available(kind: str) -> bool:
    """The board binaries this bench can run (tests/gateway/board.py no longer says)."""
    if kind == "host":
        return board_mod.HOST.exists()
    return board_mod.SIMAVR.exists() and board_mod.ELF.exists()


class GatewayWire:
    """Back-to-back four-motor V commands through the gateway's link, run a block at a time."""

    def __init__(self, kind: str, n: int) -> None:
        self.kind, self.n = kind, n
        self.board = Board(kind)
        self.link = Link(firmware="venus", keep_rtts=n + 100)
        self.driver = SerialDriver(self.link, self.board.pty, tick=lambda now: None)
        t0 = time.monotonic()
        while not self.link.up and time.monotonic() - t0 < 10:
            self.driver.turn()
        assert self.link.up, "no handshake with the board"
        self.link.stats.rtts.clear()
        self.done: list[str | None] = []
        self.i = 0
        self.seconds = 0.0

    def block(self, upto: int) -> None:
        link, t0 = self.link, time.monotonic()
        while len(self.done) < upto and time.monotonic() - t0 < 120:
            while self.i < upto and link.queued() < 2:  # one on the wire, the next waiting all the time
                # (a turn pops one: with one queued, the turn that sends it left none to encode ahead)
                link.submit(Request("V", faults.command(self.i), on_done=self.done.append))
                self.i += 1
            self.driver.turn()
        self.seconds += time.monotonic() - t0

    def finish(self) -> dict:
        n, link, board = self.n, self.link, self.board
        try:
            rss = status_kb(board.proc.pid, "VmHWM")
            self.driver.close(time.monotonic())
            time.sleep(0.3)
            runs, corrupted, in_order = faults.match(board, n)
            sizes = [len(link.codec.encode("V", faults.command(k), (k + 1) % 10).data) for k in range(n)]
            line_bytes = statistics.mean(sizes)
            wire_limit = link.spec.baud / link.spec.bits_per_byte / line_bytes
            cps = len(self.done) / self.seconds
            return {"board": self.kind, "commands": n, "acked": sum(r == "done" for r in self.done),
                    "seconds": self.seconds, "cmds_per_s": cps, "line_bytes": line_bytes,
                    "wire_limit_cmds_per_s": wire_limit, "wire_fraction": cps / wire_limit,
                    "rtt_median_ms": 1e3 * statistics.median(link.stats.rtts),
                    "rtt_p99_ms": 1e3 * pct(link.stats.rtts, 99), "line_wire_ms": 1e3 * line_bytes * 10 / 115200,
                    "executed_exactly_once": sum(1 for k in range(n) if runs[k] == 1),
                    "corrupted_executed": corrupted, "retries": link.stats.retries, "board_peak_rss_kb": rss}
        finally:
            board.stop()


class FloorWire:
    """The same CRC lines, stop-and-wait, by the barest loop (os.write, select, os.read): what
    the board and the pty allow, run a block at a time beside the gateway's."""

    def __init__(self, kind: str, n: int) -> None:
        import termios
        import tty
        self.board = Board(kind)
        codec = Link(firmware="venus").codec
        codec.crc = True
        self.lines = [codec.encode("V", faults.command(k), (k + 1) % 10).data for k in range(n)]
        self.fd = fd = os.open(self.board.pty, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(fd)
        attrs = termios.tcgetattr(fd)
        attrs[4] = attrs[5] = termios.B115200
        termios.tcsetattr(fd, termios.TCSANOW, attrs)
        time.sleep(0.3)
        os.write(fd, codec.encode("H", (1,)).data)
        select.select([fd], [], [], 2.0)
        assert os.read(fd, 16).endswith(b"D"), "no D to the handshake"
        self.rtts: list[float] = []
        self.i = 0
        self.seconds = 0.0

    def block(self, upto: int) -> None:
        fd, t0 = self.fd, time.monotonic()
        for line in self.lines[self.i:upto]:
            a = time.monotonic()
            os.write(fd, line)
            got = b""
            while not got:
                if not select.select([fd], [], [], 1.0)[0]:
                    raise RuntimeError("no reply")
                got = os.read(fd, 16)
            self.rtts.append(time.monotonic() - a)
        self.i = max(self.i, min(upto, len(self.lines)))
        self.seconds += time.monotonic() - t0

    def finish(self) -> dict:
        try:
            os.close(self.fd)
        finally:
            self.board.stop()
        line_bytes = statistics.mean(len(x) for x in self.lines)
        cps = self.i / self.seconds
        return {"commands": self.i, "cmds_per_s": cps, "wire_fraction": cps * line_bytes * 10 / 115200,
                "rtt_median_ms": 1e3 * statistics.median(self.rtts), "rtt_p99_ms": 1e3 * pct(self.rtts, 99)}


def wire_runs(kind: str, n: int, n_floor: int, blocks: int = 10) -> tuple[dict, dict]:
    """The gateway and the floor in alternating blocks (two boards), so that both see the same
    load: on a shared machine the floor alone moved from 0.63 to 0.81 of the wire in two runs a
    minute apart, so a ratio taken from runs minutes apart measures the neighbours."""
    gw, floor = GatewayWire(kind, n), FloorWire(kind, n_floor)
    try:
        for b in range(1, blocks + 1):
            gw.block(n * b // blocks)
            floor.block(n_floor * b // blocks)
    finally:
        w = gw.finish()
        f = floor.finish()
    return w, f


def main() -> int:
    parser = argparse.ArgumentParser(prog="bench/gateway.py", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--phases", default="wire,faults,shipped",
                        help="which of wire, faults, shipped to run, comma-separated (default: all)")
    parser.add_argument("--seed", type=int, default=7, help="the fault relay's seed in the shipped phase (default 7)")
    parser.add_argument("--shipped", type=int, default=N_SHIPPED, help="commands in the shipped phase (default 10000)")
    parser.add_argument("--keep-log", type=Path, default=ROOT / "out" / "bench_gateway_shipped",
                        help="folder for the shipped phase's board log, relay trace and result")
    parser.add_argument("--replay", type=Path, metavar="DIR",
                        help="replay a kept shipped run (DIR/relay_trace.txt) through the board's own line check "
                             "and print the V lines it would take that no command asked for; run nothing else")
    args = parser.parse_args()
    if args.replay is not None:
        result = json.loads((args.replay / "result.json").read_text())
        r = faults.replay(args.replay / "relay_trace.txt", result["commands"])
        for off, seq, pairs in r["unasked"]:
            print(f"byte {off}: V seq {seq} {pairs}: no command's", flush=True)
        print(json.dumps({"taken": r["taken"], "unasked": len(r["unasked"])}))
        return 0
    phases = set(args.phases.split(","))
    unknown = phases - {"wire", "faults", "shipped"}
    if unknown:
        parser.error(f"unknown phases {sorted(unknown)}: wire, faults, shipped")
    out: dict = {}
    summary: dict = {}
    met = True
    kind = "simavr" if available("simavr") else "host"
    print(f"load average {os.getloadavg()[0]:.1f} at the start", flush=True)
    if "wire" in phases:
        met = wire_phase(kind, out, summary) and met
    if "faults" in phases:
        met = faults_phase(out, summary) and met
    if "shipped" in phases:
        met = shipped_phase(kind, args, out, summary) and met
    out["gateway_peak_rss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out["load_average_end"] = os.getloadavg()[0]
    out["summary"] = summary
    Path(ROOT / "out").mkdir(exist_ok=True)
    (ROOT / "out" / "bench_gateway.json").write_text(json.dumps(out, indent=1))
    print(f"load average {os.getloadavg()[0]:.1f} at the end", flush=True)
    print("targets met" if met else "TARGETS NOT MET", flush=True)
    print(json.dumps(summary))
    return 0


def wire_phase(kind: str, out: dict, summary: dict) -> bool:
    w, f = wire_runs(kind, N_WIRE, min(N_WIRE, 1500))
    with_reply = (w["line_bytes"] + 1) / w["line_bytes"]
    w["wire_fraction_with_reply"] = w["wire_fraction"] * with_reply
    f["wire_fraction_with_reply"] = f["wire_fraction"] * with_reply
    w["floor"] = f
    w["of_floor"] = w["cmds_per_s"] / f["cmds_per_s"]
    out["wire"] = w
    print(f"[{kind} 115200] {w['cmds_per_s']:.1f} cmds/s, wire limit {w['wire_limit_cmds_per_s']:.1f} "
          f"({w['line_bytes']:.1f}-byte lines) -> {100 * w['wire_fraction']:.1f} % of the wire "
          f"({100 * w['wire_fraction_with_reply']:.1f} % counting the reply byte); "
          f"ack rtt median {w['rtt_median_ms']:.3f} ms p99 {w['rtt_p99_ms']:.3f} ms "
          f"(line alone {w['line_wire_ms']:.3f} ms); executed once {w['executed_exactly_once']}/{w['commands']}; "
          f"board peak RSS {w['board_peak_rss_kb']} kB", flush=True)
    print(f"[{kind} 115200, bare stop-and-wait floor] {f['cmds_per_s']:.1f} cmds/s -> "
          f"{100 * f['wire_fraction']:.1f} % of the wire ({100 * f['wire_fraction_with_reply']:.1f} % counting "
          f"the reply byte); rtt median {f['rtt_median_ms']:.3f} ms p99 {f['rtt_p99_ms']:.3f} ms; "
          f"the gateway reaches {100 * w['of_floor']:.1f} % of it", flush=True)
    summary.update({"cmds_per_s": round(w["cmds_per_s"], 1), "wire_fraction": round(w["wire_fraction"], 4),
                    "floor_wire_fraction": round(f["wire_fraction"], 4), "of_floor": round(w["of_floor"], 4)})
    return w["wire_fraction"] >= 0.85


def faults_phase(out: dict, summary: dict) -> bool:
    runs = {}
    for name, fw, n in (("original", "original", N_LEGACY), ("venus_crc", "venus", N_FAULT)):
        r = faults.run(n, drop=0.05, corrupt=0.01, firmware=fw, margin_s=0.003, seed=5, timeout_s=1800)
        runs[name] = r
        print(f"[faults 5% drop 1% corrupt, {name}] {r.commands} commands in {r.seconds:.0f} s: executed exactly "
              f"once {r.executed_exactly_once}, twice+ {r.executed_twice_or_more}, never {r.never_executed}, "
              f"corrupted executed {r.corrupted_executed}; link {r.link}", flush=True)
        out[f"faults_{name}"] = vars(r)
    crc = runs["venus_crc"]
    summary.update({"fault_commands": crc.commands, "executed_exactly_once": crc.executed_exactly_once,
                    "corrupted_executed": crc.corrupted_executed})
    return crc.executed_exactly_once == crc.commands and crc.corrupted_executed == 0


def shipped_phase(kind: str, args, out: dict, summary: dict) -> bool:
    s = faults.run(args.shipped, drop=0.05, corrupt=0.01, dup=0.01, delay_ms=1.0, kind=kind, shipped=True,
                   seed=args.seed, timeout_s=4 * 3600, keep=args.keep_log)
    print(f"[faults 5% drop 1% corrupt 1% dup 1 ms delay, shipped defaults, {kind}] {s.commands} commands in "
          f"{s.seconds:.0f} s: executed exactly once {s.executed_exactly_once}, twice+ {s.executed_twice_or_more}, "
          f"never {s.never_executed}, corrupted executed {s.corrupted_executed}, failed {s.failed}; link {s.link}; "
          f"seed {s.seed}, kept in {args.keep_log}", flush=True)
    for c in s.corrupted_runs:
        print(f"  ran, asked by no command: {c}", flush=True)
    out["faults_shipped"] = vars(s)
    summary.update({"shipped_fault_commands": s.commands, "shipped_executed_exactly_once": s.executed_exactly_once,
                    "shipped_corrupted_executed": s.corrupted_executed, "shipped_lost": s.never_executed,
                    "shipped_seed": s.seed})
    return s.executed_exactly_once == s.commands and s.corrupted_executed == 0 and s.never_executed == 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark: how fast the motors stop whoever dies, and that no stale command ever runs.

The real path on shipped defaults: a router, the gateway (`python -m services.arduino_gateway`,
no tuning flags) driving the AVR image in simavr (paced at real time), and a command source as
its own process (tests/gateway/cmd_client.py: a velocity command at 30 Hz, stamped when sent).
Several trials of each:

- stop_after_client_kill: kill -9 of the commanding process -> the board's stop-all (its
  liveliness token vanishes; the gateway stops at once, not at the 250 ms deadman);
- stop_after_gateway_kill: kill -9 of the gateway -> the board's stop-all (the firmware's
  watchdog, 200 ms as the gateway set it, from the last line; its board-clock figure beside);
- stop_after_cut: the network between the client and the router cut (a TCP relay that stops
  carrying bytes, tests/gateway/netcut.py) -> the board's stop-all (the deadman, from the last
  command's stamp);
- resume_after_cut: the network restored -> the first motor order of a command issued after it;
- stale_commands_executed: commands older than the 100 ms bound that reached the board, over all
  cut trials (the client changes its speed during each cut, so a motor order at that speed
  after the cut is a stale command run).

Times are wall-clock from our action to the side channel's line of the board's motor order
(simavr prints it at once; the side channel adds well under a millisecond). The machine is
shared: see `uptime` beside the figures. The last line is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "gateway"))

from netcut import NetCut  # noqa: E402
from schemas import keys  # noqa: E402
from services.arduino_gateway import primitives as prim  # noqa: E402
from venus import bus, measure  # noqa: E402
from venus.drive import DriveSpec  # noqa: E402
from venus.measure import free_port, pct, status_kb  # noqa: E402
from venus.sidechannel import BoardProcess  # noqa: E402

ROBOT = "yellow-green"
SIMAVR = ROOT / "firmware" / "build" / "venus_simavr"
ELF = ROOT / "firmware" / "build" / "venus.elf"
TRIALS = int(os.environ.get("BENCH_SAFETY_TRIALS", "6"))
CUT_S = float(os.environ.get("BENCH_SAFETY_CUT_S", "3.0"))
PY = sys.executable


def wait_port(port: int, timeout_s: float = 10.0) -> None:
    if not measure.wait_port(port, timeout_s):
        raise TimeoutError(f"nothing on port {port}")


def powers(speed: float) -> list[int]:
    return prim.velocity(DriveSpec.for_robot(ROBOT), 0.0, speed, 0.0).powers


class Bench:
    def __init__(self) -> None:
        self.tmp = Path(tempfile.mkdtemp(prefix="venus-bench-safety-"))
        self.port = free_port()
        self.ns = f"venus/benchsafety{os.getpid()}"
        self.procs: list[subprocess.Popen] = []
        self.router = self.start([PY, "-m", "services.router", "--listen", f"tcp/127.0.0.1:{self.port}",
                                  "--namespace", self.ns])
        wait_port(self.port)
        self.link = self.tmp / "ttyACM0"
        self.board = BoardProcess([str(SIMAVR), "--link", str(self.link), str(ELF)]).start(10)
        self.board.send("trace rx on")  # each line's end on the board's clock (rx events)
        self.opts = bus.SessionOptions(mode="peer", connect=[f"tcp/127.0.0.1:{self.port}"], namespace=self.ns)
        self.node = bus.Node("bench-safety", self.opts, heartbeat=False, handle_signals=False).__enter__()
        self.status = self.node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        self.gateway = None
        self.gateway_rss_kb = 0

    def start(self, argv: list[str], **kw) -> subprocess.Popen:
        kw.setdefault("stdout", subprocess.DEVNULL)
        kw.setdefault("stderr", subprocess.DEVNULL)
        p = subprocess.Popen(argv, cwd=ROOT, **kw)
        self.procs.append(p)
        return p

    def start_gateway(self) -> None:
        self.gateway = self.start([PY, "-m", "services.arduino_gateway", "--robot", ROBOT, "--port", str(self.link),
                                   *self.opts.to_argv()])
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            s = self.status.wait(0.5)
            if s is not None and s.link_up and s.firmware == "venus" and self.gateway.poll() is None:
                return
        raise RuntimeError("the gateway did not come up")

    def client(self, source: str, endpoint: str | None = None) -> subprocess.Popen:
        ep = endpoint or f"tcp/127.0.0.1:{self.port}"
        p = self.start([PY, "-m", "tests.gateway.cmd_client", "--robot", ROBOT, "--source", source,
                        "--mode", "client", "--connect", ep, "--namespace", self.ns],
                       stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if p.stdout.readline().strip() != "ready":
            raise RuntimeError("the client did not start")
        return p

    @staticmethod
    def speed(client: subprocess.Popen, value: float) -> None:
        client.stdin.write(f"speed {value}\n")
        client.stdin.flush()

    def wait_motion(self, speed: float, since_wall: float = 0.0, timeout_s: float = 10.0) -> float:
        """Wall time of the first motor order at this speed's powers after since_wall."""
        want = powers(speed)
        found: list[float] = []

        def seen(events) -> bool:
            for e in events:
                if e.word == "motor" and e.wall >= since_wall and int(e.args[0]) < 4 \
                        and want[int(e.args[0])] == int(e.args[1]) != 0:
                    found.append(e.wall)
                    return True
            return False
        if not self.board.wait_until(seen, timeout_s):
            raise RuntimeError(f"no motion at speed {speed}")
        return found[0]

    def wait_stop(self, since_wall: float, timeout_s: float = 3.0) -> float:
        found: list[float] = []

        def seen(events) -> bool:
            for e in events:
                if e.word == "stopall" and e.wall >= since_wall:
                    found.append(e.wall)
                    return True
            return False
        if not self.board.wait_until(seen, timeout_s):
            raise RuntimeError("the motors did not stop")
        return found[0]

    def ran_after(self, speed: float, since_wall: float) -> int:
        want = powers(speed)
        return sum(1 for e in self.board.since(0, {"motor"}) if e.wall >= since_wall and int(e.args[0]) == 0
                   and want[0] == int(e.args[1]))

    def close(self) -> None:
        self.node.close()
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.board.stop()


def kill_client_trials(b: Bench, n: int) -> list[float]:
    out = []
    for i in range(n):
        c = b.client(f"teleop{i}")
        b.speed(c, 0.3)
        b.wait_motion(0.3, time.monotonic())
        time.sleep(0.4)
        t = time.monotonic()
        c.kill()
        c.wait()
        out.append(1e3 * (b.wait_stop(t) - t))
        time.sleep(0.3)
    return out


def kill_gateway_trials(b: Bench, n: int) -> tuple[list[float], list[float]]:
    """Wall ms from the kill to the stop, and board ms from the board's last line to it."""
    out, board_ms = [], []
    for i in range(n):  # the gateway runs (started before the trials, or again after each kill)
        c = b.client(f"strategy{i}")
        b.speed(c, 0.3)
        b.wait_motion(0.3, time.monotonic())
        time.sleep(0.4 + 0.017 * i)  # kill at a different point of the refresh cycle each time
        t = time.monotonic()
        b.gateway_rss_kb = max(b.gateway_rss_kb, status_kb(b.gateway.pid, "VmHWM"))
        b.gateway.kill()
        b.gateway.wait()
        stopped = b.wait_stop(t)
        out.append(1e3 * (stopped - t))
        stop = [e for e in b.board.since(0, {"stopall"}) if e.wall >= t][0]
        last = [e for e in b.board.since(0, {"rx"}) if e.us <= stop.us][-1]
        board_ms.append((stop.us - last.us) / 1e3)
        c.kill()
        c.wait()
        b.start_gateway()
    return out, board_ms


def cut_trials(b: Bench, n: int) -> tuple[list[float], list[float], int]:
    stops, resumes, stale = [], [], 0
    for i in range(n):
        with NetCut(b.port) as relay:
            c = b.client(f"remote{i}", relay.endpoint)
            b.speed(c, 0.30)
            b.wait_motion(0.30, time.monotonic())
            time.sleep(0.3)
            t_cut = relay.cut()
            b.speed(c, 0.60)  # issued during the cut: stale by the time it could arrive
            stops.append(1e3 * (b.wait_stop(t_cut) - t_cut))
            time.sleep(max(0.0, CUT_S - 0.5 - (time.monotonic() - t_cut)))
            b.speed(c, 0.15)  # issued in the cut's last 0.5 s: at most 0.5 s old at the restore
            time.sleep(max(0.0, CUT_S - (time.monotonic() - t_cut)))
            t_back = relay.restore()
            resumes.append(1e3 * (b.wait_motion(0.15, t_back, timeout_s=15) - t_back))
            time.sleep(0.3)
            stale += b.ran_after(0.60, t_back)
            c.kill()
            c.wait()
        time.sleep(0.5)
    return stops, resumes, stale


def figures(name: str, values: list[float]) -> dict:
    med, p99 = statistics.median(values), pct(values, 99)
    print(f"{name}: median {med:.0f} ms, p99 {p99:.0f} ms, max {max(values):.0f} ms over {len(values)} "
          f"trials ({', '.join(f'{v:.0f}' for v in values)})", flush=True)
    return {f"{name}_ms_median": round(med, 1), f"{name}_ms_p99": round(p99, 1)}


def main() -> int:
    parser = argparse.ArgumentParser(prog="bench/safety.py", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args()
    if not (SIMAVR.exists() and ELF.exists()):
        subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), "avr", "simavr"], check=True)
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} "
          f"({os.cpu_count()} cores), {TRIALS} trials each, cuts of {CUT_S:g} s", flush=True)
    b = Bench()
    try:
        b.start_gateway()
        out = {}
        out.update(figures("stop_after_client_kill", kill_client_trials(b, TRIALS)))
        wall, board = kill_gateway_trials(b, TRIALS)
        out.update(figures("stop_after_gateway_kill", wall))
        out.update(figures("stop_after_gateway_last_line_board", board))
        stops, resumes, stale = cut_trials(b, TRIALS)
        out.update(figures("stop_after_cut", stops))
        out.update(figures("resume_after_cut", resumes))
        out["stale_commands_executed"] = stale
        out["gateway_peak_rss_kb"] = b.gateway_rss_kb
        print(f"stale commands executed: {stale}; gateway peak RSS {b.gateway_rss_kb} kB", flush=True)
    finally:
        b.close()
    met = (out["stop_after_client_kill_ms_p99"] <= 300 and out["stop_after_gateway_kill_ms_p99"] <= 300
           and out["stop_after_cut_ms_p99"] <= 300 and out["resume_after_cut_ms_p99"] <= 2000
           and out["stale_commands_executed"] == 0)
    print("targets met" if met else "TARGETS NOT MET", flush=True)
    summary = {k: out[k] for k in ("stop_after_client_kill_ms_p99", "stop_after_gateway_kill_ms_p99",
                                   "stop_after_cut_ms_p99", "resume_after_cut_ms_p99", "stale_commands_executed")}
    summary.update({k: v for k, v in out.items() if k not in summary})
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())

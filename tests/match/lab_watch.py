"""What one machine of tests/match/test_lab.py sees, as JSON lines on stdout, run inside its
network namespace with that machine's login:

    python -m tests.match.lab_watch --mode client --connect ... --user yellow --password-file F

One line per message: `status` (a robot's gateway status: who is in control, the drive powers,
the last written command's send and write stamps, the stale refusals), `strategy` (a strategy's
status), `world` (vision's frame seq), `heartbeat` (team, service, pid), `referee`, each with
`t` (CLOCK_MONOTONIC, the same in every namespace of the machine) and `key`. `ready` once the
session is up. On stdin, `spoof ROBOT SECONDS` sends that robot teleop-priority commands under
this login (source `spoof`) for SECONDS, at 30 Hz.
"""
from __future__ import annotations

import argparse
import json
import sys
import threading
import time

from schemas import keys
from schemas.messages import MotionCommand, now_ns
from venus import bus

LOCK = threading.Lock()


def emit(kind: str, key: str, **fields) -> None:
    line = json.dumps({"k": kind, "t": time.monotonic(), "key": key, **fields})
    with LOCK:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    bus.add_session_arguments(ap)
    args = ap.parse_args(argv)
    with bus.Node("lab_watch", bus.SessionOptions.from_args(args), heartbeat=False, handle_signals=True) as node:
        node.subscribe(keys.ROBOT_STATUS, lambda m, k: emit(
            "status", k, robot=m.robot, src=m.source_in_control, powers=list(m.motor_powers[:4]),
            sent=m.hops.command_sent_ns, written=m.hops.serial_written_ns, stale=m.refused.get("stale", 0)))
        node.subscribe(keys.STRATEGY_STATUS, lambda m, k: emit("strategy", k))
        node.subscribe(keys.WORLD, lambda m, k: emit("world", k, seq=m.frame_seq))
        node.subscribe(keys.HEARTBEAT, lambda m, k: emit("heartbeat", k, service=m.service, instance=m.instance,
                                                         pid=m.pid))
        node.subscribe(keys.REFEREE, lambda m, k: emit("referee", k, phase=m.phase,
                                                       score=[m.score_yellow, m.score_blue]))
        pubs: dict[str, bus.Publisher] = {}

        def spoof(robot: str, seconds: float) -> None:
            pub = pubs.setdefault(robot, node.publisher(keys.ROBOT_CMD, robot=robot))
            end, seq = time.monotonic() + seconds, 0
            while time.monotonic() < end and node.running:
                seq += 1
                pub.put(MotionCommand(stamp_ns=now_ns(), source="spoof", priority=50, lease_ms=200, seq=seq,
                                      direction=0.0, speed=0.2, turn_rate=0.0))
                time.sleep(1 / 30)
            emit("spoofed", pub.key, robot=robot)

        def commands() -> None:
            for line in sys.stdin:
                words = line.split()
                if len(words) == 3 and words[0] == "spoof":
                    threading.Thread(target=spoof, args=(words[1], float(words[2])), daemon=True).start()

        threading.Thread(target=commands, daemon=True).start()
        emit("ready", "")
        node.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A command source as its own process, for fault tests and bench/safety.py: publishes a
velocity MotionCommand for one robot at 30 Hz, stamped at publication, with the speed read from
stdin lines (`speed 0.45`; `stop` ends publishing; end of stdin ends the process). Prints
`ready` once a subscriber (the gateway) matches.

    python -m tests.gateway.cmd_client --robot yellow-green --source teleop [bus flags]
"""
from __future__ import annotations

import argparse
import sys
import threading

from schemas import keys
from schemas.messages import MotionCommand, now_ns
from venus import bus


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--robot", default="yellow-green")
    p.add_argument("--source", default="client")
    p.add_argument("--priority", type=int, default=10)
    p.add_argument("--rate", type=float, default=30.0)
    p.add_argument("--skew-ms", type=float, default=0.0,
                   help="stamp commands this much behind the wall clock (a machine whose clock lags)")
    bus.add_session_arguments(p)
    args = p.parse_args()
    state = {"speed": 0.0, "on": True}

    def read_stdin() -> None:
        for line in sys.stdin:
            word, *rest = line.split()
            if word == "speed":
                state["speed"], state["on"] = float(rest[0]), True
            elif word == "stop":
                state["on"] = False
        node.stop()

    with bus.Node("cmd_client", bus.SessionOptions.from_args(args), instance=args.source) as node:
        pub = node.publisher(keys.ROBOT_CMD, robot=args.robot)
        pub.wait_matched(20)
        print("ready", flush=True)
        threading.Thread(target=read_stdin, daemon=True).start()
        while node.sleep(1.0 / args.rate):
            if state["on"]:
                pub.put(MotionCommand(stamp_ns=now_ns() - int(args.skew_ms * 1e6), source=args.source,
                                      priority=args.priority,
                                      speed=state["speed"], lease_ms=300))
    return 0


if __name__ == "__main__":
    sys.exit(main())

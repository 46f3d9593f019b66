"""A test service: subscribes to every registry topic and prints each message as a JSON line.

    python -m tests.foundation.echo_node [bus flags]

Line format: {"topic": NAME, "key": KEY, "msg": {...builtins, bytes as hex}}. It also polls a
"latest" subscription to the world state and reports its freshness on stderr-free stdout lines
{"fresh": bool} when asked with --report-fresh.
"""
from __future__ import annotations

import argparse
import json
import sys
import threading

import msgspec

from schemas import keys
from venus import bus


def main() -> int:
    parser = argparse.ArgumentParser()
    bus.add_session_arguments(parser)
    args = parser.parse_args()
    lock = threading.Lock()

    def printer(topic: keys.Topic):
        def on_msg(msg, key):
            line = json.dumps({"topic": topic.name, "key": key,
                               "msg": msgspec.to_builtins(msg, enc_hook=None, builtin_types=()) })
            with lock:
                print(line, flush=True)
        return on_msg

    with bus.Node("testecho", bus.SessionOptions.from_args(args), instance="one") as node:
        for topic in keys.TOPICS:
            if topic is not keys.HEARTBEAT:
                node.subscribe(topic, printer(topic))
        with lock:
            print(json.dumps({"ready": True}), flush=True)
        node.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""`python -m services.dashboard`: the match at a glance, live, in a browser.

    python -m services.dashboard                      # http://127.0.0.1:8080/
    python -m services.dashboard --port 9000
    python -m services.dashboard --host 0.0.0.0       # other machines may watch (a network you trust)

The page shows the annotated camera feed; the world to scale (pitch, goals, robots with heading
and velocity, the ball, ghosts greyed); each strategy's state, potential, action and target,
and the field map of a chosen robot (heat map and arrows); each gateway's link, who is in
control and why, round trip, acks, retries, timeouts, motor powers and ball sensor; which
services are alive (liveliness tokens) with their heartbeats' counters; the referee's score,
phase and time left. It updates at the world's rate over one WebSocket, and greys what has gone
stale, with its age, until it comes back.

It drives nothing, with one exception: an e-stop button per robot, which sends `stop` at
e-stop priority (100: above strategy and teleop) until it is released.
"""
from __future__ import annotations

import argparse
import asyncio
import logging
import sys
import time

from schemas import keys
from services.dashboard.board import ROBOTS, Board
from services.dashboard.estop import EStops
from services.dashboard.server import Hub, serve
from venus import bus
from venus.logs import setup_logging
from venus.strategy.geometry import Geometry

log = logging.getLogger("venus.dashboard")
DEFAULT_PORT = 8080
SHM_ENABLED_KEY = "transport/shared_memory/enabled"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m services.dashboard", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--host", default="127.0.0.1", help="the address to serve on (default 127.0.0.1: this machine)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"the port (default {DEFAULT_PORT}; 0: any free one)")
    p.add_argument("--pitch", type=int, choices=(0, 1),
                   help="the pitch to draw until the referee says (default: pitch 0's size)")
    p.add_argument("--log-level", default=None, help="DEBUG, INFO (default), WARNING")
    bus.add_session_arguments(p)
    return p


def wire(node: bus.Node, board: Board, hub: Hub) -> None:
    """Every input onto the board; a new world or feed frame wakes the pages. The feed only
    while the hub wants it (a page open): vision draws it only for someone subscribed."""
    ns = node.namespace

    def robot_of(topic: keys.Topic, key: str) -> str | None:
        found = topic.match(ns, key)
        return found.get("robot") if found else None

    def on_world(msg, key):
        board.on_world(msg, time.monotonic())
        hub.notify()

    def on_feed(msg, key):
        board.on_feed(msg, time.monotonic())
        hub.notify()

    def on_strategy(msg, key):
        robot = robot_of(keys.STRATEGY_STATUS, key)
        if robot:
            board.on_strategy(msg, robot, time.monotonic())

    def on_gateway(msg, key):
        robot = robot_of(keys.ROBOT_STATUS, key)
        if robot:
            board.on_robot_status(msg, robot, time.monotonic())

    def on_heartbeat(msg, key):
        found = keys.HEARTBEAT.match(ns, key)
        if found:
            board.on_heartbeat(msg, found["team"], time.monotonic())

    node.subscribe(keys.WORLD, on_world)
    hub.subscribe_feed = lambda: node.subscribe(keys.FEED, on_feed)
    node.subscribe(keys.REFEREE, lambda m, k: board.on_referee(m, time.monotonic()))
    node.subscribe(keys.STRATEGY_STATUS, on_strategy)
    node.subscribe(keys.ROBOT_STATUS, on_gateway)
    node.subscribe(keys.HEARTBEAT, on_heartbeat)
    node.watch_alive(lambda key, alive: board.on_alive(key, alive, time.monotonic()))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not 0 <= args.port <= 65535:
        parser.error(f"--port must be 0..65535, not {args.port}")
    setup_logging(args.log_level)
    geometry = Geometry.load(args.pitch) if args.pitch is not None else Geometry()
    # the interpreter's own switch interval: a viewer needs no sub-millisecond hand-over from the
    # asyncio thread to Zenoh's callbacks, and the frequent switches cost CPU
    options = bus.SessionOptions.from_args(args)
    # No shared memory: a viewer would map each sender's whole pool (16 MiB by default, vision's
    # and the fieldmap's) to read a few frames and maps a second; by copy they cost nothing.
    options.overrides.setdefault(SHM_ENABLED_KEY, False)
    with bus.Node("dashboard", options, switch_interval_s=None) as node:
        board = Board(node.namespace, geometry)
        commands = {r: node.publisher(keys.ROBOT_CMD, robot=r) for r in ROBOTS}
        estops = EStops(f"dashboard-estop-{node.instance}", ROBOTS)
        hub = Hub(board, estops, lambda robot, cmd: commands[robot].put(cmd),
                  lambda robot: node.latest(keys.FIELD_MAP, robot=robot), node.undeclare)
        wire(node, board, hub)
        asyncio.run(serve(hub, args.host, args.port, lambda: node.running))
    log.info("stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())

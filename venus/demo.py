"""`venus demo`: a synthetic world state at 30 Hz, to see the bus work before any camera.

The ball circles the centre spot and the four robots drive slow ellipses; nothing reads a
camera. It exists so a newcomer can watch `venus topic hz world` on a fresh clone.
"""
from __future__ import annotations

import argparse
import math
import time

from schemas import keys
from schemas.messages import Ball, Robot, WorldState, now_ns
from venus import bus

PLATES = (("yellow", "green"), ("yellow", "pink"), ("blue", "green"), ("blue", "pink"))


def world_at(t: float, seq: int) -> WorldState:
    """The demo's world at time t [s]: ball on a 0.5 m circle, robots on ellipses."""
    ball = Ball(x=0.5 * math.cos(t), y=0.5 * math.sin(t), vx=-0.5 * math.sin(t), vy=0.5 * math.cos(t),
                visible=True)
    robots = []
    for i, (team, marker) in enumerate(PLATES):
        phase = t * 0.4 + i * math.pi / 2
        robots.append(Robot(team=team, marker=marker, x=1.0 * math.cos(phase), y=0.6 * math.sin(phase),
                            heading=phase + math.pi / 2, visible=True))
    return WorldState(stamp_ns=now_ns(), frame_seq=seq, camera_id="demo", ball=ball, robots=robots)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="publish a synthetic world state (no camera needed)")
    p.add_argument("--rate", type=float, default=keys.WORLD.rate_hz, help="Hz (default 30)")
    bus.add_session_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    with bus.Node("demo", bus.SessionOptions.from_args(args)) as node:
        pub = node.publisher(keys.WORLD)
        start = time.monotonic()
        period = 1.0 / args.rate
        seq = 0
        while node.running:
            pub.put(world_at(time.monotonic() - start, seq))
            seq += 1
            node.sleep(max(0.0, start + seq * period - time.monotonic()))
    return 0

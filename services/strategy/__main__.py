"""`python -m services.strategy`: one robot's strategy, several instances at once (one a robot).

    python -m services.strategy --robot yellow-green                     # ours, Table 2 over the fields
    python -m services.strategy --robot yellow-pink                      # our team mate
    python -m services.strategy --robot blue-green --behaviour chaser    # an opponent
    python -m services.strategy --robot yellow-green --params-file venus.yaml --set safe_kick_deg=15
    python -m services.strategy --robot yellow-green --input truth       # the simulator's exact world

In: `world` (or `sim/truth` with --input truth), `referee`, `robot/<robot>/status` (the light
sensor) and the team mate's `strategy/<mate>/status`. Out: MotionCommands on `robot/<robot>/cmd`
(priority 10, a short lease, stamped with the capture time of the world they rest on),
StrategyStatus on `strategy/<robot>/status` (10 Hz and at every state change: `venus topic echo
strategy/yellow-green/status` shows why the robot does what it does), and `vision/control`
(undistortion) when precision matters. With a stale or invalid world, or our robot out of sight,
it sends nothing (the lease lapses, the gateway stops the motors) and says why in its status.
Settings: venus/strategy/config.py documents every key of --params-file and --set.
"""
from __future__ import annotations

import argparse
import logging
import sys
import time

import msgspec

from schemas import keys
from schemas.messages import GroundTruth, WorldState
from venus.strategy.config import ConfigError, load, parse_set
from services.strategy.core import Inputs, Strategy
from venus import bus
from venus.logs import setup_logging

log = logging.getLogger("venus.strategy")
IDLE_TICK_S = 0.1  # with no new world, the status still goes out this often


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m services.strategy", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", help="the robot this instance drives, team-marker (default yellow-green)")
    p.add_argument("--teammate", help="its team mate (default: the other robot of its team; 'none' to play alone)")
    p.add_argument("--opponents", help="enemy 1 and enemy 2, comma-separated (default: the other team, green first)")
    p.add_argument("--behaviour", choices=("venus", "chaser"), help="the state machine (default) or the chaser")
    p.add_argument("--planner", choices=("venus2", "venus1"), help="venus2: velocity along the force (default); "
                   "venus1: grid automaton by calibrated moves")
    p.add_argument("--defend", choices=("auto", "left", "right"), help="the goal it defends (default auto: "
                   "the end its team stands in before kick-off)")
    p.add_argument("--pitch", type=int, choices=(0, 1), help="whose geometry (default 0)")
    p.add_argument("--input", choices=("world", "truth"), default="world",
                   help="world: vision's world state (default); truth: the simulator's exact world")
    p.add_argument("--params-file", metavar="FILE", help="a YAML file of settings (venus/strategy/config.py)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="one setting, repeatable (after the file)")
    p.add_argument("--log-level", default=None, help="DEBUG, INFO (default), WARNING")
    bus.add_session_arguments(p)
    return p


def truth_as_world(t: GroundTruth) -> WorldState:
    return WorldState(stamp_ns=t.stamp_ns, valid=t.valid, ball=t.ball, robots=t.robots)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    flags = {k: getattr(args, k) for k in ("robot", "teammate", "opponents", "behaviour", "planner", "defend", "pitch")
             if getattr(args, k) is not None}
    try:
        cfg = load(args.params_file, {**flags, **parse_set(args.set)})
        core = Strategy(cfg)
    except ConfigError as exc:
        parser.exit(2, f"strategy: {exc}\n")
    setup_logging(args.log_level)
    log.info("%s: behaviour %s, planner %s, defends %s, input %s", cfg.robot, cfg.behaviour, cfg.planner,
             cfg.defend, args.input)
    with bus.Node("strategy", bus.SessionOptions.from_args(args), instance=cfg.robot) as node:
        run(node, core, args.input)
    log.info("stopped")
    return 0


def run(node: bus.Node, core: Strategy, source: str) -> None:
    cfg = core.cfg
    world = node.latest(keys.TRUTH if source == "truth" else keys.WORLD)
    referee = node.latest(keys.REFEREE)
    status = node.latest(keys.ROBOT_STATUS, robot=cfg.robot)
    mate = node.latest(keys.STRATEGY_STATUS, robot=cfg.mate) if cfg.mate else None
    cmd_pub = node.publisher(keys.ROBOT_CMD, robot=cfg.robot)
    status_pub = node.publisher(keys.STRATEGY_STATUS, robot=cfg.robot)
    vision_pub = node.publisher(keys.VISION_CONTROL)
    last_seen = None
    while node.running:
        msg = world.wait(IDLE_TICK_S)
        if msg is None and world.recv_mono == last_seen:
            msg = world.msg  # nothing new: tick anyway, so the status says the world went stale
        last_seen = world.recv_mono
        now_ns = time.time_ns()
        recv_ns = None if world.recv_mono is None else now_ns - int((time.monotonic() - world.recv_mono) * 1e9)
        w = truth_as_world(msg) if isinstance(msg, GroundTruth) else msg
        inputs = Inputs(now_ns=now_ns, world=w, world_recv_ns=recv_ns, referee=referee.poll(),
                        robot_status=status.poll(), mate_status=mate.poll() if mate else None)
        t0 = time.perf_counter()
        try:
            out = core.tick(inputs)
        except Exception as exc:  # a bug on one world must not leave the robot without a strategy
            node.counters.add("strategy.errors")
            node.ratelog.warning("tick", "decision failed: %r", exc)
            log.debug("tick traceback", exc_info=True)
            continue
        node.counters.add("strategy.decisions")
        node.counters.add("strategy.decision_us", int((time.perf_counter() - t0) * 1e6))
        for cmd in out.commands:
            if w is not None and w.hops.frame_received_ns and cmd.stamp_ns == w.stamp_ns:  # it answers this frame
                cmd.hops = msgspec.structs.replace(w.hops, capture_ns=w.stamp_ns, world_received_ns=recv_ns or 0,
                                                   command_sent_ns=time.time_ns())
            cmd_pub.put(cmd)
        node.counters.add("strategy.commands", len(out.commands))
        if out.publish_status:
            status_pub.put(out.status)
        if out.changed:
            log.info("%s: %s (%s)", cfg.robot, out.status.state, out.status.action)
        if out.vision_control is not None:
            vision_pub.put(out.vision_control)


if __name__ == "__main__":
    sys.exit(main())

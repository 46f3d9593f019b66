"""`python -m services.fieldmap`: each running strategy's potential field over the pitch.

    python -m services.fieldmap                          # every robot whose strategy runs
    python -m services.fieldmap --robots yellow-green    # only ours
    python -m services.fieldmap --input truth            # as strategies run with --input truth

For each robot whose `strategy/<robot>/status` keeps coming and whose map someone subscribes to
(the dashboard while a page shows it, a recorder, `venus topic echo`), twice a second: the potential and
force of the state it names, on a grid of about 2 cm cells over the pitch, built by the
strategy's own plans and field functions (venus/strategy/plans.py over venus/fields.py) on the
latest world, published as a FieldMap on `fieldmap/<robot>`. A state without fields (a
chaser's, STOPPED, KICKOFF) gets an empty map, `valid` false, naming the state. A map nobody
subscribes to is not computed (Zenoh's matching status says whether anyone does; counted as
`field_map.unwatched`): in a match with no page open the service costs next to nothing.

The strategies' settings: the defaults, or the same `--params-file` and `--set` the strategy
instances run with (applied to every robot, its id replaced). Sides and pitch: the referee's,
as the strategy takes them.
"""
from __future__ import annotations

import argparse
import logging
import sys
import threading
import time

from schemas import keys
from schemas.messages import GroundTruth, StrategyStatus, WorldState
from services.fieldmap.core import FieldMapper
from venus import bus
from venus.fieldmap.grid import DEFAULT_RESOLUTION_M
from venus.logs import setup_logging
from venus.strategy.config import ROBOTS, ConfigError, load, parse_set

log = logging.getLogger("venus.fieldmap")
PERIOD_S = 1.0 / keys.FIELD_MAP.rate_hz


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m services.fieldmap", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robots", help=f"comma-separated robot ids to map (default: every one whose strategy runs, "
                                    f"of {', '.join(ROBOTS)})")
    p.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION_M,
                   help=f"grid cell, metres (default {DEFAULT_RESOLUTION_M})")
    p.add_argument("--input", choices=("world", "truth"), default="world",
                   help="world: vision's world state (default); truth: the simulator's, as a strategy with "
                        "--input truth sees it")
    p.add_argument("--params-file", metavar="FILE", help="the strategies' settings (venus/strategy/config.py)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="one setting, repeatable")
    p.add_argument("--log-level", default=None, help="DEBUG, INFO (default), WARNING")
    bus.add_session_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    robots = tuple(r.strip() for r in args.robots.split(",") if r.strip()) if args.robots else None
    if robots is not None and (not robots or any(r not in ROBOTS for r in robots)):
        parser.exit(2, f"fieldmap: --robots takes ids of {', '.join(ROBOTS)}, not {args.robots!r}\n")
    try:
        mapper = FieldMapper(load(args.params_file, parse_set(args.set)), args.resolution, robots)
    except (ConfigError, ValueError) as exc:
        parser.exit(2, f"fieldmap: {exc}\n")
    setup_logging(args.log_level)
    with bus.Node("fieldmap", bus.SessionOptions.from_args(args)) as node:
        run(node, mapper, args.input)
    log.info("stopped")
    return 0


def run(node: bus.Node, mapper: FieldMapper, source: str) -> None:
    lock = threading.Lock()

    def on_status(msg: StrategyStatus, key: str) -> None:
        with lock:
            mapper.on_status(msg, time.monotonic())

    node.subscribe(keys.STRATEGY_STATUS, on_status)
    world = node.latest(keys.TRUTH if source == "truth" else keys.WORLD)
    referee = node.latest(keys.REFEREE)
    # one publisher a robot from the start: its matching status says whether anyone reads its map
    pubs: dict[str, bus.Publisher] = {r: node.publisher(keys.FIELD_MAP, robot=r) for r in ROBOTS}
    unwatched: set[str] = set()

    def watched(robot: str) -> bool:
        if pubs[robot].matched:
            return True
        unwatched.add(robot)
        return False

    running: list[str] = []
    next_t = time.monotonic()
    while node.sleep(max(0.0, next_t - time.monotonic())):
        next_t += PERIOD_S
        now = time.monotonic()
        if next_t < now:  # fell behind (a loaded machine): the next tick a period from now
            next_t = now + PERIOD_S
        w = world.poll()
        if w is not None and not world.fresh:
            w = None  # vision stopped: no map of an old world
        if isinstance(w, GroundTruth):
            w = WorldState(stamp_ns=w.stamp_ns, valid=w.valid, ball=w.ball, robots=w.robots)
        t0 = time.perf_counter()
        with lock:
            try:
                unwatched.clear()
                outcomes = mapper.maps(w, referee.poll(), now, watched)
            except Exception as exc:  # a bug on one world must not end the maps
                node.counters.add("field_map.errors")
                node.ratelog.warning("maps", "field maps failed: %r", exc)
                log.debug("traceback", exc_info=True)
                continue
            now_running = mapper.running(now)
        node.counters.add("field_map.compute_us", int((time.perf_counter() - t0) * 1e6))
        node.counters.add("field_map.unwatched", len(unwatched))
        if now_running != running:
            log.info("mapping %s", ", ".join(now_running) or "nobody (no strategy status)")
            running = now_running
        for o in outcomes:
            if o.msg is None:
                node.counters.add("field_map.skipped")
                node.ratelog.warning(f"skip:{o.robot}", "%s: no field map: %s", o.robot, o.problem)
                continue
            pubs[o.robot].put(o.msg)


if __name__ == "__main__":
    sys.exit(main())

"""`venus map STATE`: one state's potential field drawn for one robot, as the original's
`map STATE_NAME`: heat map, quiver, pitch, robots and ball, colour bar; a PNG (shown when a
display is there).

    venus map FREE_BALL_YOURS                          # the world live from the bus
    venus map auto --world world.yaml                  # a file: `venus topic echo world --once > world.yaml`
    venus map ENEMY_BALL_TAKE_PASS --bag match.mcap --at 42.5 --robot yellow-pink -o pass.png
    venus map FREE_BALL_YOURS --range -20 20           # the specification's figures' scale

STATE is one of Table 2's states with fields, or `auto` (the one Table 2 picks on this world).
The fields are the strategy's own (venus.strategy.plans over venus.fields), built for the
robot as its strategy instance would, with the same settings (`--params-file`, `--set`). The
end it defends: `--defend`, else the referee's sides when the world comes with a referee,
else its team's default (yellow left).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

from typing import TYPE_CHECKING

from schemas import codec, keys
from schemas.messages import Referee, WorldState
from venus import bus

if TYPE_CHECKING:
    from venus.strategy.config import StrategyConfig

# OpenCV, YAML and the strategy's modules are imported when `venus map` runs, not when any other
# `venus` verb starts.
DEFAULT_RESOLUTION_M = 0.02  # venus.fieldmap.grid's (tests/fieldmap checks they agree)


class MapError(Exception):
    """Something the user gave that cannot be drawn: the message says what, in one line."""


def add_parser(sub) -> None:
    p = sub.add_parser("map", help="draw a state's potential field (heat map, quiver) to a PNG",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("state", metavar="STATE", help="auto, a state of Table 2 with fields, or list (prints them)")
    p.add_argument("--robot", default="yellow-green", help="whose fields (default yellow-green)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--world", metavar="FILE", help="a WorldState as JSON or YAML (`venus topic echo world --once`), "
                                                     "or a mapping with `world:` and `referee:`")
    src.add_argument("--bag", metavar="FILE.mcap", help="a recording (`venus record`)")
    p.add_argument("--at", type=float, metavar="SECONDS", help="with --bag: the world this long after the start "
                                                                "(default: the last one)")
    p.add_argument("-o", "--output", metavar="PNG", help="where to write it (default map-STATE-ROBOT.png)")
    p.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION_M, help="grid cell, metres (default 0.02)")
    p.add_argument("--range", nargs=2, type=float, metavar=("LO", "HI"),
                   help="the colour bar's potential range (default: the 2nd to the 90th percentile)")
    p.add_argument("--colormap", default="viridis", help="viridis (default), turbo, jet, inferno or plasma")
    p.add_argument("--px-per-m", type=float, default=250.0, help="image scale (default 250 pixels a metre)")
    p.add_argument("--defend", choices=("auto", "left", "right"), help="the end the robot defends")
    p.add_argument("--params-file", metavar="FILE", help="the strategy's settings (venus/strategy/config.py)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="one setting, repeatable")
    p.add_argument("--timeout", type=float, default=5.0, help="live: how long to wait for a world (s)")
    p.add_argument("--no-show", action="store_true", help="only write the file, even with a display")
    bus.add_session_arguments(p)
    p.set_defaults(func=run)


# --------------------------------------------------------------------------- where the world comes from


def world_from_file(path: str) -> tuple[WorldState, Referee | None]:
    import yaml
    try:
        docs = [d for d in yaml.safe_load_all(Path(path).read_text()) if d is not None]
    except OSError as exc:
        raise MapError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise MapError(f"{path}: neither JSON nor YAML: {exc}") from None
    if not docs or not isinstance(docs[-1], dict):
        raise MapError(f"{path}: expected a WorldState mapping (or one with world: and referee:)")
    data = docs[-1]  # several messages (`venus topic echo world` for a while): the last one
    try:
        if "world" in data:
            ref = codec.from_builtins(data["referee"], Referee) if data.get("referee") else None
            return codec.from_builtins(data["world"], WorldState), ref
        return codec.from_builtins(data, WorldState), None
    except codec.DecodeError as exc:
        raise MapError(f"{path}: not a WorldState: {exc}") from None


def world_from_bag(path: str, at_s: float | None) -> tuple[WorldState, Referee | None]:
    from venus.bag import codec as bag_codec
    from venus.bag.reader import BagError, open_bag
    try:
        bag = open_bag(path)
    except BagError as exc:
        raise MapError(str(exc)) from None
    wanted = {c.channel.topic: c.topic for c in bag.channels.values() if c.topic in (keys.WORLD, keys.REFEREE)}
    if keys.WORLD not in wanted.values() or bag.start_ns is None:
        raise MapError(f"{path}: no world state recorded (see `venus info {path}`)")
    end = bag.end_ns + 1 if at_s is None else bag.start_ns + int(at_s * 1e9) + 1
    if at_s is not None and not 0 <= at_s <= bag.duration_s + 1e-9:
        raise MapError(f"--at {at_s:g}: the recording lasts {bag.duration_s:.1f} s")
    world = referee = None
    for start in (end - 2_000_000_000, bag.start_ns):  # the last 2 s first; the whole file if no world there
        for stats, message in bag.messages(set(wanted), start_ns=max(start, bag.start_ns), end_ns=end):
            try:
                if stats.topic is keys.WORLD:
                    world = bag_codec.from_json(message.data, WorldState)
                else:
                    referee = bag_codec.from_json(message.data, Referee)
            except codec.DecodeError:
                continue
        if world is not None:
            break
    if world is None:
        raise MapError(f"{path}: no world state before {at_s:g} s" if at_s is not None else f"{path}: no world state")
    return world, referee


def world_from_bus(args: argparse.Namespace) -> tuple[WorldState, Referee | None]:
    options = bus.SessionOptions.from_args(args)
    with bus.Node("map", options, heartbeat=False) as node:
        world = node.latest(keys.WORLD)
        referee = node.latest(keys.REFEREE)
        got = world.wait(args.timeout)
        if got is None:
            raise MapError(f"no world state on {node.key(keys.WORLD)} within {args.timeout:g} s "
                           f"(is vision or the simulator running? --world FILE or --bag FILE draw from a file)")
        return got, referee.wait(0.5) or referee.msg


# --------------------------------------------------------------------------- the command


def draw_map(state: str, world: WorldState, referee: Referee | None, cfg: "StrategyConfig",
             resolution: float = DEFAULT_RESOLUTION_M, scale_range: tuple[float, float] | None = None,
             colormap: str = "viridis", px_per_m: float = 250.0):
    """(image, plan, grid, potential, force, scale) for `state` of cfg.robot on this world."""
    from venus.fieldmap import draw
    from venus.fieldmap.grid import Grid, field_over, geometry_for, side_for, state_plan
    geometry = geometry_for(cfg, referee)
    plan = state_plan(state, world, cfg, geometry, side_for(cfg, referee))
    grid = Grid.over(geometry, resolution)
    u, f = field_over(plan, grid)
    scale = draw.Scale(*scale_range, colormap) if scale_range else draw.Scale.auto(u, colormap)
    me = next(r for r in world.robots if r.robot_id == cfg.robot)
    at_robot = float(plan.at((me.x, me.y))[0])
    title = f"{plan.state} for {cfg.robot}: U = {at_robot:.2f} at the robot; {', '.join(t.name for t in plan.terms)}"
    img = draw.render(u, f, grid, draw.View(geometry, px_per_m), scale, world, cfg.robot, plan.target, title)
    return img, plan, grid, u, f, scale


def show(path: Path, img) -> None:
    """On a display: OpenCV's window if this OpenCV has one, else the desktop's viewer."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return
    import cv2
    try:
        cv2.imshow(path.name, img)
        cv2.waitKey(0)
        cv2.destroyAllWindows()
        return
    except cv2.error:
        pass  # opencv-python-headless: no windows
    opener = shutil.which("xdg-open")
    if opener:
        subprocess.Popen([opener, str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def list_states() -> int:
    from venus.fieldmap.grid import FIELD_STATES
    from venus.strategy.states import TABLE
    words = {r.state: r.table_2 for r in TABLE}
    print("auto  (the state Table 2 picks on the world)")
    for state in FIELD_STATES:
        print(f"{state}  ({words[state]})")
    return 0


def run(args: argparse.Namespace) -> int:
    import cv2

    from venus.fieldmap.grid import FIELD_STATES, NotComposable
    from venus.strategy import config as C
    if args.state == "list":
        return list_states()
    try:
        overrides = C.parse_set(args.set)
        overrides["robot"] = args.robot
        if args.defend:
            overrides["defend"] = args.defend
        cfg = C.load(args.params_file, overrides)
        if args.state != "auto" and args.state not in FIELD_STATES:
            raise MapError(f"{args.state!r} is not a state with fields: auto, or one of {', '.join(FIELD_STATES)}")
        if args.at is not None and not args.bag:
            raise MapError("--at needs --bag")
        if args.world:
            world, referee = world_from_file(args.world)
        elif args.bag:
            world, referee = world_from_bag(args.bag, args.at)
        else:
            world, referee = world_from_bus(args)
        if args.range and not args.range[0] < args.range[1]:
            raise MapError(f"--range {args.range[0]:g} {args.range[1]:g}: LO must be below HI")
        img, plan, grid, u, _f, scale = draw_map(args.state, world, referee, cfg, args.resolution,
                                                 tuple(args.range) if args.range else None, args.colormap,
                                                 args.px_per_m)
    except (MapError, C.ConfigError, NotComposable, ValueError) as exc:
        print(f"venus map: {exc}", file=sys.stderr)
        return 2
    out = Path(args.output or f"map-{plan.state}-{cfg.robot}.png")
    if not cv2.imwrite(str(out), img):
        print(f"venus map: cannot write {out}", file=sys.stderr)
        return 1
    print(f"{out}: {plan.state} for {cfg.robot} ({img.shape[1]}x{img.shape[0]} px, {grid.rows}x{grid.cols} cells of "
          f"{grid.resolution * 100:g} cm), potential {float(u.min()):.3g}..{float(u.max()):.3g}, colour bar "
          f"{scale.lo:.3g}..{scale.hi:.3g}")
    if not args.no_show:
        show(out, img)
    return 0

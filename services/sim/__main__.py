"""The Venus simulator: the pitch, four robots running their own firmware, a camera, a referee.

    python -m services.sim                        # AVR firmware in simavr, real time, 30 Hz camera
    python -m services.sim --fast-firmware --speed 4 --fps 60
    python -m services.sim --firmware none --start
    python -m services.sim --camera-profile recording   # frames like the lab's recordings

Each robot's serial port is a pty behind a stable symlink (`--link-dir`, default
/tmp/venus-sim/<namespace>/<robot>), published on sim/board/<robot> for its gateway. Frames go
to camera/<camera-id>/frame (JPEG), the exact world to sim/truth, the score to referee; orders
(lift, put back, place, reset, kick-off) come in on sim/control.
"""
from __future__ import annotations

import argparse
import sys

from venus import bus
from venus.logs import setup_logging


SHM_POOL_KEY = "transport/shared_memory/transport_optimization/pool_size"


def shm_pool_bytes(width: int, height: int, frames: int = 16) -> int:
    """Zenoh's shared-memory pool for the frames to local subscribers: room for `frames` JPEGs
    in flight (0.3 byte a pixel each; quality 80 takes about 0.18) instead of Zenoh's default
    16 MiB, all of which ends up resident in this process. A frame that finds the pool full
    goes by copy instead. 2 MiB at 640x480, 5 MiB at 1280x720."""
    mib = 1 << 20
    return max(mib, -(-int(frames * width * height * 0.3) // mib) * mib)


# The GIL's switch interval. The camera thread gives the GIL up in each of a frame's ~45 OpenCV
# calls and must take it back after each; when the physics loop (pure Python, about 8 % of a core
# here) holds it then, the camera waits up to this long: 45 x 8 % x half the interval is ~0.9 ms
# a frame at 0.5 ms, ~0.2 ms at 0.1 ms. The board and Zenoh threads are kept prompt by it too.
SWITCH_S = 0.0001


def session_options(args: argparse.Namespace) -> bus.SessionOptions:
    session = bus.SessionOptions.from_args(args)
    session.overrides.setdefault(SHM_POOL_KEY, shm_pool_bytes(args.width, args.height))
    return session


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m services.sim", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pitch", type=int, choices=(0, 1), default=0, help="which pitch's geometry and camera (default 0)")
    p.add_argument("--fps", type=float, choices=(30.0, 60.0), default=30.0,
                   help="camera frame rate in simulated time (default 30); with --speed N, N times as many "
                        "frames a wall second, so a strategy sees the same frames per simulated second")
    p.add_argument("--camera-id", default="cam0", help="camera id in the frame key (default cam0)")
    p.add_argument("--size", default="640x480", help="frame size WxH (default 640x480)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="run N times faster than real time (needs --fast-firmware or --firmware none); "
                        "the camera follows simulated time: a frame every 1/fps simulated seconds, N * fps a wall second")
    p.add_argument("--firmware", choices=("simavr", "host", "none"), default="simavr",
                   help="what drives the motors: the AVR image in simavr (default), the host build, or nothing")
    p.add_argument("--fast-firmware", action="store_true", help="same as --firmware host")
    p.add_argument("--elf", help="the AVR image for simavr (default firmware/build/venus.elf)")
    p.add_argument("--link-dir", help="where the per-robot pty symlinks go")
    p.add_argument("--seed", type=int, default=0, help="random seed (motor spread, noise)")
    p.add_argument("--match-s", type=float, default=600.0, help="match length in seconds (default 600)")
    p.add_argument("--left-team", choices=("yellow", "blue"), default="yellow", help="who defends the left goal")
    p.add_argument("--no-render", action="store_true", help="publish ground truth only, no frames")
    p.add_argument("--camera-profile", choices=("clean", "recording"), default="clean",
                   help="clean: the renderer's frames as JPEG 80 (default); recording: like the lab's "
                        "recordings (interlaced, washed out, colours drifting, heavy JPEG; camera_profile.py)")
    p.add_argument("--ideal-motors", action="store_true", help="no dead band, spread or acceleration limit")
    p.add_argument("--battery-drain", type=float, default=0.0, metavar="FRACTION_PER_S",
                   help="speed lost per second of driving, e.g. 0.0004 (about 20%% over a match; default off)")
    p.add_argument("--start", action="store_true", help="start the match (kick-off) at once")
    p.add_argument("--new-match", action="store_true",
                   help="do not take up the match a simulator before this one left in this namespace (by default "
                        "a restarted simulator keeps its score, clock and kick-off: services/sim/matchstate.py)")
    p.add_argument("--state-dir", help="where the match is kept across restarts (default /tmp/venus-sim/<namespace>)")
    bus.add_session_arguments(p)
    args = p.parse_args(argv)
    if args.fast_firmware:
        args.firmware = "host"
    if args.speed <= 0:
        p.error("--speed must be positive")
    if args.speed != 1.0 and args.firmware == "simavr":
        p.error("--speed needs --fast-firmware (the simavr board runs at real time)")
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        p.error("--size is WxH, e.g. 640x480")
    args.width, args.height = w, h
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    setup_logging()
    sys.setswitchinterval(SWITCH_S)
    # OpenCV's own thread pool off, as in vision: its workers woke for a frame's few full-frame
    # operations, on cores the deployment's other processes want (render + JPEG side by side at
    # load 7: 2.77 ms CPU a frame with one thread, 2.93 with the pool; wall 3.8 against 4.0 ms)
    import cv2
    cv2.setNumThreads(1)
    from services.sim.service import ServiceOptions, SimService

    opts = ServiceOptions(pitch=args.pitch, fps=args.fps, camera_id=args.camera_id, width=args.width,
                          height=args.height, speed=args.speed, firmware=args.firmware, elf=args.elf,
                          link_dir=args.link_dir, seed=args.seed, match_s=args.match_s,
                          left_team=args.left_team, render=not args.no_render, start=args.start,
                          ideal_motors=args.ideal_motors, battery_drain_per_s=args.battery_drain,
                          camera_profile=args.camera_profile, state_dir=args.state_dir,
                          new_match=args.new_match)
    with bus.Node("sim", session_options(args), instance="main", unique=True, switch_interval_s=SWITCH_S) as node:  # one simulator a namespace
        SimService(node, opts).run()
    return 0


if __name__ == "__main__":
    sys.exit(main())

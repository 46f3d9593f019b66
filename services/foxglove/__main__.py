"""The live bridge to Foxglove and Lichtblick: the bus over the Foxglove WebSocket protocol.

    python -m services.foxglove                      # ws://127.0.0.1:8765, every topic of the namespace
    python -m services.foxglove --mcap match.mcap    # and the same channels into an MCAP file

Every registry topic is a JSON channel with its JSON Schema (one per key), and beside them the
views the viewers draw natively: the feed as CompressedImage with vision's plates as
ImageAnnotations, the world (and the simulator's truth) as a SceneUpdate, each field map as a
Grid. Open Lichtblick (>= 1.22.1) or Foxglove, "Open connection", "Foxglove WebSocket", the URL
printed at start; then import services/foxglove/venus-layout.json (README: "Watching in Foxglove").
The server speaks the `foxglove.sdk.v1` subprotocol (foxglove-sdk).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import foxglove
from foxglove.mcap import MCAPWriteOptions

from venus import bus
from venus.logs import setup_logging

DEFAULT_PORT = 8765


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m services.foxglove", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--host", default="127.0.0.1",
                   help="address to serve on (default 127.0.0.1: this machine only; 0.0.0.0 for the lab's network)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"WebSocket port (default {DEFAULT_PORT}; 0: any free one)")
    p.add_argument("--mcap", metavar="FILE", help="also write every channel (JSON and views) into this MCAP file")
    p.add_argument("--overwrite", action="store_true", help="replace the --mcap file if it exists")
    p.add_argument("--our-robot", default="yellow-green", help="numbered 0 on the feed's annotations (default yellow-green)")
    bus.add_session_arguments(p)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    setup_logging()
    from services.foxglove.bridge import Bridge

    writer = None
    if args.mcap:
        path = Path(args.mcap)
        if path.exists() and not args.overwrite:
            print(f"foxglove: {path} exists: choose another name or pass --overwrite", file=sys.stderr)
            return 1
        writer = foxglove.open_mcap(path, allow_overwrite=args.overwrite, writer_options=MCAPWriteOptions())
    try:
        server = foxglove.start_server(name="venus", host=args.host, port=args.port)
    except Exception as exc:  # the SDK raises its own error type for a port in use or a bad address
        print(f"foxglove: cannot serve on {args.host}:{args.port}: {exc}", file=sys.stderr)
        if writer is not None:
            writer.close()
        return 1
    try:
        with bus.Node("foxglove", bus.SessionOptions.from_args(args)) as node:
            Bridge(node, our_robot=args.our_robot)
            node.log.info("serving %s on ws://%s:%d (foxglove.sdk.v1)%s", node.namespace, args.host, server.port,
                          f", recording into {args.mcap}" if args.mcap else "")
            print(f"foxglove: ws://{args.host}:{server.port}", flush=True)
            node.wait()
    finally:
        server.stop()
        if writer is not None:
            writer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

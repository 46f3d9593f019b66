"""The Zenoh router of a Venus deployment, run from Python (no zenohd build needed).

    python -m services.router                       # listens on tcp/127.0.0.1:7447
    python -m services.router --listen tcp/0.0.0.0:7447 --config router.json5

Machines join by connecting their services to it (`--connect tcp/ROUTER_HOST:7447`). A config
file can add credentials and access control (`transport/auth/usrpwd`, `access_control`).
"""
from __future__ import annotations

import argparse
import logging
import sys

from venus import bus
from venus.logs import setup_logging

log = logging.getLogger("venus.router")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.router", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    bus.add_session_arguments(parser)
    parser.set_defaults(mode="router")
    args = parser.parse_args(argv)
    setup_logging()
    options = bus.SessionOptions.from_args(args)
    if options.mode != "router":
        parser.error("the router runs in --mode router")
    with bus.Node("router", options, instance="main") as node:
        log.info("router up, listening on %s", options.listen or [bus.DEFAULT_ROUTER])
        node.wait()
    log.info("router stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The `venus` command: `venus topic ...`, `venus launch ...`, `venus demo`, `venus record|play|info`, `venus map`,
`venus score`, `venus teleop`."""
from __future__ import annotations

import argparse
import os
import sys

from venus import demo, launch, score, topic
from venus.bag import info, play, record
from venus.fieldmap import cli as fieldmap_cli
from venus.logs import setup_logging


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="venus", description="Venus robot football: tools")
    sub = parser.add_subparsers(dest="command", required=True)
    topic.add_parsers(sub)
    launch.add_parser(sub)
    demo.add_parser(sub)
    record.add_parser(sub)
    play.add_parser(sub)
    info.add_parser(sub)
    fieldmap_cli.add_parser(sub)
    score.add_parser(sub)
    sub.add_parser("teleop", add_help=False, help="drive a robot from the keyboard: python -m services.teleop "
                   "(venus teleop --robot blue-pink; --help for its keys and flags)")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["teleop"]:  # the service itself, with its own flags (the venus layer imports no service)
        os.execv(sys.executable, [sys.executable, "-m", "services.teleop", *argv[1:]])
    args = build_parser().parse_args(argv)
    setup_logging()
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `venus topic echo world | head`
        return 0


if __name__ == "__main__":
    sys.exit(main())

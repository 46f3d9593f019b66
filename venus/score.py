"""`venus score`: the match's score as it changes, one line each, from the referee.

    venus score                     # a line at the start, at every goal, at the end of the match
    venus score --once              # the score now, and exit
    venus score --namespace venus/pitch1 --connect tcp/127.0.0.1:7601

Each line: `venus: 03:12 yellow 2 - 1 blue  goal: yellow`. When the referee goes quiet for more
than 3 s (the simulator or the lab's referee stopped), it says so once, and again when it is back.
"""
from __future__ import annotations

import argparse
import sys
import time

from schemas import keys
from schemas.messages import Referee
from venus import bus

QUIET_S = 3.0


def clock(seconds: float) -> str:
    s = max(0, int(seconds))
    return f"{s // 60:02d}:{s % 60:02d}"


def line(ref: Referee, event: str = "") -> str:
    text = f"venus: {clock(ref.match_time_s)} yellow {ref.score_yellow} - {ref.score_blue} blue"
    return f"{text}  {event}" if event else text


class Score:
    """What to say about each referee message: the first, every goal, the end; None otherwise."""

    def __init__(self) -> None:
        self.last: Referee | None = None

    def update(self, ref: Referee) -> str | None:
        last, self.last = self.last, ref
        if last is None:
            return line(ref, {"pre_game": "before the kick-off", "ended": "the match has ended"}.get(ref.phase, ref.phase))
        if (ref.score_yellow, ref.score_blue) != (last.score_yellow, last.score_blue):
            if ref.score_yellow + ref.score_blue < last.score_yellow + last.score_blue:
                return line(ref, "a new match")
            scorer = "yellow" if ref.score_yellow > last.score_yellow else "blue"
            return line(ref, f"goal: {scorer}")
        if ref.phase != last.phase and "ended" in (ref.phase, last.phase):
            return line(ref, "the match has ended" if ref.phase == "ended" else "a new match")
        return None


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("score", help="the match's score, a line each time it changes")
    p.add_argument("--once", action="store_true", help="print the score now and exit")
    p.add_argument("--timeout", type=float, default=None, help="with --once: give up after this many seconds")
    bus.add_session_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    score = Score()
    with bus.Node("venus-score", bus.SessionOptions.from_args(args), heartbeat=False) as node:
        referee = node.latest(keys.REFEREE)
        deadline = None if args.timeout is None else time.monotonic() + args.timeout
        quiet = False
        while node.running:
            msg = referee.wait(0.5)
            if msg is not None:
                if quiet:
                    print("venus: the referee is back", flush=True)
                    quiet = False
                said = score.update(msg)
                if said:
                    print(said, flush=True)
                if args.once:
                    return 0
            elif score.last is not None and referee.age_s > QUIET_S and not quiet:
                quiet = True
                print(f"venus: no word from the referee for {QUIET_S:.0f} s", flush=True)
            if deadline is not None and time.monotonic() > deadline:
                print("venus score: no referee on the bus", file=sys.stderr)
                return 1
    return 0

"""The match as `make run` plays it: goals, CPU, memory and the end-to-end figures, during a match.

    .venv/bin/python bench/match.py [--minutes 10] [--only match|teammate]

Runs compose/match.yaml as `make run` starts it (every service its own process: router, the
simulator with its four boards on the AVR image in simavr, four gateways, vision on the rendered
camera, our pair's strategies against two `chaser`s, fieldmap, dashboard) for `--minutes` of
match time, in **real time**: simavr runs a board no faster than the wall clock (the host build
could go faster, but it is not what `make run` runs). Then the same with compose/teammate.yaml
(examples/teammate's keeper in our teammate's place). Each run is bench/e2e.py's measurement
(`measure`, with `--driver none`: the deployment's own strategies drive the robots), its window
closed when the referee says the match has ended, plus the referee's final score.

Prints, per run, bench/e2e.py's report (latencies, world rate, frames dropped, each process's
own CPU time from /proc, PSS, the machine's load and the CPU of everything else), the score,
and last one JSON line: match_goals_for, match_goals_against (our pair against the chasers, per
10 minutes of match), teammate_goals_for, teammate_goals_against (with the keeper),
match_cpu_cores (the whole match deployment's own CPU time over the window, in cores),
match_rss_mb (its sum of PSS), and bench/e2e.py's keys measured during the match run.
Also, per run: the longest stretch of match time without a goal (`match_longest_goalless_s`,
`teammate_longest_goalless_s`) and how often the strategies stopped commanding, by their
StrategyStatus's reason (`*_stale_stops`: on a world older than their stale limit).
Targets (issue #17): our pair ahead by >= 5 goals per 10 minutes; match_cpu_cores <= 1.2; the
efficiency issue's (#13) latency, rate and memory targets during the match.

On a shared machine the latencies and rates depend on the other work (the load average and the
other processes' cores are printed beside them); the CPU figures are the deployment's own.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import e2e  # noqa: E402  (bench/e2e.py: its measuring code, reused)

from schemas import keys  # noqa: E402

RUNS = {"match": "compose/match.yaml", "teammate": "compose/teammate.yaml"}


class Score:
    """The referee's latest word, on the bench's session; done once the match has ended."""

    def __init__(self) -> None:
        self.last = None
        self.lock = threading.Lock()
        self.goals: list[tuple[float, str]] = []

        self.stopped: dict[str, int] = {}  # why a strategy stopped commanding in play -> times (entering STOPPED)
        self._state: dict[str, str] = {}

    def watch(self, node) -> None:
        node.subscribe(keys.REFEREE, self.on_referee)
        node.subscribe(keys.STRATEGY_STATUS, self.on_strategy)

    def on_strategy(self, msg, key) -> None:
        """Each time a strategy enters STOPPED (bad input: a stale world, an invalid one, its robot
        out of sight), counted by why: the strategies' own word on what stopped them."""
        with self.lock:
            was, self._state[msg.robot] = self._state.get(msg.robot), msg.state
            if msg.state == "STOPPED" and was != "STOPPED":
                why = msg.action.removeprefix("stopped: ")
                why = "the world state is stale" if why.endswith("frames)") else why
                self.stopped[why] = self.stopped.get(why, 0) + 1

    def longest_goalless_s(self, played: float) -> float:
        """The longest stretch of match time without a goal (from the start, between goals, to the end)."""
        with self.lock:
            times = [0.0] + [t for t, _ in self.goals] + [played]
        return max(b - a for a, b in zip(times, times[1:]))

    def on_referee(self, msg, key) -> None:
        with self.lock:
            last, self.last = self.last, msg
            if last is not None and (msg.score_yellow, msg.score_blue) != (last.score_yellow, last.score_blue):
                self.goals.append((msg.match_time_s, "yellow" if msg.score_yellow > last.score_yellow else "blue"))

    def ended(self) -> bool:
        with self.lock:
            return self.last is not None and self.last.phase == "ended"


def play(name: str, minutes: float) -> tuple[dict, Score]:
    args = argparse.Namespace(root=str(ROOT), label=name, compose=RUNS[name], robot="yellow-green", driver="none",
                              warmup=2.0, seconds=60.0 * minutes + 180.0, fps=30.0)
    os.environ["VENUS_MATCH_S"] = str(60.0 * minutes)
    os.environ["VENUS_DASHBOARD_PORT"] = str(e2e.free_port())
    score = Score()
    r = e2e.measure(args, watch=score.watch, done=score.ended)
    return r, score


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0, help="match time of each run (default 10), real time")
    ap.add_argument("--only", choices=tuple(RUNS), help="one run only")
    args = ap.parse_args(argv)
    out: dict[str, object] = {}
    per10 = 10.0 / args.minutes
    for name in RUNS:
        if args.only and name != args.only:
            continue
        r, score = play(name, args.minutes)
        ref = score.last
        e2e.report(r)
        if ref is None:
            raise SystemExit(f"match: no referee in the {name} run")
        played = ref.match_time_s
        print(f"score ({name}): yellow {ref.score_yellow} - {ref.score_blue} blue after {played:.0f} s of match time "
              f"({ref.phase}); goals at " + ", ".join(f"{t:.0f} s {team}" for t, team in score.goals))
        longest = score.longest_goalless_s(played)
        print(f"longest goalless stretch ({name}): {longest:.0f} s of match time; the strategies stopped commanding "
              + (", ".join(f"{n} times: {why}" for why, n in sorted(score.stopped.items(), key=lambda kv: -kv[1]))
                 or "never"))
        out[f"{name}_longest_goalless_s"] = round(longest, 1)
        out[f"{name}_stale_stops"] = sum(n for why, n in score.stopped.items() if why == "the world state is stale")
        scale = 600.0 / max(played, 1.0)  # per 10 minutes of match time
        out[f"{name}_goals_for"] = round(ref.score_yellow * scale, 1)
        out[f"{name}_goals_against"] = round(ref.score_blue * scale, 1)
        if name == "match":
            s = e2e.summary(r)
            out["match_cpu_cores"] = s["deployment_cpu_cores"]
            out["match_rss_mb"] = s["deployment_rss_mb"]
            out.update(s)
        else:
            out["teammate_cpu_cores"] = round(r["deployment_cpu_cores"], 3)
    if per10 != 1.0:
        print(f"(goals scaled to 10 minutes of match time from {args.minutes:g})")
    print("match time: real time (the AVR image in simavr runs at the wall clock's pace)")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

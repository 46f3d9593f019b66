"""`make run` plays a match (issue #17 item 1): scripts/run.sh on compose/match.yaml as shipped
(the simulator with its four boards on the AVR image in simavr, at real time: simavr runs no
faster), four gateways, vision on the simulator's camera, our pair against two chasers, the
fieldmap and the dashboard. It prints the dashboard's address and the score as it changes; our
pair scores; `venus teleop` from another terminal takes over a robot and hands it back; Ctrl-C
stops it all with status 0 and nothing on stderr.

To bound the test's time the ball is put in front of the goal our pair attacks, our attacker
behind it (sim/control, the operator's hands), the chasers at the other end: the goal itself is
the strategy's, through vision, the gateway and the firmware.
"""
from __future__ import annotations

import math
import re
import urllib.request

import pytest

from schemas import keys
from schemas.messages import SimControl
from tests.conftest import ROOT, wait_for
from tests.match.deploy import RunScript
from tests.teleop.tmux import Tmux
from venus import bus


@pytest.mark.timeout(330)
def test_make_run_plays_a_match_and_teleop_takes_a_robot_over():
    run = RunScript("match")
    try:
        run.wait_line("link is up", 150)
        url = run.wait_line("the dashboard: http", 60).split("dashboard: ", 1)[1]
        assert url == f"http://127.0.0.1:{run.dashboard_port}/"
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
        run.wait_line("Ctrl-C stops the match", 30)
        # the score, from when the watcher joins (on a loaded machine the match may have a goal by then)
        first = run.wait_line(" blue", 30)
        assert re.fullmatch(r"venus: \d\d:\d\d yellow \d+ - \d+ blue.*", first), first
        with bus.Node("match-test", run.options(), heartbeat=False, handle_signals=False) as node:
            referee = node.latest(keys.REFEREE)
            wait_for(lambda: (m := referee.poll()) is not None and m.phase == "play", 60, 0.1)
            scored = referee.msg.score_yellow  # yellow's goals before ours
            attacks = 1.0 if referee.msg.yellow_attacks == "right" else -1.0
            hl = referee.msg.pitch.length_m / 2
            control = node.publisher(keys.SIM_CONTROL)
            control.wait_matched(10)
            control.put(SimControl(action="place_robot", robot="blue-green", x=-attacks * 0.9, y=0.6))
            control.put(SimControl(action="place_robot", robot="blue-pink", x=-attacks * 0.9, y=-0.6))
            control.put(SimControl(action="place_robot", robot="yellow-green", x=attacks * (hl - 0.6), y=0.0,
                                   heading=0.0 if attacks > 0 else math.pi))
            control.put(SimControl(action="place_ball", x=attacks * (hl - 0.38), y=0.0))
            goal = run.wait_line(f"yellow {scored + 1} - ", 90)
            assert goal.startswith("venus: ") and goal.endswith("goal: yellow"), goal

            # teleop from another terminal takes a robot over, and hands it back
            status = node.latest(keys.ROBOT_STATUS, robot="blue-pink")
            term = Tmux([str(ROOT / ".venv/bin/venus"), "teleop", "--robot", "blue-pink", *run.options().to_argv()],
                        cwd=str(ROOT))
            try:
                term.wait_for("link: up", timeout_s=60)
                term.keys("i")
                wait_for(lambda: (m := status.poll()) is not None and m.source_in_control == "teleop", 20, 0.05)
                term.keys("r")
                wait_for(lambda: (m := status.poll()) is not None and m.source_in_control == "strategy-blue-pink",
                         20, 0.05)
                term.keys("C-c")
            finally:
                term.kill()
        code = run.interrupt()
        assert code == 0 and run.err == [], (run.lines, run.err)
        assert run.lines[-1] == f"venus: stopped (namespace {run.ns})"
    finally:
        run.kill()

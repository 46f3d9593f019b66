"""Issue #18, 1: the renderer raised IndexError in render._motion_blur, the launcher restarted
the simulator, and the score went back to 0-0. A frame the renderer cannot draw never stops the
simulation; a restarted simulator takes its match back up (services/sim/matchstate.py)."""
from __future__ import annotations

import signal
import subprocess
import time

import pytest

from schemas import keys
from schemas.messages import SimControl
from services.sim.matchstate import MatchStore
from services.sim.referee import Referee
from services.sim.service import ServiceOptions, SimService
from tests.conftest import wait_for
from venus import bus


def test_a_frame_the_renderer_cannot_draw_never_stops_the_physics(router):
    """The service's frame path: a renderer that raises on every other frame is logged and
    counted, the truth and referee go on and the other frames are published."""
    with bus.Node("sim", router.options(), instance="main", heartbeat=False, handle_signals=False) as node, \
            bus.Node("watch", router.options(), heartbeat=False, handle_signals=False) as watch:
        truths = watch.latest(keys.TRUTH)
        frames = watch.latest(keys.CAMERA_FRAME, camera="cam0")
        svc = SimService(node, ServiceOptions(firmware="none", speed=4.0, start=True, new_match=True))
        calls = {"n": 0}
        draw = svc.renderer.render

        def flaky(truth, rng, **kw):
            calls["n"] += 1
            if calls["n"] % 2:
                raise IndexError("index 63 is out of bounds for axis 0 with size 63")
            return draw(truth, rng, **kw)

        svc.renderer.render = flaky
        svc.sim.start_match()
        svc.runner.rebase()
        svc.camera_thread.start()
        try:
            end = time.monotonic() + 20.0
            while time.monotonic() < end and not (calls["n"] >= 20 and frames.poll() is not None
                                                  and truths.poll() is not None):
                svc.runner.tick(idle=svc._idle)
        finally:
            svc.camera_thread.stop()
        assert calls["n"] >= 20 and node.counters.get("sim.render_errors") >= 10
        assert wait_for(frames.poll).data[:2] == b"\xff\xd8"  # the frames it could draw went out
        assert wait_for(truths.poll).sim_time_s > 0.5 and svc.sim.time_s > 0.5


def test_the_referee_state_survives_a_restart():
    ref = Referee(match_s=300.0)
    ref.start("blue")
    ref.update(0.5, None)
    ref.update(0.5, None)  # in play
    ref.update(0.1, "left")  # blue scores in the left goal (yellow defends it)
    ref.update(3.0, None)  # the pause after the goal: yellow kicks off
    state = ref.state()
    again = Referee(match_s=300.0)
    assert again.take_up(state)
    assert (again.score_yellow, again.score_blue, again.kickoff_team, again.last_goal_team) == (0, 1, "yellow", "blue")
    assert again.phase == "kickoff" and again.match_time_s == pytest.approx(ref.match_time_s) and again.resumes == 1
    assert again.message().resumes == 1
    # a match for another length or side, one not started, or one over is not taken up
    assert not Referee(match_s=600.0).take_up(state)
    assert not Referee(match_s=300.0, left_team="blue").take_up(state)
    assert not Referee(match_s=300.0).take_up({**state, "phase": "ended"})
    assert not Referee(match_s=300.0).take_up({**state, "phase": "pre_game"})
    paused = Referee(match_s=300.0)
    assert paused.take_up({**state, "phase": "paused"}) and paused.phase == "paused"
    paused.resume()
    assert paused.phase == "kickoff"


def test_a_saved_match_is_taken_up_only_when_recent(tmp_path):
    store = MatchStore(tmp_path)
    assert store.load() is None
    store.save({"phase": "play"}, now_wall=1000.0)
    assert store.load(now_wall=1010.0) == {"phase": "play"}
    assert store.load(now_wall=1000.0 + 3600) is None  # an hour old: a new session, a new match
    (tmp_path / "referee.json").write_text("{not json")
    assert store.load() is None


def test_a_restarted_simulator_takes_the_match_back_up(router, procs, tmp_path):
    """Killed (-9) with yellow 1 - blue 0, the next simulator in the namespace goes on from it:
    same score and clock, from a kick-off, and says so (Referee.resumes); --new-match starts afresh."""
    def start_sim(*extra):
        return procs.python("-m", "services.sim", "--firmware", "none", "--no-render", "--start",
                            "--state-dir", str(tmp_path), *extra, *router.argv(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    sim = start_sim()
    with bus.Node("ref-watch", router.options(), heartbeat=False, handle_signals=False) as node:
        referee = node.latest(keys.REFEREE)
        control = node.publisher(keys.SIM_CONTROL)
        wait_for(lambda: (r := referee.poll()) is not None and r.phase == "play", 15.0)
        control.put(SimControl(action="place_ball", x=1.25, y=0.0, vx=2.0))  # into the right goal: yellow scores
        before = wait_for(lambda: (r := referee.poll()) is not None and r.score_yellow == 1 and r, 10.0)
        store = MatchStore(tmp_path)  # the clock is saved once a second: wait for a save after `before`
        wait_for(lambda: (st := store.load()) is not None and st["match_time_s"] >= before.match_time_s, 10.0)
        sim.send_signal(signal.SIGKILL)
        sim.wait(10)
        referee.msg = None
        sim = start_sim()
        after = wait_for(referee.poll, 15.0)
        assert (after.score_yellow, after.score_blue, after.resumes) == (1, 0, 1)
        assert after.phase in ("kickoff", "play") and after.match_time_s >= before.match_time_s - 0.01
        sim.send_signal(signal.SIGTERM)
        sim.wait(10)
        referee.msg = None
        start_sim("--new-match")
        fresh = wait_for(referee.poll, 15.0)
        assert (fresh.score_yellow, fresh.score_blue, fresh.resumes) == (0, 0, 0)

"""`venus play`'s options on a small recording: --start-paused on a terminal (tmux: paused until
space, the right arrow publishes one message at a time, up raises the rate), --start-offset,
--loop, --topics."""
from __future__ import annotations

import signal
import subprocess
import time

from schemas import codec as wire
from schemas import keys
from schemas.messages import Referee, WorldState
from tests.conftest import PY, ROOT, wait_for
from tests.teleop.tmux import Tmux
from venus import bus
from venus.bag.writer import BagWriter

N = 40


def make_recording(path, namespace: str) -> None:
    w = BagWriter(path, namespace)
    t0 = time.time_ns()
    for i in range(N):
        stamp = t0 + i * 100_000_000  # 10 Hz for 4 s
        w.write(keys.REFEREE.key(namespace), stamp, wire.encode(Referee(stamp_ns=stamp, phase="play", match_time_s=i / 10)))
        w.write(keys.WORLD.key(namespace), stamp + 1, wire.encode(WorldState(stamp_ns=stamp + 1, frame_seq=i)))
    w.close()


def test_paused_start_step_and_resume_from_the_keyboard(router, tmp_path):
    path = tmp_path / "ref.mcap"
    make_recording(path, router.namespace)
    got = []
    with bus.Node("keys-probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.REFEREE, lambda m, k: got.append(m.match_time_s))
        t = Tmux([PY, "-m", "venus", "play", str(path), "--start-paused", "--topics", "referee", *router.argv()], cwd=str(ROOT))
        try:
            t.wait_for("[PAUSED ]", 30)
            time.sleep(0.5)  # paused: nothing may come out, and there is no event to wait for
            assert got == []
            t.keys("Right")
            wait_for(lambda: len(got) == 1, 10)
            t.keys("Right")
            wait_for(lambda: len(got) == 2, 10)
            assert got == [0.0, 0.1]
            t.wait_for("match 00:00.1 play yellow 0-0 blue", 10)  # the bar shows the match time
            t.keys("Up")
            t.wait_for("x1.10", 10)
            t.keys("Space")
            t.wait_for("[RUNNING]", 10)
            wait_for(lambda: len(got) == N, 15)
            assert got == [i / 10 for i in range(N)]
        finally:
            t.kill()


def test_start_offset_topics_and_loop(router, procs, tmp_path):
    path = tmp_path / "ref.mcap"
    make_recording(path, router.namespace)
    refs, worlds = [], []
    with bus.Node("options-probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.REFEREE, lambda m, k: refs.append(m.match_time_s))
        node.subscribe(keys.WORLD, lambda m, k: worlds.append(m.frame_seq))
        out = subprocess.run([PY, "-m", "venus", "play", str(path), "--start-offset", "2.5", "--rate", "4",
                              "--topics", "referee", *router.argv()], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        wait_for(lambda: len(refs) == 15, 10)
        assert refs == [i / 10 for i in range(25, N)] and worlds == []
        refs.clear()
        loop = procs.python("-m", "venus", "play", str(path), "--loop", "--rate", "8", "--exclude-topics", "world",
                            *router.argv())
        wait_for(lambda: len(refs) >= 2 * N + 5, 20)
        loop.send_signal(signal.SIGINT)
        assert loop.wait(10) == 0
    assert refs[:N] == refs[N:2 * N] == [i / 10 for i in range(N)] and worlds == []

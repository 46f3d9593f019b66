"""`venus play --start-paused` on a terminal (tmux): paused until space, the right arrow publishes
one message at a time, up raises the rate; the progress bar says so."""
from __future__ import annotations

import time

from schemas import codec as wire
from schemas import keys
from schemas.messages import Referee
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
    w.close()


def test_paused_start_step_and_resume_from_the_keyboard(router, tmp_path):
    path = tmp_path / "ref.mcap"
    make_recording(path, router.namespace)
    got = []
    with bus.Node("keys-probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.REFEREE, lambda m, k: got.append(m.match_time_s))
        t = Tmux([PY, "-m", "venus", "play", str(path), "--start-paused", *router.argv()], cwd=str(ROOT))
        try:
            t.wait_for("[PAUSED ]", 30)
            time.sleep(0.5)  # paused: nothing may come out, and there is no event to wait for
            assert got == []
            t.keys("Right")
            wait_for(lambda: len(got) == 1, 10)
            t.keys("Right")
            wait_for(lambda: len(got) == 2, 10)
            assert got == [0.0, 0.1]
            t.keys("Up")
            t.wait_for("x1.10", 10)
            t.keys("Space")
            t.wait_for("[RUNNING]", 10)
            wait_for(lambda: len(got) == N, 15)
            assert got == [i / 10 for i in range(N)]
        finally:
            t.kill()

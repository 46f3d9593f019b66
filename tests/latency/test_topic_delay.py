"""`venus topic delay KEY`: the age of messages on arrival and, for those carrying hops, where
the time went, hop by hop (as ros2 topic delay, with the hops)."""
from __future__ import annotations

import re
import subprocess
import threading
import time

from schemas import keys
from schemas.messages import Hops, WorldState, now_ns
from venus import bus

from tests.conftest import PY, ROOT


def test_delay_says_how_old_the_world_is_and_where_the_time_went(router):
    stop = threading.Event()

    def publish():
        with bus.Node("delay-test", router.options(), heartbeat=False, handle_signals=False) as node:
            pub = node.publisher(keys.WORLD)
            while not stop.is_set():
                t = now_ns()
                capture = t - 10_000_000  # captured 10 ms ago: 2 ms camera, 1 ms to vision, 4 ms vision
                pub.put(WorldState(stamp_ns=capture, hops=Hops(capture_ns=capture, frame_published_ns=capture + 2_000_000,
                                                               frame_received_ns=capture + 3_000_000,
                                                               world_published_ns=capture + 7_000_000)))
                time.sleep(0.02)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    try:
        out = subprocess.run([PY, "-m", "venus", "topic", "delay", "world", "--duration", "3", *router.argv()],
                             cwd=ROOT, capture_output=True, text=True, timeout=60)
    finally:
        stop.set()
        th.join(5)
    assert out.returncode == 0, out.stderr
    report = out.stdout.strip().split("average delay:")[-1]
    mean = float(report.split()[0])
    assert 0.009 < mean < 0.2  # 10 ms old when published, plus the way here
    hops = dict((k, float(v)) for k, v in re.findall(r"(camera|to vision|vision) (\d+\.\d+)", report))
    assert hops == {"camera": 2.0, "to vision": 1.0, "vision": 4.0}
    assert "capture to the last hop 7.00" in report

"""`venus record` asks vision for its calibration until one is recorded: CI saw a recording with
none, vision's answer to its first ask having beaten its subscription to the router, while a
recorder started beside it got two. Real router, real recorder process, this test as vision."""
from __future__ import annotations

import signal
import threading
import time

from schemas import keys
from schemas.messages import VisionCalibration, now_ns
from tests.conftest import wait_for
from venus import bus, child
from venus.bag.reader import open_bag
from venus.bag.record import CALIBRATION_ASK_PERIOD_S


def test_asks_again_until_a_calibration_is_recorded_then_stops(router, procs, tmp_path):
    asks: list[float] = []
    lock = threading.Lock()
    path = tmp_path / "asks.mcap"
    with bus.Node("vision", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.VISION_CONTROL, lambda m, k: (lock.acquire(), asks.append(time.monotonic()),
                                                          lock.release()))
        cal = node.publisher(keys.VISION_CALIBRATION)
        rec = procs.python("-m", "venus", "record", "-o", str(path), "--all", "-q", *router.argv(), text=True)
        # no answer to the first asks (vision busy, or its answer lost): asked again, a period apart
        wait_for(lambda: len(asks) >= 3, 20)
        with lock:
            gaps = [b - a for a, b in zip(asks, asks[1:])]
        assert all(g > 0.8 * CALIBRATION_ASK_PERIOD_S for g in gaps), gaps
        cal.put(VisionCalibration(stamp_ns=now_ns(), pitch=0))  # answered: recorded, and no more asks
        wait_for(lambda: (n := len(asks), time.sleep(3 * CALIBRATION_ASK_PERIOD_S), len(asks) == n)[2], 30)
        answered = len(asks)
        code = child.end(rec, signal.SIGINT, 30)
    assert code == 0, rec.stderr.read()
    assert answered <= 5
    bag = open_bag(path)
    topics = {c.topic for c in bag.channels.values()}
    assert keys.VISION_CALIBRATION in topics  # the answer is in the file

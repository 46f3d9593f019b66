"""The whole path as deployed (compose/sim.yaml: router, simulator with four simavr boards, four
gateways, vision, each its own process) with bench/e2e.py's test client answering every world
state: every hop of a frame's consequences is stamped, in order, from the capture to the bytes
on the robot's serial port (#13 item 4), and the bench says so. Its figures are not asserted."""
from __future__ import annotations

import argparse
import sys

from tests.conftest import ROOT

sys.path.insert(0, str(ROOT / "bench"))
import e2e  # noqa: E402

ORDER = ("capture_ns", "frame_published_ns", "frame_received_ns", "world_published_ns", "world_received_ns",
         "command_sent_ns", "command_received_ns", "serial_written_ns")


def test_every_hop_from_the_capture_to_the_serial_write_is_stamped_in_order():
    args = argparse.Namespace(
        seconds=4.0, warmup=1.0, root=str(ROOT), label="test", compose="compose/sim.yaml", robot="yellow-green",
        driver="client", fps=30.0)
    r = e2e.measure(args)
    # (30 Hz for 4 s on a quiet machine; at load 17 the world came at 15 Hz: the rate is the bench's)
    assert r["boards"] == 4 and r["worlds"] >= 20, (r["boards"], r["worlds"])
    assert r["writes_seen"] >= 3, r["writes_seen"]
    for h in r["writes"]:
        stamps = [getattr(h, name) for name in ORDER]
        assert all(stamps) and stamps == sorted(stamps), dict(zip(ORDER, stamps))
    s = e2e.summary(r)
    assert s["frame_to_serial_ms_p50"] is not None and s["deployment_cpu_cores"] > 0
    assert set(s) >= {"capture_to_world_ms_p50", "capture_to_world_ms_p99", "frame_to_serial_ms_p50",
                      "frame_to_serial_ms_p99", "world_hz", "frames_dropped", "deployment_cpu_cores",
                      "boards_cpu_cores", "deployment_rss_mb", "max_service_rss_mb"}

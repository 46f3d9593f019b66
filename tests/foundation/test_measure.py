"""venus.measure: what the benchmarks and the test harness read of a process, on real processes."""
from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import time

from venus import measure


def test_cpu_and_memory_of_a_live_and_of_a_gone_process():
    burner = subprocess.Popen([sys.executable, "-c", "import time\nb = bytearray(64 << 20)\nt = time.process_time()\n"
                               "while time.process_time() - t < 0.3: pass\nprint('done', flush=True)\ntime.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert burner.stdout.readline() == "done\n"
        assert measure.cpu_s(burner.pid) >= 0.3
        assert measure.hwm_mb(burner.pid) >= 64  # the 64 MB buffer was touched (zero-filled)
        assert measure.status_kb(burner.pid, "VmRSS") >= 64 * 1024
        assert 0 < measure.pss_kb(burner.pid) <= measure.status_kb(burner.pid, "VmRSS")
    finally:
        burner.kill()
        burner.wait()
    assert math.isnan(measure.cpu_s(burner.pid)) and math.isnan(measure.hwm_mb(burner.pid))
    assert measure.pss_kb(burner.pid) == 0 and measure.status_kb(burner.pid, "VmHWM") == 0
    assert measure.cpu_s(os.getpid()) > 0


def test_percentiles_as_numpy_and_nan_for_none():
    assert measure.pct([1, 2, 3, 4], 50) == 2.5
    assert measure.pct(range(101), 99) == 99.0
    assert math.isnan(measure.pct([], 50))


def test_wait_port_sees_a_listener_and_gives_up_on_none():
    port = measure.free_port()
    t0 = time.monotonic()
    assert measure.wait_port(port, timeout_s=0.3) is False
    assert time.monotonic() - t0 >= 0.3
    with socket.socket() as server:
        server.bind(("127.0.0.1", port))
        server.listen()
        assert measure.wait_port(port, timeout_s=5.0) is True

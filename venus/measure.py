"""Measuring processes as the benchmarks and the tests do: CPU and memory from /proc, percentiles,
loopback ports.

One place for what every `bench/` script and the test harness read, so that a figure means the
same in all of them: `cpu_s` is user + system time (`/proc/<pid>/stat`), `hwm_mb` the peak resident
set (VmHWM), `pss_kb` the proportional set (shared pages split among their users, so a deployment's
processes add up), `pct` the numpy percentile (q in 0..100). A process that has gone reads as NaN
(or 0 kB), never as an exception: a benchmark samples processes that may be ending.
"""
from __future__ import annotations

import math
import os
import socket
import time
from pathlib import Path
from typing import Iterable

import numpy as np


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far; NaN when it has gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return math.nan


def status_kb(pid: int, field: str) -> int:
    """A kB field of /proc/<pid>/status (VmHWM, VmRSS, ...); 0 when the process has gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except (OSError, IndexError, ValueError):
        pass
    return 0


def hwm_mb(pid: int) -> float:
    """Peak resident memory of a process (VmHWM) in MB; NaN when it has gone."""
    kb = status_kb(pid, "VmHWM")
    return kb / 1024.0 if kb else math.nan


def pss_kb(pid: int) -> int:
    """Proportional set size (/proc/<pid>/smaps_rollup) in kB; 0 when the process has gone."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1])
    except (OSError, IndexError, ValueError):
        pass
    return 0


def pct(values: Iterable[float], q: float) -> float:
    """The q-th percentile (q in 0..100) of values; NaN when there are none."""
    arr = np.asarray(list(values), dtype=float)
    return float(np.percentile(arr, q)) if arr.size else math.nan


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port: int, timeout_s: float = 10.0, period_s: float = 0.05) -> bool:
    """Wait until something listens on 127.0.0.1:port; False if nothing did within timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(period_s)

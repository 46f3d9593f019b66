"""venus.child.end on real child processes: one that stops on the signal, one that ignores it."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

from venus import child


def sleeper(*code: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", "\n".join([*code, "print('up', flush=True)", "import time",
                                                              "time.sleep(60)"])], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "up\n"
    return proc


def test_a_child_that_stops_on_the_signal_gives_its_code():
    proc = sleeper()
    assert child.end(proc, signal.SIGINT, grace_s=10) == -signal.SIGINT  # KeyboardInterrupt re-raises the signal
    child.close_pipes(proc)
    assert proc.stdout.closed


def test_a_child_that_ignores_it_is_killed_after_the_grace():
    proc = sleeper("import signal", "signal.signal(signal.SIGTERM, signal.SIG_IGN)")
    t0 = time.monotonic()
    assert child.end(proc, grace_s=0.5) == -signal.SIGKILL
    assert time.monotonic() - t0 >= 0.5


def test_a_child_already_gone_is_left_be():
    proc = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    proc.wait()
    assert child.end(proc) == 3
    child.close_pipes(proc)  # no pipes: nothing to close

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


def test_ordinary_takes_a_child_out_of_the_real_time_class_it_inherited():
    """A real-time parent (the launcher's `frame` class) starts a child: the child inherits
    SCHED_RR; `ordinary` puts it back in SCHED_OTHER (as the simulator does to its boards).
    Where this user may not use real time, a child is ordinary already and nothing changes."""
    import os

    code = "\n".join([
        "import os, subprocess, sys",
        "from venus import child",
        "try:",
        "    os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10)); rt = True",
        "except OSError:",
        "    rt = False",
        "kid = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(30)'])",
        "before = os.sched_getscheduler(kid.pid)",
        "changed = child.ordinary(kid.pid)",
        "after = os.sched_getscheduler(kid.pid)",
        "again = child.ordinary(kid.pid)",
        "kid.kill(); kid.wait()",
        "gone = child.ordinary(kid.pid)",
        "print(rt, before, changed, after, again, gone)",
    ])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    rt, before, changed, after, again, gone = out.stdout.split()
    if rt == "True":
        assert (int(before), changed) == (os.SCHED_RR, "True")
    else:
        assert (int(before), changed) == (os.SCHED_OTHER, "False")
    assert int(after) == os.SCHED_OTHER and again == "False" and gone == "False"

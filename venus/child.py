"""Ending a child process by its pid, as every service, launcher and test here must.

`ordinary` puts a child of a real-time process (the launcher's `frame` class, venus/launch.py)
back in the ordinary class, for the children that are not on the frame path.

`end` sends one signal (SIGTERM unless said otherwise: SIGINT for a program that treats Ctrl-C as
its clean stop), waits `grace_s` for the process to exit, then SIGKILLs it and reaps it. It never
raises on a process that has already gone. `close_pipes` closes whatever pipes the parent held.
"""
from __future__ import annotations

import os
import signal
import subprocess


def ordinary(pid: int = 0) -> bool:
    """`pid` (0: this process) back to SCHED_OTHER if it inherited a real-time policy; whether
    it changed. A process that simulates hardware (a board in simavr) or searches in the
    background (vision's calibration worker) must not run real time: it would be woken on the
    dot (a real-time task has no timer slack), costing more CPU, and preempt the frame path."""
    try:
        if os.sched_getscheduler(pid) not in (os.SCHED_RR, os.SCHED_FIFO):
            return False
        os.sched_setscheduler(pid, os.SCHED_OTHER, os.sched_param(0))
        return True
    except OSError:  # gone already, or not ours to change
        return False


def end(proc: subprocess.Popen, sig: int = signal.SIGTERM, grace_s: float = 10.0) -> int:
    """`sig`, then SIGKILL if the process has not exited within grace_s; its exit code."""
    if proc.poll() is None:
        try:
            proc.send_signal(sig)
        except ProcessLookupError:  # exited between the poll and the signal
            pass
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def close_pipes(proc: subprocess.Popen) -> None:
    """Close the parent's ends of the child's stdin, stdout and stderr (whichever it has)."""
    for stream in (proc.stdin, proc.stdout, proc.stderr):
        try:
            if stream:
                stream.close()
        except (BrokenPipeError, ValueError, OSError):
            pass

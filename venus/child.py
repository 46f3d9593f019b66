"""Ending a child process by its pid, as every service, launcher and test here must.

`end` sends one signal (SIGTERM unless said otherwise: SIGINT for a program that treats Ctrl-C as
its clean stop), waits `grace_s` for the process to exit, then SIGKILLs it and reaps it. It never
raises on a process that has already gone. `close_pipes` closes whatever pipes the parent held.
"""
from __future__ import annotations

import signal
import subprocess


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

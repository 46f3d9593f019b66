"""Automatic calibration's search off the frame loop: one child process, one search at a time.

    worker = SearchWorker()                       # starts the child; ready when it has imported
    if worker.idle and auto.wanted():
        worker.submit(frame, vision.pitch_for(frame), auto.generation)
    ...between frames:
    done = worker.poll()                          # None, or a Done (result or error)
    if done and done.result is not None:
        auto.apply(vision, done.result, done.generation)

A search is 0.1-0.3 s of NumPy, OpenCV and Python loops. In a thread of the service it would
hold the GIL for long stretches (frames measured at 35-50 ms p99 instead of ~2), so it runs in
a child process, `python -m services.vision.worker` (started afresh, not forked: the parent has
Zenoh's threads), at a lower priority. The frame goes to it through an unlinked file in
/dev/shm both map (a 0.1 ms copy), the job and the result over a socket pair (pickles, through multiprocessing's
Connection). The child ends when the socket closes (the service exited or died) or on `close`.
A search that raises is sent back as an error; a child that dies is started again after
`RESTART_AFTER_S`.
"""
from __future__ import annotations

import logging
import mmap
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from venus.child import ordinary

log = logging.getLogger("venus.vision")


@dataclass
class Done:
    generation: int
    result: dict | None  # AutoCalibration.search's result, or None
    error: str = ""
    seconds: float = 0.0  # the search's own time, in the child


def _serve(conn: Connection, frame_fd: int) -> None:
    """The child: search what arrives until the socket closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent ends it (Ctrl-C reaches both)
    ordinary()  # (a real-time vision's child would inherit its class)
    try:
        os.nice(5)  # the frame loop comes first where both share a core
    except OSError:
        pass
    import cv2

    from services.vision.autocal import AutoCalibration
    cv2.setNumThreads(1)
    conn.send("ready")
    while True:
        try:
            generation, shape, pitch = conn.recv()
            with mmap.mmap(frame_fd, int(np.prod(shape)), prot=mmap.PROT_READ) as mm:
                frame = np.frombuffer(mm, np.uint8).reshape(shape).copy()  # a copy of its own
        except (EOFError, OSError, ValueError):
            return
        t = time.perf_counter()
        try:
            result, error = AutoCalibration.search(frame, pitch), ""
        except Exception as exc:  # noqa: BLE001 - any failure goes back to the service, counted
            result, error = None, f"{type(exc).__name__}: {exc}"
        try:
            conn.send(Done(generation, result, error, time.perf_counter() - t))
        except (EOFError, OSError):
            return


class SearchWorker:
    RESTART_AFTER_S = 5.0  # a child that died is started again no sooner than this

    def __init__(self) -> None:
        self._proc: subprocess.Popen | None = None
        self._pending: Done | None = None
        self._retry_at = 0.0
        self.restarts = -1
        self.ready = self.busy = False
        self._start()

    def _start(self) -> None:
        mine, theirs = socket.socketpair()
        shm = Path("/dev/shm")
        self._frame_fd, path = tempfile.mkstemp(prefix="venus-autocal-", dir=shm if shm.is_dir() else None)
        os.unlink(path)  # both hold it open: it goes when they do, however they end
        root = Path(__file__).resolve().parents[2]
        self._proc = subprocess.Popen([sys.executable, "-m", "services.vision.worker", str(theirs.fileno()),
                                       str(self._frame_fd)], pass_fds=(theirs.fileno(), self._frame_fd), cwd=root,
                                      stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        theirs.close()
        self._sock = mine
        self._conn = Connection(os.dup(mine.fileno()))
        self._mm: mmap.mmap | None = None
        self._buf: np.ndarray | None = None
        self.ready = self.busy = False
        self.restarts += 1

    @property
    def idle(self) -> bool:
        """Ready for a search (the child has started and is not searching)."""
        if self._proc is None and time.monotonic() >= self._retry_at:
            self._start()
        if self._proc is not None and not self.ready:
            self._pending = self.poll() or self._pending  # a death is told by the next poll
        return self.ready and not self.busy

    def submit(self, frame: np.ndarray, pitch, generation: int) -> bool:
        if not self.idle:
            return False
        try:
            if self._buf is None or self._buf.shape != frame.shape:
                self._buf = None
                if self._mm is not None:
                    self._mm.close()
                os.ftruncate(self._frame_fd, frame.nbytes)
                self._mm = mmap.mmap(self._frame_fd, frame.nbytes)
                self._buf = np.ndarray(frame.shape, np.uint8, buffer=self._mm)
            self._buf[...] = frame  # ~0.1 ms: the frame itself does not go through the socket
            self._conn.send((generation, frame.shape, pitch))
        except (BrokenPipeError, EOFError, OSError):
            self._died()
            self._pending = Done(generation, None, "the search process died")
            return False
        self.busy = True
        return True

    def poll(self) -> Done | None:
        """A finished search, if there is one (never blocks)."""
        if self._pending is not None:
            done, self._pending = self._pending, None
            return done
        if self._proc is None:
            return None
        try:
            while self._conn.poll():
                msg = self._conn.recv()
                if msg == "ready":
                    self.ready = True
                    continue
                self.busy = False
                return msg
            alive = self._proc.poll() is None
        except (EOFError, OSError):
            alive = False
        if not alive:
            self._died()
            return Done(-1, None, "the search process died")
        return None

    def _died(self) -> None:
        log.warning("autocal search process ended (exit code %s); another in %.0f s",
                    self._proc.poll() if self._proc else None, self.RESTART_AFTER_S)
        self.close()
        self._retry_at = time.monotonic() + self.RESTART_AFTER_S

    def close(self) -> None:
        proc, self._proc = self._proc, None
        busy, self.ready, self.busy = self.busy, False, False
        if proc is None:
            return
        self._conn.close()
        self._sock.close()  # the child sees the end of its socket and returns
        self._buf = None
        if self._mm is not None:
            self._mm.close()
            self._mm = None
        os.close(self._frame_fd)
        try:
            proc.wait(0.1 if busy else 1.0)  # idle, it is gone at once; mid-search, it is ended
        except subprocess.TimeoutExpired:
            proc.terminate()  # mid-search: SIGTERM (its own pid)
            try:
                proc.wait(2.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(1.0)


if __name__ == "__main__":  # the child, started by SearchWorker with its socket's fd
    from services.vision import worker  # Done pickled as services.vision.worker.Done, not __main__'s

    worker._serve(Connection(int(sys.argv[1])), int(sys.argv[2]))

"""One job at a time on a thread of its own, the latest or none: never a queue.

    worker = LatestWorker(make_frame, "sim-camera", on_error=lambda job, exc: ...)
    worker.start()
    if not worker.offer(job):     # False: the last job is still in the making; this one is dropped
        counters.add("dropped")
    worker.stop()

What a camera, a feed or any producer of "the newest thing, when it is ready" needs: the
caller never waits (`offer` returns at once), the work runs beside it (OpenCV, Zenoh and
libjpeg let go of the GIL), and a job offered while one is in the making is refused, so a slow
job costs frames, never latency. A job that raises is handed to `on_error` (default: logged)
and the worker goes on with the next one.

The hand-off is one lock released by `offer` and acquired by the worker (no Condition: its
wait allocates a lock per call and wakes through a second one), so a job starts one thread
wake-up after it is offered.
"""
from __future__ import annotations

import logging
import threading
from typing import Callable, Generic, TypeVar

log = logging.getLogger("venus.latest")
T = TypeVar("T")
_STOP = object()


class LatestWorker(Generic[T]):
    def __init__(self, work: Callable[[T], None], name: str,
                 on_error: Callable[[T, Exception], None] | None = None) -> None:
        self.work = work
        self.on_error = on_error or (lambda job, exc: log.warning("%s: job not done: %r", name, exc))
        self.done = 0  # jobs finished (raised or not)
        self._job: object | None = None  # the job in the making (or offered and not yet taken)
        self._mutex = threading.Lock()  # guards _job between offer and the worker
        self._ready = threading.Lock()  # held while there is nothing to do: offer releases it
        self._ready.acquire()
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> "LatestWorker[T]":
        self._thread.start()
        return self

    @property
    def busy(self) -> bool:
        """A job offered and not finished yet."""
        return self._job is not None

    def offer(self, job: T) -> bool:
        """Hand `job` to the worker; False (and nothing done with it) while another is in the making."""
        with self._mutex:
            if self._job is not None:
                return False
            self._job = job
        self._ready.release()
        return True

    def stop(self, timeout_s: float = 2.0) -> None:
        """Finish the job in the making (if any, within `timeout_s`) and end the thread."""
        with self._mutex:
            pending = self._job is not None
            self._job = _STOP if not pending else self._job
            self._stopping = True
        if not pending:
            self._ready.release()
        if self._thread.is_alive():
            self._thread.join(timeout=timeout_s)

    def _run(self) -> None:
        while True:
            self._ready.acquire()
            job = self._job
            if job is _STOP:
                return
            try:
                self.work(job)
            except Exception as exc:  # noqa: BLE001 - whatever one job hit, the next is tried afresh
                self.on_error(job, exc)
            with self._mutex:
                self.done += 1
                if self._stopping:
                    return
                self._job = None

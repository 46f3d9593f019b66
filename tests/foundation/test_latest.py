"""venus.latest.LatestWorker: one job at a time on its own thread, a job offered while one is in
the making refused (never queued), a job that raises reported and the next one done."""
from __future__ import annotations

import threading

from venus.latest import LatestWorker

from tests.conftest import wait_for


def test_one_job_at_a_time_the_busy_ones_refused_and_the_next_taken_when_done():
    gate, started = threading.Event(), threading.Event()
    done: list[tuple[str, str]] = []

    def work(job: str) -> None:
        started.set()
        gate.wait(5)
        done.append((job, threading.current_thread().name))

    w = LatestWorker(work, "test-worker").start()
    try:
        assert w.offer("a")
        assert started.wait(5)
        assert w.busy
        assert not w.offer("b")  # "a" still in the making: "b" dropped, not queued
        gate.set()
        wait_for(lambda: not w.busy)
        assert done == [("a", "test-worker")]  # on the worker's own thread
        assert w.offer("c")
        wait_for(lambda: w.done == 2)
        assert [j for j, _ in done] == ["a", "c"]  # "b" never ran
    finally:
        gate.set()
        w.stop()
    assert not w.offer("d")  # stopped: nothing more is taken


def test_a_job_that_raises_is_reported_and_the_worker_goes_on():
    errors: list[tuple[int, Exception]] = []
    done: list[int] = []

    def work(job: int) -> None:
        if job == 1:
            raise ValueError("bad frame")
        done.append(job)

    w = LatestWorker(work, "test-worker", on_error=lambda job, exc: errors.append((job, exc))).start()
    try:
        assert w.offer(1)
        wait_for(lambda: w.done == 1)
        assert w.offer(2)
        wait_for(lambda: w.done == 2)
    finally:
        w.stop()
    assert [j for j, _ in errors] == [1] and isinstance(errors[0][1], ValueError)
    assert done == [2]


def test_stop_finishes_the_job_in_the_making_and_ends_the_thread():
    gate, started = threading.Event(), threading.Event()
    done: list[int] = []

    def work(job: int) -> None:
        started.set()
        gate.wait(5)
        done.append(job)

    w = LatestWorker(work, "test-worker").start()
    assert w.offer(7)
    assert started.wait(5)
    stopper = threading.Thread(target=w.stop, args=(5.0,))
    stopper.start()
    gate.set()
    stopper.join(10)
    assert done == [7] and not w._thread.is_alive()
    idle = LatestWorker(work, "test-idle").start()
    idle.stop(5.0)  # nothing in the making: ends at once
    assert not idle._thread.is_alive()

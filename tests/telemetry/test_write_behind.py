"""Jobs run behind the caller on one worker thread: in order, none lost, failures raised."""

from __future__ import annotations

import threading

import pytest

from ballbot.telemetry.write_behind import WriteBehind, WriteBehindError


def test_jobs_run_in_the_order_given_and_none_is_lost_when_the_caller_outruns_the_worker():
    done: list[int] = []
    behind = WriteBehind(depth=3)
    for k in range(2000):
        behind.submit(lambda k=k: done.append(k))
    behind.close()
    assert done == list(range(2000))


def test_close_runs_what_is_waiting_and_is_safe_twice():
    gate, done = threading.Event(), []
    behind = WriteBehind(depth=8)
    behind.submit(gate.wait)  # the worker held until the rest are queued
    for k in range(5):
        behind.submit(lambda k=k: done.append(k))
    assert done == []
    gate.set()
    behind.close()
    behind.close()
    assert done == [0, 1, 2, 3, 4]
    with pytest.raises(WriteBehindError, match="closed"):
        behind.submit(lambda: None)


def test_a_failed_job_raises_its_own_error_once_and_the_rest_are_dropped():
    done: list[int] = []
    behind = WriteBehind()

    def fail() -> None:
        raise OSError(28, "No space left on device")

    behind.submit(fail)
    behind.submit(lambda: done.append(1))
    with pytest.raises(OSError, match="No space left"):
        behind.drain()
    assert behind.failed and done == []
    with pytest.raises(WriteBehindError, match="failed earlier"):
        behind.submit(lambda: done.append(2))
    behind.close()  # raised already: not again
    assert done == []


def test_the_worker_counts_its_own_cpu_time():
    behind = WriteBehind()
    for _ in range(50):
        behind.submit(lambda: sum(i * i for i in range(20000)))
    behind.close()
    assert behind.worker_cpu_s > 0.0


def test_a_depth_below_one_is_refused():
    with pytest.raises(ValueError, match="depth"):
        WriteBehind(depth=0)

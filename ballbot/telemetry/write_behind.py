"""Work done behind the caller, in order, on a thread of its own: the recorder's encoding.

The robot's two Cortex-A9 cores run one stack loop. A recording's cost is mostly its images'
compression (``ballbot.telemetry.png``: zlib, which lets go of the GIL while it deflates), so
done on a second thread it runs on the other core and leaves the loop its own. ``WriteBehind``
runs the jobs handed to it one at a time, in the order given (a recording's messages stay in
the order the stack saw them), with at most ``depth`` waiting: a caller faster than the work
waits for room rather than losing any. A job that raises stops the work: its error is raised
to the caller, as it is, once, at the next ``submit``, ``drain`` or ``close``; the jobs after
it are dropped, and a later ``submit`` is refused (``WriteBehindError``).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable

_DONE = None  # the sentinel that ends the worker


class WriteBehindError(RuntimeError):
    """Work handed to a worker that has failed before or is closed."""


class WriteBehind:
    """A worker thread running submitted jobs in order.

    Args:
        depth: jobs that may wait (the caller blocks for room beyond that).
        name: the thread's name.

    Attributes:
        worker_cpu_s: the worker thread's CPU time, once closed.
    """

    def __init__(self, depth: int = 64, name: str = "write-behind") -> None:
        if depth < 1:
            raise ValueError(f"depth must be at least 1, got {depth}")
        self._jobs: queue.Queue[Callable[[], None] | None] = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None  # a failure not yet raised to the caller
        self._failed = False  # once a job failed, the rest are dropped
        self.worker_cpu_s = 0.0
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    @property
    def failed(self) -> bool:
        """Whether a job has failed (those after it were dropped)."""
        return self._failed

    def submit(self, job: Callable[[], None]) -> None:
        """Run ``job`` after those before it.

        Raises:
            Exception: the error of a job that failed since the last call.
            WriteBehindError: a job failed earlier, or the worker is closed.
        """
        self._raise_failure()
        if self._failed:
            raise WriteBehindError("a job behind the loop failed earlier: nothing more is done")
        if not self._thread.is_alive():
            raise WriteBehindError("the worker is closed")
        self._jobs.put(job)

    def drain(self) -> None:
        """Wait until every job submitted so far has run.

        Raises:
            Exception: the error of a job that failed since the last call.
        """
        self._jobs.join()
        self._raise_failure()

    def close(self) -> None:
        """Run what is waiting, then stop the worker; safe to call twice.

        Raises:
            Exception: the error of a job that failed since the last call.
        """
        if self._thread.is_alive():
            self._jobs.put(_DONE)
            self._thread.join()
        self._raise_failure()

    def _raise_failure(self) -> None:
        """The failed job's own error (an OSError stays one: the caller's handlers still apply)."""
        if self._error is not None:
            error, self._error = self._error, None
            error.add_note("(raised by a job run behind the loop, on its worker thread)")
            raise error

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            try:
                if job is _DONE:
                    return
                if not self._failed:
                    job()
            except BaseException as error:  # noqa: BLE001 - handed to the caller
                self._error, self._failed = error, True
            finally:
                self._jobs.task_done()
                self.worker_cpu_s = time.thread_time()

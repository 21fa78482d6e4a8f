"""Where a sweep's runs go: a pool of processes on this machine, or a Ray cluster.

Both take a job (``run_job``: spec and index in, record out) and yield records as runs finish,
in any order. A run that outlives ``timeout_s`` has its process killed and is recorded as a
``timeout``; a process that dies under a run (a segfault, the OOM killer) is recorded as a
``crash``; either way a new process takes the next run and the sweep goes on.

The local pool starts its workers with ``spawn`` (a fresh interpreter each: no GL context or
MuJoCo state is inherited through ``fork``) and keeps them for many runs, so that the imports
and each process's caches are paid once per worker, not once per run.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import multiprocessing.connection
import os
import signal
import socket
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from ballbot.cli.errors import CliError
from ballbot.cli.sweep_job import lost_record, run_job
from ballbot.scenario.sweep import SweepSpec

Job = Callable[[SweepSpec, int], dict[str, Any]]


def default_workers() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


ORPHAN_CHECK_S = 1.0  # how often a worker looks whether the sweep that started it is gone
READY = "ready"  # a worker's first message: its imports done, its runs' clocks may start
STARTUP_S = 120.0  # the longest wait for it (then its first run's clock counts its start-up)


def _worker_main(conn: Any, spec: SweepSpec, job: Job) -> None:
    """A worker's loop: an index in, a record out, until told to stop (None) or orphaned."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _exit_when_orphaned(os.getppid())
    try:
        conn.send(READY)
    except OSError:  # the sweep is gone already
        return
    while True:
        try:
            index = conn.recv()
        except (EOFError, OSError):  # the sweep is gone: nobody to run for
            return
        if index is None:
            return
        try:
            record = job(spec, index)
        except Exception:  # noqa: BLE001 - a job that raises past its own net: recorded
            record = lost_record(spec, index, "error", traceback.format_exc(), 0.0)
        try:
            conn.send(record)
        except OSError:  # the sweep is gone (killed): its record has nowhere to go
            return


def _exit_when_orphaned(parent: int) -> None:
    """End this process (mid-run too) soon after its parent dies, killed or not."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(ORPHAN_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="orphan-watch", daemon=True).start()


@dataclass(slots=True)
class _Worker:
    process: Any
    conn: Any
    index: int | None = None
    started_s: float = 0.0


class LocalPool:
    """``workers`` processes on this machine, each running one run at a time."""

    def __init__(self, workers: int, timeout_s: float, job: Job = run_job) -> None:
        self.workers, self.timeout_s, self._job = workers, timeout_s, job
        self._context = multiprocessing.get_context("spawn")

    def _start(self, spec: SweepSpec) -> _Worker:
        ours, theirs = self._context.Pipe()
        process = self._context.Process(
            target=_worker_main, args=(theirs, spec, self._job), daemon=True
        )
        process.start()
        theirs.close()
        # A run's timeout counts from its hand-over: wait out the worker's imports first (a
        # worker that dies here is found dead under its first run).
        with contextlib.suppress(EOFError, OSError):
            if ours.poll(STARTUP_S):
                ours.recv()
        return _Worker(process, ours)

    def run(self, spec: SweepSpec, indices: Sequence[int]) -> Iterator[dict[str, Any]]:
        """Run ``indices``; yield each record as its run ends."""
        pending = deque(indices)
        pool = [self._start(spec) for _ in range(min(self.workers, len(pending)))]
        try:
            while any(w.index is not None for w in pool) or pending:
                for worker in pool:
                    if worker.index is None and pending:
                        worker.index, worker.started_s = pending.popleft(), time.monotonic()
                        worker.conn.send(worker.index)
                yield from self._collect(spec, pool)
        finally:
            for worker in pool:
                _stop(worker)

    def _collect(self, spec: SweepSpec, pool: list[_Worker]) -> Iterator[dict[str, Any]]:
        """Wait for the next finished, overdue or dead worker; yield what it leaves."""
        busy = [w for w in pool if w.index is not None]
        now = time.monotonic()
        wait_s = max(0.0, min(w.started_s + self.timeout_s for w in busy) - now)
        ready = multiprocessing.connection.wait([w.conn for w in busy], timeout=min(wait_s, 1.0))
        now = time.monotonic()
        for slot, worker in enumerate(pool):
            if worker.index is None:
                continue
            elapsed = now - worker.started_s
            if worker.conn in ready:
                try:
                    record = worker.conn.recv()
                except (EOFError, OSError):
                    worker.process.join(5.0)
                    code = worker.process.exitcode
                    record = lost_record(
                        spec, worker.index, "crash", f"the worker process died ({code})", elapsed
                    )
                    pool[slot] = self._replace(spec, worker)
                else:
                    worker.index = None
                yield record
            elif elapsed > self.timeout_s:
                said = f"no result in {self.timeout_s:g} s: the worker process was killed"
                yield lost_record(spec, worker.index, "timeout", said, elapsed)
                pool[slot] = self._replace(spec, worker)

    def _replace(self, spec: SweepSpec, worker: _Worker) -> _Worker:
        _stop(worker, kill=True)
        return self._start(spec)


def _stop(worker: _Worker, *, kill: bool = False) -> None:
    """End a worker: ask it to stop if idle, kill it if busy or told to."""
    if not kill and worker.index is None and worker.process.is_alive():
        try:
            worker.conn.send(None)
        except OSError:
            kill = True
        worker.process.join(2.0)
    if worker.process.is_alive():
        worker.process.kill()
        worker.process.join()
    worker.conn.close()


def import_ray() -> Any:
    """Ray, or a CliError naming the extra that brings it."""
    try:
        import ray  # noqa: PLC0415 - an optional extra, imported only for --backend ray
    except ModuleNotFoundError:
        raise CliError("--backend ray needs Ray: pip install -e '.[scale]'") from None
    return ray


RAY_CONNECT_TIMEOUT_S = 10.0


def check_reachable(address: str, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """A CliError unless ``address`` (``HOST:PORT``, ``ray://HOST:PORT``) takes a connection.

    ``ray.init`` retries an unreachable address for minutes; this says so in seconds. ``auto``
    and ``local`` are Ray's own to find.
    """
    if address in ("auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise CliError(f"--ray-address {address}: give the head's HOST:PORT (like 10.0.0.5:6379)")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as error:
        said = error.strerror or str(error) or type(error).__name__
        raise CliError(f"cannot reach Ray at {address}: {said}") from None


class RayPool:
    """One Ray task per run, on a local Ray started here or on the cluster at ``address``.

    At most as many runs are in flight as the cluster has CPUs (or ``workers``), so that a run's
    time is measured from when it starts; an overdue task is cancelled with its worker killed.
    """

    def __init__(
        self, address: str | None, workers: int | None, timeout_s: float, job: Job = run_job
    ) -> None:
        self.address, self.workers, self.timeout_s, self._job = address, workers, timeout_s, job
        self.started_here = False

    def _connect(self, ray: Any) -> int:
        """Join or start Ray; how many runs to keep in flight."""
        options = {"include_dashboard": False, "log_to_driver": False}
        if self.address is not None:
            check_reachable(self.address)
        try:
            if self.address is None:
                ray.init(num_cpus=self.workers or default_workers(), **options)
                self.started_here = True
            else:
                ray.init(address=self.address, **options)
        except (ConnectionError, RuntimeError, ValueError) as error:
            where = self.address or "this machine"
            hint = (
                "; if the cluster authenticates, set RAY_AUTH_MODE and its token here as on "
                "its machines (docs/sweeps.md)"
                if self.address
                else ""
            )
            said = " ".join(str(error).split())
            raise CliError(f"cannot start or join Ray at {where}: {said}{hint}") from None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        return max(1, min(cpus, self.workers or cpus))

    def run(self, spec: SweepSpec, indices: Sequence[int]) -> Iterator[dict[str, Any]]:
        """Run ``indices`` as Ray tasks; yield each record as its run ends."""
        ray = import_ray()
        in_flight = self._connect(ray)
        remote = ray.remote(num_cpus=1, max_retries=0)(self._job)
        spec_ref = ray.put(spec)
        pending, running = deque(indices), {}
        try:
            while pending or running:
                while pending and len(running) < in_flight:
                    index = pending.popleft()
                    running[remote.remote(spec_ref, index)] = (index, time.monotonic())
                yield from self._collect(ray, spec, running)
        finally:
            for ref in running:
                ray.cancel(ref, force=True)
            ray.shutdown()

    def _collect(self, ray: Any, spec: SweepSpec, running: dict) -> Iterator[dict[str, Any]]:
        done, _ = ray.wait(list(running), num_returns=1, timeout=1.0)
        now = time.monotonic()
        for ref in done:
            index, started = running.pop(ref)
            try:
                yield ray.get(ref)
            except Exception as error:  # noqa: BLE001 - the worker died under the run
                said = f"the Ray task failed: {type(error).__name__}: {error}"
                yield lost_record(spec, index, "crash", said, now - started)
        for ref, (index, started) in list(running.items()):
            if now - started > self.timeout_s:
                ray.cancel(ref, force=True)
                del running[ref]
                said = f"no result in {self.timeout_s:g} s: the Ray task was cancelled"
                yield lost_record(spec, index, "timeout", said, now - started)

"""The sweep's local pool: every run recorded, whatever the run does to its process."""

from __future__ import annotations

import multiprocessing
import os
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ballbot.cli.errors import CliError
from ballbot.cli.sweep_pool import LocalPool, RayPool, _worker_main
from ballbot.scenario.sweep import draw_run, load_sweep_spec

SCENARIOS = Path(__file__).parent.parent / "scenarios"


def spec(tmp_path: Path):
    path = tmp_path / "spec.toml"
    path.write_text(
        f'base = "{SCENARIOS / "pickup_straight.toml"}"\nruns = 8\nseed = 5\n'
        '[[vary]]\nkey = "court.lighting"\nkind = "choice"\nvalues = ["midday", "sunset"]\n',
        encoding="utf-8",
    )
    return load_sweep_spec(path)


def faulty_job(spec, index):
    """Run 1 raises, run 2 hangs, run 3 kills its process; the rest pass if even."""
    if index == 1:
        raise ValueError("the run broke")
    if index == 2:
        threading.Event().wait()  # hangs until the pool kills it
    if index == 3:
        os._exit(7)
    return {"index": index, "status": "ok", "success": index % 2 == 0, "pid": os.getpid()}


def test_a_run_that_raises_hangs_or_dies_is_recorded_and_the_rest_complete(tmp_path):
    sweep = spec(tmp_path)
    start = time.monotonic()
    records = list(LocalPool(2, timeout_s=4.0, job=faulty_job).run(sweep, range(8)))
    assert time.monotonic() - start < 60.0
    by_index = {r["index"]: r for r in records}
    assert sorted(by_index) == list(range(8)) and len(records) == 8
    assert by_index[1]["status"] == "error" and "the run broke" in by_index[1]["error"]
    assert by_index[2]["status"] == "timeout" and "4 s" in by_index[2]["error"]
    assert by_index[3]["status"] == "crash" and "(7)" in by_index[3]["error"]
    for index in (1, 2, 3):  # a lost run still says which run it was
        assert by_index[index]["seed"] == draw_run(sweep, index).seed
        assert by_index[index]["success"] is False
    assert [by_index[i]["success"] for i in (0, 4, 5, 6, 7)] == [True, True, False, True, False]


def test_workers_are_kept_for_many_runs(tmp_path):
    records = list(LocalPool(2, timeout_s=30.0, job=faulty_job).run(spec(tmp_path), [0, 4, 5, 6]))
    pids = {r["pid"] for r in records}
    assert len(records) == 4 and 1 <= len(pids) <= 2


def hanging_job(spec, index):
    """Write this process's id to the pipe the spec's name says, then run until killed."""
    Path(spec.description).write_text(str(os.getpid()))
    threading.Event().wait()


def test_workers_end_when_the_sweep_is_killed_even_mid_run(tmp_path):
    sweep = spec(tmp_path)
    pid_file = tmp_path / "worker.pid"
    os.mkfifo(pid_file)  # the worker's id comes down a pipe: waited on, not polled
    reader = os.open(pid_file, os.O_RDONLY | os.O_NONBLOCK)
    script = (
        "import dataclasses, sys\n"
        "from ballbot.cli.sweep_pool import LocalPool\n"
        "from ballbot.scenario.sweep import load_sweep_spec\n"
        "from tests.test_sweep_pool import hanging_job\n"
        f"spec = dataclasses.replace(load_sweep_spec({str(sweep.source)!r}), "
        f"description={str(pid_file)!r})\n"
        "list(LocalPool(1, timeout_s=600.0, job=hanging_job).run(spec, [0]))\n"
    )
    root = Path(__file__).parent.parent
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=root, stderr=subprocess.PIPE)
    try:
        assert select.select([reader], [], [], 60.0)[0], "the worker never started its run"
        worker = int(read_all(reader))
    finally:
        os.close(reader)
    gone = os.pidfd_open(worker)  # readable once the worker has ended
    try:
        parent.kill()  # SIGKILL: no finally runs in the sweep
        parent.wait()
        assert select.select([gone], [], [], 10.0)[0], "the worker outlived its sweep"
    finally:
        os.close(gone)
    assert not running(worker)
    assert b"Traceback" not in parent.stderr.read()


def read_all(fd: int) -> str:
    """What a writer puts down the pipe ``fd`` until it closes its end."""
    chunks = []
    while chunk := os.read(fd, 64):
        chunks.append(chunk)
        select.select([fd], [], [], 10.0)
    return b"".join(chunks).decode()


def running(pid: int) -> bool:
    """Whether ``pid`` is alive (not gone, not a zombie left for a parent that is gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def test_a_worker_whose_sweep_is_gone_ends_quietly():
    ours, theirs = multiprocessing.Pipe()
    ours.close()
    _worker_main(theirs, None, faulty_job)  # EOF: returns, no EOFError


class UnreachableRay:
    """Ray's init would retry an unreachable head for minutes: it must not be called."""

    def init(self, **options):
        raise AssertionError("ray.init called for an address nothing listens on")


def test_an_unreachable_ray_address_is_refused_in_seconds():
    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    start = time.monotonic()
    for address in (f"127.0.0.1:{port}", "nosuchhost.invalid:6379", "nosuchhost"):
        with pytest.raises(CliError, match="Ray at|HOST:PORT"):
            RayPool(address, 1, 10.0)._connect(UnreachableRay())
    assert time.monotonic() - start < 30.0

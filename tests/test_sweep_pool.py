"""The sweep's local pool: every run recorded, whatever the run does to its process."""

from __future__ import annotations

import os
import time
from pathlib import Path

from ballbot.cli.sweep_pool import LocalPool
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
        time.sleep(600.0)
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

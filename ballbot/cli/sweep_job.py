"""One run of a sweep, in whatever process runs it: draw it, run it in the twin, record it.

The record is what ``results.jsonl`` holds, one per run (docs/sweeps.md): ``index``, ``seed``,
``values``, ``redraws``, ``status`` (``ok``, ``error``, ``timeout``, ``crash``), ``success``,
``report`` (the run's full report, as ``ballbot sim run`` writes it), ``error`` (a traceback)
and ``wall_s``. A run that raises is recorded, never raised: the sweep goes on.
"""

from __future__ import annotations

import time
import traceback
from typing import Any

from ballbot.scenario.sweep import SweepSpec, Undrawable, draw_run

MAX_PROBLEMS = 10  # the redraws' reasons kept in a record (the count is always whole)


def run_job(spec: SweepSpec, index: int) -> dict[str, Any]:
    """Run ``index`` of ``spec`` in this process; its record."""
    from ballbot.cli.compose import make_driver  # noqa: PLC0415 - the twin's side of the CLI
    from ballbot.cli.sim import import_sim  # noqa: PLC0415

    start = time.perf_counter()
    record: dict[str, Any] = {"index": index, "seed": None, "values": {}, "redraws": 0}
    try:
        try:
            run = draw_run(spec, index)
        except Undrawable as error:  # an error record, with every refused draw counted
            record.update(redraws=len(error.problems), redraw_problems=_kept(error.problems))
            raise
        record.update(
            seed=run.seed,
            values=run.values,
            redraws=run.redraws,
            redraw_problems=_kept(run.problems),
        )
        runner = import_sim()
        scenario = runner.prepare_scenario(run.scenario, seed=None, hal=None, link_corruption=None)
        result = runner.run_scenario(scenario, make_driver, hal=scenario.link.hal)
        report = result.report()
        record.update(status="ok", success=bool(report["success"]), report=report, error=None)
    except Exception:  # noqa: BLE001 - one run's failure is recorded and the sweep goes on
        record.update(status="error", success=False, report=None, error=traceback.format_exc())
    record["wall_s"] = round(time.perf_counter() - start, 3)
    return record


def _kept(problems: tuple[str, ...]) -> list[str]:
    """The reasons a record keeps: the first MAX_PROBLEMS."""
    return list(problems[:MAX_PROBLEMS])


def lost_record(
    spec: SweepSpec, index: int, status: str, error: str, wall_s: float
) -> dict[str, Any]:
    """The record of a run whose process was killed (``timeout``) or died (``crash``).

    Its seed and values are drawn again here: a run is a pure function of the spec and index.
    """
    record: dict[str, Any] = {"index": index, "seed": None, "values": {}, "redraws": 0}
    try:
        run = draw_run(spec, index)
        record.update(
            seed=run.seed,
            values=run.values,
            redraws=run.redraws,
            redraw_problems=_kept(run.problems),
        )
    except Exception:  # noqa: BLE001 - the record is kept whatever the draw does
        error += "\n" + traceback.format_exc()
    record.update(status=status, success=False, report=None, error=error, wall_s=round(wall_s, 3))
    return record

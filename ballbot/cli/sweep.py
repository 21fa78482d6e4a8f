"""``ballbot sim sweep | materialize``: randomized scenario sweeps, and one run written out.

A sweep draws its runs from a spec (``ballbot.scenario.sweep``), runs them on a local process
pool or a Ray cluster (``sweep_pool``), appends each run's record to ``results.jsonl`` as it
ends and writes ``summary.json`` and ``summary.png`` (``sweep_results``, ``sweep_plot``). The
failing runs' scenarios are written to ``failures/`` so that each can be run alone.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

from ballbot.cli.args import bounded, whole
from ballbot.cli.errors import EXIT_FAILED, EXIT_OK, CliError
from ballbot.cli.output import check_folder, check_outputs, write_text
from ballbot.cli.sweep_pool import (
    LocalPool,
    RayPool,
    check_reachable,
    default_workers,
    import_ray,
)
from ballbot.cli.sweep_results import FAILURES, ResultsFile, summarize, write_summary
from ballbot.config import ConfigError
from ballbot.scenario.sweep import MAX_RUNS, SweepSpec, draw_run, load_sweep_spec, scenario_toml

DEFAULT_TIMEOUT_FLOOR_S = 120.0  # --timeout-s default: this plus 10 s of wall per sim second


def load_spec(path: str, runs: int | None = None) -> SweepSpec:
    """A sweep spec, or a CliError naming the file and the key."""
    try:
        spec = load_sweep_spec(path)
    except ConfigError as error:
        raise CliError(str(error)) from None
    return spec if runs is None else spec.with_runs(runs)


class SweepProgress:
    """One line per finished run (rewritten in place on a terminal): done, pass rate, time left.

    The counts include the runs a resumed sweep had already done (``earlier``); the time left
    is estimated from this session's runs.
    """

    def __init__(
        self, total: int, earlier: list[dict[str, Any]], stream: TextIO = sys.stderr
    ) -> None:
        self.total, self._stream = total, stream
        self._tty = hasattr(stream, "isatty") and stream.isatty()
        self._start = time.monotonic()
        self.now = 0  # runs done in this session
        self.done = len(earlier)
        self.passed = sum(bool(r.get("success")) for r in earlier)
        self.lost = sum(r["status"] != "ok" for r in earlier)

    def __call__(self, record: dict[str, Any]) -> None:
        """Count one finished run and show the line."""
        self.now += 1
        self.done += 1
        self.passed += bool(record.get("success"))
        self.lost += record["status"] != "ok"
        left_s = (time.monotonic() - self._start) / self.now * (self.total - self.done)
        rate = f"{100.0 * self.passed / self.done:5.1f}%"
        lost = f"   {self.lost} errors, timeouts or crashes" if self.lost else ""
        line = (
            f"  runs {self.done:>{len(str(self.total))}} / {self.total}   pass {rate} "
            f"({self.passed} of {self.done}){lost}   {_duration(left_s)} left"
        )
        self._stream.write(("\r" + line) if self._tty else (line + "\n"))
        self._stream.flush()

    def close(self) -> None:
        """End the line in place, if one was shown."""
        if self._tty and self.now:
            self._stream.write("\n")


def _duration(seconds: float) -> str:
    minutes, secs = divmod(int(round(seconds)), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min" if hours else f"{minutes} min {secs:02d} s"


def _pool(args: argparse.Namespace, timeout_s: float) -> LocalPool | RayPool:
    if args.backend == "ray":
        import_ray()  # missing or unreachable: said now, before the folder is claimed
        if args.ray_address:
            check_reachable(args.ray_address)
        return RayPool(args.ray_address, args.workers, timeout_s)
    if args.ray_address:
        raise CliError("--ray-address is for --backend ray")
    return LocalPool(args.workers or default_workers(), timeout_s)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a sweep's missing runs, append their records, write the summary."""
    spec = load_spec(args.spec, args.runs)
    out = Path(args.out)
    check_folder(out)
    timeout_s = args.timeout_s or DEFAULT_TIMEOUT_FLOOR_S + 10.0 * _longest_s(spec)
    pool = _pool(args, timeout_s)  # bad options refused before the folder is claimed
    results = ResultsFile(out, spec, resume=args.resume)
    if results.dropped_lines or results.repeated_lines:
        print(
            f"{results.path}: dropped {results.dropped_lines} broken and "
            f"{results.repeated_lines} repeated lines (the runs of broken ones are done again)",
            file=sys.stderr,
        )
    todo = [i for i in range(spec.runs) if i not in results.records]
    print(
        f"sweep {spec.name}: {spec.runs} runs, {len(todo)} to do, {args.backend} backend, "
        f"timeout {timeout_s:g} s a run",
        file=sys.stderr,
    )
    earlier = [results.records[i] for i in range(spec.runs) if i in results.records]
    progress = SweepProgress(spec.runs, earlier)
    try:
        with _terminate_as_interrupt():  # a batch queue's kill: as Ctrl-C, workers stopped too
            for record in pool.run(spec, todo):
                results.append(record)
                progress(record)
    except KeyboardInterrupt:
        progress.close()
        print(
            f"{len(results.records)} of {spec.runs} runs are kept in {results.path}: "
            f"add --resume to finish",
            file=sys.stderr,
        )
        raise
    progress.close()
    records = [results.records[i] for i in range(spec.runs) if i in results.records]
    failures = write_failures(spec, out, records)
    summary = summarize(spec, records, failures)
    print(f"summary   {write_summary(out, summary)}")
    png = write_plot(out, spec, records)
    if png is not None:
        print(f"plot      {png}")
    low, high = summary["pass_rate_ci95"]
    print(
        f"passed    {summary['passed']} of {summary['done']} "
        f"({100.0 * (summary['pass_rate'] or 0.0):.1f}%, 95% interval "
        f"{100.0 * low:.1f}-{100.0 * high:.1f}%)"
    )
    for failure in summary["failures"][:10]:
        print(f"  run {failure['index']}: {failure['why']}\n    {failure['reproduce']}")
    return EXIT_OK if summary["failed"] == 0 else EXIT_FAILED


def _interrupted(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt meanwhile (in the main thread; elsewhere, nothing)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _longest_s(spec: SweepSpec) -> float:
    """The longest sim time a run may have: the base's, run 0's, or the most a draw can give."""
    longest = max(float(spec.base.get("duration_s", 0.0)), draw_run(spec, 0).scenario.duration_s)
    for vary in spec.vary:
        if "duration_s" not in vary.keys:
            continue
        if vary.kind in ("uniform", "integer"):
            longest = max(longest, vary.high)
        elif vary.kind == "choice":
            numbers = [v for v in vary.values if isinstance(v, int | float)]
            longest = max([longest, *numbers])
    return longest


def write_failures(spec: SweepSpec, out: Path, records: list[dict[str, Any]]) -> dict[int, Path]:
    """Each failed run's scenario in ``out/failures/``; the file of each, by index."""
    files = {}
    for record in records:
        if record.get("success"):
            continue
        index = record["index"]
        path = out / FAILURES / f"run_{index:05d}.toml"
        try:
            text = scenario_toml(spec, draw_run(spec, index))
        except ConfigError:  # undrawable: the record says why, and there is no file to run
            continue
        write_text(path, text)
        files[index] = path
    return files


def write_plot(out: Path, spec: SweepSpec, records: list[dict[str, Any]]) -> Path | None:
    """``summary.png``, or None (said on stderr) without matplotlib (the viz extra)."""
    try:
        from ballbot.cli.sweep_plot import plot_summary  # noqa: PLC0415 - needs matplotlib
    except ModuleNotFoundError as error:
        print(f"summary.png not drawn: {error.name} is missing (pip install -e '.[viz]')")
        return None
    path = out / "summary.png"
    plot_summary(path, spec, records)
    return path


def cmd_materialize(args: argparse.Namespace) -> int:
    """Write run ``--index`` of a sweep as a plain scenario file."""
    spec = load_spec(args.spec)
    out = Path(args.out)
    check_outputs([Path(args.spec), Path(spec.base_source)], [out])
    try:
        run = draw_run(spec, args.index)
    except ConfigError as error:
        raise CliError(str(error)) from None
    write_text(out, scenario_toml(spec, run))
    drawn = ", ".join(f"{k} = {v}" for k, v in run.values.items())
    print(f"{out}  (run {args.index}, seed {run.seed}, {run.redraws} redraws: {drawn})")
    return EXIT_OK


def add_commands(sim: Any) -> None:
    """``sweep`` and ``materialize`` on the ``ballbot sim`` subparsers."""
    sweep = sim.add_parser("sweep", help="run a randomized sweep of a scenario")
    sweep.add_argument("spec", help="sweep spec (TOML; see docs/sweeps.md)")
    sweep.add_argument("--out", required=True, help="folder for results.jsonl and the summary")
    sweep.add_argument("--runs", type=whole(1, MAX_RUNS), help="override the spec's runs")
    sweep.add_argument("--workers", type=whole(1, 4096), help="processes (default: cores)")
    sweep.add_argument("--backend", choices=("local", "ray"), default="local")
    sweep.add_argument("--ray-address", metavar="ADDR", help="join this Ray cluster (host:port)")
    sweep.add_argument(
        "--timeout-s",
        type=bounded(0.1, 86400.0),
        metavar="T",
        help="kill a run after T wall seconds (default: 120 + 10 per sim second)",
    )
    sweep.add_argument("--resume", action="store_true", help="run only what --out lacks")
    sweep.set_defaults(func=cmd_sweep)

    materialize = sim.add_parser("materialize", help="write one run of a sweep as a scenario")
    materialize.add_argument("spec", help="sweep spec (TOML)")
    materialize.add_argument("--index", required=True, type=whole(0, MAX_RUNS - 1))
    materialize.add_argument("--out", required=True, help="scenario file to write")
    materialize.set_defaults(func=cmd_materialize)

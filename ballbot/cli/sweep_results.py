"""A sweep's folder: the results that survive an interruption, and the summary made from them.

``results.jsonl`` gets one JSON line per run, appended and flushed to disk as the run ends, so
that a sweep killed midway keeps every run it finished; ``sweep.json`` says which spec the
folder is for, so that ``--resume`` never mixes two sweeps. A last line cut short by the kill
is dropped on resume (and counted), and that run is done again.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from ballbot.cli.errors import CliError
from ballbot.cli.output import atomic_path, write_json
from ballbot.scenario.sweep import SweepSpec

RESULTS, MANIFEST, SUMMARY, FAILURES = "results.jsonl", "sweep.json", "summary.json", "failures"
Z_95 = 1.959963984540054  # the standard normal's 97.5th percentile
_KEY_IN_PROBLEM = re.compile(r"key '([^']+)'")
STATUSES = ("ok", "error", "timeout", "crash")


def fingerprint(spec: SweepSpec) -> str:
    """What makes run *i* what it is (everything but the run count), as a SHA-256."""
    what = {
        "name": spec.name,
        "base": spec.base,
        "seed": spec.seed,
        "max_redraws": spec.max_redraws,
        "vary": [repr(v) for v in spec.vary],
    }
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()


class ResultsFile:
    """``results.jsonl`` in a sweep's folder: what is done, and appending what gets done."""

    def __init__(self, out: Path, spec: SweepSpec, *, resume: bool) -> None:
        self.path = out / RESULTS
        self.dropped_lines = 0  # broken lines: cut short, not a record, or a record of nothing
        self.repeated_lines = 0  # records of a run already recorded above them
        self.records: dict[int, dict[str, Any]] = {}
        manifest = out / MANIFEST
        ours = {"spec": spec.source, "fingerprint": fingerprint(spec)}
        if self._holds_runs():
            if not resume:
                raise CliError(
                    f"{out} already holds a sweep: add --resume to finish it, or give another --out"
                )
            self._check_manifest(manifest, ours)
            self._read()
        write_json(manifest, ours)

    def _holds_runs(self) -> bool:
        """Whether the folder has records of a sweep (a sweep.json alone is a start, no more)."""
        try:
            return self.path.stat().st_size > 0
        except FileNotFoundError:
            return False
        except OSError as error:
            raise CliError(f"cannot read {self.path}: {error.strerror or error}") from None

    def _check_manifest(self, manifest: Path, ours: dict[str, str]) -> None:
        if not manifest.exists():
            raise CliError(
                f"{manifest.parent} has results but no {MANIFEST}: which spec made them cannot be "
                "told; give another --out"
            )
        try:
            theirs = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise CliError(f"{manifest}: cannot read the sweep's manifest: {error}") from None
        if not isinstance(theirs, dict) or theirs.get("fingerprint") != ours["fingerprint"]:
            said = theirs.get("spec") if isinstance(theirs, dict) else None
            raise CliError(
                f"{manifest.parent} holds a sweep of another spec ({said}), or of this one "
                "before it changed: give another --out"
            )

    def _read(self) -> None:
        """Keep every whole record; rewrite the file without the broken lines, if any."""
        if not self.path.exists():
            return
        lines = self.path.read_text(encoding="utf-8", errors="replace").splitlines()
        kept = []
        for line in lines:
            try:
                record = json.loads(line)
            except ValueError:
                record = None
            if not is_record(record):
                self.dropped_lines += 1
            elif record["index"] in self.records:
                self.repeated_lines += 1
            else:
                self.records[record["index"]] = record
                kept.append(line)
        if len(kept) != len(lines):
            with atomic_path(self.path) as partial:
                partial.write_text("".join(f"{line}\n" for line in kept), encoding="utf-8")

    def append(self, record: dict[str, Any]) -> None:
        """Add one run's record, on disk before this returns."""
        line = json.dumps(record, separators=(",", ":"), allow_nan=False)
        try:
            with self.path.open("a", encoding="utf-8") as file:
                file.write(line + "\n")
                file.flush()
                os.fsync(file.fileno())
        except OSError as error:
            raise CliError(f"cannot write {self.path}: {error.strerror or error}") from None
        self.records[int(record["index"])] = record


def is_record(record: Any) -> bool:
    """Whether ``record`` is a whole run record: what the summary reads, with its types."""
    if not isinstance(record, dict):
        return False
    index, wall_s = record.get("index"), record.get("wall_s")
    return (
        isinstance(index, int)
        and not isinstance(index, bool)
        and index >= 0
        and record.get("status") in STATUSES
        and isinstance(record.get("success"), bool)
        and isinstance(wall_s, int | float)
        and not isinstance(wall_s, bool)
        and isinstance(record.get("values", {}), dict)
        and isinstance(record.get("redraws", 0), int)
        and isinstance(record.get("redraw_problems", []), list)
        and isinstance(record.get("report") or {}, dict)
    )


def wilson_interval(passed: int, total: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a pass rate (95% by default); (0, 1) with no runs."""
    if total == 0:
        return 0.0, 1.0
    p = passed / total
    centre = p + z * z / (2 * total)
    spread = z * math.sqrt(p * (1.0 - p) / total + z * z / (4 * total * total))
    scale = 1.0 + z * z / total
    return max(0.0, (centre - spread) / scale), min(1.0, (centre + spread) / scale)


def metric_stats(records: list[dict[str, Any]]) -> dict[str, dict[str, float | int]]:
    """Each metric's median, p10 and p90 over the runs that ran (finite values only)."""
    values: dict[str, list[float]] = {}
    for record in records:
        for name, value in ((record.get("report") or {}).get("metrics") or {}).items():
            if isinstance(value, int | float) and math.isfinite(value):
                values.setdefault(name, []).append(float(value))
    stats = {}
    for name, seen in sorted(values.items()):
        p10, median, p90 = np.percentile(seen, [10.0, 50.0, 90.0])
        stats[name] = {
            "median": round(float(median), 6),
            "p10": round(float(p10), 6),
            "p90": round(float(p90), 6),
            "runs": len(seen),
        }
    return stats


def failure_entry(
    spec: SweepSpec, record: dict[str, Any], scenario_file: Path | None
) -> dict[str, Any]:
    """A failed run for people: why, what was drawn, and the command that runs it alone.

    A run that could not be drawn has no scenario file; its command is the ``materialize`` that
    says why.
    """
    report = record.get("report") or {}
    if record["status"] == "ok":
        failed = [c["name"] for c in report.get("criteria", []) if not c["passed"]]
        why = report.get("failure") or "failed: " + "; ".join(failed)
    else:
        lines = (record.get("error") or "").strip().splitlines()
        why = f"{record['status']}: {lines[-1] if lines else 'no message'}"
    seed = record.get("seed")
    if scenario_file is None:
        index = record["index"]
        command = (
            f"ballbot sim materialize {spec.source} --index {index} --out run_{index:05d}.toml"
        )
    else:
        command = f"ballbot sim run {scenario_file}" + (
            f" --seed {seed}" if seed is not None else ""
        )
    return {
        "index": record["index"],
        "seed": seed,
        "status": record["status"],
        "why": why,
        "values": record.get("values", {}),
        "scenario": None if scenario_file is None else str(scenario_file),
        "reproduce": command,
    }


def summarize(
    spec: SweepSpec, records: list[dict[str, Any]], failure_files: dict[int, Path]
) -> dict[str, Any]:
    """``summary.json``: the pass rate and its interval, metrics, redraws and failures."""
    records = sorted(records, key=lambda r: r["index"])
    passed = sum(1 for r in records if r.get("success"))
    lost = Counter(r["status"] for r in records if r["status"] != "ok")
    low, high = wilson_interval(passed, len(records))
    redraws = Counter()
    for record in records:
        for problem in record.get("redraw_problems", []):
            found = _KEY_IN_PROBLEM.search(problem)
            redraws[found.group(1) if found else "other"] += 1
    return {
        "spec": spec.source,
        "base": spec.base_source,
        "seed": spec.seed,
        "runs": spec.runs,
        "done": len(records),
        "passed": passed,
        "failed": len(records) - passed,
        "errors": dict(sorted(lost.items())),
        "pass_rate": round(passed / len(records), 6) if records else None,
        "pass_rate_ci95": [round(low, 6), round(high, 6)],
        "metrics": metric_stats([r for r in records if r["status"] == "ok"]),
        "redraws": {
            "total": sum(r.get("redraws", 0) for r in records),
            "runs_redrawn": sum(1 for r in records if r.get("redraws", 0)),
            "by_key": dict(redraws.most_common()),
        },
        "wall_s_per_run_median": (
            round(float(np.median([r["wall_s"] for r in records])), 3) if records else None
        ),
        "failures": [
            failure_entry(spec, r, failure_files.get(r["index"]))
            for r in records
            if not r.get("success")
        ],
    }


def write_summary(out: Path, summary: dict[str, Any]) -> Path:
    """Write ``summary.json`` whole; its path."""
    path = out / SUMMARY
    write_json(path, summary)
    return path

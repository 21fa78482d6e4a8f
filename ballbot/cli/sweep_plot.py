"""``summary.png`` of a sweep: each metric's distribution, and pass/fail by each drawn value.

One panel per metric (a histogram, passing runs and failing runs stacked), then one per varied
entry: places on the court as dots over the court's lines (a pose's heading as a tick), numbers
as stacked histograms, choices and keep/drop as the pass rate of each option.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no global figure state, no display

import ballbot.transcendental as tm
from ballbot.scenario import placement
from ballbot.scenario.sweep import SweepSpec, Vary

PASS, FAIL = "#2a9d55", "#d1495b"
MAX_METRIC_PANELS = 9


def plot_summary(path: Path, spec: SweepSpec, records: list[dict[str, Any]]) -> None:
    """Draw the summary figure of ``records`` to ``path`` (PNG)."""
    varied = [v for v in spec.vary if not _constant(v)]
    metrics = sorted({n for r in records for n in ((r.get("report") or {}).get("metrics") or {})})[
        :MAX_METRIC_PANELS
    ]
    panels = len(metrics) + len(varied)
    cols = min(3, max(1, panels))
    rows = max(1, math.ceil(panels / cols))
    figure = Figure(figsize=(5.0 * cols, 3.6 * rows))
    axes = figure.subplots(rows, cols, squeeze=False)
    flat = list(axes.flat)
    passed = np.array([bool(r.get("success")) for r in records])
    for ax, name in zip(flat, metrics, strict=False):
        values = [((r.get("report") or {}).get("metrics") or {}).get(name) for r in records]
        _histogram(ax, values, passed, name)
    for ax, vary in zip(flat[len(metrics) :], varied, strict=False):
        values = [r.get("values", {}).get(vary.name) for r in records]
        if vary.kind in ("point", "pose"):
            _court_scatter(ax, values, passed, vary.name)
        elif vary.kind in ("choice", "keep"):
            _rates(ax, values, passed, vary.name)
        else:
            _histogram(ax, values, passed, vary.name)
    for ax in flat[panels:]:
        ax.axis("off")
    done = len(records)
    figure.suptitle(
        f"{spec.name}: {int(passed.sum())} of {done} runs passed "
        f"({100.0 * passed.mean() if done else 0.0:.1f}%)"
    )
    figure.tight_layout()
    figure.savefig(path, dpi=80)


def _constant(vary: Vary) -> bool:
    """An entry that sets its key alike in every run: no panel (a choice of one, keep at 0 or 1)."""
    return (vary.kind == "choice" and len(vary.values) == 1) or (
        vary.kind == "keep" and vary.p in (0.0, 1.0)
    )


def _numeric(values: list[Any], passed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    keep = [
        i
        for i, v in enumerate(values)
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
    ]
    return np.array([float(values[i]) for i in keep]), passed[keep]


def _histogram(ax: Any, values: list[Any], passed: np.ndarray, name: str) -> None:
    numbers, ok = _numeric(values, passed)
    ax.set_title(name, fontsize=9)
    if numbers.size == 0:
        ax.text(0.5, 0.5, "no values", ha="center", va="center", transform=ax.transAxes)
        return
    bins = np.histogram_bin_edges(numbers, bins=min(20, max(5, numbers.size // 4)))
    ax.hist([numbers[ok], numbers[~ok]], bins=bins, stacked=True, color=[PASS, FAIL])
    ax.legend(["pass", "fail"], fontsize=7)


def _rates(ax: Any, values: list[Any], passed: np.ndarray, name: str) -> None:
    labels = sorted({repr(v) for v in values})
    said = [repr(v) for v in values]
    rates = [np.mean([p for s, p in zip(said, passed, strict=True) if s == lab]) for lab in labels]
    counts = [said.count(lab) for lab in labels]
    ax.bar(range(len(labels)), rates, color=PASS)
    ticks = [f"{label}\n({n})" for label, n in zip(labels, counts, strict=True)]
    ax.set_xticks(range(len(labels)), ticks, fontsize=7)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("pass rate")
    ax.set_title(name, fontsize=9)


def _court_scatter(ax: Any, values: list[Any], passed: np.ndarray, name: str) -> None:
    for line in placement.COURT.lines:
        corners = line.corners_m()
        ax.fill(corners[:, 0], corners[:, 1], color="0.6", linewidth=0)
    post = placement.COURT.post_y_m
    ax.plot([0.0, 0.0], [-post, post], color="0.2", linewidth=1.5)
    places = [(v, p) for v, p in zip(values, passed, strict=True) if isinstance(v, list)]
    width = len(places[0][0]) if places else 2
    for ok, colour in ((True, PASS), (False, FAIL)):
        xy = np.array([v for v, p in places if p == ok], dtype=float).reshape(-1, width)
        if xy.size == 0:
            continue
        ax.scatter(xy[:, 0], xy[:, 1], s=10, color=colour, label="pass" if ok else "fail")
        if xy.shape[1] == 3:  # a pose: its heading as a short tick
            heading = np.radians(xy[:, 2])
            u, v = tm.cos(heading), tm.sin(heading)
            ax.quiver(xy[:, 0], xy[:, 1], u, v, color=colour, scale=40.0, width=0.003)
    ax.set_aspect("equal")
    ax.set_title(name, fontsize=9)
    ax.legend(fontsize=7, loc="upper right")

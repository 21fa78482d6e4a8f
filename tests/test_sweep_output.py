"""What a sweep tells people: the pass rate's interval, the metrics' spread, the progress line."""

from __future__ import annotations

import io

import pytest

from ballbot.cli.sweep import SweepProgress
from ballbot.cli.sweep_results import metric_stats, wilson_interval


@pytest.mark.parametrize(
    ("passed", "total", "low", "high"),
    [  # Wilson score intervals at 95% (z = 1.96), as tabulated by Newcombe (1998)
        (0, 10, 0.0, 0.2775),
        (5, 10, 0.2366, 0.7634),
        (10, 10, 0.7225, 1.0),
        (81, 263, 0.2553, 0.3662),
    ],
)
def test_the_wilson_interval_matches_the_tables(passed, total, low, high):
    assert wilson_interval(passed, total) == pytest.approx((low, high), abs=1e-4)


def test_no_runs_say_nothing_of_the_rate():
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_metric_spread_skips_missing_and_infinite_values():
    records = [{"report": {"metrics": {"e": float(v), "n": None}}} for v in range(1, 11)]
    records.append({"report": {"metrics": {"e": float("inf")}}})
    records.append({"report": None})
    stats = metric_stats(records)
    assert stats["e"] == {"median": 5.5, "p10": 1.9, "p90": 9.1, "runs": 10}
    assert "n" not in stats


def test_the_progress_line_counts_the_runs_a_resumed_sweep_had_done():
    stream = io.StringIO()
    earlier = [{"status": "ok", "success": True}, {"status": "timeout", "success": False}]
    progress = SweepProgress(5, earlier, stream)
    progress({"status": "ok", "success": True})
    line = stream.getvalue().strip()
    assert "runs 3 / 5" in line and "(2 of 3)" in line and "66.7%" in line
    assert "1 errors, timeouts or crashes" in line and "left" in line

"""The ball boy over randomized matches: how many dead balls it delivers, how fast, how safely.

    python benchmarks/ball_boy.py --json out/bench/ball_boy.json [--quick] [--out DIR]
                                  [--runs N] [--workers N] [--resume]

Runs the sweep ``scenarios/sweeps/ball_boy.toml`` (200 matches; 20 with ``--quick``) with the
local pool (``ballbot sim sweep``: results in ``--out``, ``--resume`` to finish an interrupted
one) and sums its records:

- ``retrieval_rate``: dead balls delivered over dead balls (target >= 0.95);
- ``median_retrieval_time_s``: the median over matches of each match's mean time from dead to
  delivered (target <= 30; a match's per-ball times are not in its report, its mean and max
  are), and ``max_retrieval_time_s``, the largest of any ball;
- ``incursions_during_play``, ``player_contacts``, ``collisions``: summed (targets 0);
- ``repark_error_m``: the median over matches of the final pose's distance from the parking
  spot (target <= 0.15), and ``repark_heading_error_deg`` likewise;
- ``pickup_success_rate``: balls taken into the pickup over the pickups tried (each approach
  into a ball; the paper's 96% to beat: target >= 0.99);
- ``gave_up_rate``: balls given up on over dead balls; ``passed``: matches that met every
  criterion of the base scenario.

Matches whose run failed (a crash, a timeout) count as what they are in ``lost``, not as zeros.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
from pathlib import Path

from report import print_table, write_json

from ballbot.cli import main as ballbot_main

ROOT = Path(__file__).parent.parent
SPEC = ROOT / "scenarios" / "sweeps" / "ball_boy.toml"
TARGETS = {
    "retrieval_rate": (">=", 0.95),
    "median_retrieval_time_s": ("<=", 30.0),
    "incursions_during_play": ("<=", 0),
    "player_contacts": ("<=", 0),
    "collisions": ("<=", 0),
    "repark_error_m": ("<=", 0.15),
    "pickup_success_rate": (">=", 0.99),
}


def _values(metrics: list[dict], key: str) -> list[float]:
    return [m[key] for m in metrics if m.get(key) is not None and math.isfinite(m[key])]


def summarize(records: list[dict]) -> dict:
    """The benchmark's keys from the sweep's records (see the module docstring)."""
    ran = [r for r in records if r.get("report") is not None]
    metrics = [r["report"]["metrics"] for r in ran]
    dead = sum(_values(metrics, "dead_balls"))
    retrieved = sum(_values(metrics, "balls_retrieved"))
    tried = sum(_values(metrics, "pickup_attempts"))
    taken = sum(_values(metrics, "balls_picked_up"))
    means = _values(metrics, "retrieval_time_mean_s")
    maxes = _values(metrics, "retrieval_time_max_s")
    reparks = _values(metrics, "repark_error_m")
    headings = _values(metrics, "repark_heading_error_deg")
    return {
        "matches": len(records),
        "ran": len(ran),
        "lost": len(records) - len(ran),
        "passed": sum(bool(r.get("success")) for r in ran),
        "dead_balls": int(dead),
        "balls_retrieved": int(retrieved),
        "retrieval_rate": retrieved / dead if dead else math.nan,
        "median_retrieval_time_s": statistics.median(means) if means else math.nan,
        "max_retrieval_time_s": max(maxes) if maxes else math.nan,
        "incursions_during_play": int(sum(_values(metrics, "incursions_during_play"))),
        "player_contacts": int(sum(_values(metrics, "player_contacts"))),
        "collisions": int(sum(_values(metrics, "collisions"))),
        "repark_error_m": statistics.median(reparks) if reparks else math.nan,
        "repark_heading_error_deg": statistics.median(headings) if headings else math.nan,
        "pickup_attempts": int(tried),
        "balls_picked_up": int(taken),
        "pickup_success_rate": min(1.0, taken / tried) if tried else math.nan,
        "gave_up_rate": sum(_values(metrics, "gave_up")) / dead if dead else math.nan,
        "failed_matches": [r["index"] for r in ran if not r.get("success")],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--quick", action="store_true", help="20 matches, not 200")
    parser.add_argument("--runs", type=int, default=None, help="this many matches instead")
    parser.add_argument(
        "--workers", type=int, default=None, help="processes (default: the sweep's, the cores)"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "out" / "bench" / "ball_boy_sweep",
        help="the sweep's folder (default: out/bench/ball_boy_sweep)",
    )
    parser.add_argument("--resume", action="store_true", help="run only what --out lacks")
    args = parser.parse_args(argv)
    if args.runs is not None and args.runs < 1:
        parser.error(f"--runs must be at least 1, got {args.runs}")
    runs = args.runs if args.runs is not None else (20 if args.quick else 200)
    sweep = ["sim", "sweep", str(SPEC), "--out", str(args.out), "--runs", str(runs)]
    sweep += [] if args.workers is None else ["--workers", str(args.workers)]
    sweep += ["--resume"] if args.resume else []
    status = ballbot_main(sweep)
    if status == 2:
        return 2  # a bad spec or out folder: the sweep said why
    lines = (args.out / "results.jsonl").read_text(encoding="utf-8").splitlines()
    records = [json.loads(line) for line in lines if line.strip()]
    records = sorted((r for r in records if r["index"] < runs), key=lambda r: r["index"])
    results = summarize(records)
    results.update(
        spec=str(SPEC.relative_to(ROOT)),
        workers=args.workers or len(os.sched_getaffinity(0)),
        machine={"cpus": os.cpu_count(), "python": sys.version.split()[0]},
    )
    print_table(results, TARGETS)
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What a sweep's backends cost: the same short runs serially, on the local pool and on Ray.

    python benchmarks/sweep.py --json out/bench/sweep.json [--runs 40] [--workers 2]

The workload is ``--runs`` randomized straight pickups (scenarios/pickup_straight.toml, 6 s of
sim each, both cameras rendering at 15 Hz: about a second of wall each), the start and lighting
drawn per run. They run four ways in this process, each timed from the call to the last record,
so that each backend's start (spawning workers, starting Ray) is included:

- ``serial_s``: ``run_job`` called in a loop in this process (imports and caches already warm);
- ``local_s``: ``LocalPool`` with ``--workers`` processes (spawned for the call);
- ``local_1_worker_s``: ``LocalPool`` with one worker (its start paid as each pool worker's is);
- ``ray_s``: ``RayPool`` starting a local Ray with ``--workers`` CPUs (and shutting it down).

``local_speedup`` is serial over local (target >= 1.8 on 2 cores); ``local_scaling`` is one
worker over ``--workers`` (the pool against itself, both paying a worker's start). The overheads
are what each backend costs per run beyond the runs themselves, in CPU seconds: (wall x workers
- serial) / runs. The runs' reports must be identical all four ways (``same_reports``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from report import print_table, write_json

from ballbot.cli.sweep_job import run_job
from ballbot.cli.sweep_pool import LocalPool, RayPool
from ballbot.scenario.sweep import load_sweep_spec

ROOT = Path(__file__).parent.parent
TARGETS = {"local_speedup": (">=", 1.8)}
WALL_CLOCK = ("wall_time_s", "real_time_factor")


def spec_file(folder: Path, runs: int) -> Path:
    path = folder / "bench_sweep.toml"
    path.write_text(
        f'base = "{ROOT / "scenarios" / "pickup_straight.toml"}"\nruns = {runs}\nseed = 40\n'
        '[[vary]]\nkey = "robot.start"\nkind = "pose"\nx = [-9.5, -8.5]\ny = [-3.1, -2.9]\n'
        "heading_deg = [-4.0, 4.0]\n"
        '[[vary]]\nkey = "court.lighting"\nkind = "choice"\n'
        'values = ["midday", "sunset", "overcast"]\n'
        '[[vary]]\nkey = "sim.cameras"\nkind = "choice"\nvalues = [true]\n',
        encoding="utf-8",
    )
    return path


def timed(run) -> tuple[float, list[dict]]:
    start = time.perf_counter()
    records = sorted(run(), key=lambda r: r["index"])
    return time.perf_counter() - start, records


def comparable(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in (r["report"] or {}).items() if k not in WALL_CLOCK} for r in records]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        spec = load_sweep_spec(spec_file(Path(folder), args.runs))
    indices = range(args.runs)
    run_job(spec, 0)  # imports and per-process caches, as a warm worker has them
    serial_s, serial = timed(lambda: [run_job(spec, i) for i in indices])
    local_s, local = timed(lambda: LocalPool(args.workers, 600.0).run(spec, indices))
    one_s, one = timed(lambda: LocalPool(1, 600.0).run(spec, indices))
    ray_s, ray = timed(lambda: RayPool(None, args.workers, 600.0).run(spec, indices))
    per_run = serial_s / args.runs
    results = {
        "runs": args.runs,
        "workers": args.workers,
        "serial_s": round(serial_s, 2),
        "local_s": round(local_s, 2),
        "ray_s": round(ray_s, 2),
        "local_1_worker_s": round(one_s, 2),
        "local_speedup": round(serial_s / local_s, 3),
        "local_scaling": round(one_s / local_s, 3),
        "ray_speedup": round(serial_s / ray_s, 3),
        "run_s_mean_serial": round(per_run, 3),
        "local_overhead_s_per_run": round((local_s * args.workers - serial_s) / args.runs, 3),
        "ray_overhead_s_per_run": round((ray_s * args.workers - serial_s) / args.runs, 3),
        "passed": sum(bool(r["success"]) for r in serial),
        "same_reports": comparable(serial)
        == comparable(local)
        == comparable(one)
        == comparable(ray),
        "machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]},
    }
    print_table(results, TARGETS)
    write_json(args.json, results)
    return 0 if results["same_reports"] else 1


if __name__ == "__main__":
    sys.exit(main())

"""Court-line Monte Carlo localization in the twin: accuracy, recovery and update cost.

    python benchmarks/localization.py --json out/bench/localization.json [--quick]

For every lighting preset and ``--seeds`` seeds (20; 3 with --quick) three scenarios run
headless through the whole stack (renders, line detector, filter): ``localize_lap`` (the
corner start, a 7 x 11 m lap near the lines: RMS position and heading error of the filter and
of odometry alone), ``localize_global`` (unknown start, 5000 particles: a success is the
estimate within 0.3 m and 10 degrees of the truth or of its half-turn twin, held for 2 s,
within 20 s of the start) and ``kidnap`` (the robot teleported 3 m at 12 s: recovered within
15 s). Then the observation update's wall time for 200, 1000 and 5000 particles (median, one
core, this process): the tracking update (Fig. 5 re-weighting, and resampling when due), and
the update that also draws 2% of the particles from the observation (the unknown start's).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core per run, before numpy loads a BLAS

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from multiprocessing import get_context  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from report import print_table, write_json  # noqa: E402

from ballbot.geometry import ballbot_robot  # noqa: E402
from ballbot.hal.calibration import ideal_rig_calibration  # noqa: E402
from ballbot.localization.court_model import court_model  # noqa: E402
from ballbot.localization.mcl import MclParams, MonteCarloLocalization  # noqa: E402
from ballbot.localization.observation import expected_lines  # noqa: E402
from ballbot.localization.priors import corner_start_pose  # noqa: E402
from ballbot.scenario import Lighting, load_scenario  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
RUNS = {
    "lap": ("localize_lap.toml", ("rms_position_error_m", "rms_heading_error_deg")),
    "global": ("localize_global.toml", ("time_to_localize_s",)),
    "kidnap": ("kidnap.toml", ("recovery_time_s",)),
}
GLOBAL_WITHIN_S, KIDNAP_WITHIN_S = 20.0, 15.0
TARGETS = {
    "rms_position_error_m": ("<=", 0.10),
    "rms_heading_error_deg": ("<=", 3.0),
    "global_success_rate": (">=", 0.95),
    "kidnap_recovery_rate": (">=", 0.95),
    "update_ms_200": ("<=", 3.0),
    "update_ms_5000": ("<=", 30.0),
}


def run_one(kind: str, lighting: str, seed: int) -> tuple[str, str, int, dict[str, float], float]:
    """One scenario run in a preset; (kind, preset, seed, metrics, wall seconds)."""
    from ballbot.cli.compose import make_driver  # noqa: PLC0415 - in the worker process
    from sim.runner import run_scenario  # noqa: PLC0415 - importing sim sets MUJOCO_GL

    scenario = load_scenario(SCENARIOS / RUNS[kind][0])
    court = dataclasses.replace(scenario.court, lighting=Lighting(lighting))
    scenario = dataclasses.replace(scenario, court=court)
    start = time.perf_counter()
    result = run_scenario(scenario, make_driver, seed=seed)
    return kind, lighting, seed, result.metrics, time.perf_counter() - start


def rms(values: list[float]) -> float:
    """Root mean square over runs (NaN counts: a run that lost its estimate is no good run)."""
    return float(math.sqrt(np.mean(np.square(values)))) if values else math.nan


def rate(values: list[float], within: float) -> float:
    """Share of runs that got there within ``within`` (NaN: never)."""
    return float(np.mean([v <= within for v in values])) if values else math.nan


def update_times(counts: tuple[int, ...], repeats: int, seed: int) -> dict[str, float]:
    """Median wall ms of one update, tracking and with observation-driven draws."""
    robot = ballbot_robot()
    rig = ideal_rig_calibration(robot)
    from ballbot.hal.rig_frames import Side, T_robot_from_camera  # noqa: PLC0415

    t_rc = T_robot_from_camera(rig, math.radians(30.0), math.radians(12.0), Side.LEFT)
    model = court_model()
    truth = np.array(corner_start_pose()) + np.array([0.5, 0.1, 0.03])  # the corner in view
    rng = np.random.default_rng(seed)
    seen = expected_lines(truth[None], model, t_rc, rig.left)
    detected = seen.segments + rng.normal(0.0, 1.5, seen.segments.shape)
    out = {"detected_lines": len(detected)}
    for n in counts:
        for name, params in (
            ("update_ms", MclParams()),
            ("update_with_proposals_ms", MclParams(min_injection=0.02)),
        ):
            times = []
            for _ in range(repeats):
                particles = truth + rng.normal(0.0, 1.0, (n, 3)) * (0.3, 0.3, 0.1)
                mcl = MonteCarloLocalization(particles, model, np.random.default_rng(seed), params)
                start = time.perf_counter()
                mcl.update(detected, t_rc, rig.left)
                times.append(time.perf_counter() - start)
            out[f"{name}_{n}"] = round(1e3 * statistics.median(times), 3)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run, print the table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--quick", action="store_true", help="3 seeds a preset")
    parser.add_argument("--seeds", type=int, default=None, help="seeds a preset (20)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--repeats", type=int, default=40, help="timed updates per size")
    args = parser.parse_args(argv)
    seeds = args.seeds or (3 if args.quick else 20)
    jobs = [(k, p.value, s) for k in RUNS for p in Lighting for s in range(1, seeds + 1)]
    metrics: dict[str, dict[str, list[dict[str, float]]]] = {
        k: {p.value: [] for p in Lighting} for k in RUNS
    }
    wall = []
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(run_one, *job) for job in jobs]
        for done, future in enumerate(as_completed(futures), 1):
            kind, preset, seed, values, seconds = future.result()
            metrics[kind][preset].append(values)
            wall.append(seconds)
            shown = ", ".join(f"{k} {values[k]:.3f}" for k in RUNS[kind][1])
            print(
                f"[{done}/{len(jobs)} {time.perf_counter() - start:5.0f} s] "
                f"{kind:<6} {preset:<8} seed {seed:2d}: {shown}",
                file=sys.stderr,
                flush=True,
            )

    def column(kind: str, key: str, preset: str | None = None) -> list[float]:
        presets = [preset] if preset else [p.value for p in Lighting]
        return [m[key] for p in presets for m in metrics[kind][p]]

    def summary(preset: str | None) -> dict[str, float]:
        return {
            "rms_position_error_m": round(rms(column("lap", "rms_position_error_m", preset)), 4),
            "rms_heading_error_deg": round(rms(column("lap", "rms_heading_error_deg", preset)), 3),
            "odometry_rms_position_error_m": round(
                rms(column("lap", "odometry_rms_position_error_m", preset)), 3
            ),
            "global_success_rate": round(
                rate(column("global", "time_to_localize_s", preset), GLOBAL_WITHIN_S), 3
            ),
            "global_median_time_s": round(
                float(np.nanmedian(column("global", "time_to_localize_s", preset))), 2
            ),
            "kidnap_recovery_rate": round(
                rate(column("kidnap", "recovery_time_s", preset), KIDNAP_WITHIN_S), 3
            ),
            "kidnap_median_recovery_s": round(
                float(np.nanmedian(column("kidnap", "recovery_time_s", preset))), 2
            ),
        }

    print("timing updates ...", file=sys.stderr, flush=True)
    results = {
        **summary(None),
        **update_times((200, 1000, 5000), args.repeats, seed=2026),
        "by_preset": {p.value: summary(p.value) for p in Lighting},
        "worst_lap_position_rms_m": round(max(column("lap", "rms_position_error_m")), 4),
        "seeds_per_preset": seeds,
        "run_wall_s_median": round(statistics.median(wall), 1),
        "cpus": os.cpu_count(),
        "runs": metrics,
    }
    print_table(results, TARGETS)
    keys = list(results["by_preset"][Lighting.MIDDAY.value])
    print("\nby preset:".ljust(10) + "".join(f"{p.value:>11}" for p in Lighting))
    for key in keys:
        row = "".join(f"{results['by_preset'][p.value][key]:>11}" for p in Lighting)
        print(f"  {key:<30}{row}")
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Court-line Monte Carlo localization in the twin: accuracy, recovery, honesty, update cost.

    python benchmarks/localization.py --json out/bench/localization.json [--quick]

For every lighting preset and ``--seeds`` seeds (20; 3 with --quick) these classes run headless
through the whole stack (renders, line detector, filter), each judged by the referee:

- ``lap``: ``localize_lap`` (the corner start, a 7 x 11 m lap near the lines): RMS position and
  heading error of the filter and of odometry alone;
- ``players``: ``localize_players`` (the lap on the far half with two players in view);
- ``link``: ``localize_lap_link`` (the lap through the serial protocol, 2% of bytes corrupted);
- ``global``: ``localize_global`` (unknown start, 5000 particles), and ``global_court``: the
  same from a start drawn per seed anywhere on the court (a third of them beside a net post),
  any heading, the robot circling at full lock: a success is the estimate within 0.5 m and
  10 degrees of the truth or of its half-turn twin, held for 2 s, within 20 s;
- ``kidnap``: ``kidnap`` (carried 3 m at 12 s), and ``kidnap_turn``: carried 2-8 m in any
  direction and turned by up to 180 degrees (drawn per seed), then circling at full lock:
  recovered within 15 s;
- every run's ``false_confidence_s`` (time said localized while more than 0.5 m or 10 degrees
  off; up to the symmetry for the unknown starts): the worst over all runs.

Then the observation update's wall time for 200, 1000 and 5000 particles (median, one core,
this process): the tracking update (Fig. 5 re-weighting, and resampling when due), the
update that also draws 2% of the particles from the observation (the unknown start's), both
with the corner in view, and the tracking update beside a net post with the net's likelihood
(an option, off by default).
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
from ballbot.hal.messages import Pickup  # noqa: E402
from ballbot.localization.court_model import court_model  # noqa: E402
from ballbot.localization.mcl import MclParams, MonteCarloLocalization  # noqa: E402
from ballbot.localization.net_view import NetParams  # noqa: E402
from ballbot.localization.observation import expected_lines  # noqa: E402
from ballbot.localization.priors import corner_start_pose  # noqa: E402
from ballbot.mission.script import ScriptStep  # noqa: E402
from ballbot.perception.foreground import SURFACE, UNKNOWN, GroundView  # noqa: E402
from ballbot.scenario import Lighting, load_scenario  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
RUNS = {
    "lap": ("localize_lap.toml", ("rms_position_error_m", "rms_heading_error_deg")),
    "players": ("localize_players.toml", ("rms_position_error_m",)),
    "link": ("localize_lap_link.toml", ("rms_position_error_m",)),
    "global": ("localize_global.toml", ("time_to_localize_s",)),
    "global_court": ("localize_global.toml", ("time_to_localize_s",)),
    "kidnap": ("kidnap.toml", ("recovery_time_s",)),
    "kidnap_turn": ("kidnap.toml", ("recovery_time_s",)),
}
GLOBAL_WITHIN_S, KIDNAP_WITHIN_S = 20.0, 15.0
TARGETS = {
    "rms_position_error_m": ("<=", 0.10),
    "rms_heading_error_deg": ("<=", 3.0),
    "players_rms_position_error_m": ("<=", 0.10),
    "corrupted_link_rms_position_error_m": ("<=", 0.10),
    "global_success_rate": (">=", 0.95),
    "global_fixed_start_success_rate": (">=", 0.95),
    "kidnap_recovery_rate": (">=", 0.95),
    "kidnap_turn_recovery_rate": (">=", 0.95),
    "false_confidence_s_max": ("<=", 2.0),
    "update_ms_200": ("<=", 3.0),
    "update_ms_5000": ("<=", 30.0),
}
CIRCLING_S = 18.0  # full lock at 0.6 m/s: 2.4 turns, every direction seen


def varied(kind: str, scenario, seed: int):
    """The scenario of a drawn class for ``seed``: a start (global_court) or a kidnap drawn."""
    rng = np.random.default_rng([seed, 12])
    lock = ballbot_robot().max_steering_rad
    circle = ScriptStep(
        duration_s=CIRCLING_S, speed_mps=0.6, steering_rad=lock, pickup=Pickup.OFF, mount_rad=None
    )
    steps = scenario.driver.steps
    if kind == "global_court":
        if seed % 3 == 0:  # beside a net post, either side, either end
            x = float(rng.choice([-1, 1]) * rng.uniform(1.5, 3.0))
            y = float(rng.choice([-1, 1]) * rng.uniform(4.0, 5.8))
        else:
            x, y = rng.uniform(-10.5, 10.5), rng.uniform(-4.8, 4.8)
        robot = dataclasses.replace(scenario.robot, pose=(x, y, rng.uniform(-math.pi, math.pi)))
        task = dataclasses.replace(scenario.driver, steps=(steps[0], circle))
        return dataclasses.replace(scenario, robot=robot, driver=task, duration_s=20.0)
    # kidnap_turn: from where the lap is at the kidnap, 2-8 m in any direction (on the court,
    # clear of the net), turned by up to 180 degrees; then circling where it was put down.
    (kidnap,) = scenario.kidnaps
    while True:
        distance, bearing = rng.uniform(2.0, 8.0), rng.uniform(-math.pi, math.pi)
        x = -5.0 + distance * math.cos(bearing)
        y = -1.0 + distance * math.sin(bearing)
        if abs(x) <= 10.5 and abs(y) <= 4.8 and x <= -1.5:
            break
    turned = kidnap.pose[2] + rng.uniform(-math.pi, math.pi)
    kidnap = dataclasses.replace(kidnap, pose=(x, y, turned))
    elapsed, kept = 0.0, []
    for step in steps:
        if elapsed >= kidnap.at_s:
            break
        kept.append(
            dataclasses.replace(step, duration_s=min(step.duration_s, kidnap.at_s - elapsed))
        )
        elapsed += kept[-1].duration_s
    task = dataclasses.replace(scenario.driver, steps=(*kept, circle))
    return dataclasses.replace(
        scenario, kidnaps=(kidnap,), driver=task, duration_s=kidnap.at_s + CIRCLING_S
    )


def run_one(kind: str, lighting: str, seed: int) -> tuple[str, str, int, dict[str, float], float]:
    """One scenario run in a preset; (kind, preset, seed, metrics, wall seconds)."""
    from ballbot.cli.compose import make_driver  # noqa: PLC0415 - in the worker process
    from sim.runner import run_scenario  # noqa: PLC0415 - importing sim sets MUJOCO_GL

    scenario = load_scenario(SCENARIOS / RUNS[kind][0])
    if kind in ("global_court", "kidnap_turn"):
        scenario = varied(kind, scenario, seed)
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
    """Median wall ms of one update, by particle count.

    Tracking and with observation-driven draws (the corner in view), and tracking beside a net
    post with the net's likelihood on (an option).
    """
    robot = ballbot_robot()
    rig = ideal_rig_calibration(robot)
    from ballbot.hal.rig_frames import Side, T_robot_from_camera  # noqa: PLC0415

    t_rc = T_robot_from_camera(rig, math.radians(30.0), math.radians(12.0), Side.LEFT)
    model = court_model()
    corner = np.array(corner_start_pose()) + np.array([0.5, 0.1, 0.03])  # the corner in view
    by_net = np.array([-1.8, -4.6, math.radians(40.0)])  # the net and both sidelines in view
    rng = np.random.default_rng(seed)
    ground = _plain_ground(rig.left, math.radians(12.0))
    out: dict[str, float] = {}
    cases = (
        ("update_ms", corner, MclParams()),
        ("update_with_proposals_ms", corner, MclParams(min_injection=0.02)),
        ("update_with_net_ms", by_net, MclParams(net=NetParams())),
    )
    for name, truth, params in cases:
        seen = expected_lines(truth[None], model, t_rc, rig.left)
        detected = seen.segments + rng.normal(0.0, 1.5, seen.segments.shape)
        if name == "update_ms":
            out["detected_lines"] = len(detected)
        for n in counts:
            times = []
            for _ in range(repeats):
                particles = truth + rng.normal(0.0, 1.0, (n, 3)) * (0.3, 0.3, 0.1)
                mcl = MonteCarloLocalization(particles, model, np.random.default_rng(seed), params)
                start = time.perf_counter()
                mcl.update(detected, t_rc, rig.left, t_s=0.0, ground=ground)
                times.append(time.perf_counter() - start)
            out[f"{name}_{n}"] = round(1e3 * statistics.median(times), 3)
    return out


def _plain_ground(intrinsics, tilt_rad: float) -> GroundView:
    """An image's ground view with court surface everywhere below the horizon."""
    from ballbot.perception.camera import horizon_row  # noqa: PLC0415

    shape = (intrinsics.height_px, intrinsics.width_px)
    first = max(0, int(math.ceil(horizon_row(intrinsics, tilt_rad))))
    surface = np.full(shape, SURFACE, np.int8)
    surface[:first] = UNKNOWN
    lightness = np.full(shape, 150, np.uint8)
    lightness[:first] = 0
    return GroundView(surface, np.zeros(shape, bool), lightness, 150.0)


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
            "players_rms_position_error_m": round(
                rms(column("players", "rms_position_error_m", preset)), 4
            ),
            "corrupted_link_rms_position_error_m": round(
                rms(column("link", "rms_position_error_m", preset)), 4
            ),
            "false_confidence_s_max": round(
                max(v for k in RUNS for v in column(k, "false_confidence_s", preset)), 2
            ),
            "localized_fraction_lap": round(
                float(np.mean(column("lap", "localized_fraction", preset))), 3
            ),
            "rms_heading_error_deg": round(rms(column("lap", "rms_heading_error_deg", preset)), 3),
            "odometry_rms_position_error_m": round(
                rms(column("lap", "odometry_rms_position_error_m", preset)), 3
            ),
            "global_success_rate": round(
                rate(column("global_court", "time_to_localize_s", preset), GLOBAL_WITHIN_S), 3
            ),
            "global_fixed_start_success_rate": round(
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
            "kidnap_turn_recovery_rate": round(
                rate(column("kidnap_turn", "recovery_time_s", preset), KIDNAP_WITHIN_S), 3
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

"""Path tracking in the twin, the paper's Table I protocol: plan, drive, measure against truth.

    python benchmarks/tracking.py --json out/bench/tracking.json [--quick]

Each of the paper's three Fig. 8 problems (``scenarios/track_fig8{a,b,c}.toml``) is driven
``--seeds`` times (10; 2 with --quick) in each lighting preset, every seed putting the car down
a few centimetres and a degree off its start mark (the stack is told the mark), through the
whole stack: the stereo renders at 15 Hz, the line detector, the particle filter, the lattice
planner from the filter's estimate, and Stanley. Then the same seeds on the twin's motion
capture (the paper's Vicon: the controller's error alone), then pure pursuit on the same seeds
with the filter. Then ``--approaches`` (50; 10 with --quick) randomized ball pickups, a start
and a ball drawn per seed anywhere on the court (both halves, a third across the net), for
the arrival and pickup rates. The referee measures from truth: the true front axle against the
plan (the rear axle reversing), the true rear axle against the goal when the car stopped.

Last, the controller's own cost: the median wall time of one follower step (projection, the
steering law, the speed profile's lookup) over a Fig. 8c drive on the kinematic car.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core per run, before numpy loads a BLAS

import argparse  # noqa: E402
import copy  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tomllib  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from multiprocessing import get_context  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from report import print_table, write_json  # noqa: E402

from ballbot.config import ConfigError  # noqa: E402
from ballbot.mission.goto_task import PoseSource  # noqa: E402
from ballbot.scenario import Lighting, load_scenario, parse_scenario  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CASES = ("a", "b", "c")
MODES = ("stack", "mocap", "pure_pursuit")
METRICS = ("cross_track_mean_m", "goal_position_error_m", "goal_heading_error_rad")
PAPER = {  # Table I, mean over 10 runs on the real court
    "a": (0.05, 0.067, 0.10),
    "b": (0.21, 0.116, 0.13),
    "c": (0.107, 0.15, 0.13),
}
TARGETS = {
    **{f"fig8{c}_cross_track_mean_m": ("<=", 0.04) for c in CASES},
    **{f"fig8{c}_goal_position_error_m": ("<=", 0.05) for c in CASES},
    **{f"fig8{c}_goal_heading_error_rad": ("<=", 0.05) for c in CASES},
    "arrival_rate": (">=", 0.98),
    "pickup_rate": (">=", 0.99),
    "controller_us": ("<=", 100.0),
}
START_OFF_M, START_OFF_DEG = 0.04, 1.0  # how far from the mark the car is put down, at most


def placed(scenario, seed: int):
    """The scenario with the car put down off its mark by a draw of ``seed``."""
    rng = np.random.default_rng([seed, 14])
    x, y, theta = scenario.robot.parked_at
    r, bearing = START_OFF_M * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
    turn = math.radians(rng.uniform(-START_OFF_DEG, START_OFF_DEG))
    pose = (x + r * math.cos(bearing), y + r * math.sin(bearing), theta + turn)
    return dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, pose=pose))


def on_mocap(scenario):
    """The scenario on the twin's motion capture: no cameras, no filter."""
    return dataclasses.replace(
        scenario,
        driver=dataclasses.replace(scenario.driver, pose=PoseSource.MOCAP),
        sim=dataclasses.replace(scenario.sim, mocap=True, cameras=False),
        localization=dataclasses.replace(scenario.localization, enabled=False),
    )


def approach(seed: int):
    """A randomized ball pickup for ``seed``: start and ball anywhere, a third across the net.

    Draws the placement rules refuse (a ball under the robot, a start in the net) are drawn
    again; the count of redraws is returned with the scenario.
    """
    template = tomllib.loads((SCENARIOS / "track_fig8a.toml").read_text())
    rng = np.random.default_rng([seed, 15])
    for redraws in range(1000):
        half = rng.choice([-1.0, 1.0])
        start = (half * rng.uniform(0.8, 11.5), rng.uniform(-5.3, 5.3), rng.uniform(-180, 180))
        across = seed % 3 == 0
        ball_half = -half if across else half
        ball = (ball_half * rng.uniform(0.5, 11.5), rng.uniform(-5.4, 5.4))
        distance = math.dist(start[:2], ball)
        if not 2.0 <= distance <= 8.0 + (6.0 if across else 0.0):
            continue
        data = copy.deepcopy(template)
        data["name"] = f"approach_{seed}"
        data["duration_s"] = round(12.0 + 2.5 * distance, 1)
        data["robot"].update(start=list(start), parked_at=list(start))
        data["balls"] = [{"position": list(ball)}]
        data["driver"]["ball"] = list(ball)
        try:
            return parse_scenario(data, source=f"<approach {seed}>"), redraws
        except ConfigError:
            continue
    raise RuntimeError(f"no valid approach drawn for seed {seed}")


def run_one(job: tuple) -> tuple[tuple, dict[str, float], float]:
    """One run: (job, metrics, wall seconds). ``job``: (kind, case, mode, preset, seed)."""
    from ballbot.cli.compose import make_driver  # noqa: PLC0415 - in the worker process
    from sim.runner import run_scenario  # noqa: PLC0415 - importing sim sets MUJOCO_GL

    kind, case, mode, preset, seed = job
    if kind == "approach":
        scenario, redraws = approach(seed)
    else:
        scenario, redraws = placed(load_scenario(SCENARIOS / f"track_fig8{case}.toml"), seed), 0
    if mode == "mocap":
        scenario = on_mocap(scenario)
    elif mode == "pure_pursuit":
        task = dataclasses.replace(scenario.driver, controller="pure_pursuit")
        scenario = dataclasses.replace(scenario, driver=task)
    court = dataclasses.replace(scenario.court, lighting=Lighting(preset))
    scenario = dataclasses.replace(scenario, court=court)
    start = time.perf_counter()
    result = run_scenario(scenario, make_driver, seed=seed)
    metrics = dict(result.metrics, redraws=float(redraws))
    return job, metrics, time.perf_counter() - start


def controller_us(repeats: int = 3) -> dict[str, float]:
    """Median wall microseconds of a follower step, Stanley and pure pursuit.

    Over a Fig. 8c drive on the kinematic car (one core, this process).
    """
    from ballbot.control.follower import FollowerParams, PathFollower  # noqa: PLC0415
    from ballbot.control.pure_pursuit import PurePursuit  # noqa: PLC0415
    from ballbot.control.reference import reference_path  # noqa: PLC0415
    from ballbot.control.stanley import Stanley  # noqa: PLC0415
    from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig  # noqa: PLC0415
    from ballbot.hal.messages import DriveCommand, Odometry  # noqa: PLC0415
    from ballbot.planning.costmap import CostMap  # noqa: PLC0415
    from ballbot.planning.planner import Planner  # noqa: PLC0415
    from ballbot.planning.problems import FIG8  # noqa: PLC0415
    from ballbot.planning.tables import MemoryTables  # noqa: PLC0415

    start, goal = FIG8["c"]
    path = Planner(CostMap(), tables=MemoryTables()).plan(start, goal).path
    ref = reference_path(path, 0.257)
    out = {}
    for law in (Stanley(), PurePursuit()):
        times = []
        for _ in range(repeats):
            config = KinematicRobotConfig(start_pose=tuple(start), cameras=False)
            robot = KinematicRobot(config)
            follower = PathFollower(ref, law, FollowerParams(lag_s=config.speed_time_constant_s))
            while robot.now_s() < 20.0:
                event = robot.next_event(0.02)
                if not isinstance(event, Odometry):
                    continue
                t0 = time.perf_counter()
                command = follower.step(event.t_s, robot.pose(), event.speed_mps)
                times.append(time.perf_counter() - t0)
                robot.send_drive(
                    DriveCommand(speed_mps=command.speed_mps, steering_rad=command.steering_rad)
                )
        out[law.name] = round(1e6 * statistics.median(times), 1)
    return out


def mean_sd(values: list[float]) -> tuple[float, float]:
    """Mean and standard deviation over runs (a NaN: a run that never got there counts as such)."""
    if not values:
        return math.nan, math.nan
    array = np.asarray(values, dtype=float)
    return float(np.mean(array)), float(np.std(array))


def jobs(seeds: int, approaches: int) -> list[tuple]:
    out = [
        ("fig8", case, mode, preset.value, seed)
        for mode in MODES
        for case in CASES
        for preset in Lighting
        for seed in range(1, seeds + 1)
    ]
    presets = [p.value for p in Lighting]
    out += [("approach", None, "stack", presets[s % 3], s) for s in range(1, approaches + 1)]
    return out


def main(argv: list[str] | None = None) -> int:
    """Run, print the table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--quick", action="store_true", help="2 seeds a case and preset")
    parser.add_argument("--seeds", type=int, default=None, help="seeds a case and preset (10)")
    parser.add_argument("--approaches", type=int, default=None, help="random pickups (50)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = parser.parse_args(argv)
    seeds = args.seeds or (2 if args.quick else 10)
    approaches = args.approaches if args.approaches is not None else (10 if args.quick else 50)
    todo = jobs(seeds, approaches)
    runs: dict[str, list[dict]] = {}
    wall = []
    began = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(run_one, job) for job in todo]
        for done, future in enumerate(as_completed(futures), 1):
            (kind, case, mode, preset, seed), values, seconds = future.result()
            key = "approach" if kind == "approach" else f"fig8{case}/{mode}"
            runs.setdefault(key, []).append({"preset": preset, "seed": seed, **values})
            wall.append(seconds)
            print(
                f"[{done}/{len(todo)} {time.perf_counter() - began:5.0f} s] {key:<18} "
                f"{preset:<8} seed {seed:2d}: cross-track "
                f"{values.get('cross_track_mean_m', math.nan):.3f} m, goal "
                f"{values.get('goal_position_error_m', math.nan):.3f} m, "
                f"arrived {values.get('arrived', math.nan):.0f}",
                file=sys.stderr,
                flush=True,
            )

    def column(key: str, metric: str) -> list[float]:
        return [run[metric] for run in runs.get(key, [])]

    results: dict = {}
    for case in CASES:
        for metric in METRICS:
            mean, sd = mean_sd(column(f"fig8{case}/stack", metric))
            results[f"fig8{case}_{metric}"] = round(mean, 4)
            results[f"fig8{case}_{metric}_sd"] = round(sd, 4)
    stack_runs = [r for c in CASES for r in runs.get(f"fig8{c}/stack", [])]
    approach_runs = runs.get("approach", [])
    everything = stack_runs + approach_runs
    results["arrival_rate"] = round(float(np.mean([r["arrived"] == 1.0 for r in everything])), 3)
    balls = [r for r in everything if "balls_collected" in r]
    results["pickup_rate"] = round(float(np.mean([r["balls_collected"] >= 1 for r in balls])), 3)
    results["approach_arrival_rate"] = (
        round(float(np.mean([r["arrived"] == 1.0 for r in approach_runs])), 3)
        if approach_runs
        else None
    )
    for mode in ("mocap", "pure_pursuit"):
        same = [r["cross_track_mean_m"] for c in CASES for r in runs.get(f"fig8{c}/{mode}", [])]
        results[f"{mode}_cross_track_mean_m"] = round(mean_sd(same)[0], 4)
        results[f"{mode}_goal_position_error_m"] = round(
            mean_sd(
                [r["goal_position_error_m"] for c in CASES for r in runs.get(f"fig8{c}/{mode}", [])]
            )[0],
            4,
        )
    results["stack_cross_track_mean_m"] = round(
        mean_sd([r["cross_track_mean_m"] for r in stack_runs])[0], 4
    )
    timing = controller_us()
    results["controller_us"] = timing["stanley"]
    results["pure_pursuit_controller_us"] = timing["pure_pursuit"]
    results["by_case"] = {
        f"fig8{c}": {
            mode: {m: round(mean_sd(column(f"fig8{c}/{mode}", m))[0], 4) for m in METRICS}
            for mode in MODES
        }
        for c in CASES
    }
    results["paper"] = {f"fig8{c}": dict(zip(METRICS, PAPER[c], strict=True)) for c in CASES}
    results["seeds_per_case_and_preset"] = seeds
    results["approaches"] = approaches
    results["approach_redraws"] = int(sum(r["redraws"] for r in approach_runs))
    results["run_wall_s_median"] = round(statistics.median(wall), 1) if wall else None
    results["cpus"] = os.cpu_count()
    results["runs"] = runs
    print_table(
        {k: v for k, v in results.items() if k not in ("runs", "by_case", "paper")}, TARGETS
    )
    print("\nmean over runs       " + "".join(f"{m:>26}" for m in METRICS))
    for case in CASES:
        for mode in MODES:
            row = results["by_case"][f"fig8{case}"][mode]
            print(f"  fig8{case} {mode:<13}" + "".join(f"{row[m]:>26}" for m in METRICS))
        print(f"  fig8{case} {'paper':<13}" + "".join(f"{v:>26}" for v in PAPER[case]))
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())

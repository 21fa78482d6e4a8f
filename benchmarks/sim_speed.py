"""How fast the twin runs: physics alone, with the stereo pair at 15 Hz, and the full stack.

    python benchmarks/sim_speed.py --json out/bench/sim_speed.json [--repeats 5] [--sim-s 10]

The robot workload is the worst case for the contact solver: the car circling at full lock at
0.5 m/s on the full scene (court, net, fence, trees, bench, a ball), through SimRobot, so the
firmware, sensor models and event loop are included. The full-stack workload is
``scenarios/pickup_return.toml`` (20 s: both cameras at 15 Hz, the court-line particle filter, the
scripted fetch) run as ``ballbot sim run`` runs it: ``sim.runner.run_scenario`` with the CLI's
driver composition, its real-time factor measured as the report's (scene building included).
Each configuration runs ``--repeats`` times in this process; the table shows medians and the
ratio to real time. Only the first full-stack run builds the court texture (it is cached per
process, as in a sweep's worker); ``full_stack_first_rtf`` is that run, what one ``ballbot sim
run`` gets. Targets on one core of the 2-core CI machine (issues 2 and the speed issue): physics
>= 40x real time, physics + stereo at 15 Hz >= 2x, the full stack >= 5x.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from report import write_json

from ballbot.cli.compose import make_driver
from ballbot.hal.messages import DriveCommand, Odometry, StereoFrame
from ballbot.scenario import load_scenario, parse_scenario
from sim.runner import run_scenario, seed_streams, sim_robot_config
from sim.scene import compile_scene
from sim.sim_robot import SimRobot
from sim.world import World  # importing sim sets MUJOCO_GL=egl before mujoco loads

TARGETS = {"physics_rtf": 40.0, "render_rtf_15hz": 2.0, "full_stack_rtf": 5.0}
DEFAULT_SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "pickup_return.toml"


def scenario(cameras: bool):
    return parse_scenario(
        {
            "name": "sim_speed",
            "duration_s": 60.0,
            "court": {"distractors": ["trees", "bench"]},
            "robot": {"start": [-6.0, -2.0, 0.0]},
            "balls": [{"position": [-3.0, 2.0]}],
            "sim": {"cameras": cameras, "camera_rate_hz": 15.0},
        },
        source="benchmarks/sim_speed.py",
    )


def run_robot(cameras: bool, sim_s: float, read_right: bool = True) -> tuple[float, float]:
    """Real-time factor of SimRobot circling for ``sim_s``; median ms per rendered pair.

    ``read_right``: read each frame's right image, as stereo does (the rig makes a right image
    only when it is read); without it only the left camera is rendered.
    """
    config = scenario(cameras)
    scene_rng, sensor_rng = seed_streams(0)[:2]
    world = World(compile_scene(config, scene_rng), config)
    robot = SimRobot(world, sim_robot_config(config), sensor_rng)
    command = DriveCommand(speed_mps=0.5, steering_rad=0.3519)
    pair_ms: list[float] = []
    last = time.perf_counter()
    start = last
    while robot.now_s() < sim_s:
        event = robot.next_event(sim_s - robot.now_s())
        now = time.perf_counter()
        if isinstance(event, StereoFrame):
            if read_right:
                event.right  # noqa: B018 - reading it makes it
                now = time.perf_counter()
            pair_ms.append((now - last) * 1e3)  # includes the physics since the last event
        last = now
        if isinstance(event, Odometry):
            robot.send_drive(command)
    wall = time.perf_counter() - start
    robot.close()
    return sim_s / wall, statistics.median(pair_ms) if pair_ms else float("nan")


def run_mj_step(sim_s: float) -> float:
    """Real-time factor of bare mj_step on the same scene, controls fixed."""
    import mujoco  # noqa: PLC0415 - after sim has chosen the GL backend

    config = scenario(False)
    world = World(compile_scene(config, seed_streams(0)[0]), config)
    world.set_drive_duty(0.08)
    world.set_steering(0.3519)
    steps = round(sim_s / world.timestep_s)
    start = time.perf_counter()
    mujoco.mj_step(world.model, world.data, nstep=steps)
    return sim_s / (time.perf_counter() - start)


def measure_render_ms(repeats: int = 60) -> float:
    """Median wall time of rendering one stereo pair (two 320x240 frames), no physics."""
    config = scenario(True)
    world = World(compile_scene(config, seed_streams(0)[0]), config)
    from sim.rendering import StereoRenderer

    renderer = StereoRenderer(world.model)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        renderer.render_pair(world.data)
        times.append((time.perf_counter() - start) * 1e3)
    renderer.close()
    return statistics.median(times)


def run_full_stack(path: Path = DEFAULT_SCENARIO) -> float:
    """Real-time factor of one scenario run as ``ballbot sim run`` runs it (its report's)."""
    result = run_scenario(load_scenario(path), lambda brief, rng: make_driver(brief, rng, None))
    return result.sim_time_s / result.wall_time_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sim-s", type=float, default=10.0, help="sim seconds per run")
    args = parser.parse_args(argv)

    full = [run_full_stack() for _ in range(args.repeats)]  # first, so run 0 builds the texture
    physics = [run_robot(False, args.sim_s)[0] for _ in range(args.repeats)]
    rendered = [run_robot(True, args.sim_s) for _ in range(args.repeats)]
    left_only = [run_robot(True, args.sim_s, read_right=False)[0] for _ in range(args.repeats)]
    bare = [run_mj_step(args.sim_s) for _ in range(args.repeats)]
    results = {
        "physics_rtf": round(statistics.median(physics), 2),
        "render_rtf_15hz": round(statistics.median(r[0] for r in rendered), 2),
        "render_left_rtf_15hz": round(statistics.median(left_only), 2),
        "mj_step_rtf": round(statistics.median(bare), 2),
        "stereo_pair_ms": round(measure_render_ms(), 2),
        "full_stack_rtf": round(statistics.median(full), 2),
        "full_stack_first_rtf": round(full[0], 2),
        "repeats": args.repeats,
        "sim_s_per_run": args.sim_s,
        "workload": "full scene, full-lock circle at 0.5 m/s through SimRobot",
        "full_stack_workload": "scenarios/pickup_return.toml through run_scenario, CLI drivers",
        "machine": {
            "cpus": os.cpu_count(),
            "python": sys.version.split()[0],
            "mujoco": World.mujoco_version(),
            "numpy": np.__version__,
        },
    }
    rows = [
        ("physics_rtf", "SimRobot, no cameras", results["physics_rtf"]),
        ("render_rtf_15hz", "SimRobot, stereo at 15 Hz", results["render_rtf_15hz"]),
        ("render_left_rtf_15hz", "the same, left image only", results["render_left_rtf_15hz"]),
        ("mj_step_rtf", "bare mj_step (no firmware)", results["mj_step_rtf"]),
        ("stereo_pair_ms", "one stereo pair, ms", results["stereo_pair_ms"]),
        ("full_stack_rtf", "pickup_return.toml, full stack", results["full_stack_rtf"]),
        ("full_stack_first_rtf", "its first run (cold cache)", results["full_stack_first_rtf"]),
    ]
    print(f"{'key':<20} {'what':<28} {'median':>8} {'target':>8}")
    for key, what, value in rows:
        target = TARGETS.get(key)
        mark = "" if target is None else (" ok" if value >= target else " MISSED")
        print(f"{key:<20} {what:<28} {value:>8.2f} {'' if target is None else target:>8}{mark}")
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Run a scenario headless: build the world, drive it through the HAL, judge the result.

The runner owns the loop: it pulls events from the robot, hands each to the driver (the
stack's side, which only ever sees the Robot Protocol), samples ground truth for the referee at
every odometry event, and reports progress. Randomness comes from the scenario's seed, split
into independent streams per subsystem.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from ballbot.hal.messages import Event, Odometry, StereoFrame
from ballbot.hal.robot import Robot
from ballbot.scenario import Scenario
from sim.referee import TruthLog, TruthRecorder, Verdict, compute_metrics, judge
from sim.scene import compile_scene
from sim.sim_robot import SimRobot, SimRobotConfig
from sim.world import World

REPORT_VERSION = 1


class Driver(Protocol):
    """The stack's side of a run: reacts to each event by commanding the robot."""

    def on_event(self, event: Event, robot: Robot) -> None:
        """Handle one event (odometry or a stereo frame)."""
        ...

    @property
    def last_command(self) -> Any:
        """The last drive command it sent (after limits), for the referee's speed metrics."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class Progress:
    """Where a run is, for a progress line."""

    sim_time_s: float
    duration_s: float
    wall_time_s: float

    @property
    def real_time_factor(self) -> float:
        """Sim seconds per wall second so far."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


@dataclass(frozen=True, slots=True, kw_only=True)
class RunResult:
    """What a run produced."""

    scenario: Scenario
    seed: int
    sim_time_s: float
    wall_time_s: float
    metrics: dict[str, float]
    verdicts: tuple[Verdict, ...]
    log: TruthLog
    final_pose: np.ndarray
    odometry_events: int
    frames: int

    @property
    def success(self) -> bool:
        """Whether every criterion passed."""
        return all(v.passed for v in self.verdicts)

    def report(self) -> dict[str, Any]:
        """The JSON report (keys documented in README.md, stable across versions)."""
        rtf = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else None
        return {
            "report_version": REPORT_VERSION,
            "scenario": self.scenario.name,
            "source": self.scenario.source,
            "seed": self.seed,
            "hal": "direct",
            "success": self.success,
            "sim_time_s": round(self.sim_time_s, 6),
            "wall_time_s": round(self.wall_time_s, 3),
            "real_time_factor": None if rtf is None else round(rtf, 2),
            "metrics": {k: _json_number(v) for k, v in self.metrics.items()},
            "criteria": [
                {
                    "name": v.criterion.name,
                    "metric": v.criterion.metric,
                    "op": v.criterion.op.value,
                    "threshold": v.criterion.threshold,
                    "value": _json_number(v.value),
                    "passed": v.passed,
                }
                for v in self.verdicts
            ],
            "truth": {
                "final_pose": [round(float(c), 6) for c in self.final_pose],
                "balls_final_m": [
                    [round(float(c), 4) for c in ball]
                    for ball in (self.log.balls_m[-1] if len(self.log.t_s) else [])
                ],
            },
            "events": {"odometry": self.odometry_events, "frames": self.frames},
        }


def _json_number(value: float) -> float | None:
    return round(value, 6) if math.isfinite(value) else None


def seed_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator]:
    """Independent generators for the scene layout, the sensors and the stack."""
    scene, sensors, stack = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
    )
    return scene, sensors, stack


def sim_robot_config(scenario: Scenario) -> SimRobotConfig:
    """The SimRobot a scenario asks for."""
    return SimRobotConfig(
        odometry_rate_hz=scenario.sim.odometry_rate_hz,
        camera_rate_hz=scenario.sim.camera_rate_hz,
        cameras=scenario.sim.cameras,
    )


def run_scenario(
    scenario: Scenario,
    make_driver: Callable[[Scenario, np.random.Generator], Driver],
    *,
    seed: int | None = None,
    progress: Callable[[Progress], None] | None = None,
    progress_interval_s: float = 2.0,
    on_frame: Callable[[StereoFrame, World], None] | None = None,
) -> RunResult:
    """Run ``scenario`` to its duration and judge it.

    Args:
        scenario: what to run.
        make_driver: builds the stack's driver from the scenario and its generator.
        seed: overrides the scenario's seed.
        progress: called about every ``progress_interval_s`` of wall time.
        progress_interval_s: wall time between progress calls.
        on_frame: called with each stereo frame and the world (for telemetry).
    """
    seed = scenario.seed if seed is None else seed
    scenario = replace(scenario, seed=seed)
    scene_rng, sensor_rng, stack_rng = seed_streams(seed)
    wall_start = time.perf_counter()
    world = World(compile_scene(scenario, scene_rng), scenario)
    robot = SimRobot(world, sim_robot_config(scenario), sensor_rng)
    driver = make_driver(scenario, stack_rng)
    recorder = TruthRecorder(len(scenario.balls))
    next_progress = wall_start + progress_interval_s
    try:
        while robot.now_s() < scenario.duration_s - 1e-9:
            event = robot.next_event(scenario.duration_s - robot.now_s())
            if event is None:
                continue
            driver.on_event(event, robot)
            if isinstance(event, Odometry):
                recorder.record(
                    world.truth(),
                    encoder_distance_m=event.distance_m,
                    commanded_speed_mps=driver.last_command.speed_mps,
                )
            elif on_frame is not None:
                on_frame(event, world)
            if progress is not None and time.perf_counter() >= next_progress:
                next_progress += progress_interval_s
                progress(
                    Progress(
                        sim_time_s=robot.now_s(),
                        duration_s=scenario.duration_s,
                        wall_time_s=time.perf_counter() - wall_start,
                    )
                )
    finally:
        robot.close()
    log = recorder.log()
    metrics = compute_metrics(scenario.metrics, log)
    return RunResult(
        scenario=scenario,
        seed=seed,
        sim_time_s=robot.now_s(),
        wall_time_s=time.perf_counter() - wall_start,
        metrics=metrics,
        verdicts=judge(scenario.criteria, metrics),
        log=log,
        final_pose=world.car_pose(),
        odometry_events=robot.odometry_sent,
        frames=robot.frames_rendered,
    )

"""Run a scenario headless: build the world, run the stack's loop on it, judge the result.

The loop is the stack's (``ballbot.mission.driver.run_driver``): it pulls events from the robot
and hands each to the driver, which was made from the scenario's brief and only ever sees the
Robot Protocol. Around it the runner adds only what the twin knows: kidnaps, ground truth
sampled for the referee, truth for people's telemetry, progress lines, and the judging at the
end. Randomness comes from the scenario's seed, split into independent streams per subsystem.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

import mujoco
import numpy as np

from ballbot.config import SettingError
from ballbot.geometry import itf_doubles_court
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import Event, Odometry, StereoFrame
from ballbot.hal.robot import Robot
from ballbot.mission.brief import Brief
from ballbot.mission.driver import (
    Driver,
    LoopHooks,
    LoopResult,
    MissionStatus,
    mission_status,
    run_driver,
)
from ballbot.scenario import MAX_LINK_CORRUPTION, Scenario
from ballbot.telemetry import Level, NullTelemetry, Telemetry
from sim.match_metrics import MatchRecorder
from sim.mocap import MocapModel, MocapRobot
from sim.referee import TruthLog, TruthRecorder, Verdict, compute_metrics, judge
from sim.scene import compile_scene
from sim.sensors import ImageModel
from sim.serial_sim import FirmwareInTheLoop, LinkFaults
from sim.sim_robot import SimRobot, SimRobotConfig
from sim.truth_telemetry import publish_truth
from sim.world import World

REPORT_VERSION = 1
# The stack's loop wakes at least this often, whatever the odometry rate: its drive command is
# refreshed well inside the 250 ms watchdog even at 1 Hz odometry (the rate used to set the wake).
MAX_POLL_S = 0.02


@dataclass(frozen=True, slots=True, kw_only=True)
class Progress:
    """Where a run is, for a progress line."""

    sim_time_s: float
    duration_s: float
    wall_time_s: float
    status: str = ""  # the mission's, in a few words ("" when the driver runs none)

    @property
    def real_time_factor(self) -> float:
        """Sim seconds per wall second so far."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


@dataclass(frozen=True, slots=True, kw_only=True)
class RunResult:
    """What a run produced."""

    scenario: Scenario
    seed: int
    hal: str
    sim_time_s: float
    wall_time_s: float
    metrics: dict[str, float]
    verdicts: tuple[Verdict, ...]
    log: TruthLog
    final_pose: np.ndarray
    odometry_events: int
    frames: int
    link: dict[str, Any] | None
    failure: str | None = None  # why the run stopped early (the physics diverged), or None

    @property
    def success(self) -> bool:
        """Whether the run went to its end and every criterion passed."""
        return self.failure is None and all(v.passed for v in self.verdicts)

    def report(self) -> dict[str, Any]:
        """The JSON report (keys documented in README.md, stable across versions)."""
        rtf = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else None
        return {
            "report_version": REPORT_VERSION,
            "scenario": self.scenario.name,
            "source": self.scenario.source,
            "seed": self.seed,
            "hal": self.hal,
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
                    "threshold": _json_number(v.bound),
                    "than": v.criterion.other,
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
            "link": self.link,
            "failure": self.failure,
            "tracking": self._tracking(),
        }

    def _tracking(self) -> dict[str, Any] | None:
        """What a path-following driver said last: its status and why it stopped."""
        ids = self.log.tracking_id
        if not len(ids) or ids[-1] < 0:
            return None
        last = self.log.paths[int(ids[-1])]
        return {"status": last.status, "note": last.note, "arrived": bool(last.arrived)}


def _json_number(value: float) -> float | None:
    return round(value, 6) if math.isfinite(value) else None


def seed_streams(seed: int) -> tuple[np.random.Generator, ...]:
    """Independent generators: scene layout, sensors, the stack, link faults."""
    return tuple(np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4))


def sim_robot_config(scenario: Scenario) -> SimRobotConfig:
    """The simulated robot a scenario asks for."""
    return SimRobotConfig(
        odometry_rate_hz=scenario.sim.odometry_rate_hz,
        camera_rate_hz=scenario.sim.camera_rate_hz,
        cameras=scenario.sim.cameras,
        link_cut_at_s=scenario.link.cut_at_s,
        image=ImageModel(
            blur_sigma_px=scenario.sim.image_blur_px, noise_std=scenario.sim.image_noise_dn
        ),
    )


class Backend(Protocol):
    """How the stack's Robot is made of the world: directly, or through the serial link."""

    @property
    def robot(self) -> Robot:
        """The Robot the driver talks to."""
        ...

    def watchdog_trips(self) -> list[tuple[float, float]]:
        """(last DRIVE received, motors stopped) for every watchdog trip."""
        ...

    def link_report(self) -> dict[str, Any] | None:
        """The serial link's counters, or None without one."""
        ...

    def close(self) -> None:
        """Release everything."""
        ...


class DirectBackend:
    """SimRobot: the firmware's base controller called directly."""

    def __init__(self, world: World, scenario: Scenario, rngs: tuple) -> None:
        self.robot = SimRobot(world, sim_robot_config(scenario), rngs[1])

    def watchdog_trips(self) -> list[tuple[float, float]]:
        """From the base controller."""
        return list(self.robot.firmware.trips)

    def link_report(self) -> None:
        """No serial link."""
        return None

    def close(self) -> None:
        """Close the robot."""
        self.robot.close()


class SerialBackend:
    """Firmware in the loop: SerialRobot over a pty to the firmware emulator on the car."""

    FIRMWARE = "python"

    def __init__(self, world: World, scenario: Scenario, rngs: tuple) -> None:
        config = replace(sim_robot_config(scenario), link_cut_at_s=None)
        faults = LinkFaults(corruption=scenario.link.corruption, cut_at_s=scenario.link.cut_at_s)
        self._loop = FirmwareInTheLoop(
            world, config, rngs[1], faults, link_rng=rngs[3], firmware=self.FIRMWARE
        )
        self.robot = self._loop.robot

    def watchdog_trips(self) -> list[tuple[float, float]]:
        """From the emulated firmware."""
        return self._loop.watchdog_trips()

    def link_report(self) -> dict[str, Any]:
        """Both ends' counters."""
        return self._loop.link_report()

    def close(self) -> None:
        """Close the driver and the pty."""
        self._loop.close()


class AvrBackend(SerialBackend):
    """Firmware in the loop with the C firmware's binary in simavr (firmware_emulator/avr.py)."""

    FIRMWARE = "avr"


HALS: dict[str, Callable[[World, Scenario, tuple], Backend]] = {
    "direct": DirectBackend,
    "serial": SerialBackend,
    "avr": AvrBackend,
}


class _Referee(LoopHooks):
    """The twin's additions to the stack's loop: kidnaps, truth for the referee, progress.

    Truth is sampled on its own clock, so the referee keeps watching when no odometry comes (a
    cut link); the encoder's reading is held from the last odometry. At each frame, truth and
    the estimators' errors go to telemetry, for people (never to the stack).
    """

    def __init__(
        self,
        scenario: Scenario,
        world: World,
        driver: Driver,
        telemetry: Telemetry,
        calibration: RigCalibration | None = None,
    ) -> None:
        self.scenario, self.world, self.driver, self.telemetry = scenario, world, driver, telemetry
        self.calibration = calibration  # the rig's, for the cameras' frusta in telemetry
        self._kidnaps = sorted(scenario.kidnaps, key=lambda k: k.at_s)
        self.recorder = TruthRecorder(len(scenario.balls))
        self.match = MatchRecorder(scenario)  # what the mission says, with each truth sample
        self.period_s = 1.0 / scenario.sim.odometry_rate_hz
        self._next_truth_s = 0.0
        self._encoder_m = 0.0
        self._progress: Callable[[Progress], None] | None = None
        self._interval_s = self._wall_start = self._next_progress = 0.0
        self.failure: str | None = None

    def report_progress(
        self, progress: Callable[[Progress], None], interval_s: float, wall_start: float
    ) -> None:
        """Call ``progress`` every ``interval_s`` of wall time after ``wall_start``."""
        self._progress, self._interval_s, self._wall_start = progress, interval_s, wall_start
        self._next_progress = wall_start + interval_s

    def before_poll(self, now_s: float) -> None:
        """The referee's hand: move the car where the scenario says, when it says."""
        while self._kidnaps and self.world.time_s >= self._kidnaps[0].at_s - 1e-9:
            kidnap = self._kidnaps.pop(0)
            self.world.place_car(kidnap.pose)
            self.telemetry.text(f"referee: kidnapped to {kidnap.pose}", Level.WARN)

    def after_event(self, event: Event) -> None:
        """Hold the encoder's reading; publish truth at each frame."""
        if isinstance(event, Odometry):
            self._encoder_m = event.distance_m
        elif isinstance(event, StereoFrame):
            publish_truth(self.telemetry, self.world, self.driver, event, self.calibration)

    def after_poll(self, now_s: float) -> None:
        """Sample truth on its clock; report progress on the wall clock; watch the physics."""
        if self.failure is None:
            self.failure = physics_failure(self.world.data) or escape_failure(self.world.car_pose())
        while self.world.time_s >= self._next_truth_s - 1e-9:
            self.recorder.record(
                self.world.truth(),
                encoder_distance_m=self._encoder_m,
                commanded_speed_mps=self.driver.last_command.speed_mps,
                estimates=self.driver.estimates(),
                tracking=self.driver.tracking(),
            )
            self.match.record(mission_status(self.driver))
            self._next_truth_s += self.period_s
        if self._progress is None:
            return
        wall_s = time.perf_counter()
        if wall_s >= self._next_progress:
            self._next_progress += self._interval_s
            self._progress(
                Progress(
                    sim_time_s=now_s,
                    duration_s=self.scenario.duration_s,
                    wall_time_s=wall_s - self._wall_start,
                    status=status_line(mission_status(self.driver)),
                )
            )


def status_line(status: MissionStatus | None) -> str:
    """A mission's status in a few words, for the progress line ("" for none)."""
    if status is None:
        return ""
    return (
        f"play {status.phase}, {status.branch or '-'}: {status.carrying} aboard, "
        f"{status.delivered} delivered, {status.known} known, {status.gave_up} given up"
    )


COURT = itf_doubles_court()  # the scene's (sim/scene.py)

# MuJoCo's warnings that the state blew up (it then resets the simulation and goes on).
DIVERGED = {
    mujoco.mjtWarning.mjWARN_BADQPOS: "positions",
    mujoco.mjtWarning.mjWARN_BADQVEL: "velocities",
    mujoco.mjtWarning.mjWARN_BADQACC: "accelerations",
}


def physics_failure(data: mujoco.MjData) -> str | None:
    """Why the physics is no longer to be trusted (NaN, inf or huge values), or None."""
    for warning, what in DIVERGED.items():
        stat = data.warning[warning]
        if stat.number > 0:
            return (
                f"the physics diverged: NaN, inf or huge {what} (degree of freedom "
                f"{stat.lastinfo}); MuJoCo reset the simulation, so the run stopped there"
            )
    return None


def escape_failure(pose: np.ndarray) -> str | None:
    """Why the car is where no car can be, past the fence (the contacts let it through), or None.

    Its rear axle past a fence's inner face: its body is through the fence, as no push of a
    motor on a solid fence can put it.
    """
    half_x, half_y = COURT.area_half_extent_m
    if abs(float(pose[0])) <= half_x and abs(float(pose[1])) <= half_y:
        return None
    return (
        f"the car passed through the fence, to ({pose[0]:.2f}, {pose[1]:.2f}) m (the fenced "
        f"area is +-{half_x:.2f} x +-{half_y:.2f} m); the physics is wrong, so the run stopped"
    )


def prepare_scenario(
    scenario: Scenario, *, seed: int | None, hal: str | None, link_corruption: float | None
) -> Scenario:
    """The scenario as it will run: seed, HAL and link corruption overridden, checked.

    ``hal`` None keeps the scenario's own (``[link] hal``), which the returned scenario holds.

    Raises:
        SettingError: an unknown HAL (key ``hal``), or link corruption without the serial link.
    """
    hal = scenario.link.hal if hal is None else hal
    if hal not in HALS:
        raise SettingError(
            f"unknown HAL {hal!r}", key="hal", hint=f"expected one of {', '.join(HALS)}"
        )
    scenario = replace(
        scenario,
        seed=scenario.seed if seed is None else seed,
        link=replace(scenario.link, hal=hal),
    )
    if link_corruption is not None:
        scenario = replace(scenario, link=replace(scenario.link, corruption=link_corruption))
    if not 0.0 <= scenario.link.corruption <= MAX_LINK_CORRUPTION:
        raise SettingError(
            f"link corruption {scenario.link.corruption:g} is beyond what a link can carry",
            key="link_corruption",
            hint=f"at most {MAX_LINK_CORRUPTION:g}",
        )
    if scenario.link.corruption > 0.0 and hal not in ("serial", "avr"):
        raise SettingError(
            "link corruption needs the serial link", key="hal", hint="run with hal 'serial'"
        )
    return scenario


def with_mocap(robot: Robot, world: World, scenario: Scenario, rng: np.random.Generator) -> Robot:
    """The backend's robot, with the twin's motion capture added when the scenario asks."""
    if not scenario.sim.mocap:
        return robot
    mocap = MocapModel(
        rate_hz=scenario.sim.mocap_rate_hz,
        noise_m=scenario.sim.mocap_noise_m,
        noise_rad=scenario.sim.mocap_noise_rad,
    )
    return MocapRobot(robot, world, mocap, rng.spawn(1)[0])


def run_scenario(
    scenario: Scenario,
    make_driver: Callable[[Brief, np.random.Generator], Driver],
    *,
    seed: int | None = None,
    hal: str | None = None,
    link_corruption: float | None = None,
    progress: Callable[[Progress], None] | None = None,
    progress_interval_s: float = 2.0,
    telemetry: Telemetry | None = None,
) -> RunResult:
    """Run ``scenario`` to its duration in the stack's own loop, and judge it.

    Args:
        scenario: what to run.
        make_driver: builds the stack's driver from the scenario's brief (what a real robot is
            told, never the scenario) and the stack's generator.
        seed: overrides the scenario's seed.
        hal: the backend, a key of HALS: "direct" (SimRobot), "serial" or "avr" (firmware in
            the loop: emulator, binary); None: the scenario's own (``[link] hal``).
        link_corruption: overrides the scenario's link corruption (serial only).
        progress: called about every ``progress_interval_s`` of wall time.
        progress_interval_s: wall time between progress calls.
        telemetry: where truth and the estimators' errors are published at each frame (the
            driver publishes its own state there if it was given the same one).
    """
    scenario = prepare_scenario(scenario, seed=seed, hal=hal, link_corruption=link_corruption)
    hal = scenario.link.hal
    rngs = seed_streams(scenario.seed)
    wall_start = time.perf_counter()
    world = World(compile_scene(scenario, rngs[0]), scenario)
    backend = HALS[hal](world, scenario, rngs)
    robot = with_mocap(backend.robot, world, scenario, rngs[1])
    driver = make_driver(scenario.brief(), rngs[2])
    referee = _Referee(scenario, world, driver, telemetry or NullTelemetry(), robot.calibration())
    if progress is not None:
        referee.report_progress(progress, progress_interval_s, wall_start)
    try:
        seen = run_driver(
            robot,
            driver,
            poll_s=min(referee.period_s, MAX_POLL_S),
            until_s=scenario.duration_s,
            should_stop=lambda: referee.failure is not None,
            hooks=referee,
        )
        link, trips = backend.link_report(), backend.watchdog_trips()
    finally:
        backend.close()
    log = referee.recorder.log(
        watchdog_trips=tuple(trips),
        link_cut_s=scenario.link.cut_at_s,
        link=link,
        player_radius_m=world.player_radius_m,
        contacts=world.contacts.episodes,
    )
    log = replace(log, match=referee.match.log())
    return replace(
        _judged(scenario, hal, world, log, seen, link, wall_start), failure=referee.failure
    )


def _judged(
    scenario: Scenario,
    hal: str,
    world: World,
    log: TruthLog,
    seen: LoopResult,
    link: dict[str, Any] | None,
    wall_start: float,
) -> RunResult:
    """The run's metrics and verdicts, from the truth it logged."""
    metrics = compute_metrics(scenario.metrics, log)
    return RunResult(
        scenario=scenario,
        seed=scenario.seed,
        hal=hal,
        sim_time_s=world.time_s,
        wall_time_s=time.perf_counter() - wall_start,
        metrics=metrics,
        verdicts=judge(scenario.criteria, metrics),
        log=log,
        final_pose=world.car_pose(),
        odometry_events=seen.odometry,
        frames=seen.frames,
        link=link,
    )

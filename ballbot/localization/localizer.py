"""The localization as the stack runs it: HAL events in, pose estimates out.

Odometry events are integrated between camera frames; at each frame both estimators move (the
particle filter and, for comparison, plain dead reckoning, the paper's Fig. 6), the court lines
are detected in the left image (below the horizon, outside the robot's own pickup) and the
filter is updated. Everything it believes is published to the telemetry passed in.
"""

from __future__ import annotations

import math

import numpy as np

from ballbot.geometry import Robot, ballbot_robot
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import Event, Odometry, PoseEstimate, StereoFrame
from ballbot.localization.court_model import CourtModel, court_model, half_turn
from ballbot.localization.mcl import MclParams, MonteCarloLocalization
from ballbot.localization.motion import OdometryIntegrator, arc_step
from ballbot.localization.observation import expected_lines, search_top_row
from ballbot.localization.priors import (
    corner_particles,
    corner_start_pose,
    uniform_particles,
    zone_particles,
)
from ballbot.perception.camera import Side, T_robot_from_camera, horizon_row
from ballbot.perception.court_lines import LineDetectorParams, detect_court_lines
from ballbot.perception.self_mask import self_mask
from ballbot.scenario import StartPrior
from ballbot.telemetry import NullTelemetry, Telemetry

PARTICLES = {StartPrior.CORNER: 300, StartPrior.ZONE: 300, StartPrior.UNKNOWN: 5000}
DETECTED_RGB, EXPECTED_RGB = (255, 0, 255), (0, 200, 255)


class DeadReckoning:
    """Odometry alone, from the prior's nominal start (None where the prior has none)."""

    def __init__(self, start: tuple[float, float, float] | None) -> None:
        self.pose = None if start is None else np.array(start, dtype=float)

    def move(self, distance_m: float, turn_rad: float) -> None:
        """Integrate one interval."""
        if self.pose is not None:
            self.pose = arc_step(self.pose, distance_m, turn_rad)


class Localizer:
    """Particle filter plus dead reckoning, fed by HAL events.

    Args:
        prior: what the stack is told about its start.
        rng: all the filter's randomness.
        particles: how many (default by prior: 300 for the corner or the two zones, 5000 for an
            unknown start).
        params: the filter's tuning.
        robot: the robot's geometry (for the self mask).
        model: the court.
        line_params: the line detector's tuning.
        telemetry: where to publish.
    """

    def __init__(
        self,
        prior: StartPrior,
        rng: np.random.Generator,
        *,
        particles: int | None = None,
        params: MclParams | None = None,
        robot: Robot | None = None,
        model: CourtModel | None = None,
        line_params: LineDetectorParams | None = None,
        telemetry: Telemetry | None = None,
    ) -> None:
        self.model = model or court_model()
        self.robot = robot or ballbot_robot()
        self.line_params = line_params or LineDetectorParams()
        self.telemetry = telemetry or NullTelemetry()
        count = particles or PARTICLES[prior]
        draw = {
            StartPrior.CORNER: corner_particles,
            StartPrior.ZONE: zone_particles,
            StartPrior.UNKNOWN: uniform_particles,
        }[prior]
        unknown = prior is StartPrior.UNKNOWN
        # An unknown start keeps the twins and mixes in observation-driven samples all along,
        # and never lets an early fix (perhaps a look-alike place) become the replacements'
        # prior.
        params = params or (
            MclParams(keep_symmetry=True, min_injection=0.02, trust_after_updates=10**9)
            if unknown
            else MclParams()
        )
        initial = draw(count, rng)
        if params.keep_symmetry:
            initial[count // 2 :] = half_turn(initial[: count - count // 2])[: count - count // 2]
        self.filter = MonteCarloLocalization(initial, self.model, rng, params)
        self.dead_reckoning = DeadReckoning(
            corner_start_pose() if prior is StartPrior.CORNER else None
        )
        self._odometry = OdometryIntegrator()
        self._masks: dict[tuple[float, float], np.ndarray] = {}
        self._t_s = 0.0
        self.frames = 0
        self.telemetry.court_lines(self.model.segments_m)

    def on_event(self, event: Event, calibration: RigCalibration) -> None:
        """Take one HAL event."""
        self._t_s = event.t_s
        if isinstance(event, Odometry):
            self._odometry.add(event.t_s, event.distance_m, event.yaw_rate_radps)
        elif isinstance(event, StereoFrame):
            self._on_frame(event, calibration)

    def estimates(self) -> dict[str, PoseEstimate]:
        """The particle filter's ("mcl") and dead reckoning's ("odometry") beliefs."""
        estimate = self.filter.estimate()
        mcl = PoseEstimate(
            t_s=self._t_s,
            pose=None if estimate.pose is None else tuple(float(c) for c in estimate.pose),
            localized=estimate.localized,
            n_modes=estimate.n_modes,
        )
        dr = self.dead_reckoning.pose
        odometry = PoseEstimate(
            t_s=self._t_s,
            pose=None if dr is None else tuple(float(c) for c in dr),
            localized=dr is not None,
        )
        return {"mcl": mcl, "odometry": odometry}

    def _on_frame(self, frame: StereoFrame, calibration: RigCalibration) -> None:
        distance, turn = self._odometry.take()
        self.filter.predict(distance, turn)
        self.dead_reckoning.move(distance, turn)
        intrinsics = calibration.left
        camera = T_robot_from_camera(calibration, frame.pan_rad, frame.tilt_rad, Side.LEFT)
        # Search the rows the model compares (ground within max_depth_m), never above the
        # horizon's margin.
        top = search_top_row(camera, intrinsics, self.filter.params.observation)
        horizon = horizon_row(intrinsics, frame.tilt_rad)
        segments = detect_court_lines(
            frame.left,
            self.line_params,
            horizon_row=max(horizon, top - self.line_params.horizon_margin_px),
            ignore=self._mask(calibration, frame.pan_rad, frame.tilt_rad),
        )
        self.filter.update(segments, camera, intrinsics)
        self.frames += 1
        self._publish(frame, segments, camera, calibration)

    def _mask(self, calibration: RigCalibration, pan: float, tilt: float) -> np.ndarray:
        key = (round(pan, 3), round(tilt, 3))
        if key not in self._masks:
            self._masks[key] = self_mask(self.robot, calibration, pan, tilt, Side.LEFT)
        return self._masks[key]

    def _publish(
        self, frame: StereoFrame, segments: np.ndarray, camera: np.ndarray, calibration
    ) -> None:
        t = self.telemetry
        t.set_time(frame.t_s)
        estimate = self.filter.estimate()
        t.particles(self.filter.particles, self.filter.weights)
        if estimate.pose is not None:
            t.pose("mcl", estimate.pose, estimate.covariance)
        if self.dead_reckoning.pose is not None:
            t.pose("odometry", self.dead_reckoning.pose)
        t.image("camera/left", frame.left)
        t.image_segments("camera/left/detected", segments, DETECTED_RGB)
        for index, mode in enumerate(estimate.modes[:3]):
            expected = expected_lines(
                mode.pose[None],
                self.model,
                camera,
                calibration.left,
                self.filter.params.observation,
            )
            t.image_segments(f"camera/left/expected_{index}", expected.segments, EXPECTED_RGB)
        t.scalar("series/ess", estimate.ess)
        t.scalar("series/modes", float(estimate.n_modes))
        t.scalar("series/localized", float(estimate.localized))
        if estimate.injected:
            t.text(f"injected {estimate.injected} particles from the lines seen")


def heading_error_rad(a: float, b: float) -> float:
    """|a - b| wrapped into [0, pi]."""
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)

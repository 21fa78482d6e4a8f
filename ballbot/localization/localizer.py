"""The localization as the stack runs it: HAL events in, pose estimates out.

Odometry events are integrated between camera frames; at each frame both estimators move (the
particle filter and, for comparison, plain dead reckoning, the paper's Fig. 6), the court lines
are detected in the left image (below the horizon, outside the robot's own pickup) and the
filter is updated. Everything it believes is published to the telemetry passed in.

The filter is updated only once the robot has moved a little (``UpdatePolicy``), the camera has
turned, or a second has gone by: a robot standing still sees the same image again and again, and
taking each as new evidence makes the filter ever surer of whatever a passing player or a
look-alike line suggests (ROS AMCL's update_min_d and update_min_a, for the same reason). The
estimates include the odometry since the last update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballbot.geometry import Robot, ballbot_robot
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import Estimator, Event, Odometry, PoseEstimate, StereoFrame
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.localization.court_model import CourtModel, court_model, half_turn
from ballbot.localization.mcl import MclParams, MonteCarloLocalization
from ballbot.localization.motion import OdometryIntegrator, Travel, arc_step
from ballbot.localization.net_band import BandParams, band_segments
from ballbot.localization.observation import expected_lines, search_top_row
from ballbot.localization.priors import (
    KNOWN_POSE_PRIORS,
    StartPrior,
    corner_particles,
    corner_start_pose,
    pose_particles,
    uniform_particles,
    zone_particles,
)
from ballbot.perception.camera import horizon_row
from ballbot.perception.court_lines import (
    LineDetectorParams,
    line_mask,
    lines_in_mask,
    search_first_row,
)
from ballbot.perception.foreground import (
    ForegroundParams,
    LineGate,
    foreground_mask,
    gate_lines,
    ground_view,
)
from ballbot.perception.self_mask import self_mask
from ballbot.telemetry import NullTelemetry, Telemetry

PARTICLES = {
    StartPrior.CORNER: 300,
    StartPrior.PARKED: 300,
    StartPrior.ZONE: 300,
    StartPrior.UNKNOWN: 5000,
}
DETECTED_RGB, EXPECTED_RGB = (255, 0, 255), (0, 200, 255)
SHOWN_MODES = 3  # the lines the heaviest modes expect are published, this many


class DeadReckoning:
    """Odometry alone, from the prior's nominal start (None where the prior has none)."""

    def __init__(self, start: tuple[float, float, float] | None) -> None:
        self.pose = None if start is None else np.array(start, dtype=float)

    def move(self, distance_m: float, turn_rad: float) -> None:
        """Integrate one interval."""
        if self.pose is not None:
            self.pose = arc_step(self.pose, distance_m, turn_rad)


@dataclass(frozen=True, slots=True, kw_only=True)
class UpdatePolicy:
    """When a camera frame updates the filter.

    Attributes:
        min_distance_m: after driving this far since the last update ...
        min_turn_rad: ... or turning this much ...
        stationary_s: ... or this long after it (standing still); and whenever the mount moves.
    """

    min_distance_m: float = 0.03
    min_turn_rad: float = math.radians(2.0)
    stationary_s: float = 1.0


class Localizer:
    """Particle filter plus dead reckoning, fed by HAL events.

    Args:
        prior: what the stack is told about its start.
        rng: all the filter's randomness.
        parked_at: the parking spot (x_m, y_m, theta_rad), for ``StartPrior.PARKED``.
        prior_spread: (position_std_m, heading_std_rad) about a known start (corner, parked);
            None: the prior's default (placed by hand: 0.3 m, 8 degrees).
        particles: how many (default by prior: 300 for the corner, the parking spot or the two
            zones, 5000 for an unknown start).
        params: the filter's tuning.
        policy: when frames update the filter.
        robot: the robot's geometry (for the self mask).
        model: the court.
        line_params: the line detector's tuning.
        foreground: the foreground mask's tuning (what stands on the court: the occluders).
        gate: which detected lines count as evidence.
        telemetry: where to publish.
    """

    def __init__(
        self,
        prior: StartPrior,
        rng: np.random.Generator,
        *,
        parked_at: tuple[float, float, float] | None = None,
        prior_spread: tuple[float, float] | None = None,
        particles: int | None = None,
        params: MclParams | None = None,
        policy: UpdatePolicy | None = None,
        robot: Robot | None = None,
        model: CourtModel | None = None,
        line_params: LineDetectorParams | None = None,
        foreground: ForegroundParams | None = None,
        gate: LineGate | None = None,
        telemetry: Telemetry | None = None,
    ) -> None:
        self.model = model or court_model()
        self.foreground = foreground or ForegroundParams()
        self.gate = gate or LineGate()
        self.robot = robot or ballbot_robot()
        self.line_params = line_params or LineDetectorParams()
        self.telemetry = telemetry or NullTelemetry()
        if (prior is StartPrior.PARKED) != (parked_at is not None):
            raise ValueError(f"parked_at goes with the parked prior (prior {prior.value})")
        start = corner_start_pose() if prior is StartPrior.CORNER else parked_at
        if prior_spread is not None and prior not in KNOWN_POSE_PRIORS:
            raise ValueError(f"a spread goes with a known start, not the {prior.value} prior")
        self.filter = _start_filter(
            prior, rng, start, particles or PARTICLES[prior], params, self.model, prior_spread
        )
        self.dead_reckoning = DeadReckoning(start)
        self.policy = policy or UpdatePolicy()
        self._odometry = OdometryIntegrator()
        self._pending = Travel(0.0, 0.0)  # odometry of skipped frames, not yet in the filter
        self._last_update: tuple[float, float, float] | None = None  # t_s, pan, tilt
        self._masks: dict[tuple[float, float], np.ndarray] = {}
        self._t_s = 0.0
        self.updates = 0  # frames that updated the filter
        self.telemetry.court_lines(self.model.segments_m)

    def on_event(self, event: Event, calibration: RigCalibration) -> None:
        """Take one HAL event."""
        self._t_s = event.t_s
        if isinstance(event, Odometry):
            self._odometry.add(event.t_s, event.distance_m, event.yaw_rate_radps, event.speed_mps)
        elif isinstance(event, StereoFrame):
            self._on_frame(event, calibration)

    def estimates(self) -> dict[Estimator, PoseEstimate]:
        """The particle filter's and dead reckoning's beliefs."""
        estimate = self.filter.estimate()
        since_frame = self._odometry.peek()
        unseen = (
            self._pending.distance_m + since_frame.distance_m,
            self._pending.turn_rad + since_frame.turn_rad,
        )
        mcl = PoseEstimate(
            t_s=self._t_s,
            pose=None if estimate.pose is None else _moved(estimate.pose, unseen),
            localized=estimate.localized,
            n_modes=estimate.n_modes,
            quality=estimate.quality,
        )
        dr = self.dead_reckoning.pose
        odometry = PoseEstimate(
            t_s=self._t_s,
            pose=None if dr is None else _moved(dr, since_frame[:2]),
            localized=dr is not None,
        )
        return {Estimator.MCL: mcl, Estimator.ODOMETRY: odometry}

    def _on_frame(self, frame: StereoFrame, calibration: RigCalibration) -> None:
        # The image is of the frame's time: carry the odometry on to it (between readings,
        # and across readings lost on the link).
        self._odometry.bridge_to(frame.t_s)
        step = self._odometry.take()
        self.dead_reckoning.move(step.distance_m, step.turn_rad)
        travel = Travel(*(a + b for a, b in zip(self._pending, step, strict=True)))
        if not self._due(frame, travel.distance_m, travel.turn_rad):
            self._pending = travel
            return
        self._pending = Travel(0.0, 0.0)
        pan_rad = 0.0 if self._last_update is None else frame.pan_rad - self._last_update[1]
        self._last_update = (frame.t_s, frame.pan_rad, frame.tilt_rad)
        self.filter.predict(travel.distance_m, travel.turn_rad, travel.gap_s)
        self.filter.panned(pan_rad)  # a car holding still, its mount sweeping, sees new views
        intrinsics = calibration.left
        camera = T_robot_from_camera(calibration, frame.pan_rad, frame.tilt_rad, Side.LEFT)
        # Search the rows the model compares (ground within max_depth_m), never above the
        # horizon's margin.
        top = search_top_row(camera, intrinsics, self.filter.params.observation)
        horizon = horizon_row(intrinsics, frame.tilt_rad)
        ignore = self._mask(calibration, frame.pan_rad, frame.tilt_rad)
        first = search_first_row(
            self.line_params, max(horizon, top - self.line_params.horizon_margin_px)
        )
        stripes = line_mask(frame.left, self.line_params, first, ignore)
        # What stands on the court is looked for from the horizon down: a person just beyond
        # the searched ground has their feet in it. The surface map too, if the net is used.
        looked = (frame.left, search_first_row(self.line_params, horizon), self.foreground)
        ground = None
        if self.filter.params.net is None:
            occluders = foreground_mask(*looked, ignore=ignore, paint=stripes > 0)
        else:
            ground = ground_view(*looked, ignore=ignore, paint=stripes > 0)
            occluders = ground.foreground
        segments = lines_in_mask(stripes, self.line_params)
        segments = segments[gate_lines(segments, occluders, self.gate)]
        band = None
        if self.filter.looks_for_band:  # the net's white band, above the horizon
            band = band_segments(frame.left, horizon, self.line_params, self.filter.params.band)
        self.filter.update(
            segments, camera, intrinsics, occluders, t_s=frame.t_s, ground=ground, band=band
        )
        self.updates += 1
        if not isinstance(self.telemetry, NullTelemetry):  # drawing the modes' lines costs
            self._publish(frame, segments, camera, calibration)

    def _due(self, frame: StereoFrame, distance_m: float, turn_rad: float) -> bool:
        """Whether this frame updates the filter (see ``UpdatePolicy``)."""
        if self._last_update is None:
            return True
        t_s, pan, tilt = self._last_update
        p = self.policy
        return (
            abs(distance_m) >= p.min_distance_m
            or abs(turn_rad) >= p.min_turn_rad
            or frame.t_s - t_s >= p.stationary_s
            or abs(frame.pan_rad - pan) > 1e-3
            or abs(frame.tilt_rad - tilt) > 1e-3
        )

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
            t.pose(Estimator.MCL, estimate.pose, estimate.covariance)
        if self.dead_reckoning.pose is not None:
            t.pose(Estimator.ODOMETRY, self.dead_reckoning.pose)
        t.image("camera/left", frame.left)
        t.image_segments("camera/left/detected", segments, DETECTED_RGB)
        for index in range(SHOWN_MODES):  # an empty set clears a mode that has gone
            segments = np.zeros((0, 4))
            if index < len(estimate.modes):
                segments = expected_lines(
                    estimate.modes[index].pose[None],
                    self.model,
                    camera,
                    calibration.left,
                    self.filter.params.observation,
                ).segments
            t.image_segments(f"camera/left/expected_{index}", segments, EXPECTED_RGB)
        t.scalar("series/ess_particles", estimate.ess)
        t.scalar("series/modes_count", float(estimate.n_modes))
        t.scalar("series/localized_flag", float(estimate.localized))
        t.state("localization/fix", "localized" if estimate.localized else "lost")
        if estimate.quality is not None:
            t.scalar("series/quality_fraction", estimate.quality)
        if estimate.injected:
            t.text(f"localizer: injected {estimate.injected} particles from the lines seen")


def _start_filter(
    prior: StartPrior,
    rng: np.random.Generator,
    start: tuple[float, float, float] | None,
    count: int,
    params: MclParams | None,
    model: CourtModel,
    spread: tuple[float, float] | None = None,
) -> MonteCarloLocalization:
    """The filter with its prior's particles.

    ``start``: the prior's nominal pose, if any; ``spread``: a known start's (position_std_m,
    heading_std_rad), None: the default.
    """
    known = (lambda n, rng: pose_particles(n, rng, start, *spread)) if spread else None
    draw = {
        StartPrior.CORNER: known or corner_particles,
        StartPrior.PARKED: known or (lambda n, rng: pose_particles(n, rng, start)),
        StartPrior.ZONE: zone_particles,
        StartPrior.UNKNOWN: uniform_particles,
    }[prior]
    unknown = prior is StartPrior.UNKNOWN
    # An unknown start keeps the twins and mixes in observation-driven samples while it
    # searches, and never lets an early fix (perhaps a look-alike place) become the
    # replacements' prior; its fix is earned, never assumed.
    params = params or (
        MclParams(
            keep_symmetry=True, min_injection=0.02, trust_after_updates=10**9, band=BandParams()
        )
        if unknown
        else MclParams(band=BandParams(while_tracking=False))
    )
    initial = draw(count, rng)
    if params.keep_symmetry:
        initial[count // 2 :] = half_turn(initial[: count - count // 2])[: count - count // 2]
    return MonteCarloLocalization(
        initial,
        model,
        rng,
        params,
        anchor=None if start is None else np.array(start),
        earned=not unknown,
    )


def _moved(pose: np.ndarray, odometry: tuple[float, float]) -> tuple[float, float, float]:
    """A pose carried on by odometry (distance_m, turn_rad) not yet in it."""
    x, y, theta = arc_step(np.asarray(pose, dtype=float), odometry[0], odometry[1])
    return (float(x), float(y), float(theta))


def heading_error_rad(a: float, b: float) -> float:
    """|a - b| wrapped into [0, pi]."""
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)

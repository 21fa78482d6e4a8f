"""What the cameras see standing on the court, kept in the cost map; and what to do about it.

``ObstacleWatch`` runs the stereo obstacle detector on each frame, places what it finds on the
court through the driver's pose estimate, tracks it (``ObstacleTracker``) and keeps the cost
map's live layer equal to the confirmed tracks (``ObstacleLayer``). What the map holds for good
(the fence and past it, the net, its posts) is not looked for again. Each sighting says whether
the blob was seen whole and lower than a person (``seen_low``: its top below ``TALL_M`` where the
view reaches higher): a track so seen, and never taller, is a thing, kept a smaller margin from.

``Avoidance`` is the driver's policy when the layer blocks its path, a pause or a detour,
whichever is cheaper:

- a standing obstacle on the rest of the path, seen from afar: replan now (a detour), before the
  follower has to stop for it;
- the follower stopped for an obstacle: if everything in the way walks, wait for it to walk off
  (the layer predicts when) unless the detour's extra length at cruise speed is quicker; a
  standing one is driven round;
- an obstacle gone from a path planned round it: plan again, and take the new path if it is
  shorter by ``better_m`` (the direct way again).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.control.reference import Reference
from ballbot.geometry import Robot
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.obstacle_tracker import InView, ObstacleTracker, Sighting, TrackerParams
from ballbot.perception.obstacles import ObstacleDetector, ObstacleParams
from ballbot.planning.costmap import CostMap
from ballbot.planning.obstacle_layer import LayerParams, ObstacleLayer
from ballbot.planning.results import Path, PlanResult
from ballbot.telemetry import Level, NullTelemetry, Telemetry

KNOWN_M = 0.3  # a point this near the fence, the net or a post is that
# A track is missed only where a frame shows it well: this far inside the view's edges, and
# from where the pickup stops hiding a player's legs (disparities under 64) to 5.5 m.
VIEW_MARGIN_RAD = math.radians(5.0)
VIEW_RANGE_M = (1.0, 5.5)
EDGE_PX = 2  # a blob this near the image's side ran off it
# A person stands taller than this (a bench's back is at 0.9 m); a blob whose top is lower,
# where the view reaches this much above its top at its range, was seen whole: it is low.
TALL_M = 1.2
VIEW_ROOM_M = 0.25


class ObstacleWatch:
    """Stereo obstacles into the cost map's live layer (see the module docstring).

    Args:
        costmap: the planner's map (its ``seen/`` obstacles are this watch's).
        robot: the footprint; its pickup is masked out of the images.
        detector: the detector's thresholds.
        tracker: the tracker's.
        layer: the inflation and prediction.
        telemetry: where the obstacles are shown.
    """

    def __init__(
        self,
        costmap: CostMap,
        robot: Robot,
        *,
        detector: ObstacleParams | None = None,
        tracker: TrackerParams | None = None,
        layer: LayerParams | None = None,
        telemetry: Telemetry | None = None,
    ) -> None:
        self.costmap, self.robot = costmap, robot
        self.layer = ObstacleLayer(costmap, layer)
        self.tracker = ObstacleTracker(tracker)
        self._detector_params = detector
        self._detector: ObstacleDetector | None = None
        self._rig: RigCalibration | None = None
        self.telemetry = telemetry or NullTelemetry()
        self.frames = 0  # frames looked at
        self.bad_frames = 0  # frames of the wrong size, dropped

    def known(self, xy_m: np.ndarray) -> np.ndarray:
        """Whether court points lie on what the map holds for good (or past the fence)."""
        return self.costmap.static_distance_at(xy_m) < KNOWN_M

    def on_frame(self, frame: StereoFrame, rig: RigCalibration, pose: np.ndarray | None) -> bool:
        """Look at one pair taken at ``pose``; True if the map changed.

        Without a pose (None) nothing can be placed: the tracks only age.
        """
        if pose is None:
            return self.on_time(frame.t_s)
        if self._detector is None or not _same_rig(rig, self._rig):
            self._detector = ObstacleDetector(rig, self._detector_params, self.robot)
            self._rig = rig
        try:
            detection = self._detector.detect(
                frame.left, frame.right, frame.pan_rad, frame.tilt_rad,
                pose_court=pose, known=self.known,
            )  # fmt: skip
        except ValueError as error:
            self.bad_frames += 1
            self.telemetry.text(
                f"obstacles: frame at {frame.t_s:.2f} s dropped: {error}", Level.WARN
            )
            return self.on_time(frame.t_s)
        self.frames += 1
        camera = T_court_from_camera(pose, rig, frame.pan_rad, frame.tilt_rad, Side.LEFT)
        width = self._detector.rectified.width_px
        sightings = [
            Sighting(
                centre_m=o.court_m,
                width_m=o.width_m,
                camera_m=camera[:2, 3],
                cut=o.columns[0] <= EDGE_PX or o.columns[1] >= width - 1 - EDGE_PX,
                low=seen_low(o.top_m, view_top_m(camera, rig, o.range_m)),
            )
            for o in detection.obstacles
            if o.court_m is not None
        ]
        self.tracker.update(frame.t_s, sightings, self._in_view(camera, rig))
        return self._sync((np.asarray(pose, dtype=float), self.robot))

    def _in_view(self, camera: np.ndarray, rig: RigCalibration) -> InView:
        """Which court places this frame shows well.

        Within the view's width less ``VIEW_MARGIN_RAD`` either side, and within
        ``VIEW_RANGE_M``.
        """
        axis = camera[:2, 2]
        heading = tm.arctan2(axis[1], axis[0])
        half = tm.arctan2(rig.left.cx_px, rig.left.fx_px) - VIEW_MARGIN_RAD

        def in_view(places: np.ndarray) -> np.ndarray:
            d = np.asarray(places, dtype=float).reshape(-1, 2) - camera[:2, 3]
            bearing = np.abs(
                np.remainder(tm.arctan2(d[:, 1], d[:, 0]) - heading + np.pi, 2 * np.pi) - np.pi
            )
            distance = tm.hypot(d[:, 0], d[:, 1])
            return (bearing <= half) & (distance >= VIEW_RANGE_M[0]) & (distance <= VIEW_RANGE_M[1])

        return in_view

    def on_time(self, t_s: float) -> bool:
        """Forget what has not been seen for the tracker's lifetime; True if the map changed.

        Between frames the tracks do not move: the map changes only if one is forgotten.
        """
        before = len(self.tracker.tracks)
        self.tracker.forget(t_s)
        return len(self.tracker.tracks) != before and self._sync()

    def _sync(self, car: tuple[np.ndarray, Robot] | None = None) -> bool:
        changed = self.layer.sync(self.tracker.confirmed(), car)
        if changed and not isinstance(self.telemetry, NullTelemetry):
            self.telemetry.outlines("obstacles", self.layer.outlines())
        return changed


def view_top_m(camera: np.ndarray, rig: RigCalibration, range_m: float) -> float:
    """How high the left image's top row reaches at ``range_m`` from the camera (court frame).

    ``camera``: T_court_from_camera of the left camera. The top row's centre ray, (0, -cy/fy,
    1) in the camera's frame (x right, y down, z ahead), met at that horizontal distance.
    """
    ray = camera[:3, 2] - (rig.left.cy_px / rig.left.fy_px) * camera[:3, 1]  # no @: issue 19
    return float(camera[2, 3] + range_m * ray[2] / max(float(tm.hypot(ray[0], ray[1])), 1e-9))


def seen_low(top_m: float, view_m: float) -> bool | None:
    """``Sighting.low`` of a blob whose highest points are ``top_m`` up.

    ``view_m``: how high the view reaches at its range (``view_top_m``). Tall (False) from
    ``TALL_M``; low (True) where the view reaches ``VIEW_ROOM_M`` above its top; else None
    (the view may have cut it: a player at 2.4 m reads 0.8 m, the view's top there).
    """
    if top_m >= TALL_M:
        return False
    if view_m >= top_m + VIEW_ROOM_M:
        return True
    return None


def _same_rig(a: RigCalibration, b: RigCalibration | None) -> bool:
    """Whether two calibrations are the same (a HAL may hand out a new object each time)."""
    if b is None:
        return False
    if a is b:
        return True
    arrays = ("pan_joint_in_robot_m", "tilt_joint_in_pan_m", "T_tilt_from_left", "stereo_R")
    cameras = [(a.left, b.left), (a.right, b.right)]
    return all(
        np.array_equal(getattr(a, n), getattr(b, n)) for n in (*arrays, "stereo_T_m")
    ) and all(
        np.array_equal(x.camera_matrix, y.camera_matrix)
        and np.array_equal(x.distortion, y.distortion)
        and (x.width_px, x.height_px) == (y.width_px, y.height_px)
        for x, y in cameras
    )


class Action(enum.Enum):
    """What the avoidance policy says to do."""

    GO = "go"  # nothing to do (or: wait, stopped, for what is in the way to walk off)
    DETOUR = "detour"  # plan round what is in the way, and drive that
    SHORTER = "shorter"  # plan again, and drive that if it is shorter


@dataclass(frozen=True, slots=True, kw_only=True)
class AvoidParams:
    """The pause-or-detour policy's settings.

    Attributes:
        max_wait_s: never wait longer than this for a walker.
        better_m: a new path must be this much shorter to replace the one driven.
        look_ahead_m: standing obstacles this far along the rest of the path are planned round
            before the follower meets them.
        blocked_m: the stretch of path ahead whose blockers stop the follower.
        core_m: a standing obstacle is planned round when the path ahead passes within its
            drawn radius less this (a drawn disc that moves a few centimetres, as a standing
            player's estimate does, does not make a new path every frame).
        shorter_every_s: how often a shorter way may be looked for.
    """

    max_wait_s: float = 4.0
    better_m: float = 0.25
    look_ahead_m: float = 8.0
    blocked_m: float = 2.0
    core_m: float = 0.15
    shorter_every_s: float = 0.5


class Avoidance:
    """The pause-or-detour choice (see the module docstring), over one watch's layer."""

    def __init__(self, watch: ObstacleWatch, params: AvoidParams | None = None) -> None:
        self.watch = watch
        self.params = params or AvoidParams()
        self.waits = 0  # times it chose to wait
        self._round = False  # the path driven was planned with seen obstacles in the map
        self._relaxations = 0  # the map's relaxations then (or at the last look for a shorter)
        self._next_shorter_s = -math.inf

    def planned(self) -> None:
        """A new path is driven: note what it was planned round."""
        self._round = bool(self.watch.layer.drawn)
        self._relaxations = self.watch.costmap.relaxations

    def ahead(self, ref: Reference, progress_m: float, reach_m: float) -> np.ndarray:
        """The reference's poses from ``progress_m`` on, as far as ``reach_m`` (every 8 cm)."""
        keep = (ref.s_m >= progress_m) & (ref.s_m <= progress_m + reach_m)
        return ref.poses[keep][::4]

    def on_change(self, ref: Reference, progress_m: float, t_s: float) -> Action:
        """The layer changed: what to do about the path driven.

        A standing obstacle on the rest of the path, or a walker whose way passes the car, is
        planned round now; one planned round that has gone or moved may have freed a shorter
        way (looked for at most every ``shorter_every_s``).
        """
        layer, robot = self.watch.layer, self.watch.robot
        ahead = self.ahead(ref, progress_m, self.params.look_ahead_m)
        blockers = layer.blockers(ahead, robot, shrink_m=self.params.core_m)
        if any(not layer.moving(t) or layer.coming_at(t) for t in blockers):
            return Action.DETOUR
        relaxed = self.watch.costmap.relaxations != self._relaxations
        if self._round and relaxed and t_s >= self._next_shorter_s:
            self._relaxations = self.watch.costmap.relaxations
            self._next_shorter_s = t_s + self.params.shorter_every_s
            return Action.SHORTER
        return Action.GO

    def blocked_by_seen(self, ref: Reference | None, progress_m: float) -> bool:
        """Whether something the cameras saw is on the next ``blocked_m`` of the path."""
        if ref is None:
            return False
        ahead = self.ahead(ref, progress_m, self.params.blocked_m)
        return bool(self.watch.layer.blockers(ahead, self.watch.robot))

    def when_blocked(
        self,
        ref: Reference,
        progress_m: float,
        search: Callable[[], PlanResult],
        waited_s: float,
        cruise_mps: float,
    ) -> tuple[Action, PlanResult]:
        """Stopped for something seen: wait (``GO``) or drive the detour ``search`` finds.

        Waiting wins while what is in the way walks and walks off sooner (the layer predicts
        when) than the detour's extra length takes at cruise speed, and never past
        ``max_wait_s``; a standing obstacle is driven round. With no detour, it waits.
        """
        result = search()
        ahead = self.ahead(ref, progress_m, self.params.blocked_m)
        wait = self.watch.layer.wait_s(ahead, self.watch.robot)
        if result.path is None:
            self.waits += 1
            return Action.GO, result
        detour_s = (result.path.length_m - (ref.length_m - progress_m)) / cruise_mps
        if waited_s + wait <= self.params.max_wait_s and wait <= detour_s:
            self.waits += 1
            return Action.GO, result
        return Action.DETOUR, result

    def shorter(self, path: Path, ref: Reference, progress_m: float) -> bool:
        """Whether ``path`` beats the rest of ``ref`` by ``better_m``."""
        return path.length_m < ref.length_m - progress_m - self.params.better_m

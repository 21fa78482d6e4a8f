"""Obstacles seen in stereo: what stands above the ground, as blobs with range, width and bearing.

One frame's steps (``ObstacleDetector.detect``):

1. dense disparity of the rectified pair (``disparity.StereoMatcher``, StereoSGBM);
2. the ground: the v-disparity line fitted near where the calibration and the mount's angles
   put it (``ground.fit_ground``), which also checks the mount's tilt;
3. each pixel's height above that ground, h (1 - d_g / d); the pixels between ``min_height_m``
   (well above a ball, 6.7 cm, and a stone) and ``max_height_m`` (above a person), nearer than
   ``max_range_m``, off the robot's own pickup (``self_mask``), are obstacle pixels;
4. the obstacle pixels' u-disparity image (counts per column and disparity): a column of an
   obstacle at disparity d holds many pixels at that d, the ground's few; cells holding at least
   the pixels that ``min_extent_m`` of height spans at that range are kept, and their connected
   components are the blobs;
5. each blob's pixels as points on the ground plane of the robot frame: its centre, its range
   and bearing from the camera, its width across the line of sight, its top.

With the pose estimate, each blob is also put on the court, and the points of things the map
already holds (the net, its posts, the fence and whatever is past it: ``known``) are left out
before the blobs are formed, so the net is not an obstacle twice.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.geometry import Robot, ballbot_robot
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.rig_frames import Side, T_court_from_robot, T_robot_from_camera
from ballbot.perception.disparity import MatcherParams, StereoMatcher
from ballbot.perception.ground import GroundFit, expected_ground, fit_ground, v_disparity
from ballbot.perception.self_mask import self_mask


@dataclass(frozen=True, slots=True, kw_only=True)
class ObstacleParams:
    """What counts as an obstacle.

    Attributes:
        matcher: the disparity's settings.
        min_height_m: lower points are ground, balls or stones.
        max_height_m: higher points are not an obstacle on the ground (a fence's top, trees).
        max_range_m: farther points are left to later frames (6 m: 7 px of disparity, where
            half a pixel is 7% of the range).
        min_extent_m: a u-disparity cell is an obstacle's when it holds the rows this much
            height spans at its range ...
        min_cells: ... at least this many.
        min_pixels: a blob has at least this many pixels.
        mask_margin_px: the pickup's mask grown by this.
        merge_m: blobs whose centres on the ground are nearer than this are one obstacle (a
            player's legs 0.24 m apart; two players side by side are 0.5 m or more).
        disparity_std_px: a disparity's error (its standard deviation) ...
        known_sigmas: ... of which this many along a point's line of sight reaching what the
            map holds make the point that thing.
        bearing_bin_rad: lines of sight to the map's things are marched in bins this wide ...
        march_m: ... in steps this long.
    """

    matcher: MatcherParams = field(default_factory=MatcherParams)
    min_height_m: float = 0.15
    max_height_m: float = 2.2
    max_range_m: float = 6.5
    min_extent_m: float = 0.12
    min_cells: int = 5
    min_pixels: int = 40
    mask_margin_px: int = 4
    merge_m: float = 0.45
    disparity_std_px: float = 0.5
    known_sigmas: float = 3.0
    bearing_bin_rad: float = 0.01
    march_m: float = 0.1


@dataclass(frozen=True, slots=True, kw_only=True)
class Obstacle:
    """One blob of points standing above the ground, in the robot frame.

    Attributes:
        centre_m: (2,) the centre of its points on the ground, robot frame (x forward, y left).
        range_m: the horizontal distance from the (left) camera to that centre.
        bearing_rad: its direction from the camera, robot frame (0: straight ahead).
        width_m: its extent across the line of sight.
        top_m: the height of its highest points seen (the view may cut it).
        pixels: how many pixels it holds.
        columns: (u0, u1) its first and last image column.
        disparity_px: its median disparity.
        court_m: (2,) its centre on the court, through the pose estimate (None without one).
    """

    centre_m: np.ndarray
    range_m: float
    bearing_rad: float
    width_m: float
    top_m: float
    pixels: int
    columns: tuple[int, int]
    disparity_px: float
    court_m: np.ndarray | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Detection:
    """What one frame showed: the disparity, the ground and the obstacles (robot frame).

    Attributes:
        disparity: (H, W) rectified left disparity (0: none).
        obstacle_mask: (H, W) bool, the obstacle pixels.
        ground: the v-disparity fit.
        obstacles: the blobs, nearest first.
    """

    disparity: np.ndarray
    obstacle_mask: np.ndarray
    ground: GroundFit
    obstacles: list[Obstacle]


Known = Callable[[np.ndarray], np.ndarray]  # (N, 2) court points -> (N,) already in the map


class ObstacleDetector:
    """Finds obstacles in stereo pairs of one rig (see the module docstring).

    Args:
        rig: the stereo calibration.
        params: thresholds.
        robot: its pickup is masked out of the images.
    """

    def __init__(
        self,
        rig: RigCalibration,
        params: ObstacleParams | None = None,
        robot: Robot | None = None,
    ) -> None:
        self.rig = rig
        self.params = params or ObstacleParams()
        self.robot = robot or ballbot_robot()
        self.matcher = StereoMatcher(rig, self.params.matcher)
        self.rectified = self.matcher.rectified
        self._masks: dict[tuple[float, float], np.ndarray] = {}
        rect = self.rectified
        v, u = np.mgrid[0 : rect.height_px, 0 : rect.width_px]
        self._u, self._v = u.astype(np.float32), v.astype(np.float32)

    def T_robot_from_rect(self, pan_rad: float, tilt_rad: float) -> np.ndarray:
        """The rectified left camera's frame in the robot frame."""
        t = T_robot_from_camera(self.rig, pan_rad, tilt_rad, Side.LEFT).copy()
        t[:3, :3] = pr.matmul(t[:3, :3], self.rectified.R_rect_from_left.T)
        return t

    def _mask(self, pan_rad: float, tilt_rad: float) -> np.ndarray:
        key = (round(pan_rad, 3), round(tilt_rad, 3))
        if key not in self._masks:
            if len(self._masks) > 64:
                self._masks.clear()
            mask = self_mask(
                self.robot, self.rig, *key, Side.LEFT, margin_px=self.params.mask_margin_px
            )
            self._masks[key] = self.matcher.rectify_mask(mask)
        return self._masks[key]

    def detect(
        self,
        left: np.ndarray,
        right: np.ndarray,
        pan_rad: float,
        tilt_rad: float,
        *,
        pose_court: np.ndarray | None = None,
        known: Known | None = None,
    ) -> Detection:
        """The obstacles in one stereo pair, taken at these mount angles.

        With ``pose_court`` (the estimate when the pair was taken) each obstacle gets its place
        on the court, and the points ``known`` says the map already holds are left out first.

        Raises:
            ValueError: images of another size than the calibration's.
        """
        p, rect = self.params, self.rectified
        disparity = self.matcher.disparity(left, right)
        valid = (disparity > 0.0) & ~self._mask(pan_rad, tilt_rad)
        t_robot = self.T_robot_from_rect(pan_rad, tilt_rad)
        ground = fit_ground(
            rect,
            v_disparity(disparity, p.matcher.num_disparities, valid),
            expected_ground(rect, t_robot),
        )
        plane = ground.used
        with np.errstate(divide="ignore", invalid="ignore"):
            height = plane.height_m * (1.0 - plane.disparity_px(rect, self._u, self._v) / disparity)
        near = disparity >= rect.disparity_px(p.max_range_m)
        standing = valid & near & (height >= p.min_height_m) & (height <= p.max_height_m)
        v_idx, u_idx = np.nonzero(standing)
        d = disparity[v_idx, u_idx]
        rays = rect.rays(u_idx, v_idx) * rect.depth_m(d)[:, None]
        points = pr.matmul(rays, t_robot[:3, :3].T) + t_robot[:3, 3]
        court = None
        if pose_court is not None:
            t_court = T_court_from_robot(np.asarray(pose_court, dtype=float))
            court = pr.matmul(points[:, :2], t_court[:2, :2].T) + t_court[:2, 3]
            if known is not None and len(court):
                camera = pr.matmul(t_court[:2, :2], t_robot[:2, 3]) + t_court[:2, 3]
                fresh = ~self._on_or_behind_known(court, camera, d, known)
                standing[v_idx[~fresh], u_idx[~fresh]] = False
                v_idx, u_idx, d, points, court = (
                    a[fresh] for a in (v_idx, u_idx, d, points, court)
                )
        pixels = _Pixels(u_idx, d, points, height[v_idx, u_idx], court)
        return Detection(
            disparity=disparity,
            obstacle_mask=standing,
            ground=ground,
            obstacles=self._blobs(pixels, t_robot),
        )

    def _on_or_behind_known(
        self, court: np.ndarray, camera: np.ndarray, disparity: np.ndarray, known: Known
    ) -> np.ndarray:
        """(N,) which points may be on something the map holds, or behind it.

        A point is the known thing when it lies within ``known_sigmas`` of its range error
        (range r, disparity d: r ``disparity_std_px`` / d) of where its line of sight first
        meets a known thing, or beyond: a disparity's error stretches along the line of sight,
        most of all where the net or the fence is seen end on. Lines of sight are marched in
        bins of ``bearing_bin_rad`` every ``march_m``.
        """
        p = self.params
        sight = court - camera
        ranges = tm.hypot(sight[:, 0], sight[:, 1])
        bearings = tm.arctan2(sight[:, 1], sight[:, 0])
        low = float(bearings.min())
        bins = ((bearings - low) / p.bearing_bin_rad).astype(np.int64)
        centres = low + (np.arange(int(bins.max()) + 1) + 0.5) * p.bearing_bin_rad
        steps = np.arange(p.march_m, float(ranges.max()) * 1.5 + p.march_m, p.march_m)
        rays = (
            camera
            + steps[None, :, None]
            * np.stack([tm.cos(centres), tm.sin(centres)], axis=-1)[:, None, :]
        )
        hit = np.asarray(known(rays.reshape(-1, 2)), dtype=bool).reshape(rays.shape[:2])
        first = np.where(hit.any(axis=1), steps[np.argmax(hit, axis=1)], np.inf)
        error = ranges * p.disparity_std_px / np.maximum(disparity, 1e-3)
        return np.asarray(known(court), dtype=bool) | (
            ranges + p.known_sigmas * error >= first[bins]
        )

    def _blobs(self, px: _Pixels, t_robot: np.ndarray) -> list[Obstacle]:
        """Connected components of the u-disparity image's obstacle cells, as obstacles."""
        p, rect = self.params, self.rectified
        bins = p.matcher.num_disparities
        if len(px.u) < p.min_pixels:
            return []
        d_bin = np.clip(np.rint(px.d).astype(np.intp), 0, bins - 1)
        counts = np.bincount(d_bin * rect.width_px + px.u, minlength=bins * rect.width_px)
        counts = counts.reshape(bins, rect.width_px)
        # the rows min_extent_m of height spans at disparity d: f e / Z = e d / b
        need = np.maximum(p.min_cells, p.min_extent_m * np.arange(bins) / rect.baseline_m)
        cells = (counts >= need[:, None]).astype(np.uint8)
        cells = cv2.morphologyEx(cells, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        n, labels = cv2.connectedComponents(cells, connectivity=8)
        member = labels[d_bin, px.u] * cells[d_bin, px.u]
        groups = [px.take(member == k) for k in range(1, n)]
        found = [self._obstacle(g, t_robot) for g in self._merged(groups)]
        return sorted(_unshadowed([o for o in found if o is not None]), key=lambda o: o.range_m)

    def _merged(self, groups: list[_Pixels]) -> list[_Pixels]:
        """Blobs whose ground centres lie within ``merge_m`` of each other, joined.

        A player's two legs, or a sliver beside them, are one thing, not several.
        """
        centres = [np.median(g.points[:, :2], axis=0) if len(g.u) else None for g in groups]
        parent = list(range(len(groups)))

        def root(i: int) -> int:
            while parent[i] != i:
                i = parent[i]
            return i

        for i, a in enumerate(centres):
            for j in range(i + 1, len(groups)):
                b = centres[j]
                if a is not None and b is not None and tm.hypot(*(a - b)) < self.params.merge_m:
                    parent[root(j)] = root(i)
        joined: dict[int, list[_Pixels]] = {}
        for i, g in enumerate(groups):
            joined.setdefault(root(i), []).append(g)
        return [_Pixels.join(parts) for parts in joined.values()]

    def _obstacle(self, px: _Pixels, t_robot: np.ndarray) -> Obstacle | None:
        if len(px.u) < self.params.min_pixels:
            return None
        camera = t_robot[:2, 3]
        centre = np.median(px.points[:, :2], axis=0)
        sight = centre - camera
        range_m = float(tm.hypot(*sight))
        if range_m <= 1e-6:
            return None
        across = np.array([-sight[1], sight[0]]) / range_m
        low, high = np.percentile(pr.matmul(px.points[:, :2] - centre, across), [2.0, 98.0])
        return Obstacle(
            centre_m=centre,
            range_m=range_m,
            bearing_rad=tm.arctan2(sight[1], sight[0]),
            width_m=float(high - low),
            top_m=float(np.percentile(px.height, 98.0)),
            pixels=len(px.u),
            columns=(int(px.u.min()), int(px.u.max())),
            disparity_px=float(np.median(px.d)),
            court_m=None if px.court is None else np.median(px.court, axis=0),
        )


def _unshadowed(obstacles: list[Obstacle]) -> list[Obstacle]:
    """The obstacles less the slivers beside a nearer one, which are no obstacles.

    Beside a nearer thing at disparity d_a SGBM has nothing true to match: just left of it the
    left image shows a band of background that the right image has behind the thing (d_a -
    d_background columns wide, d_a at most), and on either side the blocks straddling its edge
    mix the two disparities. What it finds there is a thin blob at an in-between disparity,
    seen beside players and the bench. A farther blob no wider than d_a columns, ending within
    d_a columns of a nearer one's side, is dropped (a farther player hidden all but such a
    sliver is seen again when it steps out).
    """
    kept = []
    for b in obstacles:
        shadowed = False
        for a in obstacles:
            band = a.disparity_px
            if a.disparity_px - b.disparity_px <= 1.0:
                continue
            narrow = b.columns[1] - b.columns[0] <= band + 2.0
            left = a.columns[0] - band - 2.0 <= b.columns[1] <= a.columns[0] + 1.0
            right = a.columns[1] - 1.0 <= b.columns[0] <= a.columns[1] + band + 2.0
            shadowed |= narrow and (left or right)
        if not shadowed:
            kept.append(b)
    return kept


@dataclass(frozen=True, slots=True)
class _Pixels:
    """The obstacle pixels' columns, disparities, robot-frame points, heights, court points."""

    u: np.ndarray
    d: np.ndarray
    points: np.ndarray
    height: np.ndarray
    court: np.ndarray | None

    @staticmethod
    def join(parts: list[_Pixels]) -> _Pixels:
        """The pixels of several blobs as one."""
        if len(parts) == 1:
            return parts[0]
        court = None if parts[0].court is None else np.concatenate([p.court for p in parts])
        return _Pixels(
            np.concatenate([p.u for p in parts]),
            np.concatenate([p.d for p in parts]),
            np.concatenate([p.points for p in parts]),
            np.concatenate([p.height for p in parts]),
            court,
        )

    def take(self, which: np.ndarray) -> _Pixels:
        return _Pixels(
            self.u[which],
            self.d[which],
            self.points[which],
            self.height[which],
            None if self.court is None else self.court[which],
        )

"""The net as a landmark: where the court's lines repeat, the net does not.

Beside a net post the camera sees two parallel sidelines and nothing across them: the lines
alone place the robot anywhere along them, and near a service line's T the same view repeats
12.8 m away. The net is a dark mesh across the court at x = 0 from post to post. Up to the
camera's height it is seen against the ground behind it, which it darkens: a point on the
mesh is darker than the court just in front of its foot, seen in the same image (a shadow
darkens both alike, the light's level cancels). So each particle predicts where pairs of
points fall in its image: one on the net, ``height_m`` up, every ``spacing_m`` from post to
post, no farther than ``max_range_m``, and one on the court ``front_m`` before the net on the
particle's side. Where the court point is seen on a court surface (``ground_view``) and in
the light (at least ``lit_ratio`` of the surface's median lightness: the net's own shadow lies
before it at sunset, and a court point in it is darker than the mesh) the pair is judged: the
net is seen if the mesh point is at most ``dark_ratio`` as light, else bare
court is seen where the particle expects the net. With m pairs judged, b of them bare:

    factor = 1 - (1 - miss) b / max(m, full_points)

Expecting the net where bare court is seen is wrong, and costs. Seeing something dark where
the net is expected is not rewarded: a person, a bag, a shadow's edge or the fence's foot
near the horizon is dark too (rewarded, it made look-alike places win: 5 of 9 unknown starts
across the court localized, against 7 of 9 without the reward). Where a particle expects no
net it says nothing either: what stands there may be a person. The net is symmetric under
the court's half turn, like the lines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.hal.calibration import CameraIntrinsics
from ballbot.localization.court_model import CourtModel
from ballbot.perception.camera import project_points
from ballbot.perception.foreground import SURFACE, GroundView


@dataclass(frozen=True, slots=True, kw_only=True)
class NetParams:
    """Tuning of the net's likelihood.

    Attributes:
        height_m: the mesh points' height (below the camera's: seen against the ground).
        front_m: the court points lie this far before the net.
        spacing_m: between pairs along the net.
        max_range_m: pairs farther from the camera than this say nothing (small in the image).
        dark_ratio: the mesh point at most this light as the court point: the net is seen.
        lit_ratio: a court point darker than this share of the lit surface's lightness is in
            a shadow, and judges nothing.
        full_points: with this many pairs judged the evidence is whole.
        miss: the factor when every pair shows bare court.
    """

    height_m: float = 0.15
    front_m: float = 0.3
    spacing_m: float = 0.4
    max_range_m: float = 6.0
    dark_ratio: float = 0.8
    lit_ratio: float = 0.8
    full_points: int = 8
    miss: float = 0.3

    def __post_init__(self) -> None:
        lengths = (self.height_m, self.front_m, self.spacing_m, self.max_range_m)
        if not all(np.isfinite(lengths)) or min(lengths[1:]) <= 0.0 or self.height_m < 0.0:
            raise ValueError(f"the net's sample geometry must be finite and positive: {self}")
        if not (0.0 < self.dark_ratio <= 1.0 and 0.0 <= self.lit_ratio <= 1.0):
            raise ValueError(f"dark_ratio in (0, 1] and lit_ratio in [0, 1]: {self}")
        if self.full_points < 1 or not 0.0 <= self.miss <= 1.0:
            raise ValueError(f"full_points >= 1 and miss in [0, 1]: {self}")


def net_points(model: CourtModel, params: NetParams) -> np.ndarray:
    """(M, 3) points on the mesh, court frame (the pairs' court points: x = -/+ front_m)."""
    half = model.net_half_width_m
    count = int(np.floor(2.0 * half / params.spacing_m)) + 1
    y = np.linspace(-half, half, count)
    return np.stack([np.zeros(count), y, np.full(count, params.height_m)], axis=1)


def _pixels(points_robot: np.ndarray, t_robot_cam: np.ndarray, intrinsics: CameraIntrinsics, shape):
    """(K, 2) int pixels of robot-frame points and (K,) whether inside the image."""
    pixels, in_front = project_points(points_robot, t_robot_cam, intrinsics)
    u = np.nan_to_num(pixels[:, 0], nan=-1.0)
    v = np.nan_to_num(pixels[:, 1], nan=-1.0)
    inside = in_front & (u >= 0) & (u < shape[1]) & (v >= 0) & (v < shape[0])
    return np.stack([v, u], axis=1).astype(np.int64) * inside[:, None], inside


def net_counts(
    particles: np.ndarray,
    model: CourtModel,
    view: GroundView,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: NetParams,
) -> tuple[np.ndarray, np.ndarray]:
    """((N,) pairs judged, (N,) of them showing bare court) for each particle."""
    particles = np.asarray(particles, float).reshape(-1, 3)
    n = len(particles)
    judged, bare = np.zeros(n), np.zeros(n)
    # Only a particle whose camera may be within range of the net has a pair to judge: most of
    # the court is farther, and costs one comparison.
    reach = params.max_range_m + float(tm.hypot(*T_robot_from_cam[:2, 3]))
    close = np.flatnonzero(np.abs(particles[:, 0]) <= reach)
    if len(close) == 0:
        return judged, bare
    if len(close) < n:
        judged[close], bare[close] = net_counts(
            particles[close], model, view, T_robot_from_cam, intrinsics, params
        )
        return judged, bare
    points = net_points(model, params)
    cos, sin = tm.cos(particles[:, 2]), tm.sin(particles[:, 2])
    rel = points[None, :, :2] - particles[:, None, :2]  # (N, M, 2)
    x = cos[:, None] * rel[..., 0] + sin[:, None] * rel[..., 1]
    y = -sin[:, None] * rel[..., 0] + cos[:, None] * rel[..., 1]
    camera = T_robot_from_cam[:2, 3]
    near = tm.hypot(x - camera[0], y - camera[1]) <= params.max_range_m
    if not near.any():
        return judged, bare
    particle, point = np.nonzero(near)
    # The court point: front_m from the mesh towards the particle's side, on the ground.
    side = np.where(particles[particle, 0] < 0.0, -params.front_m, params.front_m)
    fx, fy = cos[particle] * side, -sin[particle] * side  # the court frame's x, in the robot's
    mesh = np.stack([x[near], y[near], np.full(len(particle), params.height_m)], axis=1)
    front = np.stack([x[near] + fx, y[near] + fy, np.zeros(len(particle))], axis=1)
    mesh_px, mesh_in = _pixels(mesh, T_robot_from_cam, intrinsics, view.surface.shape)
    front_px, front_in = _pixels(front, T_robot_from_cam, intrinsics, view.surface.shape)
    ok = mesh_in & front_in
    ok &= view.surface[front_px[:, 0], front_px[:, 1]] == SURFACE
    light_mesh = view.lightness[mesh_px[:, 0], mesh_px[:, 1]].astype(float)
    light_front = view.lightness[front_px[:, 0], front_px[:, 1]].astype(float)
    ok &= light_mesh > 0  # below the first row looked at
    ok &= light_front >= params.lit_ratio * view.lit
    is_bare = ok & (light_mesh > params.dark_ratio * light_front)
    judged = np.bincount(particle, weights=ok, minlength=n)
    bare = np.bincount(particle, weights=is_bare, minlength=n)
    return judged, bare


def net_factor(
    particles: np.ndarray,
    model: CourtModel,
    view: GroundView,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: NetParams = NetParams(),
) -> np.ndarray:
    """(N,) the factor each particle's weight is multiplied by for what it expects of the net."""
    judged, bare = net_counts(particles, model, view, T_robot_from_cam, intrinsics, params)
    return 1.0 - (1.0 - params.miss) * bare / np.maximum(judged, params.full_points)

"""Poses proposed by the observation itself, for recovery (sensor resetting, Mixture MCL).

A detected line, back-projected onto the ground, is laid on every court line, either way round,
at places every ``step_m`` along it: each such pose explains that line exactly (Lenser and
Veloso 2000; the proposal of Mixture MCL, Thrun et al. 2001). Scored by the whole image
(Fig. 5), and weighed by how plausible their place is, they are what the filter injects when
it has lost the robot.
"""

from __future__ import annotations

import math

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.hal.calibration import CameraIntrinsics
from ballbot.localization.court_model import CourtModel, wrap_angle
from ballbot.perception.camera import backproject_to_plane


def line_candidates(
    detected: np.ndarray,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    model: CourtModel,
    *,
    step_m: float,
    max_range_m: float,
    seeds: int = 3,
    min_length_m: float = 0.3,
) -> np.ndarray:
    """(C, 3) poses each of which lays one of the ``seeds`` longest detected lines on a court line.

    Lines that miss the ground, lie beyond ``max_range_m`` or are shorter than
    ``min_length_m`` on it seed nothing.
    """
    ends = np.asarray(detected, float).reshape(-1, 2)
    ground, hit = backproject_to_plane(ends, T_robot_from_cam, intrinsics, 0.0)
    ground = ground[:, :2].reshape(-1, 2, 2)
    hit = hit.reshape(-1, 2).all(axis=1)
    camera = T_robot_from_cam[:2, 3]
    lengths = pr.norm_rows(ground[:, 1] - ground[:, 0])
    near = pr.norm_rows(ground.mean(axis=1) - camera) <= max_range_m
    usable = np.nonzero(hit & near & (np.nan_to_num(lengths) > min_length_m))[0]
    if not len(usable):
        return np.zeros((0, 3))
    usable = usable[np.argsort(-lengths[usable], kind="stable")][:seeds]
    places, court_angle = _places_along_lines(model, step_m)
    out = []
    for j in usable:
        seen = ground[j, 1] - ground[j, 0]
        mid = ground[j].mean(axis=0)
        for flip in (0.0, math.pi):
            heading = court_angle + flip - tm.arctan2(seen[1], seen[0])
            cos, sin = tm.cos(heading), tm.sin(heading)
            position = places - np.column_stack(
                [cos * mid[0] - sin * mid[1], sin * mid[0] + cos * mid[1]]
            )
            out.append(np.column_stack([position, wrap_angle(heading)]))
    return np.vstack(out)


def _places_along_lines(model: CourtModel, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step_m`` along every court line (P, 2), and the line's angle there (P,)."""
    places, directions = [], []
    for (a, b), direction in zip(model.segments_m, model.directions, strict=True):
        n = max(1, int(pr.norm_rows(b - a) / step_m))
        u = (np.arange(n) + 0.5) / n
        places.append(a + u[:, None] * (b - a))
        directions.append(np.repeat(direction[None], n, axis=0))
    directions = np.vstack(directions)
    return np.vstack(places), tm.arctan2(directions[:, 1], directions[:, 0])


def prior_weight(
    poses: np.ndarray,
    centre: np.ndarray | None,
    sigma_m: float,
    turn_sigma_rad: float,
    floor: float,
) -> np.ndarray:
    """How plausible each pose (C, 3) is given a last known pose: a Gaussian, floored (0-1].

    ``centre`` None: every pose is as plausible.
    """
    if centre is None or len(poses) == 0:
        return np.ones(len(poses))
    d2 = np.sum((poses[:, :2] - centre[:2]) ** 2, axis=1)
    turn = wrap_angle(poses[:, 2] - centre[2])
    exponent = 0.5 * d2 / sigma_m**2 + 0.5 * (turn / turn_sigma_rad) ** 2
    return np.maximum(tm.exp(-exponent), floor)


def near_modes(poses: np.ndarray, modes: list, radius_m: float, turn_rad: float) -> np.ndarray:
    """(C,) how plausible each pose (C, 3) is by the particles' modes (each a ``Mode``).

    A Gaussian of ``radius_m`` and ``turn_rad`` about each mode's pose, scaled by its weight;
    the best of them (0 with no modes).
    """
    weight = np.zeros(len(poses))
    for mode in modes:
        near = prior_weight(poses, mode.pose, radius_m, turn_rad, 0.0)
        weight = np.maximum(weight, mode.weight * near)
    return weight


def far_from(poses: np.ndarray, pose: np.ndarray, distance_m: float, turn_rad: float) -> np.ndarray:
    """(C,) bool: poses more than ``distance_m`` or ``turn_rad`` from ``pose`` (3,)."""
    apart = tm.hypot(poses[:, 0] - pose[0], poses[:, 1] - pose[1]) > distance_m
    return apart | (np.abs(wrap_angle(poses[:, 2] - pose[2])) > turn_rad)


def draw_proposals(
    rng: np.random.Generator,
    count: int,
    candidates: np.ndarray,
    score: np.ndarray,
    step_m: float,
    turn_rad: float = 0.01,
) -> np.ndarray:
    """``count`` poses (count, 3) drawn from the candidates in proportion to ``score``.

    Each moved by Gaussian jitter of half the candidates' spacing ``step_m`` and ``turn_rad``
    (none: an empty score, or no candidates).
    """
    if count <= 0 or len(candidates) == 0 or not score.sum() > 0:
        return np.zeros((0, 3))
    picks = rng.choice(len(candidates), size=count, p=score / score.sum())
    jitter = rng.standard_normal((count, 3)) * np.array([0.5 * step_m, 0.5 * step_m, turn_rad])
    poses = candidates[picks] + jitter
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses

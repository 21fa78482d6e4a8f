"""The observation update of paper Fig. 5, vectorized over particles and lines.

For each particle the known court lines are projected into its camera image (the paper's
backprojection, compared in the image plane because a pitch vibration moves near and far lines
alike there). A detected segment z_j and an expected one zhat_k agree by

    p_jk = exp(-(d_perp^2 + d_gap^2) / (2 sigma_px^2) - dangle^2 / (2 sigma_angle^2))

where d_perp is the detected segment's midpoint distance from the expected line, d_gap how far
the two lie apart along it (0 where they overlap) and dangle their angle. Then, per particle,

    w1 = prod_j (1 + r_j max_k p_jk)         a matching line is rewarded, an extra one is not
    w2 = prod_k max(miss_k, max_j p_jk)      an expected line not seen costs a little
    w <- w (w1 + w2)

Robust to what is not the court (a person, the net, a bag): a detected line that matches
nothing leaves w1 alone (its factor is 1, against at most 2 for one that matches: an outlier
costs a bounded amount, whatever it is); a short segment, the likeliest to be a shoe or a
shadow, is rewarded less (r_j = min(1, length / ``full_length_px``)); and an expected line
hidden behind something standing in front of it (``occluders``, a mask) costs nothing for
the part hidden: miss_k = miss + (1 - miss) x the hidden share. (The short segments' lesser
reward slows convergence from a loose prior: from the two-zone prior, 0.25 m off after 4.5 s
against 0.13 m without it; without it, kidnap_turn and localize_global_net fail.)

Expected lines are what the detector could find: the part of each line in the image below
the row of the ground ``max_depth_m`` ahead (the detector is reliable to about 3 m, and the
localizer has it search only those rows: model and detector see the same region), at least
``min_length_px`` long there. How thick each would be in the image goes with it: a 5 cm line
across the view is foreshortened by the camera's height over the distance, so from 0.3 m up it
is under a pixel thick beyond about 2 m (f h w / d^2 with f = 261 px), and blurred it is not
there to find; one along the view is w / d wide, several pixels at 4 m. A line too thin to see
counts as hidden (``thin_px``, ``thick_px``): not finding it says nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.hal.calibration import CameraIntrinsics
from ballbot.localization.court_model import CourtModel
from ballbot.perception.camera import ground_depth_row, project_camera_segments
from ballbot.perception.foreground import covered_fraction


@dataclass(frozen=True, slots=True, kw_only=True)
class ObservationParams:
    """Tuning of the line likelihood.

    Attributes:
        sigma_px: image distance (across and along) at which agreement falls to exp(-1/2).
        sigma_angle_rad: angle difference at which it falls to exp(-1/2).
        miss: the factor an expected but undetected line costs (1: nothing, 0: everything);
            the paper: "penalized slightly", or particles that expect nothing win.
        max_depth_m: lines are compared below the image row of the ground this far ahead.
        min_length_px: and must be this long in the image (the detector's shortest segment).
        cull_range_m: lines farther than this on the ground are not projected at all (a quick
            cull: at the image's edges ground at ``max_depth_m`` is ~1.2 times as far).
        full_length_px: a detected segment this long or longer earns the full reward.
        sure_depth_m: the detector finds lines reliably this near, along the optical axis (about
            3 m in range at the image's edges; farther ones, thinner in
            the image, it can miss: an expected far line not seen says less).
        thin_px: an expected line this thin in the image (at its nearest) cannot be found ...
        thick_px: ... one this thick can; between, the chance grows linearly.
    """

    sigma_px: float = 8.0
    sigma_angle_rad: float = math.radians(6.0)
    miss: float = 0.6
    max_depth_m: float = 4.5
    min_length_px: float = 12.0
    cull_range_m: float = 7.0
    full_length_px: float = 40.0
    sure_depth_m: float = 2.5
    thin_px: float = 0.5
    thick_px: float = 1.5


def search_top_row(
    T_robot_from_cam: np.ndarray, intrinsics: CameraIntrinsics, params: ObservationParams
) -> float:
    """The first image row compared: the ground ``max_depth_m`` ahead (or the top)."""
    return max(0.0, ground_depth_row(T_robot_from_cam, intrinsics, params.max_depth_m))


def _clip_to_disc(
    a: np.ndarray, b: np.ndarray, centre: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments a-b (..., 2) clipped to a disc; returns (a', b', non-empty)."""
    d = b - a
    f = a - centre
    qa = pr.dot_rows(d, d)
    qb = 2.0 * pr.dot_rows(f, d)
    qc = pr.dot_rows(f, f) - radius * radius
    disc = qb * qb - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    t0 = np.maximum(0.0, (-qb - root) / (2.0 * qa))
    t1 = np.minimum(1.0, (-qb + root) / (2.0 * qa))
    keep = (disc > 0.0) & (t0 < t1)
    return a + t0[..., None] * d, a + t1[..., None] * d, keep


@dataclass(frozen=True, slots=True)
class ExpectedLines:
    """The visible expected lines of a batch of particles, as a flat list of (particle, line).

    Attributes:
        particle: (V,) particle index of each visible expected segment.
        line: (V,) its court line.
        segments: (V, 4) pixel segments (u0, v0, u1, v1).
        n_particles: N.
        n_lines: L.
        thickness_px: (V,) how thick each is in the image at its nearer end (None: not known,
            taken as thick).
    """

    particle: np.ndarray
    line: np.ndarray
    segments: np.ndarray
    n_particles: int
    n_lines: int
    thickness_px: np.ndarray | None = None

    def seeable(self, params: ObservationParams) -> np.ndarray:
        """(V,) in [0, 1]: how surely a line this thick would be found (0 below ``thin_px``)."""
        if self.thickness_px is None:
            return np.ones(len(self.segments))
        span = max(params.thick_px - params.thin_px, 1e-9)
        return np.clip((self.thickness_px - params.thin_px) / span, 0.0, 1.0)

    def dense(self) -> tuple[np.ndarray, np.ndarray]:
        """((N, L, 4) segments, NaN where not visible; (N, L) visible)."""
        segments = np.full((self.n_particles, self.n_lines, 4), np.nan)
        segments[self.particle, self.line] = self.segments
        visible = np.zeros((self.n_particles, self.n_lines), bool)
        visible[self.particle, self.line] = True
        return segments, visible


def expected_lines(
    particles: np.ndarray,
    model: CourtModel,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: ObservationParams = ObservationParams(),
) -> ExpectedLines:
    """The court lines as each particle's camera would see them.

    Args:
        particles: (N, 3) robot poses x_m, y_m, theta_rad.
        model: the court's lines.
        T_robot_from_cam: (4, 4) the camera's optical frame in the robot frame (mount angles
            of this frame).
        intrinsics: the camera's.
        params: range and length limits.
    """
    particles = np.asarray(particles, dtype=float).reshape(-1, 3)
    n, lines = len(particles), len(model.segments_m)
    cos, sin = tm.cos(particles[:, 2]), tm.sin(particles[:, 2])
    # Court line ends in each particle's robot frame: R(theta)^T (p - t).
    rel = model.segments_m[None, :, :, :] - particles[:, None, None, :2]  # (N, L, 2, 2)
    x = cos[:, None, None] * rel[..., 0] + sin[:, None, None] * rel[..., 1]
    y = -sin[:, None, None] * rel[..., 0] + cos[:, None, None] * rel[..., 1]
    ends = np.stack([x, y], axis=-1)
    camera_ground = T_robot_from_cam[:2, 3]
    a, b, near = _clip_to_disc(ends[:, :, 0], ends[:, :, 1], camera_ground, params.cull_range_m)
    particle, line = np.nonzero(near)
    a, b = a[particle, line], b[particle, line]
    r, t = T_robot_from_cam[:3, :3], T_robot_from_cam[:3, 3]
    zeros = np.zeros((len(a), 1))
    a_cam = pr.matmul(np.hstack([a, zeros]) - t, r)
    b_cam = pr.matmul(np.hstack([b, zeros]) - t, r)
    top = search_top_row(T_robot_from_cam, intrinsics, params)
    pixels, visible = project_camera_segments(a_cam, b_cam, intrinsics, top_px=top)
    pixels = pixels.reshape(-1, 4)
    length = tm.hypot(pixels[:, 2] - pixels[:, 0], pixels[:, 3] - pixels[:, 1])
    visible &= np.nan_to_num(length) >= params.min_length_px
    widths = model.widths_m[line]
    thickness = _thickness_px(a_cam, b_cam, T_robot_from_cam, widths, intrinsics, pixels)
    return ExpectedLines(
        particle=particle[visible],
        line=line[visible],
        segments=pixels[visible],
        n_particles=n,
        n_lines=lines,
        thickness_px=thickness[visible],
    )


def _thickness_px(
    a_cam: np.ndarray,
    b_cam: np.ndarray,
    T_robot_from_cam: np.ndarray,
    width_m: np.ndarray,
    intrinsics: CameraIntrinsics,
    pixels: np.ndarray,
) -> np.ndarray:
    """(V,) a ground line's thickness in the image at its nearest visible point (pinhole).

    The nearest visible point is the image segment's lower end, back-projected onto the ground.
    The line's width across it on the ground, w n (n the ground normal to the line, in the
    camera frame), moves that point's image by J w n (J the pinhole's Jacobian there); the
    thickness is that move across the image segment.
    """
    r, t = T_robot_from_cam[:3, :3], T_robot_from_cam[:3, 3]
    up = r[2]  # the robot frame's z axis, in the camera frame
    lower = np.where((pixels[:, 1] >= pixels[:, 3])[:, None], pixels[:, :2], pixels[:, 2:])
    fx, fy = intrinsics.fx_px, intrinsics.fy_px
    cx, cy = intrinsics.camera_matrix[0, 2], intrinsics.camera_matrix[1, 2]
    ray = np.column_stack([(lower[:, 0] - cx) / fx, (lower[:, 1] - cy) / fy, np.ones(len(lower))])
    down = pr.matmul(ray, up)
    scale = np.where(down < -1e-9, -t[2] / np.where(down < -1e-9, down, -1.0), np.nan)
    near = ray * scale[:, None]
    n = np.cross(np.broadcast_to(up, a_cam.shape), b_cam - a_cam)
    n /= np.maximum(pr.norm_rows(n, keepdims=True), 1e-12)
    z = near[:, 2]
    du = fx * (n[:, 0] - near[:, 0] * n[:, 2] / z) / z
    dv = fy * (n[:, 1] - near[:, 1] * n[:, 2] / z) / z
    seg = pixels[:, 2:] - pixels[:, :2]
    seg = seg / np.maximum(pr.norm_rows(np.nan_to_num(seg), keepdims=True), 1e-12)
    across = np.abs(seg[:, 0] * dv - seg[:, 1] * du)
    return np.nan_to_num(width_m * across, nan=0.0, posinf=0.0)


def match_probabilities(
    detected: np.ndarray, expected: np.ndarray, params: ObservationParams = ObservationParams()
) -> np.ndarray:
    """p_jk for each pair of a detected and an expected segment: (V, J).

    Args:
        detected: (J, 4) detected pixel segments.
        expected: (V, 4) expected pixel segments.
        params: the spreads.
    """
    if len(detected) == 0 or len(expected) == 0:
        return np.zeros((len(expected), len(detected)))
    e0, e1 = expected[:, None, :2], expected[:, None, 2:]  # (V, 1, 2)
    length = np.maximum(pr.norm_rows(e1 - e0), 1e-9)  # (V, 1)
    along = (e1 - e0) / length[..., None]
    d0, d1 = detected[None, :, :2], detected[None, :, 2:]  # (1, J, 2)
    rel_mid = 0.5 * (d0 + d1) - e0  # (V, J, 2)
    perp = np.abs(rel_mid[..., 0] * along[..., 1] - rel_mid[..., 1] * along[..., 0])
    s0 = ((d0 - e0) * along).sum(axis=-1)
    s1 = ((d1 - e0) * along).sum(axis=-1)
    low, high = np.minimum(s0, s1), np.maximum(s0, s1)
    gap = np.maximum(0.0, np.maximum(low - length, -high))
    angle_d = tm.arctan2(d1[..., 1] - d0[..., 1], d1[..., 0] - d0[..., 0])
    angle_e = tm.arctan2(along[..., 1], along[..., 0])
    diff = np.abs(angle_d - angle_e) % math.pi
    diff = np.minimum(diff, math.pi - diff)
    exponent = (perp**2 + gap**2) / (2.0 * params.sigma_px**2) + diff**2 / (
        2.0 * params.sigma_angle_rad**2
    )
    return tm.exp(-exponent)


def reliability(detected: np.ndarray, params: ObservationParams) -> np.ndarray:
    """(J,) how much each detected segment's match counts: its length over full_length_px."""
    length = tm.hypot(detected[:, 2] - detected[:, 0], detected[:, 3] - detected[:, 1])
    return np.clip(length / params.full_length_px, 0.0, 1.0)


def fig5_weights(
    p: np.ndarray,
    expected: ExpectedLines,
    n_detected: int,
    miss: float,
    reliable: np.ndarray | None = None,
    hidden: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """w1 + w2 of Fig. 5 for each particle from p (V, J) over the visible pairs.

    Args:
        p: (V, J) match probabilities.
        expected: the visible expected segments.
        n_detected: J.
        miss: what an expected line not seen costs.
        reliable: (J,) r_j (None: 1).
        hidden: (V,) share of each expected segment behind an occluder or too thin to see
            (None: 0).

    Returns:
        (w, explained): (N,) w1 + w2, and (N, J) how well each particle explains each detected
        line (max_k p_jk).
    """
    n, lines = expected.n_particles, expected.n_lines
    dense = np.zeros((n, lines, n_detected))
    dense[expected.particle, expected.line] = p
    explained = dense.max(axis=1) if lines else np.zeros((n, n_detected))
    reward = explained if reliable is None else explained * reliable[None, :]
    w1 = np.prod(1.0 + reward, axis=1)
    cost = miss if hidden is None else miss + (1.0 - miss) * hidden
    best_for_expected = np.full((n, lines), 1.0)
    best_for_expected[expected.particle, expected.line] = np.maximum(
        cost, p.max(axis=1) if n_detected else 0.0
    )
    return w1 + np.prod(best_for_expected, axis=1), explained


def detection_chance(
    segments: np.ndarray,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: ObservationParams,
    occluders: np.ndarray | None = None,
    seeable: np.ndarray | None = None,
) -> np.ndarray:
    """(V,) how surely the detector finds each expected pixel segment, in [0, 1].

    The weight of an expected line in the consistency: its length's reliability (as a detected
    line's), times how near it comes (full once it reaches the ground ``sure_depth_m`` ahead,
    nothing at the searched rows' top: a far line is thin and faint), times how thick it is
    (``seeable``: ``ExpectedLines.seeable``; None: thick enough), times the share of it not
    hidden behind an occluder.
    """
    top = search_top_row(T_robot_from_cam, intrinsics, params)
    sure = ground_depth_row(T_robot_from_cam, intrinsics, params.sure_depth_m)
    chance = reliability(segments, params)
    if math.isfinite(sure):
        lowest = np.maximum(segments[:, 1], segments[:, 3])
        chance = chance * np.clip((lowest - top) / max(sure - top, 1.0), 0.0, 1.0)
    if seeable is not None:
        chance = chance * seeable
    if occluders is not None and occluders.any():
        chance = chance * (1.0 - covered_fraction(segments, occluders))
    return chance


def line_likelihood_terms(
    particles: np.ndarray,
    detected: np.ndarray,
    model: CourtModel,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: ObservationParams = ObservationParams(),
    occluders: np.ndarray | None = None,
    *,
    by_chance: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """((N,) the factor w1 + w2 each particle's weight is multiplied by, (N, J) max_k p_jk).

    ``occluders``: (H, W) bool, what stands in front of the ground (None: nothing);
    ``by_chance``: an expected line not seen costs by how surely the detector would have found
    it (``detection_chance``: a far, short or hidden one little) instead of alike. Poses far
    apart are compared so (the window test, ``rivals``): with a flat cost, a place that
    expects fewer lines (none but the one seen) beats the true one whenever the detector
    misses a far line.
    """
    expected = expected_lines(particles, model, T_robot_from_cam, intrinsics, params)
    detected = np.asarray(detected, float).reshape(-1, 4)
    p = match_probabilities(detected, expected.segments, params)
    seeable = expected.seeable(params)
    if by_chance:
        chance = detection_chance(
            expected.segments, T_robot_from_cam, intrinsics, params, occluders, seeable
        )
        hidden = 1.0 - chance
    elif occluders is not None and occluders.any():
        hidden = 1.0 - (1.0 - covered_fraction(expected.segments, occluders)) * seeable
    else:
        hidden = 1.0 - seeable
    return fig5_weights(
        p, expected, len(detected), params.miss, reliability(detected, params), hidden
    )


def line_likelihood(
    particles: np.ndarray,
    detected: np.ndarray,
    model: CourtModel,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: ObservationParams = ObservationParams(),
    occluders: np.ndarray | None = None,
    *,
    by_chance: bool = False,
) -> np.ndarray:
    """(N,) the factor w1 + w2 each particle's weight is multiplied by (``by_chance``: above)."""
    return line_likelihood_terms(
        particles,
        detected,
        model,
        T_robot_from_cam,
        intrinsics,
        params,
        occluders,
        by_chance=by_chance,
    )[0]


MATCHED = 0.5  # a line agrees when its best match is this good (about 1.2 sigma off)


@dataclass(frozen=True, slots=True)
class Consistency:
    """How well one pose explains one image: the evidence behind the localization quality.

    Attributes:
        explained: (J,) each detected line's best match at the pose (max_k p_jk).
        reliable: (J,) how much each counts (r_j).
        seen: (K,) each line the pose expects, its best match (max_j p_jk).
        visible: (K,) how much each counts: the share not hidden by an occluder, times its
            length's reliability, times how near it comes (full within ``sure_depth_m``).
    """

    explained: np.ndarray
    reliable: np.ndarray
    seen: np.ndarray
    visible: np.ndarray

    @property
    def evidence(self) -> float:
        """How much there is to judge by: the detected lines and the visible expected ones."""
        return float(self.reliable.sum() + self.visible.sum())

    @property
    def score(self) -> float:
        """In [0, 1]: the share of the evidence that agrees (NaN with none).

        A line agrees when its best match passes ``MATCHED``: half matches (a pose slid
        sideways to half fit a line it does not really see) count for nothing.
        """
        if self.evidence <= 0.0:
            return math.nan
        agree = pr.matmul(self.explained > MATCHED, self.reliable) + pr.matmul(
            self.seen > MATCHED, self.visible
        )
        return float(agree / self.evidence)


def pose_consistency(
    pose: np.ndarray,
    detected: np.ndarray,
    model: CourtModel,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: ObservationParams = ObservationParams(),
    occluders: np.ndarray | None = None,
) -> Consistency:
    """Line by line, how the image agrees with what ``pose`` (3,) expects."""
    expected = expected_lines(
        np.asarray(pose, float).reshape(1, 3), model, T_robot_from_cam, intrinsics, params
    )
    detected = np.asarray(detected, float).reshape(-1, 4)
    p = match_probabilities(detected, expected.segments, params)
    visible = detection_chance(
        expected.segments,
        T_robot_from_cam,
        intrinsics,
        params,
        occluders,
        expected.seeable(params),
    )
    return Consistency(
        explained=p.max(axis=0) if len(expected.segments) else np.zeros(len(detected)),
        reliable=reliability(detected, params),
        seen=p.max(axis=1) if len(detected) else np.zeros(len(expected.segments)),
        visible=visible,
    )

"""The net's white band as a landmark seen far beyond the court lines' 4.5 m.

The court's lines repeat: by a service line's T the view 12.8 m along the sideline is the
same within the line detector's range, and beside a net post a half turn about where the net
crosses the alley maps the alley's lines onto themselves. The net's top does not repeat. It
is a white band (ITF Rule 1: 5-6.35 cm deep) over a straight cord from 0.914 m at the centre
strap to 1.07 m at each post (``ballbot.geometry``), above the camera (0.30 m): seen above the
horizon, against the fence and the far court, from about 3 m (nearer, it is above the image)
to the far baseline. Two straight segments in the world are two straight segments in the
image, and where they lie says how far the net is along every ray: the along-sideline place
the lines cannot give.

The band is found like a court line (``court_lines.line_mask``: thin, light, unsaturated)
but in the rows above the horizon, where no court line is (``band_segments``). Each particle
predicts the band's two halves in its image (``expected_band``) and is scored by Fig. 5's
form (``observation.fig5_weights``):

    w1 = prod_j (1 + max_k p_jk),  w2 = prod_k max(miss, max_j p_jk),  factor = w1 + w2

A white thing above the horizon that is not the band (a shirt, the top of a bench) matches
nothing and leaves w1 alone; a band hidden (a player in front, a white sky behind) costs an
expecting particle at most ``miss``. Unlike a darkness test, it is two-sided: a particle too
far from the net expects the band lower in the image than it is, one too near higher, and
neither is rewarded.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.geometry import Court, itf_doubles_court
from ballbot.hal.calibration import CameraIntrinsics
from ballbot.localization.observation import (
    ExpectedLines,
    ObservationParams,
    fig5_weights,
    match_probabilities,
)
from ballbot.perception.camera import project_camera_segments
from ballbot.perception.court_lines import LineDetectorParams, line_mask, lines_in_mask


@dataclass(frozen=True, slots=True, kw_only=True)
class BandParams:
    """Tuning of the band's likelihood.

    Attributes:
        depth_m: the band's depth (ITF: 5-6.35 cm; the twin's is 6 cm): its centreline lies
            half this below the cord.
        max_range_m: the band is predicted out to this far from the camera (thinner beyond
            than the detector's thinnest line).
        sigma_px: image distance at which agreement falls to exp(-1/2) (the band is thin and
            its row is what tells the range) ...
        sigma_angle_rad: ... and angle.
        miss: the factor an expected half of the band not seen costs.
        min_length_px: an expected half this short in the image is not expected.
        min_angle_rad: detected segments steeper than this from the image's rows are not the
            band (a post, a leg, the centre strap: upright; the band itself, seen from beside
            the net, slants by up to 40 degrees).
        while_tracking: looked for at every image; False: only while the filter searches (a
            lost fix, or none yet), where a look-alike must be told from the truth.
    """

    depth_m: float = 0.06
    max_range_m: float = 12.0
    sigma_px: float = 4.0
    sigma_angle_rad: float = math.radians(4.0)
    miss: float = 0.6
    min_length_px: float = 12.0
    min_angle_rad: float = math.radians(50.0)
    while_tracking: bool = True

    def __post_init__(self) -> None:
        values = (self.depth_m, self.max_range_m, self.sigma_px, self.sigma_angle_rad)
        if not (all(np.isfinite(values)) and min(values) > 0.0):
            raise ValueError(f"BandParams: lengths and spreads must be positive: {self}")
        if not (0.0 <= self.miss <= 1.0 and self.min_length_px >= 0.0):
            raise ValueError(f"BandParams: miss in [0, 1], min_length_px >= 0: {self}")


@functools.lru_cache(maxsize=8)
def band_centreline(court: Court | None = None, depth_m: float = 0.06) -> np.ndarray:
    """(2, 2, 3) the band's two halves, centre strap to post, court frame (x_m, y_m, z_m).

    (Read-only, shared.)
    """
    court = court or itf_doubles_court()
    post = court.post_y_m
    low, high = court.net_height_centre_m - depth_m / 2, court.net_height_posts_m - depth_m / 2
    centre = [0.0, 0.0, low]
    out = np.array([[centre, [0.0, post, high]], [centre, [0.0, -post, high]]])
    out.setflags(write=False)
    return out


def band_segments(
    image_bgr: np.ndarray,
    horizon_row: float,
    params: LineDetectorParams | None = None,
    band: BandParams = BandParams(),
) -> np.ndarray:
    """(J, 4) light, thin, near-horizontal segments above the horizon (the band, perhaps).

    Found as court lines are (``params``: the line detector's tuning; None: its defaults).
    """
    params = params or LineDetectorParams()
    last = int(min(image_bgr.shape[0], max(0.0, math.floor(horizon_row))))
    if last < params.min_length_px:
        return np.zeros((0, 4))
    # Bright rows above the image: a light sliver along its top (sky over the fence, cut off
    # by the frame) is the edge of a large light region, not a stripe.
    pad = np.full((params.tophat_px, *image_bgr.shape[1:]), 255, np.uint8)
    mask = line_mask(np.concatenate([pad, image_bgr[:last]]), params, 0)[len(pad) :]
    segments = lines_in_mask(mask, params)
    if not len(segments):
        return segments
    angle = tm.arctan2(segments[:, 3] - segments[:, 1], segments[:, 2] - segments[:, 0])
    slope = np.abs(angle) % math.pi
    slope = np.minimum(slope, math.pi - slope)
    return segments[slope <= band.min_angle_rad]


def expected_band(
    particles: np.ndarray,
    segments_court: np.ndarray,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: BandParams,
) -> ExpectedLines:
    """The band's halves (S, 2, 3) as each particle's camera would see them."""
    particles = np.asarray(particles, float).reshape(-1, 3)
    n, s = len(particles), len(segments_court)
    cos, sin = tm.cos(particles[:, 2]), tm.sin(particles[:, 2])
    rel = segments_court[None, :, :, :2] - particles[:, None, None, :2]  # (N, S, 2, 2)
    x = cos[:, None, None] * rel[..., 0] + sin[:, None, None] * rel[..., 1]
    y = -sin[:, None, None] * rel[..., 0] + cos[:, None, None] * rel[..., 1]
    z = np.broadcast_to(segments_court[None, :, :, 2], x.shape)
    ends = np.stack([x, y, z], axis=-1)  # (N, S, 2, 3) robot frame
    camera = T_robot_from_cam[:3, 3]
    ends = _clip_to_range(ends, camera, params.max_range_m)
    r = T_robot_from_cam[:3, :3]
    a_cam = pr.matmul(ends[:, :, 0].reshape(-1, 3) - camera, r)
    b_cam = pr.matmul(ends[:, :, 1].reshape(-1, 3) - camera, r)
    ok = np.isfinite(a_cam).all(axis=1)
    a_cam, b_cam = np.nan_to_num(a_cam), np.nan_to_num(b_cam)
    pixels, visible = project_camera_segments(a_cam, b_cam, intrinsics)
    pixels = pixels.reshape(-1, 4)
    length = tm.hypot(pixels[:, 2] - pixels[:, 0], pixels[:, 3] - pixels[:, 1])
    visible &= ok & (np.nan_to_num(length) >= params.min_length_px)
    index = np.flatnonzero(visible)
    return ExpectedLines(
        particle=index // s, line=index % s, segments=pixels[visible], n_particles=n, n_lines=s
    )


def _clip_to_range(ends: np.ndarray, camera: np.ndarray, range_m: float) -> np.ndarray:
    """Segments (..., 2, 3) cut to the part within ``range_m`` of the camera on the ground.

    A segment entirely beyond is NaN.
    """
    a, b = ends[..., 0, :], ends[..., 1, :]
    d, f = b[..., :2] - a[..., :2], a[..., :2] - camera[:2]
    qa = np.maximum(pr.dot_rows(d, d), 1e-12)
    qb = 2.0 * pr.dot_rows(f, d)
    qc = pr.dot_rows(f, f) - range_m * range_m
    disc = qb * qb - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    t0 = np.maximum(0.0, (-qb - root) / (2.0 * qa))
    t1 = np.minimum(1.0, (-qb + root) / (2.0 * qa))
    keep = (disc > 0.0) & (t0 < t1)
    out = np.stack([a + t0[..., None] * (b - a), a + t1[..., None] * (b - a)], axis=-2)
    out[~keep] = np.nan
    return out


def band_factor(
    particles: np.ndarray,
    segments_court: np.ndarray,
    detected: np.ndarray,
    T_robot_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    params: BandParams = BandParams(),
) -> np.ndarray:
    """(N,) each particle's factor for the band segments detected (J, 4), in [1, 2^J + 1]."""
    detected = np.asarray(detected, float).reshape(-1, 4)
    expected = expected_band(particles, segments_court, T_robot_from_cam, intrinsics, params)
    spread = ObservationParams(sigma_px=params.sigma_px, sigma_angle_rad=params.sigma_angle_rad)
    p = match_probabilities(detected, expected.segments, spread)
    w, _ = fig5_weights(p, expected, len(detected), params.miss)
    return w

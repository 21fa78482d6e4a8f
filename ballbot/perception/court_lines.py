"""Court-line detector (paper §IV-A): light regions, a probabilistic Hough transform, merging.

The paper thresholds the grayscale image for light regions, runs the probabilistic Hough
transform (Matas et al., CVIU 2000; ``cv2.HoughLinesP``) and removes duplicates by grouping
segments of similar angle and distance. Here "light" is relative: a morphological top-hat keeps
what is brighter than its surroundings and thinner than its kernel (a painted stripe, not the
bright court below a dark fence), then a contrast threshold and a saturation cap (lines are
white, balls are not). So it holds from midday to sunset without retuning. Only rows below the
horizon are searched, and the robot's own pickup is masked out. The output is pixel segments;
the localization compares them with the court model in the image plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm

BORDER_KERNEL = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))


@dataclass(frozen=True, slots=True, kw_only=True)
class LineDetectorParams:
    """Tuning of the line detector (defaults tuned on the twin's renders, all presets).

    Attributes:
        tophat_px: top-hat kernel: widest stripe (px) still seen as a line (odd).
        contrast: a line pixel is this much brighter (0-255) than the opened image ...
        contrast_over_texture: ... and this many times the median top-hat response, the
            court's own texture and noise (about 4 in the twin, 8 in a grainy photo).
        max_saturation: and at most this saturated (0-255): white paint, not a yellow ball.
        hough_threshold: accumulator votes for a line.
        min_length_px: shortest segment kept.
        max_gap_px: gap bridged within a segment.
        merge_angle_deg: segments closer in angle than this ...
        merge_distance_px: ... and this close to each other's line are one.
        horizon_margin_px: search from this many rows below the horizon: the court meets the
            fence there, and lines that far are beyond use.
        min_extent_px: light specks smaller than this across (sensor or salt noise, a pebble)
            are not stripes and are dropped before the Hough transform, which would otherwise
            string them into lines.
        impulse_fraction: when more than this fraction of pixels stand out from their 3x3
            median by over 40 DN, the image carries salt-and-pepper noise (hot pixels, a
            damaged or augmented photo) and is median-filtered first; a clean image keeps its
            one-pixel far lines, which the filter would erase (the twin's renders: < 0.15%).
    """

    tophat_px: int = 31
    contrast: float = 8.0
    contrast_over_texture: float = 2.0
    max_saturation: int = 90
    hough_threshold: int = 14
    min_length_px: int = 12
    max_gap_px: int = 8
    merge_angle_deg: float = 6.0
    merge_distance_px: float = 5.0
    horizon_margin_px: int = 6
    min_extent_px: int = 5
    impulse_fraction: float = 0.0025


def line_mask(
    image_bgr: np.ndarray,
    params: LineDetectorParams,
    first_row: int,
    ignore: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W) uint8 mask (255) of stripe-like light, unsaturated pixels from ``first_row`` on.

    Args:
        image_bgr: the image.
        params: tuning.
        first_row: rows above are not searched.
        ignore: (H, W) bool pixels to leave out (the robot's own pickup).
    """
    mask = np.zeros(image_bgr.shape[:2], np.uint8)
    if first_row >= image_bgr.shape[0]:
        return mask
    region = image_bgr[first_row:]
    gray = cv2.cvtColor(region, cv2.COLOR_BGR2GRAY)
    smoothed = cv2.medianBlur(gray, 3)
    _, impulses = cv2.threshold(cv2.absdiff(gray, smoothed), 40, 255, cv2.THRESH_BINARY)
    if cv2.countNonZero(impulses) > params.impulse_fraction * gray.size:
        gray = smoothed
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (params.tophat_px, params.tophat_px))
    tophat = cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, kernel)
    texture = float(np.median(tophat[::4, ::4]))
    contrast = max(params.contrast, params.contrast_over_texture * texture)
    _, local = cv2.threshold(tophat, contrast, 255, cv2.THRESH_BINARY)
    saturation = cv2.cvtColor(region, cv2.COLOR_BGR2HSV)[:, :, 1]
    _, white = cv2.threshold(saturation, params.max_saturation, 255, cv2.THRESH_BINARY_INV)
    if ignore is not None:
        white[ignore[first_row:]] = 0
    local = cv2.bitwise_and(local, white)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(local, connectivity=8)
    specks = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
    specks = specks < params.min_extent_px
    specks[0] = False  # the background
    if specks.any():
        local[specks[labels]] = 0
    mask[first_row:] = local
    return mask


NO_ROW = 2**31 - 1  # a first row past the bottom of any image: nothing is searched


def detect_court_lines(
    image_bgr: np.ndarray,
    params: LineDetectorParams = LineDetectorParams(),
    horizon_row: float | None = None,
    ignore: np.ndarray | None = None,
) -> np.ndarray:
    """Detect court-line segments.

    Args:
        image_bgr: (H, W, 3) uint8 image.
        params: tuning.
        horizon_row: image row of the horizon (camera model); None searches the whole image.
        ignore: (H, W) bool pixels to leave out (the robot's pickup: self_mask.self_mask).

    Returns:
        (N, 4) float array of segments (u0, v0, u1, v1), pixels, merged.
    """
    mask = line_mask(image_bgr, params, search_first_row(params, horizon_row), ignore)
    return lines_in_mask(mask, params)


def search_first_row(params: LineDetectorParams, horizon_row: float | None) -> int:
    """The first image row searched: ``horizon_margin_px`` below the horizon (None: the top).

    A camera looking straight down has its horizon at -inf (every row is ground), one looking
    straight up at +inf (no row is): the first row is then 0, or past any image.
    """
    if horizon_row is None or horizon_row == -math.inf:
        return 0
    if horizon_row == math.inf:
        return NO_ROW
    return max(0, int(math.ceil(horizon_row)) + params.horizon_margin_px)


def lines_in_mask(mask: np.ndarray, params: LineDetectorParams) -> np.ndarray:
    """The merged segments (N, 4) of a stripe mask (``line_mask``)."""
    # A near line is a stripe tens of pixels wide; its two borders carry the same lines for a
    # fraction of the Hough transform's work (a thin far line is all border and stays whole).
    border = cv2.subtract(mask, cv2.erode(mask, BORDER_KERNEL))
    raw = cv2.HoughLinesP(
        border,
        1,
        math.pi / 180.0,
        params.hough_threshold,
        minLineLength=params.min_length_px,
        maxLineGap=params.max_gap_px,
    )
    if raw is None:
        return np.zeros((0, 4))
    segments = raw.reshape(-1, 4).astype(float)
    return merge_segments(
        segments, params.merge_angle_deg, params.merge_distance_px, stripe_widths_px(mask, segments)
    )


def stripe_widths_px(mask: np.ndarray, segments: np.ndarray, reach_px: int = 30) -> np.ndarray:
    """Width of the mask's stripe across each segment's midpoint (N,), in pixels.

    A near line is a stripe tens of pixels wide and the Hough transform finds several segments
    inside it; they are one line if they lie within the stripe's width of each other.
    """
    height, width = mask.shape
    mid = (segments[:, :2] + segments[:, 2:]) / 2
    direction = segments[:, 2:] - segments[:, :2]
    normal = np.column_stack([-direction[:, 1], direction[:, 0]])
    normal /= np.maximum(pr.norm_rows(normal, keepdims=True), 1e-9)
    steps = np.arange(-reach_px, reach_px + 1)
    points = mid[:, None, :] + steps[None, :, None] * normal[:, None, :]
    cols = np.clip(np.round(points[..., 0]).astype(int), 0, width - 1)
    rows = np.clip(np.round(points[..., 1]).astype(int), 0, height - 1)
    on = mask[rows, cols] > 0
    # The run of stripe pixels through the midpoint, out to the first gap on either side.
    before = np.cumprod(on[:, reach_px::-1], axis=1).sum(axis=1)
    after = np.cumprod(on[:, reach_px:], axis=1).sum(axis=1)
    return np.maximum(before + after - 1, 0).astype(float)


def segment_angles(segments: np.ndarray) -> np.ndarray:
    """Undirected angle of each segment (N, 4) in [0, pi)."""
    return np.mod(
        tm.arctan2(segments[:, 3] - segments[:, 1], segments[:, 2] - segments[:, 0]), math.pi
    )


def merge_segments(
    segments: np.ndarray, angle_deg: float, distance_px: float, widths_px: np.ndarray | None = None
) -> np.ndarray:
    """Greedy grouping of near-collinear segments; each group becomes its extent along its line.

    Longest first: a segment joins the first group whose seed (its longest segment) it lies
    along: angle within ``angle_deg`` and both end points within ``distance_px`` of the seed's
    line, or within the stripe's width there (``widths_px``, per segment) when that is more. A
    group is replaced by the span of its end points along the seed's direction, at the mean
    offset of its end points from that line. Who may join whom is one (N, N) test up front.
    """
    if len(segments) == 0:
        return np.zeros((0, 4))
    lengths = tm.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
    order = np.argsort(-lengths, kind="stable")  # ties in order: numpy's SIMD sorts differ
    segments = segments[order]
    widths = None if widths_px is None else np.asarray(widths_px)[order]
    starts, ends = segments[:, :2], segments[:, 2:]
    lengths = np.maximum(pr.norm_rows(ends - starts), 1e-9)
    directions = (ends - starts) / lengths[:, None]
    normals = np.column_stack([-directions[:, 1], directions[:, 0]])
    angles = segment_angles(segments)
    diff = np.abs(angles[:, None] - angles[None, :])
    close = np.minimum(diff, math.pi - diff) <= math.radians(angle_deg)
    # offsets[i, j]: how far segment i's end points lie from segment j's line.
    offset_a = np.abs(pr.dot_rows(starts[:, None, :] - starts[None, :, :], normals[None]))
    offset_b = np.abs(pr.dot_rows(ends[:, None, :] - starts[None, :, :], normals[None]))
    reach = distance_px if widths is None else np.maximum(distance_px, widths)[None, :]
    fits = close & (offset_a <= reach) & (offset_b <= reach)
    group_of = np.full(len(segments), -1)
    seeds: list[int] = []
    for i in range(len(segments)):
        joined = np.nonzero(fits[i, seeds])[0] if seeds else ()
        if len(joined):
            group_of[i] = seeds[joined[0]]
        else:
            seeds.append(i)
            group_of[i] = i
    merged = []
    for seed in seeds:
        members = group_of == seed
        points = np.vstack([starts[members], ends[members]])
        origin, direction, normal = starts[seed], directions[seed], normals[seed]
        t = pr.matmul(points - origin, direction)
        base = origin + float(np.mean(pr.matmul(points - origin, normal))) * normal
        merged.append(np.concatenate([base + t.min() * direction, base + t.max() * direction]))
    return np.array(merged)

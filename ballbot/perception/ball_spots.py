"""Small balls as spots: peaks of a difference of Gaussians over the image's yellowness.

A far ball in a hazy photo is a few pixels across and pale: its hue and saturation sit near the
court's, its R - B stands a little above the court's, and the mean shift (ball_detector.py)
averages it into the court or joins it to the line it lies on. What still tells it is a small,
round spot yellower than what surrounds it: a peak of the difference of Gaussians (a
scale-space blob detector, Lindeberg 1998; Lowe 2004 for the DoG as the Laplacian's
approximation) over the yellowness R + G - 2B, which is near zero on the grey lines and the
green court alike and large on optic yellow. A white line is no peak of it (R + G - 2B ~ 0), and
a long yellowish fringe is a ridge, not a peak. Each peak's blob is the connected pixels around
it whose DoG is at least half the peak's: the spot as wide as the ball, whatever its contrast.
The peak's half-response blob is a larger ball's lit core (a 12-16 px ball gives a 6 px blob,
IoU under 0.3 with the ball): the spot is grown to the connected pixels whose yellowness is at
least halfway from the window's median (the court) to the core's mean, and that is its blob when
it stays inside a wider window and is as ball-sized and round as a spot must be.
A spot is kept only where it is the scale-space extremum over the two scales: a peak that
responds more at twice the scale (the same DoG on the half-size image) is the lit middle of a
larger ball, which the mean shift outlines whole.
The learned check (ball_check.py) judges the spots with the other blobs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ballbot.distance_map import exact_gaussian_blur
from ballbot.perception.ball_check import blob_features
from ballbot.perception.ball_detection import BallDetection
from ballbot.perception.ball_size import BallSizeModel


@dataclass(frozen=True, slots=True, kw_only=True)
class SpotParams:
    """Tuning of the spot stage.

    Attributes:
        inner_sigma_px: the DoG's narrow Gaussian (a ball of 2-5 px radius responds most).
        outer_sigma_px: its wide one (the court around the ball).
        min_response: a peak's DoG of R + G - 2B (0-510 scale) at least this; the court's
            texture, JPEG and salt noise reach ~10 at their 99.5th percentile (12 gave 3
            fewer dev balls a blob; 8 more noise than the check turns away).
        blob_fraction: a spot's pixels have at least this fraction of its peak's response.
        max_radius_px: spots of a larger equivalent radius are left to the mean shift.
        max_spots: most spots per 320x240 of image, strongest first.
        window_px: half-width of the window a spot's blob is grown in.
        extent_window_px: half-width of the window its half-contrast extent is grown in (0:
            the spot is its half-response blob).
    """

    inner_sigma_px: float = 1.5
    outer_sigma_px: float = 4.0
    min_response: float = 10.0
    blob_fraction: float = 0.5
    max_radius_px: float = 5.0
    max_spots: int = 24
    window_px: int = 8
    extent_window_px: int = 16


def yellowness(image_bgr: np.ndarray) -> np.ndarray:
    """(H, W) float32 R + G - 2B."""
    channels = image_bgr.astype(np.float32)
    return channels[:, :, 2] + channels[:, :, 1] - 2.0 * channels[:, :, 0]


def yellowness_dog(yellow: np.ndarray, params: SpotParams) -> np.ndarray:
    """(H, W) float32 difference of Gaussians of the ``yellowness``."""
    # Exact blurs (distance_map.py): OpenCV's float32 blur rounds differently by machine.
    narrow = exact_gaussian_blur(yellow, params.inner_sigma_px)
    wide = exact_gaussian_blur(yellow, params.outer_sigma_px)
    return narrow - wide


def coarse_dog(yellow: np.ndarray, params: SpotParams) -> np.ndarray:
    """(H/2, W/2) float32 the same DoG at twice the scale (on the half-size yellowness)."""
    return yellowness_dog(cv2.pyrDown(yellow), params)


def spot_peaks(
    dog: np.ndarray, coarse: np.ndarray, params: SpotParams, allowed: np.ndarray
) -> list[tuple[int, int]]:
    """(col, row) of the strongest local maxima of ``dog`` inside ``allowed``, strongest first.

    Only the peaks whose response at twice the scale (``coarse``, half size) is not larger.
    """
    peaks = (dog >= cv2.dilate(dog, np.ones((5, 5), np.uint8))) & allowed
    peaks &= dog >= params.min_response
    rows, cols = np.nonzero(peaks)
    half_rows = np.minimum(rows // 2, coarse.shape[0] - 1)
    half_cols = np.minimum(cols // 2, coarse.shape[1] - 1)
    finest = coarse[half_rows, half_cols] <= dog[rows, cols]
    rows, cols = rows[finest], cols[finest]
    most = max(params.max_spots, round(params.max_spots * dog.size / 76800))
    order = np.argsort(-dog[rows, cols], kind="stable")[:most]
    return [(int(cols[i]), int(rows[i])) for i in order]


def spot_blob(
    dog: np.ndarray, peak: tuple[int, int], params: SpotParams
) -> tuple[tuple[int, int], np.ndarray] | None:
    """The spot around ``peak``: (crop origin x, y) and its (h, w) bool pixels in the crop.

    The crop is the window around the peak grown by a margin, so the blob never reaches its
    edge; None when the blob does (it is part of something larger) or is larger than a spot.
    """
    col, row = peak
    m = params.window_px
    x0, y0 = max(0, col - m), max(0, row - m)
    x1, y1 = min(dog.shape[1], col + m + 1), min(dog.shape[0], row + m + 1)
    window = dog[y0:y1, x0:x1] >= params.blob_fraction * dog[row, col]
    _, labels = cv2.connectedComponents(window.astype(np.uint8), connectivity=4)
    blob = labels == labels[row - y0, col - x0]
    if blob[0].any() or blob[-1].any() or blob[:, 0].any() or blob[:, -1].any():
        return None
    if np.sqrt(blob.sum() / np.pi) > params.max_radius_px:
        return None
    return (x0, y0), blob


def spot_extent(
    yellow: np.ndarray,
    peak: tuple[int, int],
    spot: tuple[tuple[int, int], np.ndarray],
    params: SpotParams,
) -> tuple[tuple[int, int], np.ndarray] | None:
    """The spot grown to half its yellowness contrast: (crop origin x, y), (h, w) bool pixels.

    The crop is the grown blob's box and ``window_px`` around it (the ring its features read,
    as wide as a spot's own). None when the blob reaches its window's edge (part of something
    larger) or holds no more than the spot's own blob.
    """
    (x0, y0), core = spot
    col, row = peak
    m = params.extent_window_px
    x1, y1 = max(0, col - m), max(0, row - m)
    window = yellow[y1 : min(yellow.shape[0], row + m + 1), x1 : min(yellow.shape[1], col + m + 1)]
    middle = window.size // 2
    court = float(np.partition(window, middle, axis=None)[middle])
    inside = yellow[y0 : y0 + core.shape[0], x0 : x0 + core.shape[1]][core]
    above = (window >= 0.5 * (float(inside.mean()) + court)).astype(np.uint8)
    if not above[row - y1, col - x1]:
        return None
    _, labels, stats, _ = cv2.connectedComponentsWithStats(above, connectivity=4)
    label = labels[row - y1, col - x1]
    x, y, w, h, area = (int(v) for v in stats[label])
    if x == 0 or y == 0 or x + w == window.shape[1] or y + h == window.shape[0]:
        return None
    if area <= core.sum():
        return None
    margin = params.window_px  # as much court around it as a spot's own window has
    bx, by = max(0, x - margin), max(0, y - margin)
    blob = labels[by : y + h + margin, bx : x + w + margin] == label
    return (x1 + bx, y1 + by), blob


def spot_detections(
    image: np.ndarray,
    maps: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    allowed: np.ndarray,
    size_model: BallSizeModel,
    params: SpotParams,
) -> list[tuple[BallDetection, np.ndarray]]:
    """The spots as ball-sized and round as balls, with their features for the learned check.

    No colour test here: a spot is yellower than the court around it by construction, and
    how pale a ball may be is the learned check's to judge from the features. ``maps``: the
    R - B contrast, the yellowness DoG, the same at twice the scale, and the yellowness.
    """
    contrast, dog, coarse, yellow = maps
    out = []
    for peak in spot_peaks(dog, coarse, params, allowed):
        spot = spot_blob(dog, peak, params)
        if spot is None:
            continue
        extent = spot_extent(yellow, peak, spot, params) if params.extent_window_px > 0 else None
        sized = [s for s in (extent, spot) if s is not None and _ball_sized(s, size_model)]
        if not sized:
            continue
        (x0, y0), blob = sized[0]
        rows, cols = np.nonzero(blob)
        w, h = int(np.ptp(cols)) + 1, int(np.ptp(rows)) + 1
        radius = math.sqrt(blob.sum() / math.pi)
        window = (slice(y0, y0 + blob.shape[0]), slice(x0, x0 + blob.shape[1]))
        crop = np.ascontiguousarray(image[window])
        rho = max(w, h) / min(w, h)
        detection = BallDetection(
            centre_px=(x0 + float(cols.mean()), y0 + float(rows.mean())),
            radius_px=radius,
            score=0.5,
            box_xywh=(x0 + int(cols.min()), y0 + int(rows.min()), w, h),
            area_px=int(blob.sum()),
            rho=rho,
            delta=0.0,
        )
        maps_crop = (contrast[window], dog[window])
        features = blob_features(
            crop, crop, maps_crop, blob, rho=rho, delta=0.0, is_part=False, is_spot=True
        )
        out.append((detection, features))
    return out


def _ball_sized(spot: tuple[tuple[int, int], np.ndarray], size_model: BallSizeModel) -> bool:
    """A spot's blob is as large as a ball at its row and about as wide as tall."""
    (_, y0), blob = spot
    rows, cols = np.nonzero(blob)
    w, h = int(np.ptp(cols)) + 1, int(np.ptp(rows)) + 1
    low, high = size_model.radius_range_px(y0 + float(rows.mean()))
    return low <= math.sqrt(blob.sum() / math.pi) <= high and max(w, h) <= 2 * min(w, h) + 1

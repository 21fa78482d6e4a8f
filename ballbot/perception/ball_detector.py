"""Ball detector (paper §VI-A): mean-shift posterization, flood-filled blobs, shape and colour.

The paper's pipeline, stage by stage: only the region below the horizon; mean-shift
clustering over space and colour (Comaniciu and Meer 1999, ``cv2.pyrMeanShiftFiltering``)
posterizes it into near-constant patches; a flood fill grows each patch into a connected
component; components larger than a ball can be at their image row are dropped; contours
(Suzuki and Abe 1985, ``cv2.findContours``) and a least-squares ellipse (Fitzgibbon et al. 1996,
``cv2.fitEllipse``) give rho = M/m and Delta = 1 - area(blob)/area(ellipse); an HSV test keeps
optic yellow. The survivors are the balls (or the largest one in single-ball mode).

"Successive filtering leads to a progressively diminishing set of candidates", the paper says;
we start the diminishing earlier: mean-shift runs only on crops around pixels whose colour
could be a ball's (red well above blue: optic yellow has both red and green and little blue,
the court, its lines, stones and the sky do not). That keeps a frame under ~10 ms on one core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from ballbot.perception.ball_candidates import (
    BALL_HUE_RANGE,
    CandidateParams,
    candidate_masks,
    candidate_regions,
    contrast_map,
    despeckled,
)
from ballbot.perception.ball_check import BallCheck, blob_features, shipped_check
from ballbot.perception.ball_detection import BallDetection, suppress_duplicates
from ballbot.perception.ball_size import BallSizeModel
from ballbot.perception.ball_spots import (
    SpotParams,
    coarse_dog,
    spot_detections,
    yellowness,
    yellowness_dog,
)
from ballbot.perception.blob_split import inscribed_part, split_blob

TINY_BLOB_PX = 12  # fewer pixels than this carry no useful ellipse
SPLIT_VERDICTS = ("not round", "too large", "leaks out")  # what a blob of several balls fails


@dataclass(frozen=True, slots=True, kw_only=True)
class BallDetectorParams:
    """Tuning of the detector: defaults from the twin's renders and the real dev photos.

    Attributes:
        candidates: the candidate stage (ball_candidates.py).
        spots: the small-ball stage (ball_spots.py); None leaves small balls to the mean shift.
        max_candidates: most candidate regions examined per frame (the most ball-sized).
        crop_margin_px: context around a candidate for the mean shift, at least ...
        crop_margin_frac: ... and this fraction of the candidate's larger side: a candidate
            may cover only part of its ball (the lit top), and a crop a fixed few pixels
            wider than it would cut the ball, whose blob then touches the crop's edge.
        meanshift_spatial_px: mean-shift spatial window radius.
        meanshift_colour: mean-shift colour window radius, for a crop whose brightest
            channel reaches ``meanshift_reference_level``; a darker crop gets a window
            smaller in proportion, down to ``meanshift_min_scale`` of it.
        max_rho: largest major/minor axis ratio of a ball's ellipse.
        max_delta: largest 1 - area/ellipse area.
        hue_range: OpenCV hue (0-180) of optic yellow: from sunset orange (22) through midday
            yellow (35) to the pale yellow-green of a far ball in a phone photo (up to ~52); the
            court is at 55-70, white lines lit by a setting sun at ~16, skin below 19.
        min_saturation: of the blob's mean colour.
        min_saturation_tiny: of a tiny blob's (under 12 px, too few for an ellipse): with no
            shape to go by, only a strong colour tells a far ball from the yellowish fringe
            where a leg or a stone blurs into the court (saturation ~60-80 against a ball's
            ~120 and up).
        min_value: of the blob's mean colour ...
        min_value_contrasted: ... or this, for a blob whose R - B stands out from the court
            around it (``candidates.relative_red_minus_blue``): a far ball in the dusk is
            dark (value 50-57 on a sunset render) but still much redder than the court.
        min_pale_contrast: a pale blob (saturation under ``min_saturation``, a far ball in
            haze) is a ball's colour when its mean R - B stands this far above the court
            around it (its pixels' fringe brings the mean under the candidates' 14).
        max_chromaticity_step: the blob's pixels are this close to the seed's chromaticity.
        split_core_fraction: a blob that is no ball is split where its distance transform
            exceeds this fraction of its maximum (blob_split.py) ...
        overlap_core_fraction: ... or this, when that leaves one core and two balls' worth
            of blob (balls that overlap in the image).
        pair_min_rho: a blob that passes as a ball but is this elongated is split too, its
            parts judged beside it (the duplicate suppression keeps the parts when both pass).
        horizon_margin_px: search from this many rows above the horizon.
        check: the learned last stage (ball_check.py); None keeps every blob that passed.
    """

    candidates: CandidateParams = CandidateParams()
    spots: SpotParams | None = SpotParams()
    max_candidates: int = 24
    crop_margin_px: int = 5
    crop_margin_frac: float = 0.75
    meanshift_spatial_px: int = 3
    meanshift_colour: int = 28
    meanshift_reference_level: float = 160.0
    meanshift_min_scale: float = 0.35
    max_rho: float = 1.9
    max_delta: float = 0.4
    hue_range: tuple[int, int] = BALL_HUE_RANGE
    min_saturation: int = 45
    min_saturation_tiny: int = 100
    min_value: int = 60
    min_value_contrasted: int = 45
    min_pale_contrast: float = 10.0
    max_chromaticity_step: float = 0.09
    split_core_fraction: float = 0.6
    overlap_core_fraction: float = 0.8
    pair_min_rho: float = 1.4
    check: BallCheck | None = field(default_factory=shipped_check, compare=False)
    horizon_margin_px: int = 4


@dataclass(slots=True)
class DetectionTrace:
    """What each stage kept, for figures and debugging (pass one in to have it filled)."""

    candidates: np.ndarray | None = None  # (H, W) bool candidate pixels
    crops: list[tuple[tuple[int, int, int, int], np.ndarray]] = field(default_factory=list)
    components: list[tuple[np.ndarray, str]] = field(default_factory=list)  # (contour, verdict)
    # every blob the classical stages passed, with its features, before the learned check
    checked: list[tuple[BallDetection, np.ndarray]] = field(default_factory=list)


def detect_balls(
    image_bgr: np.ndarray,
    size_model: BallSizeModel,
    params: BallDetectorParams | None = None,
    *,
    horizon_row: float | None = None,
    ignore: np.ndarray | None = None,
    multi: bool = True,
    trace: DetectionTrace | None = None,
) -> list[BallDetection]:
    """Find balls.

    Args:
        image_bgr: (H, W, 3) uint8 image.
        size_model: plausible ball radii per row (CameraSizeModel or PixelSizeModel).
        params: tuning (None: the defaults, with the shipped learned check).
        horizon_row: image row of the horizon; None searches the whole image.
        ignore: (H, W) bool pixels to leave out (the robot's pickup, letterbox bars).
        multi: all survivors (best first), or only the largest one (the paper's mode).
        trace: filled with the intermediate stages when given.

    Returns:
        Detections, best score first.
    """
    params = params or BallDetectorParams()
    height, width = image_bgr.shape[:2]
    first_row = (
        0
        if horizon_row is None
        else int(np.clip(np.floor(horizon_row) - params.horizon_margin_px, 0, height))
    )
    image_bgr = despeckled(image_bgr, params.candidates.impulse_fraction)
    contrast = contrast_map(image_bgr, params.candidates)
    candidates, absolute = candidate_masks(
        image_bgr, contrast, params.candidates, first_row, ignore
    )
    if trace is not None:
        trace.candidates = candidates
    yellow = yellowness(image_bgr)
    dog = yellowness_dog(yellow, params.spots or SpotParams())
    # max_candidates is per 320x240 frame: a larger photo shows more of the court.
    most = max(params.max_candidates, round(params.max_candidates * height * width / 76800))
    found: list[tuple[BallDetection, np.ndarray]] = []
    for box, radius_range in candidate_regions(
        candidates, absolute, size_model.radius_range_px, most
    ):
        found += _examine(image_bgr, (contrast, dog), box, radius_range, params, trace)
    if params.spots is not None:
        allowed = np.zeros((height, width), bool)
        allowed[first_row:] = True
        if ignore is not None:
            allowed &= ~ignore
        coarse = coarse_dog(yellow, params.spots)
        found += spot_detections(
            image_bgr, (contrast, dog, coarse, yellow), allowed, size_model, params.spots
        )
    found = suppress_duplicates(_checked(found, params.check, trace))
    if not multi and found:
        return [max(found, key=lambda d: d.area_px)]
    return sorted(found, key=lambda d: -d.score)


def _examine(
    image: np.ndarray,
    maps: tuple[np.ndarray, np.ndarray],
    box: tuple[int, int, int, int],
    radius_range: tuple,
    params: BallDetectorParams,
    trace: DetectionTrace | None,
) -> list[tuple[BallDetection, np.ndarray]]:
    """Mean shift, flood fill, contour, ellipse and colour tests on one candidate region.

    A blob that fails as one ball for its shape or size (two touching balls, a ball and the
    line or the tape it lies on) is cut into the balls it may hold and each part judged.
    ``maps``: the image's R - B ``contrast_map`` and its ``yellowness_dog``.
    """
    contrast, dog = maps
    x, y, w, h = box
    m = max(params.crop_margin_px, math.ceil(params.crop_margin_frac * max(w, h)))
    x0, y0 = max(0, x - m), max(0, y - m)
    x1, y1 = min(image.shape[1], x + w + m), min(image.shape[0], y + h + m)
    crop = np.ascontiguousarray(image[y0:y1, x0:x1])
    # maxLevel 0: the default level 1 smears a 3 px ball's colour over its neighbours.
    posterized = cv2.pyrMeanShiftFiltering(
        crop, params.meanshift_spatial_px, _colour_window(crop, params), maxLevel=0
    )
    if trace is not None:
        trace.crops.append(((x0, y0, x1 - x0, y1 - y0), posterized))
    contrast_crop = contrast[y0:y1, x0:x1]
    yellow = _ball_coloured(posterized, contrast_crop, params)
    seed = _seed(posterized, yellow, (x - x0, y - y0, w, h))
    if seed is None:
        return []
    blob = _flood(posterized, seed, yellow & _same_chromaticity(posterized, seed, params))
    verdict, detection = _judge(blob, posterized, contrast_crop, (x0, y0), radius_range, params)
    judged = [(blob, verdict, detection)]
    if detection is None:
        parts = _parts(blob, params) if verdict in SPLIT_VERDICTS else []
        judged = judged if not parts else []
    else:  # an elongated ball may be two merged: its parts are judged beside it
        parts = _pair(blob, params) if detection.rho >= params.pair_min_rho else []
    judged += [
        (p, *_judge(p, posterized, contrast_crop, (x0, y0), radius_range, params)) for p in parts
    ]
    if trace is not None:
        _record(trace, [(part, verdict) for part, verdict, _ in judged], (x0, y0))
    return [
        (
            d,
            blob_features(
                crop,
                posterized,
                (contrast_crop, dog[y0:y1, x0:x1]),
                p,
                rho=d.rho,
                delta=d.delta,
                is_part=p is not blob,
            ),
        )
        for p, _, d in judged
        if d is not None
    ]


def _record(trace: DetectionTrace, judged: list, offset: tuple[int, int]) -> None:
    """Each judged blob's outline and verdict, in image coordinates, into the trace."""
    for part, verdict in judged:
        contours, _ = cv2.findContours(
            part.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
        )
        if contours:
            trace.components.append((contours[0] + np.array(offset), verdict))


def _pair(blob: np.ndarray, params: BallDetectorParams) -> list[np.ndarray]:
    """The balls a round-enough but elongated blob splits into (none when it does not)."""
    for fraction in (params.split_core_fraction, params.overlap_core_fraction):
        parts = split_blob(blob, fraction)
        if len(parts) > 1:
            return parts
    return []


def _parts(blob: np.ndarray, params: BallDetectorParams) -> list[np.ndarray]:
    """A blob that is no ball, cut into the balls it may hold (none if it cannot be cut).

    Touching balls split at the humps of the distance transform; a single hump is a ball
    grown into something beside it, and its largest inscribed disc is what is left of it;
    unless what lies beside the disc is as thick as a ball: then two balls overlapping so much
    that their neck is nearly as wide as they are, split again at a higher core fraction.
    """
    parts = split_blob(blob, params.split_core_fraction)
    if len(parts) > 1:
        return parts
    inscribed = inscribed_part(blob)
    if inscribed is None:
        parts = split_blob(blob, params.overlap_core_fraction)
        return parts if len(parts) > 1 else []
    return [] if np.array_equal(inscribed, blob) else [inscribed]


def _checked(
    found: list[tuple[BallDetection, np.ndarray]],
    check: BallCheck | None,
    trace: DetectionTrace | None,
) -> list[BallDetection]:
    """The blobs the learned check calls balls, scored with its probability."""
    if trace is not None:
        trace.checked += found
    if check is None or not found:
        return [detection for detection, _ in found]
    probability = check.probability(np.stack([features for _, features in found]))
    return [
        replace(detection, score=float(p))
        for (detection, _), p in zip(found, probability, strict=True)
        if p >= check.threshold
    ]


def _colour_window(crop: np.ndarray, params: BallDetectorParams) -> float:
    """The mean-shift colour radius for a crop, scaled with its exposure.

    Dimmer light scales every colour difference down with it: a far ball in the dusk differs
    from the court by less than the daylight window and would be averaged into it.
    """
    scale = float(crop.max()) / params.meanshift_reference_level
    return params.meanshift_colour * min(1.0, max(params.meanshift_min_scale, scale))


def _ball_coloured(
    posterized: np.ndarray, contrast: np.ndarray, params: BallDetectorParams
) -> np.ndarray:
    """(h, w) bool: posterized patches whose colour is optic yellow, lit or shaded, or pale.

    Shading darkens a patch but keeps its hue, so value and saturation are asked for loosely
    here; the blob's mean colour must pass the full test later. A pale patch (a far ball in
    haze) counts when its R - B stands out from the court around it (``contrast``).
    """
    hsv = cv2.cvtColor(posterized, cv2.COLOR_BGR2HSV)
    hue = hsv[:, :, 0]
    lo, hi = params.hue_range
    lit = hsv[:, :, 2] >= 0.6 * params.min_value
    vivid = (hue <= hi) & (hsv[:, :, 1] >= 0.7 * params.min_saturation)
    pale = (hue <= params.candidates.pale_hue_max) & (
        contrast >= 0.5 * params.candidates.relative_red_minus_blue
    )
    return (hue >= lo) & lit & (vivid | pale)


def _seed(
    posterized: np.ndarray, yellow: np.ndarray, box: tuple[int, int, int, int]
) -> tuple[int, int] | None:
    """The candidate region's most ball-coloured pixel (largest R - B among yellow ones)."""
    x, y, w, h = box
    patch = posterized[y : y + h, x : x + w].astype(np.int16)
    score = np.where(yellow[y : y + h, x : x + w], patch[:, :, 2] - patch[:, :, 0], -1000)
    row, col = np.unravel_index(int(np.argmax(score)), score.shape)
    if score[row, col] <= -1000:
        return None
    return int(x + col), int(y + row)


def _same_chromaticity(
    posterized: np.ndarray, seed: tuple[int, int], params: BallDetectorParams
) -> np.ndarray:
    """(h, w) bool: pixels with the seed's chromaticity (r, g) = (R, G) / (R + G + B).

    Shading scales a surface's channels together and leaves its chromaticity: the lit and the
    shaded side of a ball agree, the orange-lit leg or stone beside it does not.
    """
    rgb = posterized[:, :, ::-1].astype(np.float32) + 1.0
    chroma = rgb[:, :, :2] / rgb.sum(axis=2, keepdims=True)
    distance = np.abs(chroma - chroma[seed[1], seed[0]]).max(axis=2)
    return distance <= params.max_chromaticity_step


def _flood(posterized: np.ndarray, seed: tuple[int, int], yellow: np.ndarray) -> np.ndarray:
    """(h, w) bool: the connected optic-yellow patches of the posterized crop around ``seed``.

    A flood fill over the posterized image (8-connected) that may cross from patch to patch,
    lit top to shaded bottom, but never into a patch of another colour.
    """
    h, w = posterized.shape[:2]
    mask = np.ones((h + 2, w + 2), np.uint8)  # 1 blocks the fill ...
    mask[1:-1, 1:-1][yellow] = 0  # ... except on ball-coloured patches
    flags = 8 | cv2.FLOODFILL_MASK_ONLY | (2 << 8)
    cv2.floodFill(posterized.copy(), mask, seed, (0, 0, 0), (255, 255, 255), (255, 255, 255), flags)
    return mask[1:-1, 1:-1] == 2


def _judge(
    blob: np.ndarray,
    posterized: np.ndarray,
    contrast: np.ndarray,
    offset: tuple[int, int],
    radius_range: tuple[float, float],
    params: BallDetectorParams,
) -> tuple[str, BallDetection | None]:
    """Size, shape and colour tests; returns (verdict, detection or None)."""
    area = int(blob.sum())
    if area == 0:
        return "empty", None
    low, high = radius_range
    equivalent_r = math.sqrt(area / math.pi)
    if equivalent_r > high:
        return "too large", None
    if equivalent_r < low:
        return "too small", None
    if blob[0].any() or blob[-1].any() or blob[:, 0].any() or blob[:, -1].any():
        return "leaks out", None  # grew to the crop's edge: part of something bigger
    rows, cols = np.nonzero(blob)
    tiny = area < TINY_BLOB_PX
    centre, radius, rho, delta = _shape(blob, area, rows, cols)
    if tiny:
        # No ellipse for so few pixels; a far ball's blob is still about as wide as tall,
        # a fringe along a leg or a post is one pixel wide and several tall.
        w, h = int(np.ptp(cols)) + 1, int(np.ptp(rows)) + 1
        rho = max(w, h) / min(w, h)
        if max(w, h) > 2 * min(w, h) + 1:
            return "not round", None
    elif rho > params.max_rho or delta > params.max_delta:
        return "not round", None
    hue, saturation, value = _mean_hsv(posterized, blob)
    lo_hue, hi_hue = params.hue_range
    min_saturation = params.min_saturation_tiny if tiny else params.min_saturation
    vivid = hue <= hi_hue and saturation >= min_saturation
    mean_contrast = float(contrast[blob].mean())
    contrasted = mean_contrast >= params.candidates.relative_red_minus_blue
    pale = hue <= params.candidates.pale_hue_max and mean_contrast >= params.min_pale_contrast
    lit = value >= (params.min_value_contrasted if contrasted else params.min_value)
    if not (hue >= lo_hue and lit and (vivid or pale)):
        return "not yellow", None
    score = _score(hue, params.hue_range, rho, delta, equivalent_r, radius_range)
    box = (
        int(cols.min() + offset[0]),
        int(rows.min() + offset[1]),
        int(np.ptp(cols) + 1),
        int(np.ptp(rows) + 1),
    )
    return "ball", BallDetection(
        centre_px=(centre[0] + offset[0], centre[1] + offset[1]),
        radius_px=radius,
        score=score,
        box_xywh=box,
        area_px=area,
        rho=rho,
        delta=delta,
    )


def _shape(
    blob: np.ndarray, area: int, rows: np.ndarray, cols: np.ndarray
) -> tuple[tuple[float, float], float, float, float]:
    """Centre, radius, rho and Delta from the least-squares ellipse of the blob's contour.

    Blobs whose contour has fewer than 5 points (a ball a few pixels across) cannot carry an
    ellipse; they count as round, with their pixel centroid and equivalent radius.
    """
    contours, _ = cv2.findContours(blob.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=len)
    if len(contour) < 5 or area < TINY_BLOB_PX:
        return (float(cols.mean()), float(rows.mean())), math.sqrt(area / math.pi), 1.0, 0.0
    (cx, cy), (a, b), _ = cv2.fitEllipse(contour)
    major, minor = max(a, b), max(min(a, b), 1e-6)
    ellipse_area = math.pi * major * minor / 4.0
    # The blob's area counts whole pixels, the ellipse passes through their centres: compare
    # like with like by growing the ellipse by half a pixel.
    grown = math.pi * (major + 1.0) * (minor + 1.0) / 4.0
    delta = max(0.0, 1.0 - area / grown) if ellipse_area > 0 else 1.0
    return (float(cx), float(cy)), (major + minor) / 4.0, major / minor, delta


def _mean_hsv(posterized: np.ndarray, blob: np.ndarray) -> tuple[float, float, float]:
    mean = posterized[blob].mean(axis=0).astype(np.uint8).reshape(1, 1, 3)
    hue, saturation, value = cv2.cvtColor(mean, cv2.COLOR_BGR2HSV)[0, 0]
    return float(hue), float(saturation), float(value)


def _score(
    hue: float,
    hue_range: tuple[int, int],
    rho: float,
    delta: float,
    radius: float,
    radius_range: tuple[float, float],
) -> float:
    centre, half = (hue_range[0] + hue_range[1]) / 2, (hue_range[1] - hue_range[0]) / 2
    colour = max(0.0, 1.0 - abs(hue - centre) / half)
    shape = (1.0 / rho) * (1.0 - delta)
    low, high = radius_range
    expected = (low + high) / 2
    size = max(0.0, 1.0 - abs(radius - expected) / max(high - low, 1e-6))
    return float(np.clip(0.4 * colour + 0.4 * shape + 0.2 * size, 0.0, 1.0))

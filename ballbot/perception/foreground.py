"""What stands on the court in front of it: people, bags, a ball basket, the net's mesh.

The court-line localization compares line detections with the court model; a person in view
breaks that in two ways. The edges of legs, white shoes and a white kit look like lines (the
shoes, a short bright stripe on the ground, look just like a far court line), and a body hides
the lines behind it, which the model then expects and misses. Both are fixed by knowing where
something stands: detections on or next to it are dropped, and the expected lines it covers
are not expected (``ballbot.localization.observation``).

Without stereo (which plugs in here as another mask) the cue is colour. The ground ahead is a
few large surfaces (the court, the run-off, the white paint), whatever the light or the
surface colour: the colours of most pixels in the searched rows are, by definition, the ground.
So the ground's colours are learnt from each image itself, from a chroma histogram (CIE Lab's a
and b, which a shadow or the light's brightness moves little): a surface is a cell holding a
good share of the pixels and the populated cells around it (its texture, noise and shading);
an object of one uniform colour makes a dense cell too, but an isolated one. A pixel is
foreground when its chroma is in no surface and it is not line paint (the line
detector's stripes, grown a little for their blurred borders). Foreground specks are dropped;
compact pieces of paint touching what remains join it (white shoes and a white kit look like
paint; a court line passing behind a player is long, and stays out), and the whole is grown by
a margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

import ballbot.transcendental as tm


@dataclass(frozen=True, slots=True, kw_only=True)
class ForegroundParams:
    """Tuning of the foreground mask.

    Attributes:
        bin_size: chroma histogram cell, Lab a/b units (0-255 scale).
        surface_share: a cell with this share of the non-paint pixels is a surface's ...
        populated_share: ... and so are the cells joined to it holding at least this share ...
        ground_grow_bins: ... all grown by this many cells (texture, noise, a shadow's tint).
        min_pixels: a foreground blob smaller than this (pixels) is a speck, or a ball.
        min_height_px: and one shorter than this is not something standing ...
        max_aspect: ... nor one this many times wider than tall (the far edge of the ground,
            the foot of a fence, a shadow's band).
        margin_px: what remains is grown by this much (the shoes beside the legs).
        paint_grow_px: the paint mask is grown by this much (a stripe's blurred border).
        attached_px: a piece of paint at most this long and wide that touches something
            standing is part of it (a shoe; a court line is longer).
        min_region_rows: with fewer searched rows than this there is nothing to learn from.
    """

    bin_size: int = 4
    surface_share: float = 0.04
    populated_share: float = 0.002
    ground_grow_bins: int = 1
    min_pixels: int = 30
    min_height_px: int = 8
    max_aspect: float = 4.0
    margin_px: int = 5
    paint_grow_px: int = 2
    attached_px: int = 60
    min_region_rows: int = 12


SURFACE, STANDING, UNKNOWN = 1, 0, -1  # a pixel of ``ground_view``'s surface map


@dataclass(frozen=True, slots=True)
class GroundView:
    """What one image shows of the ground (``ground_view``).

    Attributes:
        surface: (H, W) int8: ``SURFACE`` where a court surface is seen, ``STANDING`` where a
            colour no surface has (something standing, the net's mesh), ``UNKNOWN`` above the
            first row looked at, on paint and where ignored.
        foreground: (H, W) bool: something standing on the ground (``foreground_mask``).
        lightness: (H, W) uint8 CIE L (0-255 scale), 0 above the first row looked at.
        lit: the median lightness of the court surface's pixels (0: none seen): what a
            court point in the light looks like here (one in a shadow is darker).
    """

    surface: np.ndarray
    foreground: np.ndarray
    lightness: np.ndarray
    lit: float = 0.0


def foreground_mask(
    image_bgr: np.ndarray,
    first_row: int,
    params: ForegroundParams = ForegroundParams(),
    ignore: np.ndarray | None = None,
    paint: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W) bool: pixels of something standing on the ground, from ``first_row`` down.

    Args:
        image_bgr: the image.
        first_row: rows above are not looked at (above the searched ground).
        params: tuning.
        ignore: (H, W) bool pixels to leave out (the robot's own pickup).
        paint: (H, W) the line detector's stripe mask (``court_lines.line_mask``), if any.
    """
    mask = np.zeros(image_bgr.shape[:2], bool)
    cells = _ground_cells(image_bgr, first_row, params, ignore, paint)
    if cells is not None:
        mask[cells.first_row :] = _standing(cells, paint, params)
    return mask


def ground_view(
    image_bgr: np.ndarray,
    first_row: int,
    params: ForegroundParams = ForegroundParams(),
    ignore: np.ndarray | None = None,
    paint: np.ndarray | None = None,
) -> GroundView:
    """The surface map and the foreground mask of an image (arguments: ``foreground_mask``)."""
    shape = image_bgr.shape[:2]
    mask = np.zeros(shape, bool)
    surface = np.full(shape, UNKNOWN, np.int8)
    lightness = np.zeros(shape, np.uint8)
    cells = _ground_cells(image_bgr, first_row, params, ignore, paint)
    if cells is None:
        return GroundView(surface, mask, lightness)
    first, ground, considered = cells.first_row, cells.ground, cells.considered
    mask[first:] = _standing(cells, paint, params)
    lightness[first:] = cells.lab[..., 0]
    surface[first:] = np.where(considered, np.where(ground, SURFACE, STANDING), UNKNOWN)
    on_surface = cells.lab[::2, ::2, 0][(ground & considered)[::2, ::2]]
    lit = float(np.median(on_surface)) if len(on_surface) else 0.0
    return GroundView(surface, mask, lightness, lit)


@dataclass(frozen=True, slots=True)
class _Cells:
    """The searched rows' Lab pixels, which are looked at, and which are a ground surface's."""

    first_row: int
    lab: np.ndarray
    considered: np.ndarray
    ground: np.ndarray


def _ground_cells(
    image_bgr: np.ndarray,
    first_row: int,
    params: ForegroundParams,
    ignore: np.ndarray | None,
    paint: np.ndarray | None,
) -> _Cells | None:
    """Each pixel from ``first_row`` down: on a ground surface or not (None: nothing to learn)."""
    height = image_bgr.shape[0]
    first_row = max(0, int(first_row))
    if height - first_row < params.min_region_rows:
        return None
    region = image_bgr[first_row:]
    lab = cv2.cvtColor(region, cv2.COLOR_BGR2Lab)
    considered = np.ones(region.shape[:2], bool)
    if paint is not None:
        size = 2 * params.paint_grow_px + 1
        grown = cv2.dilate(paint[first_row:].astype(np.uint8), np.ones((size, size), np.uint8))
        considered &= grown == 0
    if ignore is not None:
        considered &= ~ignore[first_row:]
    bins = 256 // params.bin_size
    cell = (lab[..., 1] // params.bin_size).astype(np.int32) * bins + (
        lab[..., 2] // params.bin_size
    ).astype(np.int32)
    counts = np.bincount(cell[considered], minlength=bins * bins)
    total = counts.sum()
    if total == 0:
        return None
    ground = _surface_cells(counts.reshape(bins, bins), total, params)[cell] != 0
    return _Cells(first_row, lab, considered, ground)


def _standing(cells: _Cells, paint: np.ndarray | None, params: ForegroundParams) -> np.ndarray:
    """The searched rows' foreground: blobs of no surface's colour, attached paint, a margin."""
    blobs = _standing_blobs((~cells.ground & cells.considered).astype(np.uint8), params)
    if paint is not None and blobs.any():
        blobs |= _attached_paint(paint[cells.first_row :], blobs, params)
    if params.margin_px > 0 and blobs.any():
        size = 2 * params.margin_px + 1
        blobs = cv2.dilate(blobs.astype(np.uint8), np.ones((size, size), np.uint8)).astype(bool)
    return blobs


def _surface_cells(counts: np.ndarray, total: int, params: ForegroundParams) -> np.ndarray:
    """(bins * bins,) uint8: the chroma cells of the ground's surfaces (see the module)."""
    populated = (counts >= params.populated_share * total).astype(np.uint8)
    count, labels = cv2.connectedComponents(populated, connectivity=8)
    surface = np.zeros(count, bool)
    surface[np.unique(labels[counts >= params.surface_share * total])] = True
    surface[0] = False
    if not surface.any():  # no surface stands out: the whole image is taken for ground
        return np.ones(counts.size, np.uint8)
    grow = 2 * params.ground_grow_bins + 1
    ground = surface[labels].astype(np.uint8)
    return cv2.dilate(ground, np.ones((grow, grow), np.uint8)).ravel()


def _standing_blobs(other: np.ndarray, params: ForegroundParams) -> np.ndarray:
    """The connected parts of ``other`` big and tall enough to be something standing."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(other, connectivity=8)
    if count <= 1:
        return np.zeros(other.shape, bool)
    height, width = stats[:, cv2.CC_STAT_HEIGHT], stats[:, cv2.CC_STAT_WIDTH]
    keep = (
        (stats[:, cv2.CC_STAT_AREA] >= params.min_pixels)
        & (height >= params.min_height_px)
        & (width <= params.max_aspect * height)
    )
    keep[0] = False
    return keep[labels]


def _attached_paint(paint: np.ndarray, blobs: np.ndarray, params: ForegroundParams) -> np.ndarray:
    """Compact pieces of ``paint`` that touch ``blobs`` (shoes, a kit): (h, w) bool."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(
        paint.astype(np.uint8), connectivity=8
    )
    if count <= 1:
        return np.zeros(paint.shape, bool)
    size = 2 * params.paint_grow_px + 3
    near = cv2.dilate(blobs.astype(np.uint8), np.ones((size, size), np.uint8)).astype(bool)
    touching = np.zeros(count, bool)
    touching[np.unique(labels[near & (labels > 0)])] = True
    compact = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
    attached = touching & (compact <= params.attached_px)
    attached[0] = False
    return attached[labels]


def covered_fraction(segments: np.ndarray, mask: np.ndarray, samples: int = 9) -> np.ndarray:
    """(N,) share of each pixel segment (N, 4) lying on ``mask`` (points off the image: not)."""
    segments = np.asarray(segments, float).reshape(-1, 4)
    if len(segments) == 0 or not mask.any():
        return np.zeros(len(segments))
    height, width = mask.shape
    t = (np.arange(samples) + 0.5) / samples
    u = segments[:, None, 0] + t * (segments[:, None, 2] - segments[:, None, 0])
    v = segments[:, None, 1] + t * (segments[:, None, 3] - segments[:, None, 1])
    inside = (u >= 0) & (u < width) & (v >= 0) & (v < height)
    cols = np.clip(u.astype(np.intp), 0, width - 1)
    rows = np.clip(v.astype(np.intp), 0, height - 1)
    return np.mean(mask[rows, cols] & inside, axis=1)


@dataclass(frozen=True, slots=True, kw_only=True)
class LineGate:
    """Which detected lines are evidence about the court.

    Attributes:
        max_covered: a line with more than this share on or within ``next_to_px`` of
            something standing is not (a shoe, a leg's edge, a white kit, the net's tape beside
            its mesh) ...
        next_to_px: ... how near counts as next to ...
        clear_px: ... unless this much of it lies clear (a court line passing behind a
            player's feet).
        short_px: a line shorter than this ...
        vertical_deg: ... and within this of the image's vertical is not either: a leg, a
            post, a pole (a court line that short and that steep is a far line seen end on,
            which says little anyway).
    """

    max_covered: float = 0.2
    next_to_px: int = 8
    clear_px: float = 40.0
    short_px: float = 25.0
    vertical_deg: float = 12.0


def gate_lines(
    segments: np.ndarray, occluders: np.ndarray | None, gate: LineGate = LineGate()
) -> np.ndarray:
    """(N,) bool: the segments (N, 4) to keep as evidence about the court."""
    segments = np.asarray(segments, float).reshape(-1, 4)
    du, dv = segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1]
    length = tm.hypot(du, dv)
    from_vertical = np.degrees(tm.arctan2(np.abs(du), np.abs(dv)))
    keep = ~((length < gate.short_px) & (from_vertical < gate.vertical_deg))
    if occluders is not None and occluders.any():
        size = 2 * gate.next_to_px + 1
        near = cv2.dilate(occluders.astype(np.uint8), np.ones((size, size), np.uint8)) > 0
        covered = covered_fraction(segments, near)
        keep &= (covered <= gate.max_covered) | ((1.0 - covered) * length >= gate.clear_px)
    return keep

"""Rasterize the court's lines top-down, from ``ballbot.geometry``.

Two users: the twin's ground texture (1 cm texels, sim/scene.py) and the kinematic robot's
flat camera (ballbot/hal/flat_court_camera.py). The raster covers the ground plane once: texel
(row i, column j) is the square x in [-X + j s, -X + (j + 1) s], y in [Y - (i + 1) s, Y - i s]
of the court frame, with (X, Y) the plane's half extent and s the texel size. That is how
MuJoCo maps a texture onto a plane with texrepeat 1 1 (row 0 at +y, column 0 at -x);
tests/sim/test_court_texture.py checks it by rendering. Each texel's colour is mixed by the
exact area of it each line covers, so an edge inside a texel is placed to a fraction of it:
with 1 cm texels the lines are accurate to well under 1 cm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballbot.geometry import Court, CourtLine


@dataclass(frozen=True, slots=True, kw_only=True)
class SurfaceColours:
    """Colours of the court, its run-off and its lines, RGB in [0, 1]."""

    court_rgb: tuple[float, float, float]
    runoff_rgb: tuple[float, float, float]
    line_rgb: tuple[float, float, float]


def _coverage_1d(edges_lo: np.ndarray, texel_m: float, lo: float, hi: float) -> np.ndarray:
    """Fraction of each texel [e, e + s] that the interval [lo, hi] covers."""
    overlap = np.minimum(edges_lo + texel_m, hi) - np.maximum(edges_lo, lo)
    return np.clip(overlap / texel_m, 0.0, 1.0)


def _axis_aligned_box(line: CourtLine) -> tuple[float, float, float, float]:
    corners = line.corners_m()
    x0, y0 = corners.min(axis=0)
    x1, y1 = corners.max(axis=0)
    span = corners.max(axis=0) - corners.min(axis=0)
    if not np.isclose(min(span), line.width_m):
        raise ValueError(f"court line {line.name!r} is not axis-aligned; only ITF lines are")
    return float(x0), float(x1), float(y0), float(y1)


ROWS_PER_BLOCK = 64  # texture rows rasterized at a time: the float32 work stays in the cache


def court_texture(
    court: Court,
    colours: SurfaceColours,
    *,
    half_extent_m: tuple[float, float],
    texel_m: float = 0.01,
) -> np.ndarray:
    """Rasterize the ground texture.

    The court, then each line, is blended over the run-off by the area of each texel it
    covers, a block of rows at a time (each texel's arithmetic is the same whatever the block:
    the blocks only keep the float32 work small, which the whole raster in float32, 80 MB of
    fresh memory at 1 cm texels, was not).

    Args:
        court: the court whose lines to draw.
        colours: surface, run-off and line colours.
        half_extent_m: (X, Y) half size of the ground plane the texture covers.
        texel_m: texel edge length.

    Returns:
        (H, W, 3) uint8 RGB texture, H = 2Y / s, W = 2X / s (rounded).
    """
    half_x, half_y = half_extent_m
    width = round(2.0 * half_x / texel_m)
    height = round(2.0 * half_y / texel_m)
    x_lo = -half_x + texel_m * np.arange(width)  # left edge of each column
    y_lo = half_y - texel_m * (np.arange(height) + 1)  # bottom edge of each row
    hx, hy = court.half_length_m, court.doubles_width_m / 2.0
    boxes = [((-hx, hx, -hy, hy), colours.court_rgb)]
    boxes += [(_axis_aligned_box(line), colours.line_rgb) for line in court.lines]
    columns = [_columns(x_lo, texel_m, box[0], box[1]) for box, _ in boxes]

    out = np.empty((height, width, 3), dtype=np.uint8)
    scratch = np.empty((ROWS_PER_BLOCK, width, 3), dtype=np.float32)
    for start in range(0, height, ROWS_PER_BLOCK):
        rows = slice(start, min(start + ROWS_PER_BLOCK, height))
        rgb = scratch[: rows.stop - rows.start]
        rgb[:] = np.asarray(colours.runoff_rgb, dtype=np.float32)
        for ((_, _, y0, y1), colour), (cols, x_cover) in zip(boxes, columns, strict=True):
            _paint(rgb, _coverage_1d(y_lo[rows], texel_m, y0, y1), cols, x_cover, colour)
        np.clip(rgb, 0.0, 1.0, out=rgb)
        rgb *= 255.0
        rgb += 0.5
        out[rows] = rgb  # the float-to-uint8 cast of astype(np.uint8)
    return out


def _columns(x_lo: np.ndarray, texel_m: float, x0: float, x1: float) -> tuple[slice, np.ndarray]:
    """The columns [x0, x1] touches and the fraction of each it covers."""
    cols = np.nonzero(_coverage_1d(x_lo, texel_m, x0, x1))[0]
    if cols.size == 0:
        return slice(0, 0), np.empty(0)
    c = slice(cols[0], cols[-1] + 1)
    return c, _coverage_1d(x_lo[c], texel_m, x0, x1)


def _paint(
    rgb: np.ndarray, y_cover: np.ndarray, cols: slice, x_cover: np.ndarray, colour: tuple
) -> None:
    """Blend ``colour`` over the block ``rgb`` by its coverage, touching only its texels."""
    rows = np.nonzero(y_cover)[0]
    if rows.size == 0 or x_cover.size == 0:
        return
    r = slice(rows[0], rows[-1] + 1)
    alpha = np.outer(y_cover[r], x_cover).astype(np.float32)
    patch = rgb[r, cols]
    patch += alpha[..., None] * (np.asarray(colour, dtype=np.float32) - patch)

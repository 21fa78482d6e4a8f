"""Touching balls: one blob split into its balls at the peaks of its distance transform.

Two balls that touch (or one partly in front of another) posterize into one yellow blob that is
neither round nor ball-sized. Each ball is a hump of the blob's distance transform (the distance
of every blob pixel to the nearest background pixel: Borgefors 1986, ``cv2.distanceTransform``)
and the neck between them a saddle: the pixels within a fraction of the highest hump's height
form one core per ball, and every blob pixel goes to the nearest core
(``cv2.distanceTransformWithLabels``), as a marker-based watershed would cut it.
"""

from __future__ import annotations

import cv2
import numpy as np


def split_blob(
    blob: np.ndarray, core_fraction: float = 0.6, min_core_px: float = 1.5
) -> list[np.ndarray]:
    """The parts of ``blob``, one per hump of its distance transform (the blob itself if one).

    Args:
        blob: (h, w) bool pixels of one connected blob.
        core_fraction: a core is where the distance reaches this fraction of its maximum.
        min_core_px: a blob whose widest point is under this (px, distance to the edge) is
            too small to carry two balls and is returned whole.

    Returns:
        (h, w) bool masks, disjoint, covering the blob; largest first.
    """
    padded = np.pad(blob, 1).astype(np.uint8)  # the crop's edge is background too
    distance = cv2.distanceTransform(padded, cv2.DIST_L2, 3)[1:-1, 1:-1]
    peak = float(distance.max())
    if peak < min_core_px:
        return [blob]
    cores = (distance >= core_fraction * peak).astype(np.uint8)
    count, _ = cv2.connectedComponents(cores, connectivity=8)
    if count <= 2:  # the background and one core
        return [blob]
    # Label every pixel with its nearest core: the zero pixels of the input are the cores.
    _, nearest = cv2.distanceTransformWithLabels(
        1 - cores, cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_CCOMP
    )
    parts = [blob & (nearest == label) for label in np.unique(nearest[cores > 0])]
    return sorted(parts, key=lambda part: -int(part.sum()))


def inscribed_part(
    blob: np.ndarray, grow_px: float = 1.0, max_rest_fraction: float = 0.9
) -> np.ndarray | None:
    """The blob's pixels within its largest inscribed disc, grown by ``grow_px``.

    A ball whose blob grew into something beside it (the net's tape, a shadow, a patch of
    yellowish court) is the blob's widest round part: the disc around the maximum of the
    distance transform, as wide as that maximum.

    Args:
        blob: (h, w) bool pixels of one connected blob.
        grow_px: the disc's radius beyond the distance maximum (a blob's outline pixels lie
            up to a pixel beyond the distance the transform gives them).
        max_rest_fraction: the pixels outside the disc must lie closer to the blob's edge
            than this fraction of the disc's radius (a thin wing, not a second body).

    Returns:
        (h, w) bool, a subset of ``blob``; None when what lies outside the disc is as thick as
        a ball too (a bar, a stripe, balls the split could not separate): no one ball there.
    """
    padded = np.pad(blob, 1).astype(np.uint8)
    distance = cv2.distanceTransform(padded, cv2.DIST_L2, 3)[1:-1, 1:-1]
    row, col = np.unravel_index(int(np.argmax(distance)), distance.shape)
    rows, cols = np.ogrid[: blob.shape[0], : blob.shape[1]]
    peak = float(distance[row, col])
    disc = (rows - row) ** 2 + (cols - col) ** 2 <= (peak + grow_px) ** 2
    if (distance[~disc] >= max_rest_fraction * peak).any():
        return None
    return blob & disc

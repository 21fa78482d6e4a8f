"""Touching balls: one blob split into its balls at the peaks of its distance transform.

Two balls that touch (or one partly in front of another) posterize into one yellow blob that is
neither round nor ball-sized. Each ball is a hump of the blob's distance transform (the distance
of every blob pixel to the nearest background pixel: Borgefors 1986's 3x3 chamfer, as OpenCV
4.6's ``cv2.distanceTransform`` gives it, distance_map.py) and the neck between them a saddle:
the pixels within a fraction of the highest hump's height form one core per ball, and every
blob pixel goes to the nearest core (Euclidean), as a marker-based watershed would cut it.
(OpenCV's chamfer transforms and their labels differ between its versions: the robot's 4.6
sums fixed-point weights, OpenCV 5 float ones; distance_map.py's are 4.6's, on any machine.)
"""

from __future__ import annotations

import cv2
import numpy as np

from ballbot.distance_map import chamfer_distance_to_zero_px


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
    distance = chamfer_distance_to_zero_px(padded)[1:-1, 1:-1]
    peak = float(distance.max())
    if peak < min_core_px:
        return [blob]
    cores = (distance >= core_fraction * peak).astype(np.uint8)
    count, labels = cv2.connectedComponents(cores, connectivity=8)
    if count <= 2:  # the background and one core
        return [blob]
    nearest = _nearest_core(blob, labels)
    parts = [blob & (nearest == label) for label in range(1, count)]
    return sorted(parts, key=lambda part: -int(part.sum()))


def _nearest_core(blob: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(h, w) the label of the core pixel nearest to each blob pixel (0 off the blob).

    By whole squared distances, ties to the lower label (then the earlier core pixel).
    """
    core_rows, core_cols = np.nonzero(labels)
    rows, cols = np.nonzero(blob)
    d2 = (rows[:, None] - core_rows[None, :]) ** 2 + (cols[:, None] - core_cols[None, :]) ** 2
    core_labels = labels[core_rows, core_cols]
    order = np.argsort(core_labels, kind="stable")  # the lower label first among equals
    nearest = np.zeros(blob.shape, dtype=labels.dtype)
    nearest[rows, cols] = core_labels[order][np.argmin(d2[:, order], axis=1)]
    return nearest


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
    distance = chamfer_distance_to_zero_px(padded)[1:-1, 1:-1]
    row, col = np.unravel_index(int(np.argmax(distance)), distance.shape)
    rows, cols = np.ogrid[: blob.shape[0], : blob.shape[1]]
    peak = float(distance[row, col])
    disc = (rows - row) ** 2 + (cols - col) ** 2 <= (peak + grow_px) ** 2
    if (distance[~disc] >= max_rest_fraction * peak).any():
        return None
    return blob & disc

"""The ball detector's last stage: a learned check over each surviving blob's features.

The classical stages (ball_detector.py) are tuned to miss little; what they let through that is
no ball (a yellowish fringe on a leg, a leaf, a line's blurred edge, a fragment of a ball) is
turned away here by the mean of two probabilities: a logistic regression over the blob's colour,
contrast, texture, shape and size and their pairwise products, and a small ensemble of
gradient-boosted trees (Friedman's gradient boosting, Newton steps as in XGBoost) over the same
features.
Both are plain numpy arrays in ``ball_check.npz`` beside this module, fitted offline by
``scripts/train_ball_check.py`` from the real dev photos (and smaller copies of them) and the
twin's renders; the threshold was chosen by cross-validation on the dev photos. Evaluating it is
a dot product and a few table look-ups: no runtime dependency beyond numpy.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm

SHIPPED = Path(__file__).with_name("ball_check.npz")
FEATURES = (
    "hue",
    "saturation",
    "value",
    "red_minus_blue_contrast",
    "value_contrast",
    "saturation_contrast",
    "rho",
    "delta",
    "log_radius_px",
    "fill",
    "red_minus_blue_spread",
    "is_part",
    "hue_contrast",
    "red_chromaticity",
    "green_chromaticity",
    "background_contrast",
    "background_contrast_max",
    "ring_red_minus_blue_spread",
    "value_spread",
    "hue_spread",
    "saturation_unposterized",
    "aspect",
    "yellowness_dog_max",
    "is_spot",
    "yellowness_contrast",
)
N_TERMS = len(FEATURES) + len(FEATURES) * (len(FEATURES) + 1) // 2  # linear and quadratic


def expanded(z: np.ndarray) -> np.ndarray:
    """(N, N_TERMS) the standardized features (N, F) and all their pairwise products.

    The products let a linear model weigh one feature by another (a pale blob passes with a
    strong contrast, a small one needs a round shape), as a tree would, still a dot product.
    """
    z = np.atleast_2d(z)
    i, j = np.triu_indices(z.shape[1])
    return np.column_stack([z, z[:, i] * z[:, j]])


@dataclass(frozen=True, slots=True, kw_only=True)
class BoostedTrees:
    """Gradient-boosted trees of one depth D, complete, in level order: p = sigmoid(margin).

    Node k of a tree sends a blob right when ``features[feature[k]] > split[k]``; its children
    are 2k + 1 and 2k + 2, and the 2^D leaves follow the 2^D - 1 inner nodes.

    Attributes:
        feature: (T, 2^D - 1) int index into ``FEATURES`` of each inner node.
        split: (T, 2^D - 1) float the node's threshold, in the feature's own units.
        leaf: (T, 2^D) float the leaves' additions to the log-odds.
        bias: the initial log-odds.
    """

    feature: np.ndarray
    split: np.ndarray
    leaf: np.ndarray
    bias: float

    def __post_init__(self) -> None:
        trees, nodes = self.feature.shape
        if self.split.shape != (trees, nodes) or self.leaf.shape != (trees, nodes + 1):
            raise ValueError(
                f"BoostedTrees needs (T, 2^D - 1) feature and split and (T, 2^D) leaf arrays,"
                f" got {self.feature.shape}, {self.split.shape}, {self.leaf.shape}"
            )

    def margin(self, features: np.ndarray) -> np.ndarray:
        """(N,) the log-odds of each row of ``features`` (N, F): the bias plus one leaf a tree."""
        x = np.atleast_2d(features)
        trees, nodes = self.feature.shape
        node = np.zeros((len(x), trees), dtype=np.intp)
        rows, tree = np.arange(len(x))[:, None], np.arange(trees)[None, :]
        for _ in range(int(nodes + 1).bit_length() - 1):  # the depth
            right = x[rows, self.feature[tree, node]] > self.split[tree, node]
            node = 2 * node + 1 + right
        # Summed in order, bias first, as the fit adds the trees: the same bits on every machine.
        terms = np.column_stack([np.full(len(x), self.bias), self.leaf[tree, node - nodes]])
        return np.add.accumulate(terms, axis=1)[:, -1]


@dataclass(frozen=True, slots=True, kw_only=True)
class BallCheck:
    """A fitted check: p = sigmoid(w . q(z) + b), averaged with the trees' p where there are any.

    z = (f - mean) / scale are the standardized features, q(z) them and their pairwise
    products (``expanded``); a ball if p >= threshold.

    Attributes:
        mean: (F,) feature means of the training set.
        scale: (F,) feature standard deviations of the training set.
        weights: (N_TERMS,) logistic weights on the expanded standardized features.
        bias: the intercept.
        threshold: probability at or above which a blob is a ball.
        trees: boosted trees over the raw features, or None (the logistic alone).
    """

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    bias: float
    threshold: float
    trees: BoostedTrees | None = None

    def __post_init__(self) -> None:
        shapes = (self.mean.shape, self.scale.shape, self.weights.shape)
        if shapes != ((len(FEATURES),), (len(FEATURES),), (N_TERMS,)):
            raise ValueError(
                f"BallCheck needs ({len(FEATURES)},) mean and scale and ({N_TERMS},) weights"
                f" arrays, got {shapes}"
            )
        if not 0.0 <= self.threshold <= 1.0:
            raise ValueError(f"BallCheck threshold must be in [0, 1], got {self.threshold}")

    def probability(self, features: np.ndarray) -> np.ndarray:
        """(N,) probability that each row of ``features`` (N, F) is a ball."""
        q = expanded((np.atleast_2d(features) - self.mean) / self.scale)
        p = _sigmoid(pr.matmul(q, self.weights) + self.bias)
        return p if self.trees is None else 0.5 * (p + _sigmoid(self.trees.margin(features)))

    def save(self, path: Path) -> None:
        """Write the arrays to an ``.npz`` file (what ``load_check`` reads)."""
        trees = {}
        if self.trees is not None:
            trees = {
                "tree_feature": self.trees.feature,
                "tree_split": self.trees.split,
                "tree_leaf": self.trees.leaf,
                "tree_bias": np.array(self.trees.bias),
            }
        np.savez(
            path,
            mean=self.mean,
            scale=self.scale,
            weights=self.weights,
            bias=np.array(self.bias),
            threshold=np.array(self.threshold),
            features=np.array(FEATURES),
            **trees,
        )


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + tm.exp(-np.clip(z, -50.0, 50.0)))


@functools.cache
def shipped_check() -> BallCheck:
    """The check shipped with the package (loaded once)."""
    return load_check(SHIPPED)


def load_check(path: Path = SHIPPED) -> BallCheck:
    """The check stored at ``path`` (the shipped one by default).

    Raises:
        ValueError: the file was written for another feature list.
    """
    with np.load(path) as arrays:
        names = tuple(str(n) for n in arrays["features"])
        if names != FEATURES:
            raise ValueError(f"{path} was fitted on features {names}, this code has {FEATURES}")
        return BallCheck(
            mean=arrays["mean"].astype(float),
            scale=arrays["scale"].astype(float),
            weights=arrays["weights"].astype(float),
            bias=float(arrays["bias"]),
            threshold=float(arrays["threshold"]),
            trees=_load_trees(arrays),
        )


def _load_trees(arrays) -> BoostedTrees | None:
    if "tree_feature" not in arrays:
        return None
    return BoostedTrees(
        feature=arrays["tree_feature"].astype(np.intp),
        split=arrays["tree_split"].astype(float),
        leaf=arrays["tree_leaf"].astype(float),
        bias=float(arrays["tree_bias"]),
    )


def blob_features(
    crop_bgr: np.ndarray,
    posterized: np.ndarray,
    maps: tuple[np.ndarray, np.ndarray],
    blob: np.ndarray,
    *,
    rho: float,
    delta: float,
    is_part: bool,
    is_spot: bool = False,
) -> np.ndarray:
    """(F,) features of one blob, in the order of ``FEATURES``.

    Args:
        crop_bgr: (h, w, 3) uint8 image crop around the blob.
        posterized: (h, w, 3) uint8 its mean-shift posterization.
        maps: (h, w) float R - B above the local background, and the yellowness DoG.
        blob: (h, w) bool the blob's pixels.
        rho: the blob's major/minor axis ratio.
        delta: 1 - area/ellipse area.
        is_part: the blob is one part of a blob cut up (touching balls, a ball on a line).
        is_spot: the blob is a spot (ball_spots.py), not a mean-shift blob.
    """
    (contrast, dog), area, ring = maps, int(blob.sum()), _ring(blob)
    # float64: numpy's float32 sums and sqrt differ by machine (1.24's NEON sqrt: an estimate)
    hsv = cv2.cvtColor(posterized, cv2.COLOR_BGR2HSV).astype(np.float64)
    hsv_crop = cv2.cvtColor(crop_bgr, cv2.COLOR_BGR2HSV).astype(np.float64)
    rgb = crop_bgr[:, :, ::-1].astype(np.float64) + 1.0
    chroma = (rgb / rgb.sum(axis=2, keepdims=True))[blob].mean(axis=0)
    rb = crop_bgr[:, :, 2].astype(np.float64) - crop_bgr[:, :, 0].astype(np.float64)
    inside = hsv[blob].mean(axis=0)
    inside_crop, around = hsv_crop[blob].mean(axis=0), np.median(hsv_crop[ring], axis=0)
    width, height = (int(np.ptp(ix)) + 1 for ix in np.nonzero(blob)[::-1])
    return np.array(
        [
            inside[0],
            inside[1],
            inside[2],
            float(rb[blob].mean() - np.median(rb[ring])),
            float(inside_crop[2] - around[2]),
            float(inside_crop[1] - around[1]),
            rho,
            delta,
            tm.log(math.sqrt(area / math.pi)),
            area / (width * height),
            float(rb[blob].std()),
            float(is_part),
            float(inside_crop[0] - around[0]),
            float(chroma[0]),
            float(chroma[1]),
            float(contrast[blob].mean(dtype=np.float64)),
            float(contrast[blob].max()),
            float(rb[ring].std()),
            float(hsv_crop[blob][:, 2].std()),
            float(hsv_crop[blob][:, 0].std()),
            float(inside_crop[1]),
            max(width, height) / min(width, height),
            *_yellowness_terms(crop_bgr, dog, blob, ring, is_spot),
        ]
    )


def _ring(blob: np.ndarray) -> np.ndarray:
    """(h, w) bool the pixels more than 2 px from the blob (all others where there are none)."""
    ring = cv2.dilate(blob.astype(np.uint8), np.ones((5, 5), np.uint8)) == 0
    return ring if ring.any() else ~blob


def _yellowness_terms(
    crop_bgr: np.ndarray, dog: np.ndarray, blob: np.ndarray, ring: np.ndarray, is_spot: bool
) -> tuple[float, float, float]:
    """The blob's peak yellowness DoG, ``is_spot``, its yellowness R + G - 2B against the ring."""
    channels = crop_bgr.astype(np.float64)
    yellow = channels[:, :, 2] + channels[:, :, 1] - 2.0 * channels[:, :, 0]
    contrast = float(yellow[blob].mean() - np.median(yellow[ring]))
    return float(dog[blob].max()), float(is_spot), contrast

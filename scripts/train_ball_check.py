"""Fit the ball detector's learned check (ballbot/perception/ball_check.npz) and cross-validate it.

    python scripts/train_ball_check.py [--out ballbot/perception/ball_check.npz] [--json FILE]

Training blobs are what the classical stages pass (the detector run with no check): on the real
dev photos (``../shared/data/real_court_photos/dev``, the full 640x480 and copies at 0.75 and
half size, the robot's 320x240), labelled a ball when the blob's box meets a labelled box at
IoU >= 0.3;
and on the twin's renders (seeds the benchmark does not use: it uses 2026 and 2027), labelled a
ball when the blob's centre lies on a ball's box. Never the eval photos.

The fit is a logistic regression with an L2 penalty, by Newton's method (IRLS) from zero, and
gradient-boosted trees (depth 3, Newton steps on the log-loss, splits between the quantiles of
each feature, no sampling) whose probability is averaged with it: deterministic, so the same
data gives the same arrays bit for bit. The threshold is the lowest (the most recall) whose
precision of ball detections (recall and precision over the labelled balls, as the benchmark
counts them) is at least PRECISION_FLOOR over 5-fold cross-validation on the dev photos, grouped
by photo (folds drawn with a fixed seed); each fold is fitted on the other folds' photos and all
the renders. (The threshold of best F1 is reported beside it.)
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from ballbot.geometry import ballbot_robot, regulation_ball
from ballbot.hal.rig_frames import Side
from ballbot.perception.ball_check import FEATURES, SHIPPED, BallCheck, BoostedTrees, expanded
from ballbot.perception.ball_detector import (
    BallDetection,
    BallDetectorParams,
    DetectionTrace,
    detect_balls,
    suppress_duplicates,
)
from ballbot.perception.ball_size import CameraSizeModel
from ballbot.perception.camera import horizon_row
from ballbot.perception.frame_detector import detect_image
from ballbot.perception.self_mask import self_mask

PHOTOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "real_court_photos"
RENDER_SEEDS = (11, 12, 13)
RENDERS_PER_SEED = 60
FOLDS, FOLD_SEED = 5, 18
# The photo as labelled, and smaller copies: a ball further off, the robot's 320x240 at 0.5.
DEV_SCALES = (1.0, 0.75, 0.5)
L2 = 10.0  # on the expanded terms (a 25-feature model's 350): fewer, firmer weights
# The robot sees the twin's kind of image (320x240, its camera): a render's blob counts for
# three photo blobs, so the check keeps the far, dim balls of a sunset render.
RENDER_WEIGHT = 3.0
# The trees split on what the photos' blobs need; weighted as much as the photos' blobs (3: the
# trees fit the renders' blobs and lose the photos': cross-validated F1 0.80 against 0.85).
TREE_RENDER_WEIGHT = 1.0
# 80 trees, not 40: the fainter spots (ball_spots.py, min_response 10) need the capacity
# (CV recall at the precision floor 0.848 against 0.833, and over fold seeds 7 and 29 too).
TREES, TREE_DEPTH, TREE_RATE, TREE_L2, TREE_BINS, TREE_MIN_HESSIAN = 80, 3, 0.2, 1.0, 32, 1.0
UNCHECKED = BallDetectorParams(check=None)
# The target is recall and precision >= 0.85 each; recall is the short one (the candidates
# stop it at 0.85), so the threshold buys recall down to this CV precision: the target and a
# margin for photos the threshold was not chosen on. Best F1 (0.65 on dev) gives precision 0.93
# for recall 0.83; this floor, 0.52, gives 0.887 for 0.848.
PRECISION_FLOOR = 0.88


@dataclass(slots=True)
class PhotoBlobs:
    """The unchecked blobs of one photo: detections, their features (N, F), the labelled boxes."""

    detections: list[BallDetection]
    features: np.ndarray
    labels: list[list[int]]


def iou(a, b) -> float:
    """Intersection over union of two (x, y, w, h) boxes."""
    ix = max(0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    return ix * iy / (a[2] * a[3] + b[2] * b[3] - ix * iy)


def photo_blobs(image: np.ndarray, labels: list[list[int]]) -> PhotoBlobs:
    """Run the detector without its check on a photo and keep every blob it passed."""
    trace = DetectionTrace()
    detect_image(image, ball_params=UNCHECKED, trace=trace)
    features = np.array([f for _, f in trace.checked]).reshape(-1, len(FEATURES))
    return PhotoBlobs(detections=[d for d, _ in trace.checked], features=features, labels=labels)


def blob_is_ball(blobs: PhotoBlobs) -> np.ndarray:
    """(N,) 1.0 where a blob's box meets a labelled box at IoU >= 0.3."""
    return np.array(
        [
            float(any(iou(d.box_xywh, label) >= 0.3 for label in blobs.labels))
            for d in blobs.detections
        ]
    )


def dev_photos(scales=DEV_SCALES) -> dict[str, list[PhotoBlobs]]:
    """Blobs of every dev photo, at each scale (the first is the photo as labelled)."""
    labels = json.loads((PHOTOS / "annotations.json").read_text())["images"]
    out = {}
    for name in sorted(n for n in labels if n.startswith("dev/")):
        image = cv2.imread(str(PHOTOS / name))
        out[name] = []
        for scale in scales:
            scaled = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
            boxes = [[round(c * scale) for c in box] for box in labels[name]["balls"]]
            out[name].append(photo_blobs(scaled, [b for b in boxes if min(b[2:]) >= 2]))
    return out


def render_blobs(per_seed: int = RENDERS_PER_SEED) -> tuple[np.ndarray, np.ndarray]:
    """Features (N, F) and labels (N,) of the unchecked blobs on the twin's renders."""
    from ballbot.scenario import Lighting  # noqa: PLC0415
    from sim.labelled_frames import FrameGenerator  # noqa: PLC0415 - sets MUJOCO_GL first

    robot, radius = ballbot_robot(), regulation_ball().radius_m
    features, labels = [], []
    for lighting in Lighting:
        for seed in RENDER_SEEDS:
            generator = FrameGenerator(lighting, seed=seed)
            for frame in generator.frames(per_seed, (0.5, 10.0)):
                intrinsics = frame.calibration.left
                trace = DetectionTrace()
                detect_balls(
                    frame.left,
                    CameraSizeModel(frame.T_court_from_left, intrinsics, radius),
                    UNCHECKED,
                    horizon_row=horizon_row(intrinsics, frame.tilt_rad),
                    ignore=self_mask(robot, frame.calibration, 0.0, frame.tilt_rad, Side.LEFT),
                    trace=trace,
                )
                for detection, f in trace.checked:
                    features.append(f)
                    labels.append(float(any(_on(detection, b.box_xywh) for b in frame.balls_left)))
            generator.close()
    return np.array(features).reshape(-1, len(FEATURES)), np.array(labels)


def _on(detection, box, pad: int = 2) -> bool:
    x, y, w, h = box
    u, v = detection.centre_px
    return x - pad <= u <= x + w + pad and y - pad <= v <= y + h + pad


def fit_logistic(
    features: np.ndarray,
    labels: np.ndarray,
    sample_weight: np.ndarray | None = None,
    threshold: float = 0.5,
) -> BallCheck:
    """L2-penalized logistic regression by Newton's method, balanced classes, from zero.

    Over the standardized features and their pairwise products (``ball_check.expanded``).
    """
    mean = features.mean(axis=0)
    scale = features.std(axis=0)
    scale[scale < 1e-9] = 1.0
    x = np.column_stack([expanded((features - mean) / scale), np.ones(len(features))])
    weight = balanced(labels, sample_weight)
    penalty = np.full(x.shape[1], L2)
    penalty[-1] = 0.0
    beta = np.zeros(x.shape[1])
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-np.clip(x @ beta, -50, 50)))
        gradient = x.T @ (weight * (p - labels)) + penalty * beta
        hessian = (x * (weight * p * (1 - p))[:, None]).T @ x + np.diag(penalty)
        step = np.linalg.solve(hessian, gradient)
        beta -= step
        if np.abs(step).max() < 1e-10:
            break
    return BallCheck(
        mean=mean, scale=scale, weights=beta[:-1], bias=float(beta[-1]), threshold=threshold
    )


def balanced(labels: np.ndarray, sample_weight: np.ndarray | None) -> np.ndarray:
    """(N,) sample weights with the two classes weighing the same."""
    positives = max(labels.sum(), 1.0)
    weight = np.where(
        labels > 0, len(labels) / (2 * positives), len(labels) / (2 * (len(labels) - positives))
    )
    return weight if sample_weight is None else weight * sample_weight


def fit_trees(
    features: np.ndarray, labels: np.ndarray, sample_weight: np.ndarray | None = None
) -> BoostedTrees:
    """Gradient-boosted trees on the log-loss, balanced classes, deterministic."""
    weight = balanced(labels, sample_weight)
    edges = [
        np.unique(np.quantile(column, np.linspace(0, 1, TREE_BINS + 1)[1:-1]))
        for column in features.T
    ]
    codes = np.column_stack(
        [np.searchsorted(e, column) for e, column in zip(edges, features.T, strict=True)]
    )
    codes = codes + np.arange(features.shape[1]) * TREE_BINS  # one bin space per feature
    valid = np.arange(TREE_BINS - 1)[None, :] < np.array([len(e) for e in edges])[:, None]
    prior = np.sum(weight * labels) / np.sum(weight)
    bias = float(np.log(prior / (1.0 - prior)))
    margin = np.full(len(labels), bias)
    trees = []
    for _ in range(TREES):
        p = 1.0 / (1.0 + np.exp(-margin))
        tree = _fit_tree(features, codes, edges, valid, weight * (p - labels), weight * p * (1 - p))
        margin = margin + tree[2][tree[3]]
        trees.append(tree[:3])
    feature, split, leaf = (np.array(a) for a in zip(*trees, strict=True))
    return BoostedTrees(feature=feature, split=split, leaf=leaf, bias=bias)


def _fit_tree(features, codes, edges, valid, gradient, hessian):
    """One tree, level by level: (feature, split, leaf) rows and each sample's leaf index."""
    nodes = 2**TREE_DEPTH - 1
    feature, split = np.zeros(nodes, dtype=np.intp), np.full(nodes, np.inf)
    node = np.zeros(len(gradient), dtype=np.intp)
    for level in range(TREE_DEPTH):
        for k in range(2**level - 1, 2 ** (level + 1) - 1):
            inside = node == k
            best = _best_split(codes[inside], gradient[inside], hessian[inside], valid)
            if best is not None:
                feature[k], split[k] = best[0], edges[best[0]][best[1]]
        right = features[np.arange(len(node)), feature[node]] > split[node]
        node = 2 * node + 1 + right
    node = node - nodes
    g = np.bincount(node, weights=gradient, minlength=nodes + 1)
    h = np.bincount(node, weights=hessian, minlength=nodes + 1)
    return feature, split, -TREE_RATE * g / (h + TREE_L2), node


def _best_split(codes, gradient, hessian, valid) -> tuple[int, int] | None:
    """(feature, bin) of the split of most gain (left: bins <= bin), None if none gains."""
    if len(gradient) == 0:
        return None
    count = valid.shape[0] * TREE_BINS
    sums = [
        np.bincount(codes.ravel(), weights=np.repeat(v, codes.shape[1]), minlength=count)
        .reshape(valid.shape[0], TREE_BINS)
        .cumsum(axis=1)
        for v in (gradient, hessian)
    ]
    (g_left, g_all), (h_left, h_all) = ((c[:, :-1], c[:, -1:]) for c in sums)
    g_right, h_right = g_all - g_left, h_all - h_left
    gain = (
        g_left**2 / (h_left + TREE_L2)
        + g_right**2 / (h_right + TREE_L2)
        - g_all**2 / (h_all + TREE_L2)
    )
    gain[~valid | (h_left < TREE_MIN_HESSIAN) | (h_right < TREE_MIN_HESSIAN)] = -np.inf
    best = np.unravel_index(np.argmax(gain), gain.shape)
    return (int(best[0]), int(best[1])) if gain[best] > 0 else None


def fit_check(
    features: np.ndarray, labels: np.ndarray, is_render: np.ndarray, threshold: float = 0.5
) -> BallCheck:
    """The logistic (renders weighted RENDER_WEIGHT) and the trees (TREE_RENDER_WEIGHT)."""
    logistic = fit_logistic(features, labels, np.where(is_render, RENDER_WEIGHT, 1.0), threshold)
    trees = fit_trees(features, labels, np.where(is_render, TREE_RENDER_WEIGHT, 1.0))
    return replace(logistic, trees=trees)


def detections_score(
    photos: list[PhotoBlobs], probabilities: list[np.ndarray], threshold: float
) -> tuple[int, int, int]:
    """(true positives, labelled balls, detections) over photos at a threshold, as benchmarked."""
    tp = balls = found = 0
    for blobs, p in zip(photos, probabilities, strict=True):
        kept = suppress_duplicates(
            [
                replace(d, score=float(q))
                for d, q in zip(blobs.detections, p, strict=True)
                if q >= threshold
            ]
        )
        used: set[int] = set()
        for label in blobs.labels:
            overlaps = [
                iou(label, d.box_xywh) if i not in used else -1.0 for i, d in enumerate(kept)
            ]
            if overlaps and max(overlaps) >= 0.3:
                used.add(int(np.argmax(overlaps)))
        tp, balls, found = tp + len(used), balls + len(blobs.labels), found + len(kept)
    return tp, balls, found


def stacked(photos: list[PhotoBlobs]) -> tuple[np.ndarray, np.ndarray]:
    """Features and labels of many photos' blobs, stacked."""
    features = np.vstack([b.features for b in photos] + [np.zeros((0, len(FEATURES)))])
    return features, np.concatenate([blob_is_ball(b) for b in photos] + [np.zeros(0)])


def with_renders(
    features: np.ndarray, labels: np.ndarray, renders: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Photo and render blobs stacked, and which are the renders'."""
    is_render = np.concatenate([np.zeros(len(labels), bool), np.ones(len(renders[1]), bool)])
    return np.vstack([features, renders[0]]), np.concatenate([labels, renders[1]]), is_render


def cross_validate(
    dev: dict[str, list[PhotoBlobs]], renders: tuple[np.ndarray, np.ndarray]
) -> dict[str, float]:
    """Out-of-fold probabilities on the dev photos; the chosen threshold and its numbers."""
    names = sorted(dev)
    order = np.random.default_rng(FOLD_SEED).permutation(len(names))
    folds = [[names[i] for i in order[k::FOLDS]] for k in range(FOLDS)]
    held, probabilities = [], []
    for fold in folds:
        train = [b for n in names if n not in fold for b in dev[n]]
        features, labels = stacked(train)
        check = fit_check(*with_renders(features, labels, renders))
        for name in fold:
            held.append(dev[name][0])
            probabilities.append(check.probability(dev[name][0].features))
    rows = []
    for threshold in np.round(np.arange(0.05, 0.96, 0.01), 2):
        tp, balls, found = detections_score(held, probabilities, float(threshold))
        recall, precision = tp / max(balls, 1), tp / max(found, 1)
        f1 = 2 * recall * precision / max(recall + precision, 1e-9)
        rows.append(
            {"threshold": float(threshold), "f1": f1, "recall": recall, "precision": precision}
        )
    best_f1 = max(rows, key=lambda r: r["f1"])  # the first of ties
    floor = [r for r in rows if r["precision"] >= PRECISION_FLOOR]
    best = dict(min(floor, key=lambda r: r["threshold"]) if floor else best_f1)
    best["threshold_best_f1"] = best_f1["threshold"]
    best["recall_best_f1"], best["precision_best_f1"] = best_f1["recall"], best_f1["precision"]
    unchecked = detections_score(held, [np.ones(len(b.features)) for b in held], 0.5)
    best["recall_unchecked"] = unchecked[0] / max(unchecked[1], 1)
    best["precision_unchecked"] = unchecked[0] / max(unchecked[2], 1)
    return {k: round(v, 4) for k, v in best.items()}


def train(renders_per_seed: int = RENDERS_PER_SEED) -> tuple[BallCheck, dict[str, float]]:
    """The shipped check (fitted on all dev photos and the renders) and its CV numbers."""
    dev = dev_photos()
    renders = render_blobs(renders_per_seed)
    cv = cross_validate(dev, renders)
    features, labels = stacked([b for n in sorted(dev) for b in dev[n]])
    check = fit_check(*with_renders(features, labels, renders), threshold=cv["threshold"])
    return check, cv


def main(argv: list[str] | None = None) -> int:
    """Fit, cross-validate, write the arrays (and the CV numbers as JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=SHIPPED)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    check, cv = train()
    check.save(args.out)
    print(json.dumps(cv, indent=2))
    for name, w in zip(FEATURES, check.weights, strict=False):  # the linear terms
        print(f"  {name:<28} {w:+.3f}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(cv, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Perception against the twin's labelled renders and the real court photos.

    python benchmarks/perception.py --json out/bench/perception.json [--quick]

Per lighting preset: ``--frames`` labelled renders (480; 64 with --quick) with the main ball
0.5 to 8 m away, as many in each distance bin (uniform within it), and the distractors on
(trees, a bench, stones, players' legs and white shoes, a second ball far off). Recall by
distance for the mean-shift detector and the colour-threshold baseline; false targets over
short sequences through the tracker; stereo range error at 3 m; court-line recall within 3 m;
detector times (median, one core); the real eval photos with no calibration (IoU >= 0.3
against the labels; benchmarks/real_photos.py), and the learned check's 5-fold cross-validation
on the dev photos (scripts/train_ball_check.py).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from real_photos import PHOTOS, real_photo_scores
from report import print_table, write_json

from ballbot.geometry import ballbot_robot, regulation_ball
from ballbot.hal.rig_frames import Side
from ballbot.perception.ball_detector import detect_balls
from ballbot.perception.ball_size import CameraSizeModel
from ballbot.perception.ball_tracker import BallTracker
from ballbot.perception.camera import horizon_row
from ballbot.perception.color_threshold import detect_ball_by_threshold
from ballbot.perception.court_lines import detect_court_lines
from ballbot.perception.self_mask import self_mask
from ballbot.perception.stereo import locate_balls, match_stereo, stereo_position
from ballbot.scenario import Lighting
from sim.labelled_frames import FrameGenerator  # importing sim sets MUJOCO_GL=egl

ROBOT, BALL_R = ballbot_robot(), regulation_ball().radius_m
BINS_M = [
    (0.5, 1.5),
    (1.5, 2.5),
    (2.5, 3.5),
    (3.5, 4.5),
    (4.5, 5.5),
    (5.5, 6.5),
    (6.5, 7.5),
    (7.5, 8.0),
]
TARGETS = {
    "ball_recall_at_6m": (">=", 0.95),
    "ball_recall_at_8m": (">=", 0.80),
    "false_target_frame_rate": ("<=", 0.02),
    "line_recall_3m": (">=", 0.90),
    "ball_detector_ms": ("<=", 10.0),
    "line_detector_ms": ("<=", 2.0),
    "real_eval_recall": (">=", 0.85),
    "real_eval_precision": (">=", 0.85),
}


def on_ball(centre, box, pad=2) -> bool:
    x, y, w, h = box
    return x - pad <= centre[0] <= x + w + pad and y - pad <= centre[1] <= y + h + pad


class Context:
    """Per-frame camera-model inputs, cached per tilt (the self mask only changes with it)."""

    def __init__(self) -> None:
        self._masks: dict[tuple, np.ndarray] = {}

    def mask(self, frame, side: Side) -> np.ndarray:
        """The self mask for this frame's tilt and camera."""
        key = (round(frame.tilt_rad, 6), side)
        if key not in self._masks:
            self._masks[key] = self_mask(ROBOT, frame.calibration, 0.0, frame.tilt_rad, side)
        return self._masks[key]


def camera_of(frame, side: Side) -> np.ndarray:
    """The camera's optical frame in the court frame (the truth, from MuJoCo)."""
    return frame.T_court_from_left if side is Side.LEFT else frame.T_court_from_right


def detect(frame, side: Side, context: Context, times: list[float] | None = None):
    intrinsics = frame.calibration.left if side is Side.LEFT else frame.calibration.right
    size = CameraSizeModel(camera_of(frame, side), intrinsics, BALL_R)
    mask = context.mask(frame, side)
    image = frame.left if side is Side.LEFT else frame.right
    start = time.perf_counter()
    found = detect_balls(
        image, size, horizon_row=horizon_row(intrinsics, frame.tilt_rad), ignore=mask
    )
    if times is not None:
        times.append(time.perf_counter() - start)
    return found


def preset_frames(lighting: Lighting, frames: int, seed: int) -> dict:
    """Recall by distance (both detectors), line recall, stereo error, detector times."""
    generator = FrameGenerator(lighting, seed=seed)
    context = Context()
    hits = {name: [[0, 0] for _ in BINS_M] for name in ("meanshift", "threshold")}
    line_hits = line_total = 0
    ball_ms, line_ms, stereo = [], [], []
    rng = np.random.default_rng(seed)
    # Stratified: the same number of balls in every distance bin (uniform within it).
    distances = (rng.uniform(*BINS_M[i % len(BINS_M)]) for i in range(frames))
    for frame in (generator.frame(float(d)) for d in distances):
        ball = frame.balls_left[0]
        found = detect(frame, Side.LEFT, context, ball_ms)
        start = time.perf_counter()
        segments = detect_court_lines(
            frame.left,
            horizon_row=horizon_row(frame.calibration.left, frame.tilt_rad),
            ignore=context.mask(frame, Side.LEFT),
        )
        line_ms.append(time.perf_counter() - start)
        for label in frame.lines_left:
            line_total += 1
            line_hits += label.found_in(segments)
        if ball.occluded:
            continue
        b = next(i for i, (lo, hi) in enumerate(BINS_M) if ball.distance_m < hi or i == 7)
        baseline = detect_ball_by_threshold(frame.left)
        for name, detections in (("meanshift", found), ("threshold", baseline)):
            hits[name][b][1] += 1
            hits[name][b][0] += any(on_ball(d.centre_px, ball.box_xywh) for d in detections)
        if 2.5 <= ball.distance_m < 3.5:
            stereo.append(stereo_error(frame, found, context))
    generator.close()
    return {
        "hits": hits,
        "line": (line_hits, line_total),
        "ball_ms": ball_ms,
        "line_ms": line_ms,
        "stereo": [e for e in stereo if e is not None],
    }


def stereo_error(frame, left, context: Context) -> float | None:
    ball = frame.balls_left[0]
    left = [d for d in left if on_ball(d.centre_px, ball.box_xywh)]
    right = detect(frame, Side.RIGHT, context)
    pairs = match_stereo(left, right, frame.calibration)
    if not pairs:
        return None
    i, j = pairs[0]
    position = stereo_position(
        left[i], right[j], np.array(frame.pose), frame.calibration, 0.0, frame.tilt_rad
    )
    if position is None:
        return None
    truth = float(np.linalg.norm(np.array(ball.world_m) - frame.T_court_from_left[:3, 3]))
    return abs(position.range_m - truth) / truth


def false_targets(lighting: Lighting, sequences: int, length: int, seed: int) -> tuple[int, int]:
    """Frames with a confirmed track that is no ball, over sequences through the tracker."""
    generator = FrameGenerator(lighting, seed=seed)
    context = Context()
    bad = total = 0
    for _ in range(sequences):
        tracker = BallTracker()
        distance = float(generator._rng.uniform(1.0, 8.0))
        for k, frame in enumerate(generator.sequence(distance, length)):
            left, right = detect(frame, Side.LEFT, context), detect(frame, Side.RIGHT, context)
            positions = locate_balls(
                left, right, np.array(frame.pose), frame.calibration, 0.0, frame.tilt_rad, BALL_R
            )
            tracks = tracker.update(k / 15.0, positions)
            camera = frame.T_court_from_left[:3, 3]
            balls = [np.array(b.world_m) for b in frame.balls_left]
            total += 1
            bad += any(
                not any(_same_ball(t.position_m[:2], b, camera) for b in balls) for t in tracks
            )
    generator.close()
    return bad, total


def _same_ball(estimate_xy: np.ndarray, truth: np.ndarray, camera: np.ndarray) -> bool:
    """Within 0.5 m, or 10% of the range for far balls (a 12 m ball is ranged to ~5%)."""
    error = float(np.linalg.norm(estimate_xy - truth[:2]))
    return error <= max(0.5, 0.1 * float(np.linalg.norm(truth - camera)))


def real_dev_cv() -> dict[str, float]:
    """Recall and precision of the detector with its learned check, 5-fold CV on dev photos."""
    if not PHOTOS.is_dir():
        return {}
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from train_ball_check import cross_validate, dev_photos, render_blobs  # noqa: PLC0415

    cv = cross_validate(dev_photos(), render_blobs())
    return {"real_dev_cv_recall": cv["recall"], "real_dev_cv_precision": cv["precision"]}


def recall(hits, b) -> float:
    found, total = hits[b]
    return found / total if total else math.nan


def main(argv: list[str] | None = None) -> int:
    """Run, print the tables, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True)
    parser.add_argument("--quick", action="store_true", help="64 frames per preset")
    parser.add_argument("--frames", type=int, default=None)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument(
        "--no-eval", action="store_true", help="leave the eval photos alone (while tuning)"
    )
    args = parser.parse_args(argv)
    frames = args.frames or (64 if args.quick else 480)
    sequences = 6 if args.quick else 30
    per_preset, fp_frames = {}, [0, 0]
    for lighting in Lighting:
        print(f"{lighting.value}: {frames} frames ...", file=sys.stderr, flush=True)
        per_preset[lighting.value] = preset_frames(lighting, frames, args.seed)
        bad, total = false_targets(lighting, sequences, 15, args.seed + 1)
        fp_frames[0] += bad
        fp_frames[1] += total
    table = {
        preset: {
            name: [round(recall(r["hits"][name], b), 3) for b in range(len(BINS_M))]
            for name in ("meanshift", "threshold")
        }
        for preset, r in per_preset.items()
    }
    worst = {
        key: min(table[p]["meanshift"][b] for p in table)
        for key, b in (("ball_recall_at_6m", 5), ("ball_recall_at_8m", 7))
    }
    results = {
        **worst,
        "baseline_recall_at_3m": min(table[p]["threshold"][2] for p in table),
        "false_target_frame_rate": round(fp_frames[0] / max(fp_frames[1], 1), 4),
        "stereo_range_error_at_3m": round(
            statistics.median(e for r in per_preset.values() for e in r["stereo"]), 4
        ),
        "line_recall_3m": round(min(r["line"][0] / r["line"][1] for r in per_preset.values()), 3),
        "ball_detector_ms": round(
            1e3 * statistics.median(t for r in per_preset.values() for t in r["ball_ms"]), 3
        ),
        "line_detector_ms": round(
            1e3 * statistics.median(t for r in per_preset.values() for t in r["line_ms"]), 3
        ),
        **(real_photo_scores("eval") if PHOTOS.is_dir() and not args.no_eval else {}),
        **real_dev_cv(),
        "recall_by_distance": {"bins_m": BINS_M, **table},
        "balls_per_bin": {
            p: [r["hits"]["meanshift"][b][1] for b in range(len(BINS_M))]
            for p, r in per_preset.items()
        },
        "line_recall_by_preset": {
            p: round(r["line"][0] / r["line"][1], 3) for p, r in per_preset.items()
        },
        "frames_per_preset": frames,
        "tracker_sequences_per_preset": sequences,
        "cpus": os.cpu_count(),
    }
    print_table(results, TARGETS)
    print("\nrecall by distance (m):", "  ".join(f"{lo:g}-{hi:g}" for lo, hi in BINS_M))
    for preset, rows in table.items():
        for name, row in rows.items():
            print(f"  {preset:<9} {name:<10} " + "  ".join(f"{v:6.2f}" for v in row))
        counts = results["balls_per_bin"][preset]
        print(f"  {preset:<9} {'balls':<10} " + "  ".join(f"{n:6d}" for n in counts))
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Stereo obstacles in the twin: player recall by range, range error, false obstacles, costs.

    python benchmarks/obstacles.py --json out/bench/obstacles.json [--quick]

One process, one core (OpenCV's threads set to 1). One scene per lighting preset (midday,
sunset, overcast) with the distractors: trees past the fences, the bench beside a net post,
stones moved off the lines (``obstacle_twin.py``; how things are put down: ``placement`` in the
JSON). The robot's detector (``ObstacleDetector``, default settings, the mount at the scenario's
default 12 deg tilt) runs on the noisy 320x240 renders through the true pose, with the map's
``known`` filter of ``ObstacleWatch`` (the fence, the net and its posts left out). Then:

- recall: one player at each range (1 to 6 m) and bearing (-25 to 25 deg) from the left camera,
  in each kit and lighting, at ``--places`` random robot places each (12; 4 with --quick), with a
  uniform heading: recalled when some obstacle's ``court_m`` lies within 0.6 m of the player's
  vertical axis;
- range error of the recalled players, relative: |range_m - true| / true, the true range being
  the blob's own computation (``obstacle_twin.true_range_m``) with each of its pixels at the
  twin's z-depth instead of f b / d; and the disparity's error d - f b / z (its median
  magnitude, and its median: the bias) over every fifth render's pixels where SGBM found one
  and the truth lies in its search range (not the sky, not the robot's own pickup); also how
  many blobs a recalled player makes, and recall by the player's distance to the fence or net
  (what stands within 3 disparity errors of them is taken for them: the map's ``known``);
- false obstacles: drives at 1 m/s, straight or curved, at random places and headings on both
  halves in every lighting, 4 s each, frames at 15 Hz (``--drive-s`` in all: 480 s; 24 s with
  --quick), each frame's obstacles into an ``ObstacleTracker`` (one per drive): a confirmed
  track more than 1 m from the bench is a false obstacle (counted once); the raw blobs (before
  the tracker) more than 1 m from the bench per frame too;
- time: the median wall time of ``detect`` over every frame above, and of the disparity alone
  (every third drive frame); then SGBM's variants (3-way, 5-path, HH; 48 or 64 disparities;
  blocks 3, 5, 7) on a subset of the recall renders within 4 m, each with its recall there;
- the ground's v-disparity fit against the calibration's and the mount's (tilt, height), over
  every frame;
- replanning after an obstacle goes: a player-sized disc (0.85 m: the narrowest player's
  half-width and the layer's 0.7 m safety) on the straight way of ``--pairs`` start/goal pairs,
  planned round, removed, planned again by the lattice planner, by Lazy MT-Adaptive A*
  restarting and keeping what it learnt (GAA*'s consistency procedure), and by a fresh planner
  on a fresh map (each time includes the map's grid rebuild, as on the robot), with the same
  cost; and the map's grid rebuild after one obstacle is added or moved.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core per run, before numpy loads a BLAS

import argparse  # noqa: E402
import itertools  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import obstacle_twin as tw  # noqa: E402
from obstacle_replan import replanning  # noqa: E402
from report import print_table, write_json  # noqa: E402

from ballbot.hal.rig_frames import Side, T_court_from_camera  # noqa: E402
from ballbot.perception.disparity import MatcherParams, SgbmMode  # noqa: E402
from ballbot.perception.obstacle_tracker import ObstacleTracker, Sighting  # noqa: E402
from ballbot.perception.obstacles import ObstacleDetector, ObstacleParams  # noqa: E402
from ballbot.scenario import Kit, Lighting  # noqa: E402

RANGES_M = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0)
BEARINGS_DEG = (-25.0, -12.0, 0.0, 12.0, 25.0)
KITS = (Kit.WHITE, Kit.DARK)  # the scene's players 0 and 1
RECALL_M = 0.6  # a player is recalled by an obstacle this near its axis
REAL_M = 1.0  # a confirmed track this near the bench is the bench
RATE_HZ, SPEED_MPS, DRIVE_S = 15.0, 1.0, 4.0
VARIANTS = list(itertools.product(SgbmMode, (48, 64), (3, 5, 7)))
TARGETS = {
    "player_recall_within_4m": (">=", 0.95),
    "range_error_at_3m": ("<=", 0.10),
    "false_obstacles_per_min": ("<=", 1.0),
    "obstacle_ms": ("<=", 20.0),
}


def timed(f, *args, **kwargs):
    """(f's result, wall ms)."""
    t0 = time.perf_counter()
    out = f(*args, **kwargs)
    return out, 1e3 * (time.perf_counter() - t0)


def nearest(obstacles, xy_m: np.ndarray):
    """(the obstacle whose court_m is nearest ``xy_m``, its distance), (None, inf) if none."""
    found = [(float(np.hypot(*(o.court_m - xy_m))), i) for i, o in enumerate(obstacles)]
    if not found:
        return None, math.inf
    distance, index = min(found)
    return obstacles[index], distance


class Log:
    """What the runs collect: per-frame times, ground fits, disparity errors, kept renders."""

    def __init__(self) -> None:
        self.detect_ms: list[float] = []
        self.sgbm_ms: list[float] = []
        self.ground: list[tuple[float, float, bool]] = []  # tilt error, height error, agrees
        self.disparity_errors: list[np.ndarray] = []
        self.kept: list[tuple] = []  # (twin index, pose, player xy, left, right) for variants

    def detection(self, detection, ms: float) -> None:
        """Note one detection's time and ground fit."""
        self.detect_ms.append(ms)
        g = detection.ground
        self.ground.append((g.tilt_error_rad, g.height_error_m, g.agrees))


def recall_one(twin, log: Log, rng, job: tuple, index: int) -> dict:
    """One recall render: a player at (kit, range, bearing) from a random robot place."""
    kit, range_m, bearing_deg = job
    pose, player, redraws = tw.player_spot(twin, rng, range_m, math.radians(bearing_deg), index)
    heading = rng.uniform(-math.pi, math.pi)
    twin.stage(pose, (KITS.index(kit), *player, heading))
    left, right = twin.pair()
    detection, ms = timed(twin.detect, left, right, pose)
    log.detection(detection, ms)
    depth = twin.depth_m()
    if index % 5 == 0:
        log.disparity_errors.append(
            tw.disparity_errors_px(twin.detector, detection.disparity, depth)
        )
    found, distance = nearest(detection.obstacles, player)
    recalled = distance <= RECALL_M
    on_player = sum(np.hypot(*(o.court_m - player)) <= RECALL_M for o in detection.obstacles)
    truth = tw.true_range_m(twin, twin.detector, detection, found, depth) if recalled else math.nan
    return {
        "lighting": twin.lighting.value,
        "kit": kit.value,
        "range_m": range_m,
        "bearing_deg": bearing_deg,
        "pose": [round(float(v), 3) for v in pose],
        "player_m": [round(float(v), 3) for v in player],
        "heading_rad": round(heading, 3),
        "static_m": round(float(twin.costmap.static_distance_at(player)), 3),
        "recalled": bool(recalled),
        "blobs_on_player": int(on_player),
        "nearest_m": round(distance, 3) if math.isfinite(distance) else None,
        "obstacles": len(detection.obstacles),
        "range_est_m": round(found.range_m, 3) if recalled else None,
        "range_true_m": round(truth, 3) if recalled else None,
        "ground_agrees": bool(detection.ground.agrees),
        "redraws": redraws,
        "_kept": (pose, player, left, right),
    }


def recall_runs(twin, twin_index: int, places: int, stride: int, log: Log, seed: int) -> list[dict]:
    """Every recall render in one lighting; every ``stride``-th within 4 m kept for variants."""
    rng = np.random.default_rng([seed, twin_index, 10])
    samples = []
    jobs = itertools.product(KITS, RANGES_M, BEARINGS_DEG, range(places))
    for index, (kit, range_m, bearing, _place) in enumerate(jobs):
        sample = recall_one(twin, log, rng, (kit, range_m, bearing), index)
        kept = sample.pop("_kept")
        if range_m <= 4.0 and index % stride == 0:
            log.kept.append((twin_index, *kept))
        samples.append(sample)
    return samples


def drive(twin, log: Log, rng, half: float) -> dict:
    """One drive on the empty court: raw false blobs, and the confirmed tracks not the bench."""
    poses, kappa, redraws = tw.drive_poses(twin, rng, half, DRIVE_S, RATE_HZ, SPEED_MPS)
    tracker, counted, false_tracks, raw_false, bench_tracks = ObstacleTracker(), set(), [], 0, 0
    for k, pose in enumerate(poses):
        t_s = k / RATE_HZ
        twin.stage(pose)
        left, right = twin.pair()
        detection, ms = timed(twin.detect, left, right, pose)
        log.detection(detection, ms)
        if k % 3 == 0:
            log.sgbm_ms.append(timed(twin.detector.matcher.disparity, left, right)[1])
        camera = T_court_from_camera(pose, twin.rig, twin.pan_rad, twin.tilt_rad, Side.LEFT)[:2, 3]
        raw_false += sum(
            tw.bench_distance_m(twin.bench_m, o.court_m) > REAL_M for o in detection.obstacles
        )
        tracker.update(
            t_s,
            [
                Sighting(centre_m=o.court_m, width_m=o.width_m, camera_m=camera)
                for o in detection.obstacles
            ],
        )
        for track in tracker.confirmed():
            if track.track_id in counted:
                continue
            counted.add(track.track_id)
            if tw.bench_distance_m(twin.bench_m, track.centre_m) <= REAL_M:
                bench_tracks += 1
            else:
                false_tracks.append(false_track(twin, track, t_s, pose, detection))
    return {
        "lighting": twin.lighting.value,
        "start": [round(float(v), 3) for v in poses[0]],
        "curvature_per_m": kappa,
        "frames": len(poses),
        "raw_false_blobs": int(raw_false),
        "bench_tracks": bench_tracks,
        "false_tracks": false_tracks,
        "redraws": redraws,
    }


def false_track(twin, track, t_s: float, pose: np.ndarray, detection) -> dict:
    """What a false confirmed track was, for the JSON (and the eye)."""
    blob, _ = nearest(detection.obstacles, track.centre_m)
    stones = twin.world.stone_positions_m()[:, :2]
    return {
        "t_s": round(t_s, 3),
        "pose": [round(float(v), 3) for v in pose],
        "centre_m": [round(float(v), 3) for v in track.centre_m],
        "width_m": round(track.width_m, 3),
        "fence_or_net_m": round(float(twin.costmap.static_distance_at(track.centre_m)), 3),
        "nearest_stone_m": round(float(np.min(np.hypot(*(stones - track.centre_m).T))), 3),
        "blob": None
        if blob is None
        else {
            "range_m": round(blob.range_m, 3),
            "bearing_deg": round(math.degrees(blob.bearing_rad), 1),
            "top_m": round(blob.top_m, 3),
            "pixels": blob.pixels,
            "columns": list(blob.columns),
            "disparity_px": round(blob.disparity_px, 2),
        },
    }


def variant_rows(twins, kept: list[tuple]) -> list[dict]:
    """SGBM's variants on the kept renders: median detect ms, median disparity ms, recall."""
    rows = []
    for mode, disparities, block in VARIANTS:
        matcher = MatcherParams(mode=mode, num_disparities=disparities, block_size=block)
        detector = ObstacleDetector(twins[0].rig, ObstacleParams(matcher=matcher))
        ms, sgbm, hits = [], [], 0
        for twin_index, pose, player, left, right in kept:
            detection, t = timed(twins[twin_index].detect, left, right, pose, detector)
            ms.append(t)
            sgbm.append(timed(detector.matcher.disparity, left, right)[1])
            hits += nearest(detection.obstacles, player)[1] <= RECALL_M
        rows.append(
            {
                "mode": mode.value,
                "num_disparities": disparities,
                "block_size": block,
                "obstacle_ms": round(statistics.median(ms), 2),
                "sgbm_ms": round(statistics.median(sgbm), 2),
                "recall_within_4m": round(hits / len(kept), 3),
            }
        )
        print(f"variant {rows[-1]}", file=sys.stderr, flush=True)
    return rows


def rate(flags) -> float | None:
    """The share of true flags (None if none)."""
    flags = list(flags)
    return round(float(np.mean(flags)), 3) if flags else None


def range_errors(samples: list[dict]) -> list[float]:
    """The recalled samples' relative range errors."""
    return [
        abs(s["range_est_m"] - s["range_true_m"]) / s["range_true_m"]
        for s in samples
        if s["recalled"] and s["range_true_m"]
    ]


def median_or_none(values, digits: int = 4) -> float | None:
    """The median, rounded (None if there are no values)."""
    values = list(values)
    return round(float(np.median(values)), digits) if values else None


def recall(samples: list[dict]) -> float | None:
    """The share of these renders where the player was recalled."""
    return rate(s["recalled"] for s in samples)


def by_range(samples: list[dict], value) -> dict:
    """``value`` of the renders at each range, keyed by the range."""
    return {f"{r:g}": value([s for s in samples if s["range_m"] == r]) for r in RANGES_M}


def by_static_m(samples: list[dict]) -> dict:
    """Recall by how near the player stands to the fence, the net or a post."""
    bins = {"0.5-1": (0.0, 1.0), "1-2": (1.0, 2.0), "2+": (2.0, math.inf)}
    return {
        k: recall([s for s in samples if lo <= s["static_m"] < hi]) for k, (lo, hi) in bins.items()
    }


def disparity_section(log: Log) -> dict:
    """The disparity's error against the twin's depth, pooled over the renders that kept it."""
    signed = np.concatenate(log.disparity_errors) if log.disparity_errors else np.zeros(0)
    if not len(signed):
        return {"disparity_error_px": None}
    errors = np.abs(signed)
    return {
        "disparity_error_px": round(float(np.median(errors)), 3),
        "disparity_bias_px": round(float(np.median(signed)), 3),
        "disparity_error_px_p90": round(float(np.percentile(errors, 90)), 3),
        "disparity_gross_rate": round(float(np.mean(errors > 1.0)), 3),
        "disparity_frames": len(log.disparity_errors),
    }


def recall_section(samples: list[dict]) -> dict:
    """Recall and range error, from the recall renders."""
    near = [s for s in samples if s["range_m"] <= 4.0]
    at3 = range_errors([s for s in samples if s["range_m"] == 3.0])
    by = defaultdict(list)
    for s in samples:
        by[f"{s['lighting']}/{s['kit']}"].append(s)
    return {
        "player_recall_within_4m": recall(near),
        "player_recall_by_range": by_range(samples, recall),
        "range_error_at_3m": median_or_none(at3),
        "range_error_at_3m_p90": round(float(np.percentile(at3, 90)), 4) if at3 else None,
        "range_error_by_range": by_range(samples, lambda g: median_or_none(range_errors(g))),
        "player_blobs_by_range": by_range(
            samples, lambda g: median_or_none((s["blobs_on_player"] for s in g if s["recalled"]), 1)
        ),
        "recall_within_4m_by_lighting_kit": {
            k: recall([s for s in g if s["range_m"] <= 4.0]) for k, g in sorted(by.items())
        },
        "recall_by_range_per_lighting_kit": {k: by_range(g, recall) for k, g in sorted(by.items())},
        "recall_within_4m_by_bearing_deg": {
            f"{b:g}": recall([s for s in near if s["bearing_deg"] == b]) for b in BEARINGS_DEG
        },
        "recall_within_4m_by_static_m": by_static_m(near),
        "recall_5_6m_by_static_m": by_static_m([s for s in samples if s["range_m"] > 4.0]),
        "recall_renders": len(samples),
    }


def drive_section(drives: list[dict]) -> dict:
    """False obstacles from the drives."""
    frames = sum(d["frames"] for d in drives)
    minutes = frames / RATE_HZ / 60.0
    false = [t for d in drives for t in d["false_tracks"]]
    return {
        "false_obstacles_per_min": round(len(false) / minutes, 3),
        "false_obstacles": len(false),
        "false_blobs_per_frame": round(sum(d["raw_false_blobs"] for d in drives) / frames, 4),
        "false_obstacles_by_lighting": {
            light.value: sum(len(d["false_tracks"]) for d in drives if d["lighting"] == light.value)
            for light in Lighting
        },
        "bench_tracks": sum(d["bench_tracks"] for d in drives),
        "drive_s": round(frames / RATE_HZ, 1),
        "drives": drives,
    }


def timing_section(log: Log) -> dict:
    """Times and the ground fit, over every frame."""
    tilt, height, agrees = (np.array(c, dtype=float) for c in zip(*log.ground, strict=True))
    sgbm = statistics.median(log.sgbm_ms)
    obstacle = statistics.median(log.detect_ms)
    return {
        "obstacle_ms": round(obstacle, 2),
        "obstacle_ms_p90": round(float(np.percentile(log.detect_ms, 90)), 2),
        "sgbm_ms": round(sgbm, 2),
        "sgbm_share": round(sgbm / obstacle, 3),
        "ground_tilt_error_deg": round(math.degrees(float(np.nanmedian(tilt))), 3),
        "ground_tilt_error_deg_abs": round(math.degrees(float(np.nanmedian(np.abs(tilt)))), 3),
        "ground_height_error_m": round(float(np.nanmedian(height)), 4),
        "ground_height_error_m_abs": round(float(np.nanmedian(np.abs(height))), 4),
        "ground_fit_agrees_rate": round(float(np.mean(agrees)), 3),
        "ground_fit_missing_rate": round(float(np.mean(np.isnan(tilt))), 3),
        "frames": len(log.detect_ms),
    }


def print_extra(results: dict) -> None:
    """The tables print_table leaves to the JSON: recall by range and case, SGBM's variants."""
    print("\nrecall by range (m)     " + "".join(f"{r:>6g}" for r in RANGES_M))
    for case, row in results["recall_by_range_per_lighting_kit"].items():
        print(f"  {case:<22}" + "".join(f"{v if v is not None else '-':>6}" for v in row.values()))
    print("\nSGBM variant        obstacle_ms  sgbm_ms  recall<=4m")
    for v in results["sgbm_variants"]:
        name = f"{v['mode']} {v['num_disparities']} b{v['block_size']}"
        print(f"  {name:<18}{v['obstacle_ms']:>11}{v['sgbm_ms']:>9}{v['recall_within_4m']:>12}")
    for track in [t for d in results["drives"] for t in d["false_tracks"]][:8]:
        print(f"false obstacle: {track}")


def run_scenes(args, places: int, drives_per_lighting: int, stride: int):
    """Recall renders and drives in each lighting: (samples, drives, log, twins)."""
    samples, drives, log, twins = [], [], Log(), []
    began = time.perf_counter()
    for i, lighting in enumerate(Lighting):
        twin = tw.Twin(lighting, args.seed)
        samples += recall_runs(twin, i, places, stride, log, args.seed)
        rng = np.random.default_rng([args.seed, i, 20])
        drives += [
            drive(twin, log, rng, -1.0 if k % 2 == 0 else 1.0) for k in range(drives_per_lighting)
        ]
        twin.close()
        twins.append(twin)
        print(
            f"[{time.perf_counter() - began:5.0f} s] {lighting.value} done",
            file=sys.stderr,
            flush=True,
        )
    return samples, drives, log, twins


def main(argv: list[str] | None = None) -> int:
    """Run, print the table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--quick", action="store_true", help="4 places, 24 s of drives, 4 pairs")
    parser.add_argument("--places", type=int, default=None, help="robot places a case (12)")
    parser.add_argument(
        "--drive-s", type=float, default=None, help="empty-court drives in all (480 s)"
    )
    parser.add_argument("--pairs", type=int, default=None, help="replanning start/goal pairs (12)")
    parser.add_argument("--seed", type=int, default=2027)
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    places = args.places or (4 if args.quick else 12)
    drive_s = args.drive_s or (24.0 if args.quick else 480.0)
    drives_per_lighting = max(2, round(drive_s / DRIVE_S / len(Lighting)))
    kept_target = 60 if args.quick else 150
    stride = max(1, round(len(Lighting) * 50 * places / kept_target))
    samples, drives, log, twins = run_scenes(args, places, drives_per_lighting, stride)
    results: dict = {
        **recall_section(samples),
        **disparity_section(log),
        **drive_section(drives),
        **timing_section(log),
    }
    results["sgbm_variants"] = variant_rows(twins, log.kept)
    results["variant_renders"] = len(log.kept)
    results.update(replanning(args.pairs or (4 if args.quick else 12), args.seed))
    results["placement"] = tw.PLACEMENT
    results["recall_rule"] = f"an obstacle's court_m within {RECALL_M} m of the player's axis"
    results["range_truth"] = (
        "true_range_m: the blob's pixels (obstacle mask, its columns, disparity within "
        "max(1 px, 15%) of its median) at the twin's z-depth, the median point on the ground, "
        "its horizontal distance from the left camera (Obstacle.range_m's computation)"
    )
    results["false_rule"] = f"a confirmed track more than {REAL_M} m from the bench's seat"
    results["cpus"] = os.cpu_count()
    results["recall_samples"] = samples
    skip = ("drives", "recall_samples", "replan_pairs", "sgbm_variants", "placement", "range_truth")
    print_table({k: v for k, v in results.items() if k not in skip}, TARGETS)
    print_extra(results)
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())

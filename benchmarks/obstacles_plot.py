"""A figure of the stereo obstacle detector on one frame of the twin: a player 3 m ahead.

    python benchmarks/obstacles_plot.py --out docs/img/obstacles.png

The robot at (-9, -3) facing along the court at midday, the mount at its default 12 deg tilt, a
player in white 3 m from the left camera, 8 deg left of its axis, with the distractors of
``benchmarks/obstacles.py``. Three panels: the left image as the robot records it (blur and
noise) with the obstacle pixels tinted and each blob's box and range; the disparity (colour,
black where there is none); the v-disparity image (how many pixels of each row show each
disparity, log scale) with the ground line fitted to it and the one the calibration and the
mount's angles predict. Needs matplotlib (the viz extra).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import cv2  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import obstacle_twin as tw  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from ballbot.perception.ground import GroundPlane, v_disparity  # noqa: E402
from ballbot.scenario import Lighting  # noqa: E402

POSE = np.array([-9.0, -3.0, 0.0])
RANGE_M, BEARING_RAD, HEADING_RAD = 3.0, math.radians(8.0), 1.0


def ground_line(plane: GroundPlane, rect, rows: np.ndarray) -> np.ndarray:
    """The plane's disparity down the principal column (where the roll term vanishes)."""
    return plane.slope_v * (rows - rect.cy_px) + plane.at_cy


def draw_image(ax, left: np.ndarray, detection, twin) -> None:
    """The left image, the obstacle pixels tinted red, each blob boxed with its range."""
    rgb = cv2.cvtColor(left, cv2.COLOR_BGR2RGB).astype(float)
    mask = detection.obstacle_mask
    rgb[mask] = 0.5 * rgb[mask] + 0.5 * np.array([255.0, 0.0, 0.0])
    ax.imshow(rgb.astype(np.uint8))
    for obstacle in detection.obstacles:
        rows, columns = tw.blob_pixels(detection, obstacle)
        if not len(rows):
            continue
        u0, u1, v0, v1 = columns.min(), columns.max(), rows.min(), rows.max()
        ax.add_patch(Rectangle((u0, v0), u1 - u0, v1 - v0, fill=False, color="yellow", lw=1.5))
        ax.text(u1 + 2, v0 + 8, f"{obstacle.range_m:.2f} m", color="yellow", fontsize=8)
    ax.set(title=f"left image, {twin.lighting.value}: obstacle pixels, blobs", xticks=[], yticks=[])


def draw_v_disparity(ax, detection, twin) -> None:
    """The v-disparity histogram with the fitted and the expected ground lines."""
    rect = twin.detector.rectified
    bins = twin.detector.params.matcher.num_disparities
    histogram = v_disparity(detection.disparity, bins, detection.disparity > 0.0)
    ax.imshow(np.log1p(histogram), cmap="gray_r", aspect="auto", interpolation="nearest")
    rows = np.arange(rect.height_px, dtype=float)
    ground = detection.ground
    for plane, colour, style, label in (
        (ground.plane, "tab:red", "-", "fitted"),
        (ground.expected, "tab:cyan", "--", "expected: calibration and mount"),
    ):
        if plane is None:
            continue
        d = ground_line(plane, rect, rows)
        keep = (d > 0) & (d < bins)
        ax.plot(d[keep], rows[keep], color=colour, lw=1.5, ls=style, label=label)
    tilt, height = math.degrees(ground.tilt_error_rad), 100 * ground.height_error_m
    ax.set(
        xlabel="disparity (px)",
        ylabel="row (px)",
        title=f"v-disparity; the fit: {tilt:+.2f} deg tilt, {height:+.1f} cm height",
        xlim=(0, bins - 1),
        ylim=(rect.height_px - 1, 0),
    )
    ax.legend(fontsize=7, loc="upper right")


def main(argv: list[str] | None = None) -> int:
    """Render, detect, draw the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--seed", type=int, default=2027)
    args = parser.parse_args(argv)
    twin = tw.Twin(Lighting.MIDDAY, args.seed)
    camera, heading = twin.camera(POSE)
    player = camera + RANGE_M * np.array(
        [math.cos(heading + BEARING_RAD), math.sin(heading + BEARING_RAD)]
    )
    twin.stage(POSE, (0, *player, HEADING_RAD))
    left, right = twin.pair()
    detection = twin.detect(left, right, POSE)
    twin.close()
    for o in detection.obstacles:
        off = float(np.hypot(*(o.court_m - player)))
        print(f"blob: range {o.range_m:.2f} m, width {o.width_m:.2f} m, {off:.2f} m off the player")
    fig, (image_ax, disparity_ax, v_ax) = plt.subplots(1, 3, figsize=(15, 4.2))
    draw_image(image_ax, left, detection, twin)
    shown = np.ma.masked_less_equal(detection.disparity, 0.0)
    cmap = plt.get_cmap("turbo").with_extremes(bad="black")
    bins = twin.detector.params.matcher.num_disparities
    picture = disparity_ax.imshow(shown, cmap=cmap, vmin=0, vmax=bins, interpolation="nearest")
    fig.colorbar(picture, ax=disparity_ax, fraction=0.04, label="disparity (px)")
    disparity_ax.set(title="disparity (SGBM 3-way, 64, block 5)", xticks=[], yticks=[])
    draw_v_disparity(v_ax, detection, twin)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

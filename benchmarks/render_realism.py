"""Far balls on the twin's renders against far balls in the real photos, at the same pixel size.

    python benchmarks/render_realism.py [--per-preset 60] [--seed 31] [--json FILE]

For every labelled ball 5-12 px across (the box's larger side) that touches no other ball: the
labelled dev photos (``../shared/data/real_court_photos/dev``, as labelled, salt noise replaced
by the 5x5 median as the detector does) and the twin's labelled frames (``sim/labelled_frames.py``,
every lighting preset, the main ball placed 1.3-4 m away, a seed neither the benchmark nor the
check's training uses). Per ball, over the *core* (pixels within half the ball's radius of the
box's centre) and the *ring* of court around it (1.6 to 2.6 radii plus 2 px, its median):

- ``sat_ball`` / ``sat_court``: median HSV saturation (0-255) of the core, of the ring;
- ``dV``: the core's median value above the ring's (brightness contrast);
- ``dRB``: the core's median R - B above the ring's (the candidates' colour contrast);
- ``dYel``: the core's peak yellowness R + G - 2B above the ring's (the spots' contrast);
- ``val_court``: the ring's median value (exposure);
- ``blur_luma_px`` / ``blur_chroma_px``: the edge's Gaussian sigma, a disc blurred by a
  Gaussian fitted to the luma (Y) and to the yellowness of every pixel around the ball (where
  its contrast is at least 12 DN; the pixel grid's own 0.3 px is in it); the chroma's over the
  luma's is chroma bleeding (a 4:2:2 or 4:2:0 chroma channel is wider than luma);
- ``court_hf``: the ring's luma high-pass (luma minus its 1 px Gaussian) standard deviation:
  sensor noise and texture left after the optics and the compression soften them.

Prints the medians per size bin (5-8, 8-12 px) and source (the photos; the twin's renders as
they are; the renders through ``sim.sensors.PHOTO_MATCHED``); eval photos are never read.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy import special

from ballbot.perception.ball_candidates import despeckled

PHOTOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "real_court_photos"
SIZE_BINS_PX = ((5, 8), (8, 12))
STATS = (
    "sat_ball",
    "sat_court",
    "dV",
    "dRB",
    "dYel",
    "val_court",
    "blur_luma_px",
    "blur_chroma_px",
    "court_hf",
)
MIN_EDGE_CONTRAST = 12.0


def ball_stats(image_bgr: np.ndarray, box: tuple[int, int, int, int]) -> dict[str, float] | None:
    """The module docstring's numbers for the ball in ``box`` (None near the image's edge)."""
    x, y, w, h = box
    r = max(w, h) / 2.0
    cx, cy = x + w / 2.0 - 0.5, y + h / 2.0 - 0.5
    outer = int(math.ceil(2.6 * r + 3))
    x0, y0, x1, y1 = int(cx) - outer, int(cy) - outer, int(cx) + outer + 1, int(cy) + outer + 1
    if x0 < 0 or y0 < 0 or x1 > image_bgr.shape[1] or y1 > image_bgr.shape[0]:
        return None
    crop = image_bgr[y0:y1, x0:x1]
    f = crop.astype(np.float32)
    b, g, red = f[:, :, 0], f[:, :, 1], f[:, :, 2]
    hsv = cv2.cvtColor(crop, cv2.COLOR_BGR2HSV).astype(np.float32)
    luma = 0.114 * b + 0.587 * g + 0.299 * red
    yellow = red + g - 2 * b
    yy, xx = np.mgrid[y0:y1, x0:x1]
    d = np.hypot(xx - cx, yy - cy)
    core, ring = d <= max(0.5 * r, 1.0), (d >= 1.6 * r) & (d <= 2.6 * r + 2)
    out = {
        "sat_ball": float(np.median(hsv[:, :, 1][core])),
        "sat_court": float(np.median(hsv[:, :, 1][ring])),
        "dV": float(np.median(hsv[:, :, 2][core]) - np.median(hsv[:, :, 2][ring])),
        "dRB": float(np.median((red - b)[core]) - np.median((red - b)[ring])),
        "dYel": float(yellow[core].max() - np.median(yellow[ring])),
        "val_court": float(np.median(hsv[:, :, 2][ring])),
        "court_hf": float(np.std((luma - cv2.GaussianBlur(luma, (0, 0), 1.0))[ring])),
    }
    for name, channel in (("blur_luma_px", luma), ("blur_chroma_px", yellow)):
        out[name] = edge_sigma_px(channel[d <= 2.6 * r + 2], d[d <= 2.6 * r + 2], r)
    return out


SIGMAS_PX = np.arange(0.2, 3.01, 0.1)


def edge_sigma_px(values: np.ndarray, d: np.ndarray, r: float) -> float:
    """The Gaussian sigma of a blurred disc fitted to pixel ``values`` at distances ``d``.

    Least squares over a grid of edge radii (0.6-1.4 r) and sigmas, the disc's contrast and the
    court's level linear in each; NaN when the best contrast is under 12 DN (no edge to read).
    Every pixel enters, so sensor noise averages out instead of steepening the slope.
    """
    best = (math.inf, math.nan, 0.0)
    for edge in np.linspace(0.6 * r, 1.4 * r, 9):
        for sigma in SIGMAS_PX:
            disc = 0.5 * special.erfc((d - edge) / (math.sqrt(2.0) * sigma))
            a = np.column_stack([disc, np.ones_like(disc)])
            coef, residual, *_ = np.linalg.lstsq(a, values, rcond=None)
            error = float(residual[0]) if residual.size else math.inf
            if error < best[0]:
                best = (error, float(sigma), float(coef[0]))
    return best[1] if abs(best[2]) >= MIN_EDGE_CONTRAST else math.nan


def separate(boxes: list) -> list:
    """The boxes that, grown by 2 px, meet no other box (touching balls share a ring)."""
    return [
        (x, y, w, h)
        for i, (x, y, w, h) in enumerate(boxes)
        if not any(
            j != i and x - 2 < bx + bw and bx < x + w + 2 and y - 2 < by + bh and by < y + h + 2
            for j, (bx, by, bw, bh) in enumerate(boxes)
        )
    ]


def photo_balls(photos: Path = PHOTOS) -> list[tuple[int, dict]]:
    """(size px, stats) of the dev photos' separate balls."""
    labels = json.loads((photos / "annotations.json").read_text())["images"]
    rows = []
    for name in sorted(n for n in labels if n.startswith("dev/")):
        image = despeckled(cv2.imread(str(photos / name)), 0.0025)
        for box in separate(labels[name]["balls"]):
            stats = ball_stats(image, box)
            if stats is not None:
                rows.append((max(box[2:]), stats))
    return rows


def render_balls(per_preset: int, seed: int, image_model=None) -> list[tuple[int, dict]]:
    """(size px, stats) of the main ball on the twin's labelled frames, every preset."""
    from ballbot.scenario import Lighting  # noqa: PLC0415
    from sim.labelled_frames import FrameGenerator  # noqa: PLC0415 - sets MUJOCO_GL first

    rows = []
    for lighting in Lighting:
        generator = FrameGenerator(lighting, seed=seed, image_model=image_model)
        for frame in generator.frames(per_preset, (1.3, 4.0)):
            ball = frame.balls_left[0]
            if ball.occluded or ball.visible_px < 0.9 * ball.expected_px:
                continue
            stats = ball_stats(frame.left, ball.box_xywh)
            if stats is not None:
                rows.append((max(ball.box_xywh[2:]), stats))
        generator.close()
    return rows


def medians(rows: list[tuple[int, dict]]) -> dict[str, dict[str, float]]:
    """Median of every statistic per size bin, with the bin's ball count."""
    out = {}
    for lo, hi in SIZE_BINS_PX:
        chosen = [s for size, s in rows if lo <= size < hi]
        out[f"{lo}-{hi}px"] = {"balls": len(chosen)} | {
            k: round(float(np.nanmedian([s[k] for s in chosen])), 2) if chosen else math.nan
            for k in STATS
        }
    return out


def print_medians(table: dict[str, dict[str, dict[str, float]]]) -> None:
    """One row per source and size bin."""
    print(f"{'source':<8} {'bin':<7} {'balls':>5} " + " ".join(f"{k:>14}" for k in STATS))
    for source, bins in table.items():
        for name, row in bins.items():
            values = " ".join(f"{row[k]:>14.2f}" for k in STATS)
            print(f"{source:<8} {name:<7} {row['balls']:>5} {values}")


def main(argv: list[str] | None = None) -> int:
    """Measure both sources, print, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-preset", type=int, default=60)
    parser.add_argument("--seed", type=int, default=31)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    from sim.sensors import PHOTO_MATCHED  # noqa: PLC0415 - sets MUJOCO_GL first

    table = {
        "photo": medians(photo_balls()),
        "render": medians(render_balls(args.per_preset, args.seed)),
        "matched": medians(render_balls(args.per_preset, args.seed, PHOTO_MATCHED)),
    }
    print_medians(table)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(table, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

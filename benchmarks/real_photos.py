"""The ball detector on the real court photos: recall and precision, by ball size and by class.

    python benchmarks/real_photos.py dev|eval

No calibration (the photos' camera is unknown): ``detect_image`` as ``ballbot detect`` runs it.
A labelled ball is found when an unused detection's box meets its box at IoU >= 0.3. Each ball
is put in one class, by rule, from the labels and the image:

- ``touching``: its box, grown by 2 px, overlaps another labelled ball's box;
- ``line``: else, the ring around its box (as wide as half the ball) holds white paint or the
  net's tape (pixels of saturation under 60 and 30 DN brighter than their 31 px neighbourhood,
  after a 3x3 median against salt noise) on at least a tenth of its pixels (3 at the least);
- ``isolated``: the rest.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

from ballbot.perception.frame_detector import detect_image

PHOTOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "real_court_photos"
SIZE_BINS_PX = ((0, 8), (8, 12), (12, 20), (20, 1000))
CLASSES = ("isolated", "touching", "line")


def iou(a, b) -> float:
    """Intersection over union of two (x, y, w, h) boxes."""
    ix = max(0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    return ix * iy / (a[2] * a[3] + b[2] * b[3] - ix * iy)


def ball_classes(image_bgr: np.ndarray, boxes: list[list[int]]) -> list[str]:
    """The class of each labelled ball (module docstring)."""
    hsv = cv2.cvtColor(cv2.medianBlur(image_bgr, 3), cv2.COLOR_BGR2HSV)
    value = hsv[:, :, 2].astype(np.float32)
    white = (hsv[:, :, 1] < 60) & (value > cv2.blur(value, (31, 31)) + 30)
    out = []
    for i, (x, y, w, h) in enumerate(boxes):
        touching = any(
            j != i and x - 2 < bx + bw and bx < x + w + 2 and y - 2 < by + bh and by < y + h + 2
            for j, (bx, by, bw, bh) in enumerate(boxes)
        )
        r = max(2, (w + h) // 4)
        x0, y0 = max(0, x - r), max(0, y - r)
        ring = white[y0 : y + h + r, x0 : x + w + r].copy()
        inner = ring[y - y0 : y - y0 + h, x - x0 : x - x0 + w]
        ring_px = ring.size - inner.size
        inner[:] = False
        on_line = ring.sum() >= max(3, 0.1 * ring_px)
        out.append("touching" if touching else "line" if on_line else "isolated")
    return out


def matched(labels: list[list[int]], found: list[tuple[int, int, int, int]]) -> list[bool]:
    """For each labelled box, whether an unused detection meets it at IoU >= 0.3."""
    used: set[int] = set()
    hits = []
    for label in labels:
        overlaps = [iou(label, box) if i not in used else -1.0 for i, box in enumerate(found)]
        hit = bool(overlaps) and max(overlaps) >= 0.3
        if hit:
            used.add(int(np.argmax(overlaps)))
        hits.append(hit)
    return hits


def real_photo_scores(split: str, photos: Path = PHOTOS) -> dict:
    """Recall, precision, photos with a hit, recall by size (px, larger side) and by class."""
    labels = json.loads((photos / "annotations.json").read_text())["images"]
    rows, detections, with_hit, images = [], 0, 0, 0
    for name in sorted(n for n in labels if n.startswith(split + "/")):
        image = cv2.imread(str(photos / name))
        boxes = labels[name]["balls"]
        found = [d.box_xywh for d in detect_image(image).balls]
        hits = matched(boxes, found)
        rows += zip([max(b[2:]) for b in boxes], ball_classes(image, boxes), hits, strict=True)
        detections += len(found)
        images += 1
        with_hit += any(hits)
    tp = sum(hit for _, _, hit in rows)
    return {
        f"real_{split}_recall": round(tp / max(len(rows), 1), 3),
        f"real_{split}_precision": round(tp / max(detections, 1), 3),
        f"real_{split}_images_with_a_hit": f"{with_hit}/{images}",
        f"real_{split}_recall_by_size_px": {
            f"{lo}-{hi}": _fraction([h for s, _, h in rows if lo <= s < hi])
            for lo, hi in SIZE_BINS_PX
        },
        f"real_{split}_recall_by_class": {
            c: _fraction([h for _, k, h in rows if k == c]) for c in CLASSES
        },
    }


def _fraction(hits: list[bool]) -> str:
    return f"{sum(hits)}/{len(hits)}"


if __name__ == "__main__":
    print(json.dumps(real_photo_scores(sys.argv[1] if len(sys.argv) > 1 else "dev"), indent=2))

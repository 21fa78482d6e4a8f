"""The reality check: the detectors on real court photos, no calibration (README there)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from ballbot.perception.frame_detector import detect_image

PHOTOS = Path(__file__).resolve().parents[3] / "shared" / "data" / "real_court_photos"
pytestmark = pytest.mark.skipif(not PHOTOS.is_dir(), reason="real court photos not present")


def iou(a, b) -> float:
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    ix = max(0, min(ax + aw, bx + bw) - max(ax, bx))
    iy = max(0, min(ay + ah, by + bh) - max(ay, by))
    inter = ix * iy
    return inter / (aw * ah + bw * bh - inter)


def test_most_eval_photos_have_a_labelled_ball_found():
    """Measured at 18 of 18 (recall 0.72, precision 0.93 over all balls); the bar is 14."""
    labels = json.loads((PHOTOS / "annotations.json").read_text())["images"]
    hits = images = 0
    for name, label in labels.items():
        if not name.startswith("eval/"):
            continue
        image = cv2.imread(str(PHOTOS / name))
        found = detect_image(image).balls
        images += 1
        hits += any(iou(ball, d.box_xywh) >= 0.3 for ball in label["balls"] for d in found)
    assert images == 18
    assert hits >= 14

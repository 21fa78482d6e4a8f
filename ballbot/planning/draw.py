"""A plan drawn on the court (OpenCV): lines, net and posts, obstacles, the path, start and goal."""

from __future__ import annotations

import cv2
import numpy as np

import ballbot.transcendental as tm
from ballbot.planning.costmap import Circle, CostMap, Polygon
from ballbot.planning.goals import Goal
from ballbot.planning.results import Path

PX_PER_M = 30
COURT_BGR, RUNOFF_BGR, LINE_BGR = (70, 110, 60), (60, 90, 120), (235, 235, 235)
FORWARD_BGR, REVERSE_BGR, OBSTACLE_BGR = (230, 120, 20), (40, 40, 220), (30, 30, 30)


def draw_plan(
    costmap: CostMap,
    paths: list[Path | None],
    starts: list[np.ndarray],
    goals: list[Goal],
    labels: list[str] | None = None,
) -> np.ndarray:
    """A top view (BGR, x to the right, y up) of the court with each plan drawn on it."""
    half_x, half_y = costmap.court.area_half_extent_m
    width, height = int(2 * half_x * PX_PER_M), int(2 * half_y * PX_PER_M)

    def px(xy) -> tuple[int, int]:
        return (int(round((xy[0] + half_x) * PX_PER_M)), int(round((half_y - xy[1]) * PX_PER_M)))

    image = np.full((height, width, 3), RUNOFF_BGR, dtype=np.uint8)
    court = costmap.court
    hx, hy = court.half_length_m, court.doubles_width_m / 2
    cv2.rectangle(image, px((-hx, hy)), px((hx, -hy)), COURT_BGR, -1)
    for line in court.lines:
        cv2.line(image, px(line.start_m), px(line.end_m), LINE_BGR, 2, cv2.LINE_AA)
    cv2.line(image, px((0, -court.post_y_m)), px((0, court.post_y_m)), (20, 20, 20), 3)
    for sign in (-1, 1):
        cv2.circle(image, px((0, sign * court.post_y_m)), 4, (20, 20, 20), -1)
    for shape in costmap.obstacles.values():
        _obstacle(image, px, shape)
    labels = labels or [""] * len(paths)
    for path, start, goal, label in zip(paths, starts, goals, labels, strict=True):
        if path is not None:
            _path(image, px, path)
        _arrow(image, px, start, (255, 255, 255))
        for pose in goal.poses:
            _arrow(image, px, pose, (0, 215, 255))
        if label:
            cv2.putText(
                image,
                label,
                px(start[:2] + (0.3, 0.3)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.6,
                (255, 255, 255),
                1,
                cv2.LINE_AA,
            )
    return image


def _obstacle(image: np.ndarray, px, shape: Circle | Polygon) -> None:
    if isinstance(shape, Circle):
        cv2.circle(image, px(shape.centre), int(shape.radius_m * PX_PER_M), OBSTACLE_BGR, -1)
    else:
        points = np.array([px(v) for v in shape.vertices], dtype=np.int32)
        cv2.fillPoly(image, [points], OBSTACLE_BGR)


def _path(image: np.ndarray, px, path: Path) -> None:
    points = [px(p) for p in path.poses]
    for k in range(len(points) - 1):
        colour = REVERSE_BGR if path.reverse[k] else FORWARD_BGR
        cv2.line(image, points[k], points[k + 1], colour, 2, cv2.LINE_AA)


def _arrow(image: np.ndarray, px, pose: np.ndarray, colour: tuple[int, int, int]) -> None:
    tip = (pose[0] + 0.5 * tm.cos(pose[2]), pose[1] + 0.5 * tm.sin(pose[2]))
    cv2.arrowedLine(image, px(pose[:2]), px(tip), colour, 2, cv2.LINE_AA, tipLength=0.35)

"""The ball boy's search tour: which viewpoints to drive to, in what order, to find a ball soonest.

A ball that died where the parked car cannot see it (beyond the detector's reach, behind the
net's mesh, behind the car) is found from viewpoints round the court. Each candidate viewpoint
(``candidates``) sees a part of the fenced area (``seen``: within ``VIEW_RANGE_M``, inside the
image at one of its pans, not through the net between its posts). The tour is the order of
viewpoints that sees the unseen area soonest on average: the time to first sight of a point,
summed over the area, counting each drive (round the court and the net, ``travel_m``) and each
look. A viewpoint that adds next to nothing is left out. Pure functions of the court, the car
and the parking spot.
"""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np

import ballbot.transcendental as tm
from ballbot.geometry import Court, Robot
from ballbot.mission.viewpoints import (
    ACROSS_OFF_M,
    ACROSS_PANS_DEG,
    ACROSS_X_M,
    CORNER_OFF_M,
    FACING_PANS_DEG,
    SIDE_OFF_M,
    SIDE_X_M,
    View,
)

# The ball detector's reach on the twin's renders: recall per frame 0.85-0.95 at 10-12 m in
# every light (docs/ball_boy.md), so a ball at rest is seen over a look's 2.4 s pan.
VIEW_RANGE_M = 12.0
AREA_MARGIN_M = 1.5  # the area searched: this far inside the fence (nearer, nothing is fetched)
AREA_STEP_M = 0.5  # its grid
TOUR_MPS = 1.0  # the average speed of a leg round the court (turns, the slowing near the lines)
LEG_S = 4.0  # and what each leg costs besides (starting, squaring up)
LOOK_S = 1.8  # each pan of a look
MIN_GAIN = 0.01  # a viewpoint that shows less than this share of the area is left out
AROUND_M = 0.6  # a leg keeps this far off the court's lines and the net's ends


def area(court: Court) -> np.ndarray:
    """(N, 2) the grid of court points searched: the fenced area, ``AREA_MARGIN_M`` in."""
    ax, ay = court.area_half_extent_m
    xs = np.arange(-ax + AREA_MARGIN_M, ax - AREA_MARGIN_M + 1e-9, AREA_STEP_M)
    ys = np.arange(-ay + AREA_MARGIN_M, ay - AREA_MARGIN_M + 1e-9, AREA_STEP_M)
    return np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)


def seen(
    court: Court, robot: Robot, pose, pans_deg: tuple[float, ...], xy_m: np.ndarray
) -> np.ndarray:
    """(N,) which court points the left camera at ``pose`` sees at any of ``pans_deg``.

    Within ``VIEW_RANGE_M``, inside the image's width, and not through the net between its
    posts (the detector finds no ball behind its mesh).
    """
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    w, h = robot.image_width_px, robot.image_height_px
    half_fov = tm.arctan(tm.tan(robot.diagonal_fov_rad / 2.0) * w / math.hypot(w, h))
    d = xy - np.asarray(pose[:2], dtype=float)
    bearing = tm.arctan2(d[:, 1], d[:, 0]) - float(pose[2])
    off = np.full(len(xy), math.inf)
    for pan in pans_deg:
        off = np.minimum(
            off, np.abs(np.remainder(bearing - math.radians(pan) + math.pi, math.tau) - math.pi)
        )
    across = float(pose[0]) * xy[:, 0] < 0.0
    t = np.where(across, float(pose[0]) / np.where(across, float(pose[0]) - xy[:, 0], 1.0), 0.0)
    behind_net = across & (
        np.abs(float(pose[1]) + t * (xy[:, 1] - float(pose[1]))) < court.post_y_m
    )
    return (off <= half_fov) & (tm.hypot(*d.T) < VIEW_RANGE_M) & ~behind_net


def _crosses(a: np.ndarray, b: np.ndarray, box: tuple[float, float, float, float]) -> bool:
    """Whether the segment a-b passes through the open box (x0, y0, x1, y1) (Liang-Barsky)."""
    x0, y0, x1, y1 = box
    d = b - a
    lo, hi = 0.0, 1.0
    for p, q in ((-d[0], a[0] - x0), (d[0], x1 - a[0]), (-d[1], a[1] - y0), (d[1], y1 - a[1])):
        if abs(p) < 1e-12:
            if q <= 0.0:
                return False
            continue
        r = q / p
        lo, hi = (max(lo, r), hi) if p < 0.0 else (lo, min(hi, r))
        if lo >= hi:
            return False
    return hi - lo > 1e-9


def travel_m(court: Court, a, b) -> float:
    """The length of the shortest way from a to b round the court's lines and the net.

    Both are boxes (the court grown by ``AROUND_M``; the net, post to post, grown likewise);
    the way runs through their corners (a visibility graph, Dijkstra over ten points).
    """
    hx, hy = court.half_length_m + AROUND_M, court.doubles_width_m / 2.0 + AROUND_M
    net_y = court.post_y_m + AROUND_M
    boxes = [(-hx, -hy, hx, hy), (-AROUND_M, -net_y, AROUND_M, net_y)]
    corners = [(x, y) for x0, y0, x1, y1 in boxes for x in (x0, x1) for y in (y0, y1)]
    points = [np.asarray(a[:2], float), np.asarray(b[:2], float)]
    points += [np.array(c) * (1.0 + 1e-6) for c in corners]  # just outside their boxes
    best = [math.inf] * len(points)
    best[0], todo = 0.0, [(0.0, 0)]
    while todo:
        dist, i = heapq.heappop(todo)
        if i == 1:
            return dist
        if dist > best[i]:
            continue
        for j, q in enumerate(points):
            step = float(tm.hypot(*(q - points[i])))
            shorter = j != i and dist + step < best[j]
            if shorter and not any(_crosses(points[i], q, box) for box in boxes):
                best[j] = dist + step
                heapq.heappush(todo, (best[j], j))
    return math.inf


def candidates(court: Court, park: tuple[float, float, float]) -> list[View]:
    """The viewpoints a tour may use, each off the court, facing it, inside the fence.

    Beside both sidelines either side of the net, off the court's four corners (facing its
    centre), and across the net from the parking spot beside its sideline, between the post
    and the court (a bench stands behind the post), its pans towards the other half first.
    """
    hx, hy = court.half_length_m, court.doubles_width_m / 2.0
    side = math.copysign(1.0, park[1] or 1.0)
    views = [
        View((x, s * (hy + SIDE_OFF_M), -s * math.pi / 2.0), FACING_PANS_DEG)
        for x in (-SIDE_X_M, SIDE_X_M)
        for s in (-1.0, 1.0)
    ]
    cx, cy = hx + CORNER_OFF_M, hy + CORNER_OFF_M
    corners = [(sx * cx, sy * cy) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)]
    views += [View((x, y, tm.arctan2(-y, -x)), FACING_PANS_DEG) for x, y in corners]
    away = math.copysign(1.0, -park[0] or 1.0)
    right = side * away < 0.0  # the other half on the car's right (facing the court)
    pans = tuple(-p for p in ACROSS_PANS_DEG) if right else ACROSS_PANS_DEG
    views.append(View((away * ACROSS_X_M, side * (hy + ACROSS_OFF_M), -side * math.pi / 2.0), pans))
    return views


def _order_cost(order: tuple[int, ...], legs_s: np.ndarray, looks_s: list[float], news) -> float:
    """The summed time at which each unseen grid point is first seen, on a tour in ``order``.

    ``legs_s[i + 1, j + 1]``: the drive from viewpoint i (0: the parking spot) to j; a point
    first seen at a viewpoint counts from halfway through its look.
    """
    t, total, here, unseen = 0.0, 0.0, 0, news[-1]
    for k in order:
        t += legs_s[here, k + 1]
        gain = news[k] & unseen
        total += (t + looks_s[k] / 2.0) * int(np.count_nonzero(gain))
        unseen = unseen & ~gain
        t += looks_s[k]
        here = k + 1
    return total


def plan(
    court: Court, robot: Robot, park: tuple[float, float, float], parked_pans_deg: tuple[float, ...]
) -> list[View]:
    """The tour from the parking spot (whose sweep is ``parked_pans_deg``).

    Of the candidates, those that add at least ``MIN_GAIN`` of the area to what the others and
    the parked sweep see, in the order that finds a ball soonest on average (every order is
    tried: eight viewpoints at most, 40,320 orders, under a second here, once a driver).
    """
    grid = area(court)
    parked = seen(court, robot, park, parked_pans_deg, grid)
    views = candidates(court, park)
    masks = [seen(court, robot, v.pose, v.pans_deg, grid) & ~parked for v in views]
    while len(views) > 1:  # the least useful viewpoint out, while it adds next to nothing
        unique = [
            np.count_nonzero(m & ~np.any([o for j, o in enumerate(masks) if j != i], axis=0))
            for i, m in enumerate(masks)
        ]
        i = int(np.argmin(unique))
        if unique[i] >= MIN_GAIN * len(grid):
            break
        del views[i], masks[i]
    places = [park] + [v.pose for v in views]
    legs_s = np.array([[travel_m(court, a, b) / TOUR_MPS + LEG_S for b in places] for a in places])
    looks_s = [LOOK_S * len(v.pans_deg) for v in views]
    news = masks + [~parked]
    best = min(
        itertools.permutations(range(len(views))),
        key=lambda order: _order_cost(order, legs_s, looks_s, news),
    )
    return [views[k] for k in best]

"""Scripted players: the ``[[players]]`` tables, and where each player is at a time.

A player walks a ``path`` at a speed (standing at its first point until ``start_s``, at its last
when done, or round again with ``loop``), or keeps a ``schedule`` of timed points: at the first
until its time, moving straight between points to be at each at its time, at the last from then
on. ``player_pose`` is the one definition of where a player is: the twin moves its players by it
(``sim/world.py``), the referee's obstacle metrics see them there, and the loader checks what a
player would stand on at a time with it.
"""

from __future__ import annotations

import math

import numpy as np

import ballbot.transcendental as tm
from ballbot.config import Table
from ballbot.scenario import placement
from ballbot.scenario.schema import Kit, PlayerConfig

# A sprinting tennis player; nobody on a court runs faster (nor does a walker's ``speed_mps``).
MAX_PLAYER_SPEED_MPS = 8.0
MAX_GIVE_WAY_M = 3.0  # a player stopping farther short of the car than this is not walking


def read_player(table: Table) -> PlayerConfig:
    """A ``[[players]]`` table: exactly one of ``path`` and ``schedule``, and the kit."""
    if table.has("path") and table.has("schedule"):
        raise table.error("schedule", "a player has a path or a schedule, not both")
    if not (table.has("path") or table.has("schedule")):
        raise table.error(
            "path",
            "a player needs a path = [[x, y], ...] or a schedule = [[t_s, x, y], ...]",
        )
    kit = table.choice("kit", Kit, Kit.WHITE.value, what="kit")
    heading_rad = math.radians(table.number("heading_deg", 0.0, minimum=-360.0, maximum=360.0))
    give_way_m = table.number("give_way_m", 0.0, minimum=0.0, maximum=MAX_GIVE_WAY_M)
    if table.has("schedule"):
        for name in ("speed_mps", "start_s", "loop"):
            if table.has(name):
                raise table.error(name, "only for a path: a schedule's times say when and how fast")
        times, points = _schedule(table)
        return PlayerConfig(
            path_m=points,
            speed_mps=1.0,
            start_s=0.0,
            loop=False,
            kit=kit,
            heading_rad=heading_rad,
            schedule_s=times,
            give_way_m=give_way_m,
        )
    points = table.points("path", min_count=1)
    loop = table.boolean("loop", False)
    _check_points(table, "path", points, loop=loop)
    return PlayerConfig(
        path_m=points,
        speed_mps=table.number(
            "speed_mps", 1.0, minimum=0.0, maximum=MAX_PLAYER_SPEED_MPS, exclusive_minimum=True
        ),
        start_s=table.number("start_s", 0.0, minimum=0.0),
        loop=loop,
        kit=kit,
        heading_rad=heading_rad,
        give_way_m=give_way_m,
    )


def _schedule(table: Table) -> tuple[tuple[float, ...], tuple[tuple[float, float], ...]]:
    """``schedule = [[t_s, x, y], ...]``: times from 0, increasing, no leg faster than a sprint."""
    rows = table.rows("schedule", "t_s, x, y", min_count=1)
    times = tuple(row[0] for row in rows)
    points = tuple((row[1], row[2]) for row in rows)
    if times[0] < 0.0:
        raise table.error("schedule", f"times start at 0 s or later, got {times[0]:g}")
    for index in range(1, len(rows)):
        (t0, x0, y0), (t1, x1, y1) = rows[index - 1], rows[index]
        if t1 <= t0:
            raise table.error(
                "schedule",
                f"times must increase: {t1:g} s (point {index}) is not after {t0:g} s",
            )
        speed = math.hypot(x1 - x0, y1 - y0) / (t1 - t0)
        if speed > MAX_PLAYER_SPEED_MPS:
            raise table.error(
                "schedule",
                f"from ({x0:g}, {y0:g}) at {t0:g} s to ({x1:g}, {y1:g}) at {t1:g} s (leg "
                f"{index - 1}) is {speed:.3g} m/s: faster than a sprinting player (at most "
                f"{MAX_PLAYER_SPEED_MPS:g} m/s)",
            )
    _check_points(table, "schedule", points, loop=False)
    return times, points


def _check_points(
    table: Table, name: str, points: tuple[tuple[float, float], ...], *, loop: bool
) -> None:
    """Every point inside the fence; no leg (nor the loop back) through the net."""
    for point in points:
        problem = placement.outside_area_problem(placement.COURT, point)
        if problem is not None:
            raise table.error(name, problem)
    legs = list(zip(points, points[1:] + points[:1] if loop else points[1:], strict=False))
    for index, (a, b) in enumerate(legs):
        if placement.path_crosses_net(placement.COURT, a, b):
            raise table.error(
                name,
                f"the leg from ({a[0]:g}, {a[1]:g}) to ({b[0]:g}, {b[1]:g}) (leg {index}) walks "
                "through the net: go round the posts",
            )


def player_pose(player: PlayerConfig, t_s: float) -> tuple[float, float, float]:
    """Where a player is at ``t_s``: (x_m, y_m, heading_rad), court frame.

    Along a path: the player stands at the first waypoint until ``start_s``, walks the path at
    ``speed_mps``, and then stands at the end, or (``loop``) walks back to the start and round
    again. A path of one point: standing there for good, facing ``heading_rad``. On a schedule:
    see ``_scheduled_pose``.
    """
    if player.schedule_s:
        return _scheduled_pose(player, t_s)
    points = np.asarray(player.path_m, dtype=float)
    if len(points) == 1:  # standing
        return float(points[0, 0]), float(points[0, 1]), player.heading_rad
    if player.loop:
        points = np.vstack([points, points[:1]])
    legs = np.diff(points, axis=0)
    lengths = tm.hypot(legs[:, 0], legs[:, 1])
    total = float(lengths.sum())
    travelled = max(0.0, t_s - player.start_s) * player.speed_mps
    if player.loop and total > 0.0:
        travelled = math.fmod(travelled, total)
    travelled = min(travelled, total)
    ends = np.cumsum(lengths)
    leg = min(int(np.searchsorted(ends, travelled, side="right")), len(legs) - 1)
    into = travelled - (ends[leg] - lengths[leg])
    fraction = into / lengths[leg] if lengths[leg] > 0 else 0.0
    x_m, y_m = points[leg] + fraction * legs[leg]
    return float(x_m), float(y_m), float(tm.arctan2(legs[leg][1], legs[leg][0]))


def _scheduled_pose(player: PlayerConfig, t_s: float) -> tuple[float, float, float]:
    """Where a player on a schedule is at ``t_s``, facing the way it moves (or last moved).

    At the first point until its time, moving straight and steadily between timed points, at
    the last point after its time. Standing (before any motion, or between two times at one
    spot, or at the end) it faces the way it last moved, or ``heading_rad`` if it has not yet.
    """
    times = np.asarray(player.schedule_s, dtype=float)
    points = np.asarray(player.path_m, dtype=float)
    leg = int(np.searchsorted(times, t_s, side="right")) - 1  # the leg under way (-1: before)
    if leg < 0:
        x_m, y_m = points[0]
    elif leg >= len(times) - 1:
        x_m, y_m = points[-1]
    else:
        fraction = (t_s - times[leg]) / (times[leg + 1] - times[leg])
        x_m, y_m = points[leg] + fraction * (points[leg + 1] - points[leg])
    heading = player.heading_rad
    for index in range(min(leg, len(points) - 2), -1, -1):  # the latest leg that moves
        dx, dy = points[index + 1] - points[index]
        if dx != 0.0 or dy != 0.0:
            heading = tm.arctan2(dy, dx)
            break
    return float(x_m), float(y_m), float(heading)

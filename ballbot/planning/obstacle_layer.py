"""The cost map's layer for what moves: the tracked obstacles, inflated, drawn and forgotten.

Each confirmed obstacle track (``perception.obstacle_tracker``, read through a Protocol) is
drawn into the cost map as a named obstacle (``seen/<id>``), on top of the static court map: a
disc of its half-width plus ``safety_m`` (what the car keeps between its footprint and a player;
the map's own margin comes on top), and for one walking faster than ``moving_mps`` the stadium
its disc sweeps over the next ``predict_s``. A track that moved or grew less than ``redraw_m``
since it was drawn is left as it is, so a player standing still does not change the map (and
the planner's caches) every frame; a forgotten track is removed, and the costs fall again.

Pure: the tracks and the time come in as arguments; the cost map is the one it was given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

import ballbot.transcendental as tm
from ballbot.geometry import Robot
from ballbot.planning.costmap import Circle, CostMap, Polygon, Shape

PREFIX = "seen/"
ARC_POINTS = 8  # per half circle of a stadium


class ObstacleTrack(Protocol):
    """What the layer reads of a track (``perception.obstacle_tracker.ObstacleTrack``)."""

    @property
    def track_id(self) -> int: ...  # noqa: D102
    @property
    def centre_m(self) -> np.ndarray: ...  # noqa: D102
    @property
    def velocity_mps(self) -> np.ndarray: ...  # noqa: D102
    @property
    def speed_mps(self) -> float: ...  # noqa: D102
    @property
    def width_m(self) -> float: ...  # noqa: D102


@dataclass(frozen=True, slots=True, kw_only=True)
class LayerParams:
    """How tracked obstacles are drawn.

    Attributes:
        safety_m: added to an obstacle's half-width ...
        low_safety_m: ... or to a low one's (a track seen whole and lower than a person: a
            bench, no player; ``low`` on the track): what the car keeps from a thing, not a
            person. Beside the net post a bench's discs at the full margin left the car a
            corridor to the court's lines as wide as it needs, opened and closed by each few
            centimetres the estimates moved: 8 plans round it in 16 s (sweep run 0).
        predict_s: a walking obstacle also covers where it will be this much later ...
        behind_s: ... and where it was this much earlier (its estimate lags).
        moving_mps: slower than this is standing.
        body_margin_m: a walker whose body would pass this near the standing car is walking
            into it (``wait_s``).
        car_gap_m: a shape is drawn at least this short of the car's footprint (``sync``).
        toward_s: a walker whose way passes the car is drawn along this much of it.
        redraw_m: an obstacle is redrawn when it moves or grows this much.
    """

    safety_m: float = 0.7
    low_safety_m: float = 0.3
    predict_s: float = 0.8
    behind_s: float = 0.1
    moving_mps: float = 0.5
    body_margin_m: float = 0.3
    car_gap_m: float = 0.02
    toward_s: float = 3.0
    redraw_m: float = 0.05


@dataclass(frozen=True, slots=True)
class Drawn:
    """What a track was drawn as: its centre, radius and sweep."""

    centre_m: np.ndarray
    radius_m: float
    sweep_m: np.ndarray  # (2,) the stadium's axis (zero for a disc)


class ObstacleLayer:
    """Keeps the cost map's ``seen/`` obstacles equal to the tracks it is given.

    Args:
        costmap: the map the planner and the follower read.
        params: inflation and prediction.
    """

    def __init__(self, costmap: CostMap, params: LayerParams | None = None) -> None:
        self.costmap = costmap
        self.params = params or LayerParams()
        self.drawn: dict[int, Drawn] = {}
        self.tracks: dict[int, ObstacleTrack] = {}
        self.removed = 0  # obstacles taken out of the map so far (the costs fell)
        self._car: tuple[np.ndarray, Robot] | None = None  # the car's last pose, its footprint

    def radius_m(self, track: ObstacleTrack) -> float:
        """The drawn disc's radius."""
        low = getattr(track, "low", False)
        return 0.5 * track.width_m + (self.params.low_safety_m if low else self.params.safety_m)

    def moving(self, track: ObstacleTrack) -> bool:
        """Whether the track walks."""
        return track.speed_mps >= self.params.moving_mps

    def sync(
        self, tracks: list[ObstacleTrack], car: tuple[np.ndarray, Robot] | None = None
    ) -> bool:
        """Draw these tracks (and only these); True if the map changed.

        ``car``: its pose and footprint. No shape is drawn over the car itself: one that would
        reach it is drawn only up to ``car_gap_m`` short of its footprint (never narrower than
        the obstacle's half-width), so the car can always plan from where it stands, and no
        plan takes it nearer than it is (a player who steps up to it, or whose estimate moves
        onto it, does not leave it standing inside an obstacle with no way out).
        """
        if car is not None:
            self._car = car
        changed = False
        live = {t.track_id: t for t in tracks}
        for track_id in list(self.drawn):
            if track_id not in live:
                self.costmap.remove(PREFIX + str(track_id))
                del self.drawn[track_id]
                self.removed += 1
                changed = True
        for track_id, track in live.items():
            drawn = self._drawing(track)
            if self._redraw(self.drawn.get(track_id), drawn):
                self.costmap.add(PREFIX + str(track_id), _shape(drawn))
                self.drawn[track_id] = drawn
                changed = True
        self.tracks = live
        return changed

    def may_clear(self) -> bool:
        """Whether anything drawn may walk off: a track not ``low`` (a bench stays where it is)."""
        return any(not getattr(self.tracks.get(i), "low", False) for i in self.drawn)

    def coming_at(self, track: ObstacleTrack) -> bool:
        """Whether a walker's way passes within its drawn radius of the car (as last seen)."""
        if self._car is None or not self.moving(track):
            return False
        pose, robot = self._car
        ahead = track.velocity_mps * np.linspace(0.0, self.params.toward_s, 31)[:, None]
        reach = footprint_distance_m(pose, track.centre_m + ahead, robot)
        return bool(reach.min() < self.radius_m(track))

    def _drawing(self, track: ObstacleTrack) -> Drawn:
        p = self.params
        velocity = track.velocity_mps if self.moving(track) else np.zeros(2)
        start = track.centre_m - velocity * p.behind_s
        ahead_s = p.toward_s if self.coming_at(track) else p.predict_s
        sweep = velocity * (p.behind_s + ahead_s)
        radius = self.radius_m(track)
        if self._car is not None:
            pose, robot = self._car
            steps = np.linspace(0.0, 1.0, 17)
            reach = footprint_distance_m(pose, start + steps[:, None] * sweep, robot)[0]
            gap = self.costmap.margin_m + 2.0 * self.costmap.resolution_m + p.car_gap_m
            clear = reach >= radius + gap
            if clear[0]:  # the sweep up to just short of the car
                sweep = sweep * steps[len(clear) - 1 if clear.all() else int(np.argmin(clear)) - 1]
            else:  # the disc itself would reach it: drawn short of it, without a sweep
                sweep = np.zeros(2)
                radius = max(reach[0] - gap, 0.5 * track.width_m)
        return Drawn(start, radius, sweep)

    def _redraw(self, old: Drawn | None, new: Drawn) -> bool:
        if old is None:
            return True
        limit = self.params.redraw_m
        return bool(
            tm.hypot(*(old.centre_m - new.centre_m)) > limit
            or abs(old.radius_m - new.radius_m) > limit
            or tm.hypot(*(old.centre_m + old.sweep_m - new.centre_m - new.sweep_m)) > limit
        )

    def outlines(self, points: int = 24) -> list[np.ndarray]:
        """Each drawn shape's outline, (K, 2) court points (for telemetry)."""
        out = []
        for drawn in self.drawn.values():
            shape = _shape(drawn)
            if isinstance(shape, Polygon):
                out.append(np.array(shape.vertices))
            else:
                a = np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)
                ring = np.column_stack([tm.cos(a), tm.sin(a)])
                out.append(drawn.centre_m + drawn.radius_m * ring)
        return out

    def blockers(
        self, poses: np.ndarray, robot: Robot, shrink_m: float = 0.0
    ) -> list[ObstacleTrack]:
        """The tracks whose drawn shape (less ``shrink_m``) the footprint meets at ``poses``."""
        out = []
        for track_id, drawn in self.drawn.items():
            ends = np.array([drawn.centre_m, drawn.centre_m + drawn.sweep_m])
            steps = max(2, int(tm.hypot(*drawn.sweep_m) / 0.1) + 1)
            centres = ends[0] + np.linspace(0.0, 1.0, steps)[:, None] * (ends[1] - ends[0])
            if (footprint_distance_m(poses, centres, robot) < drawn.radius_m - shrink_m).any():
                out.append(self.tracks[track_id])
        return out

    def wait_s(
        self, poses: np.ndarray, robot: Robot, horizon_s: float = 6.0, step_s: float = 0.1
    ) -> float:
        """How long until the tracks that block ``poses`` have walked off them (inf: never).

        ``poses[0]`` is where the car stands. Each blocking track walks on at its velocity; one
        standing still never clears, nor one whose body (half its width and ``body_margin_m``)
        would walk into the car standing there before it clears: waiting for a player who walks
        at the car is waiting to be hit.
        """
        blockers = self.blockers(poses, robot)
        if not blockers:
            return 0.0
        if any(not self.moving(t) for t in blockers):
            return math.inf
        times = np.arange(0.0, horizon_s + 1e-9, step_s)
        clear = np.ones(len(times), dtype=bool)
        hit = np.zeros(len(times), dtype=bool)
        for track in blockers:
            centres = track.centre_m + times[:, None] * track.velocity_mps
            reach = footprint_distance_m(poses, centres, robot)
            clear &= reach.min(axis=0) >= self.radius_m(track)
            hit |= reach[0] < 0.5 * track.width_m + self.params.body_margin_m
        after = np.nonzero(clear)[0]
        if not len(after) or hit[: after[0] + 1].any():
            return math.inf
        return float(times[after[0]])


def _shape(drawn: Drawn) -> Shape:
    """A disc, or the stadium a disc sweeps along ``sweep_m``."""
    length = float(tm.hypot(*drawn.sweep_m))
    if length < 1e-3:
        return Circle((float(drawn.centre_m[0]), float(drawn.centre_m[1])), drawn.radius_m)
    heading = tm.arctan2(drawn.sweep_m[1], drawn.sweep_m[0])
    arc = np.linspace(-math.pi / 2, math.pi / 2, ARC_POINTS)
    ahead = drawn.centre_m + drawn.sweep_m
    front = ahead + drawn.radius_m * np.column_stack([tm.cos(heading + arc), tm.sin(heading + arc)])
    back = drawn.centre_m + drawn.radius_m * np.column_stack(
        [tm.cos(heading + math.pi + arc), tm.sin(heading + math.pi + arc)]
    )
    return Polygon(tuple((float(x), float(y)) for x, y in np.vstack([front, back])))


def footprint_distance_m(poses: np.ndarray, points: np.ndarray, robot: Robot) -> np.ndarray:
    """(M, N) distance from the footprint's rectangle at each pose (M, 3) to each point (N, 2).

    Zero for a point inside the footprint.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    rear, front, half = robot.footprint_m
    d = points[None, :, :] - poses[:, None, :2]
    c, s = tm.cos(poses[:, 2])[:, None], tm.sin(poses[:, 2])[:, None]
    along = c * d[..., 0] + s * d[..., 1]
    across = -s * d[..., 0] + c * d[..., 1]
    dx = np.maximum(np.maximum(rear - along, along - front), 0.0)
    dy = np.maximum(np.abs(across) - half, 0.0)
    return tm.hypot(dx, dy)

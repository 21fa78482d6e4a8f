"""Scripted players: kinematic obstacles walking a path or keeping a schedule, in their kit.

Where a player is at a time is ``player_pose``, defined once in ``ballbot.scenario.players``
(the loader checks placements with it) and taken from here by the twin and the referee. Also
what the referee knows of a player's body: a vertical cylinder about where they stand, as wide
as the farthest any of their geoms reaches sideways (``body_radius_m``). And how a player who
gives way to the car (``give_way_m``) runs late for it (``PlayerClocks``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ballbot.scenario import Kit, PlayerConfig
from ballbot.scenario.players import player_pose
from sim.obstacle_metrics import footprint_gap_m

__all__ = ["KITS", "KitColours", "PlayerClocks", "body_radius_m", "player_pose"]

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class KitColours:
    """What a player wears (models/player/player.xml: the shirt on torso and shoulders)."""

    shirt_rgba: RGBA
    shorts_rgba: RGBA
    shoes_rgba: RGBA


# The one definition of the kits (sim/scene.py dresses each player in its scenario's kit).
KITS: dict[Kit, KitColours] = {
    # Tennis whites, as Wimbledon rules them: white shirt, shorts and shoes.
    Kit.WHITE: KitColours(
        shirt_rgba=(0.93, 0.93, 0.95, 1.0),
        shorts_rgba=(0.93, 0.93, 0.95, 1.0),
        shoes_rgba=(0.95, 0.95, 0.95, 1.0),
    ),
    # A navy shirt, black shorts and dark shoes.
    Kit.DARK: KitColours(
        shirt_rgba=(0.07, 0.09, 0.2, 1.0),
        shorts_rgba=(0.04, 0.04, 0.06, 1.0),
        shoes_rgba=(0.08, 0.08, 0.09, 1.0),
    ),
}


# Horizontal directions the support functions are sampled in: 0.1 deg apart, so the reach is
# short by at most r (1 - cos 0.05 deg), under a micrometre at 0.3 m.
_ANGLES_RAD = np.linspace(0.0, 2.0 * math.pi, 3600, endpoint=False)
_DIRECTIONS = np.column_stack([np.cos(_ANGLES_RAD), np.sin(_ANGLES_RAD), np.zeros(3600)])


def body_radius_m(model: mujoco.MjModel, data: mujoco.MjData, frame: int) -> float:
    """How far a player's body reaches sideways from the vertical axis through its frame.

    The largest horizontal distance of any point of any geom of the body ``frame`` roots (a
    player's mocap frame) from that body's origin: shoes, arms and all, as MuJoCo last placed
    them (``mj_forward``). Exact for spheres, capsules, cylinders, boxes and ellipsoids: the
    farthest point of a convex geom along a direction is its support function there, sampled
    round the axis.

    Raises:
        ValueError: a geom of another type (a mesh, a plane).
    """
    origin = data.xpos[frame]
    geoms = np.nonzero(model.body_rootid[model.geom_bodyid] == frame)[0]
    reach = [float(np.max(_support_m(model, data, g, origin))) for g in geoms]
    return max(reach, default=0.0)


def _support_m(
    model: mujoco.MjModel, data: mujoco.MjData, geom: int, origin: np.ndarray
) -> np.ndarray:
    """(K,) how far geom ``geom`` reaches from ``origin`` along each of ``_DIRECTIONS``."""
    u = _DIRECTIONS
    centre = (data.geom_xpos[geom] - origin) @ u.T
    axes = u @ data.geom_xmat[geom].reshape(3, 3)  # (K, 3): each direction in the geom's frame
    size = model.geom_size[geom]
    kind = model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return centre + size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return centre + size[1] * np.abs(axes[:, 2]) + size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        across = np.sqrt(np.maximum(1.0 - axes[:, 2] ** 2, 0.0))
        return centre + size[1] * np.abs(axes[:, 2]) + size[0] * across
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return centre + np.abs(axes) @ size
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return centre + np.sqrt((axes**2) @ (size**2))
    raise ValueError(
        f"geom {model.geom(geom).name!r}: a player's body is measured for primitive geoms, "
        f"not {mujoco.mjtGeom(kind).name}"
    )


class PlayerClocks:
    """Where each player stands, on their own clock: the match's, less the time they gave way.

    A player with ``give_way_m`` > 0 whose next place (their script's, on their clock) would
    leave less than that between their body (a cylinder of ``radius_m``) and the car's
    footprint, and less than it leaves now, does not take the step: they stand where they are
    and their clock stops, so the rest of their script runs that much late. A person walking
    back to the baseline stops short of a robot in the way and goes on once it has moved; a
    player of ``give_way_m`` 0 walks through it (the scripted crossings the avoidance is
    measured on). Nothing else stops them: giving way is to the car only.
    """

    def __init__(self, players: tuple[PlayerConfig, ...], radius_m: tuple[float, ...]) -> None:
        self._players = players
        self._radius_m = np.asarray(radius_m, dtype=float).reshape(-1)
        self.late_s = np.zeros(len(players))
        self._t_s: float | None = None
        self._at: list[tuple[float, float, float]] = []

    def poses(self, t_s: float, car_pose: np.ndarray) -> list[tuple[float, float, float]]:
        """Each player's (x_m, y_m, heading_rad) at ``t_s``, the car's rear axle at ``car_pose``."""
        dt_s = 0.0 if self._t_s is None else max(0.0, t_s - self._t_s)
        self._t_s = t_s
        pose = np.asarray(car_pose, dtype=float).reshape(1, 3)
        poses = []
        for index, player in enumerate(self._players):
            step = player_pose(player, t_s - self.late_s[index])
            if player.give_way_m > 0.0 and dt_s > 0.0 and self._at:
                now, then = self._at[index][:2], step[:2]
                gaps = footprint_gap_m(
                    pose, np.array([[now, then]]).reshape(1, 2, 2), self._radius_m[[index] * 2]
                )[0]
                if gaps[1] < player.give_way_m and gaps[1] < gaps[0] - 1e-9:
                    self.late_s[index] += dt_s
                    step = self._at[index]
            poses.append(step)
        self._at = poses
        return poses

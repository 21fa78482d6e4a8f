"""Scripted players: kinematic obstacles walking a polyline at constant speed, in their kit.

Also what the referee knows of a player's body: a vertical cylinder about where they stand,
as wide as the farthest any of their geoms reaches sideways (``body_radius_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ballbot.scenario import Kit, PlayerConfig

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


def player_pose(player: PlayerConfig, t_s: float) -> tuple[float, float, float]:
    """Where a player is at ``t_s``: (x_m, y_m, heading_rad) along its path.

    The player stands at the first waypoint until ``start_s``, walks the path at
    ``speed_mps``, and then stands at the end, or (``loop``) walks back to the start and
    round again. A path of one point: standing there for good, facing ``heading_rad``.
    """
    points = np.asarray(player.path_m, dtype=float)
    if len(points) == 1:  # standing
        return float(points[0, 0]), float(points[0, 1]), player.heading_rad
    if player.loop:
        points = np.vstack([points, points[:1]])
    legs = np.diff(points, axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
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
    return float(x_m), float(y_m), float(math.atan2(legs[leg][1], legs[leg][0]))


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

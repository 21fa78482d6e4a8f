"""Scripted players: kinematic obstacles walking a path or keeping a schedule, in their kit.

Where a player is at a time is ``player_pose``, defined once in ``ballbot.scenario.players``
(the loader checks placements with it) and taken from here by the twin and the referee. Also
what the referee knows of a player's body: a vertical cylinder about where they stand, as wide
as the farthest any of their geoms reaches sideways (``body_radius_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ballbot.scenario import Kit
from ballbot.scenario.players import player_pose

__all__ = ["KITS", "KitColours", "body_radius_m", "player_pose"]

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

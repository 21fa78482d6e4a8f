"""What the car touched: contact episodes between the car and the obstacles it can hit.

The referee's ``collisions`` and ``player_contacts`` (docs/scenarios.md) count these. A knock
lasts a few physics steps, so ``World.step`` hands every step's contacts to a
``ContactMonitor``, which looks them up in a table of (car geom, obstacle geom) pairs made once
from the compiled model: a few microseconds a step, and a Python loop only over what touches.

Obstacles are what stands fixed or walks and collides with the car: the net and its posts, the
fence, the bench (geoms welded to the world, all but the court's floor) and each scripted
player (its mocap body's geoms). Not the floor, the balls or the loose stones, which the car
rolls on, picks up or pushes aside. A pair counts as touching at a distance of 0 or less: a
speculative contact (MuJoCo's, a step ahead of a fast touch) is not a touch yet. An episode with
an obstacle starts at its first touch after at least ``EPISODE_GAP_S`` without one: a car
pressed against a player is one episode, and so is one that bounces off and runs in again
(driving into a standing player at 0.5-1 m/s, the car touched it two or three times in 0.5 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sim import names

# Contact with an obstacle that breaks off for less than this is the same episode.
EPISODE_GAP_S = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class ContactEpisode:
    """The start of a run of contact between the car and one obstacle (ContactMonitor).

    Attributes:
        start_s: sim time of the physics step of the first touch.
        obstacle: which: the model it belongs to, "net", "court" (the fence), "bench_0",
            "player_1".
        player: whether the obstacle is a scripted player.
    """

    start_s: float
    obstacle: str
    player: bool


class ContactMonitor:
    """Watches every physics step's contacts for the car touching an obstacle."""

    def __init__(self, model: mujoco.MjModel, n_players: int) -> None:
        players = [model.body(names.player_body(i)).id for i in range(n_players)]
        groups = obstacle_groups(model, players)
        self._names = [names.player_model(i) for i in range(n_players)]
        self._names += sorted({name for name in groups.values() if name not in self._names})
        self._is_player = [i < n_players for i in range(len(self._names))]
        car = car_geoms(model)
        self._pairs = np.full((model.ngeom, model.ngeom), -1, dtype=np.int16)
        for geom, name in groups.items():
            group = self._names.index(name)
            self._pairs[car, geom] = group
            self._pairs[geom, car] = group
        self._last_touch_s = np.full(len(self._names), -math.inf)
        self._episodes: list[ContactEpisode] = []

    @property
    def episodes(self) -> tuple[ContactEpisode, ...]:
        """Every episode so far, in time order."""
        return tuple(self._episodes)

    def observe(self, data: mujoco.MjData) -> None:
        """Take the contacts of the step just made (call after every ``mj_step``)."""
        contact = data.contact
        geom = contact.geom
        if not len(geom):
            return
        groups = self._pairs[geom[:, 0], geom[:, 1]]
        if groups.max() < 0:
            return
        now_s = float(data.time)
        for group in np.unique(groups[(groups >= 0) & (contact.dist <= 0.0)]):
            if now_s - self._last_touch_s[group] > EPISODE_GAP_S:
                self._episodes.append(
                    ContactEpisode(
                        start_s=now_s,
                        obstacle=self._names[group],
                        player=self._is_player[group],
                    )
                )
            self._last_touch_s[group] = now_s


def car_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the car's colliding geoms (those of its subtree with collision bits)."""
    root = model.body_rootid[model.body(names.CAR_FRAME_BODY).id]
    in_car = model.body_rootid[model.geom_bodyid] == root
    colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    return np.nonzero(in_car & colliding)[0]


def obstacle_groups(model: mujoco.MjModel, player_frames: list[int]) -> dict[int, str]:
    """Geom id -> obstacle name, for every geom the car can collide with that is an obstacle.

    Args:
        model: the compiled scene.
        player_frames: body ids of the players' mocap frames, in player order.
    """
    car = car_geoms(model)
    car_contype = int(np.bitwise_or.reduce(model.geom_contype[car]))
    car_conaffinity = int(np.bitwise_or.reduce(model.geom_conaffinity[car]))
    hits_car = ((model.geom_contype & car_conaffinity) != 0) | (
        (model.geom_conaffinity & car_contype) != 0
    )
    ground = model.geom(names.GROUND_GEOM).id
    root = model.body_rootid[model.geom_bodyid]
    fixed = model.body_weldid[model.geom_bodyid] == 0  # welded to the world (or a mocap body)
    groups: dict[int, str] = {}
    for geom in np.nonzero(hits_car)[0]:
        if root[geom] in player_frames:
            groups[int(geom)] = names.player_model(player_frames.index(root[geom]))
        elif fixed[geom] and geom != ground:
            groups[int(geom)] = model.geom(geom).name.split("/")[0] or "world"
    return groups

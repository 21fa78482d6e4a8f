"""Compose the twin's scene from the models in ``models/`` with dm_control.mjcf.

Each part is its own MJCF file (car, court, net, ball, distractors, player); this module
attaches them under one root with their name prefixes, sets the physics and visual options
the children cannot carry (MuJoCo ignores an attached child's <option> and <visual>), adds the
lighting preset, and compiles. The court's line texture is rasterized from ballbot.geometry and
written into the compiled model's texture memory before any renderer uploads it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from ballbot.court_raster import SurfaceColours, court_texture
from ballbot.geometry import Court, itf_doubles_court, regulation_ball
from ballbot.scenario import CourtConfig, Distractor, Scenario
from sim import names
from sim.lighting import LightingPreset, lighting_preset
from sim.players import KITS, KitColours
from sim.surface import grained

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
TEXEL_M = 0.01
SHADOW_MAP_PX = 4096


class ModelsNotFound(FileNotFoundError):
    """The MJCF models are not where the twin looks for them."""


def model_path(thing: str) -> Path:
    """Path of ``models/<thing>/<thing>.xml`` (or ``models/distractors/<thing>.xml``)."""
    for path in (MODELS_DIR / thing / f"{thing}.xml", MODELS_DIR / "distractors" / f"{thing}.xml"):
        if path.is_file():
            return path
    raise ModelsNotFound(
        f"no model {thing!r} under {MODELS_DIR}: run from a checkout of "
        f"the repository (models/ sits next to the sim package)"
    )


@dataclass(frozen=True, slots=True)
class CompiledScene:
    """A compiled scene and what was decided while composing it."""

    model: mujoco.MjModel
    xml: str
    distractor_positions_m: dict[str, np.ndarray]  # kind -> (N, 2) x_m, y_m


def compile_scene(scenario: Scenario, rng: np.random.Generator) -> CompiledScene:
    """Compose, compile and texture the scene a scenario describes.

    Args:
        scenario: the scenario (court, lighting, distractors, robot start, balls, players).
        rng: draws the distractor layout.
    """
    court = itf_doubles_court()
    root = mjcf.RootElement(model="ballbot_scene")
    _set_options(root, scenario)
    _add_lighting(root, lighting_preset(scenario.court.lighting), shadows=scenario.court.shadows)
    root.worldbody.attach(_court_model(court))
    root.worldbody.attach(mjcf.from_path(model_path("net")))
    layout = _add_distractors(root, scenario, court, rng)
    _attach_free(root, mjcf.from_path(model_path("car")), _pose_xyz_quat(scenario.robot.pose))
    for index, ball in enumerate(scenario.balls):
        model = mjcf.from_path(model_path("ball"))
        model.model = names.ball_model(index)
        radius = regulation_ball().radius_m
        _attach_free(root, model, ((*ball.position_m, radius), (1.0, 0.0, 0.0, 0.0)))
    for index, player in enumerate(scenario.players):
        model = mjcf.from_path(model_path("player"))
        model.model = names.player_model(index)
        _dress(model, KITS[player.kit])
        frame = root.worldbody.attach(model)
        frame.mocap = "true"
        frame.pos = (*player.path_m[0], 0.0)

    xml = root.to_xml_string()
    model = mujoco.MjModel.from_xml_string(xml, root.get_assets())
    _write_court_texture(model, court, scenario.court)
    return CompiledScene(model=model, xml=xml, distractor_positions_m=layout)


def _dress(player: mjcf.RootElement, kit: KitColours) -> None:
    """Colour a player's shirt, shorts and shoes as its kit says (before it is attached)."""
    for geoms, rgba in (
        (names.PLAYER_SHIRT_GEOMS, kit.shirt_rgba),
        (names.PLAYER_SHORTS_GEOMS, kit.shorts_rgba),
        (names.PLAYER_SHOE_GEOMS, kit.shoes_rgba),
    ):
        for name in geoms:
            player.find("geom", name).rgba = rgba


def _set_options(root: mjcf.RootElement, scenario: Scenario) -> None:
    root.compiler.angle = "radian"
    root.option.timestep = scenario.sim.physics_dt_s
    root.option.integrator = "implicitfast"
    # Elliptic friction cones: the roller pinch only grips the ball with them (pyramidal
    # cones let it slip and the pickup stalls).
    root.option.cone = "elliptic"
    root.option.impratio = 10
    # Speculative contacts: a struck ball (up to ~40 m/s) moves 8 cm a step, more than the
    # net's 2 cm; without them it tunnels through.
    root.option.flag.speculative = "enable"
    root.visual.quality.shadowsize = SHADOW_MAP_PX if scenario.court.shadows else 0
    root.visual.quality.offsamples = 0
    getattr(root.visual, "global").offwidth = 640
    getattr(root.visual, "global").offheight = 480
    # A fixed extent makes znear (relative to it) 1 cm whatever the scene holds.
    root.statistic.extent = 20.0
    root.statistic.center = (0.0, 0.0, 0.5)
    root.visual.map.znear = 0.0005
    root.visual.map.zfar = 5.0


def _add_lighting(root: mjcf.RootElement, preset: LightingPreset, *, shadows: bool) -> None:
    root.visual.headlight.ambient = preset.sky_ambient_rgb
    root.visual.headlight.diffuse = (0.0, 0.0, 0.0)
    root.visual.headlight.specular = (0.0, 0.0, 0.0)
    root.asset.add(
        "texture",
        name="sky",
        type="skybox",
        builtin="gradient",
        rgb1=preset.sky_zenith_rgb,
        rgb2=preset.sky_horizon_rgb,
        width=64,
        height=64,
    )
    root.worldbody.add(
        "light",
        name="sun",
        type="directional",
        pos=(0.0, 0.0, 30.0),
        dir=preset.sun_direction(),
        diffuse=preset.sun_rgb,
        specular=preset.sun_specular_rgb,
        castshadow=shadows,
    )


def _court_model(court: Court) -> mjcf.RootElement:
    model = mjcf.from_path(model_path("court"))
    texture = model.asset.find("texture", "surface")
    half_x, half_y = court.area_half_extent_m
    # A flat texture of the final size; _write_court_texture fills in the lines.
    texture.width = round(2.0 * half_x / TEXEL_M)
    texture.height = round(2.0 * half_y / TEXEL_M)
    return model


@functools.lru_cache(maxsize=4)
def _cached_texture(court: Court, colours: SurfaceColours) -> np.ndarray:
    flat = court_texture(court, colours, half_extent_m=court.area_half_extent_m, texel_m=TEXEL_M)
    return grained(flat)


def _write_court_texture(model: mujoco.MjModel, court: Court, config: CourtConfig) -> None:
    colours = SurfaceColours(
        court_rgb=config.court_rgb, runoff_rgb=config.runoff_rgb, line_rgb=config.line_rgb
    )
    image = _cached_texture(court, colours)
    tex_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, names.SURFACE_TEXTURE)
    height, width = int(model.tex_height[tex_id]), int(model.tex_width[tex_id])
    if (height, width) != image.shape[:2] or model.tex_nchannel[tex_id] != 3:
        raise RuntimeError(
            f"court texture is {width}x{height}x{model.tex_nchannel[tex_id]} "
            f"in the model but {image.shape} was rasterized"
        )
    start = int(model.tex_adr[tex_id])
    model.tex_data[start : start + image.size] = image.reshape(-1)


def _pose_xyz_quat(pose: tuple[float, float, float]) -> tuple[tuple, tuple]:
    x_m, y_m, theta_rad = pose
    return (x_m, y_m, 0.0), (math.cos(theta_rad / 2.0), 0.0, 0.0, math.sin(theta_rad / 2.0))


def _attach_free(root: mjcf.RootElement, model: mjcf.RootElement, pose: tuple) -> None:
    # A freejoint inside an attached file fails in dm_control.mjcf: put it on the frame.
    position, quat = pose
    frame = root.worldbody.attach(model)
    frame.pos = position
    frame.quat = quat
    frame.add("freejoint")


def _add_distractors(
    root: mjcf.RootElement, scenario: Scenario, court: Court, rng: np.random.Generator
) -> dict[str, np.ndarray]:
    half_x, half_y = court.area_half_extent_m
    layouts = {
        Distractor.TREES: lambda: _tree_positions(half_x, half_y, rng),
        Distractor.STONES: lambda: _stone_positions(scenario, half_x, half_y, rng),
        # Beside the net post, facing the court (the usual place for players' benches).
        Distractor.BENCH: lambda: np.array([[2.5, -(court.post_y_m + 1.2)]]),
    }
    layout: dict[str, np.ndarray] = {}
    for kind in scenario.court.distractors:
        positions = layout[kind.value] = layouts[kind]()
        for index, (x_m, y_m) in enumerate(positions):
            model = mjcf.from_path(model_path(_DISTRACTOR_MODELS[kind]))
            model.model = distractor_model(kind, index)
            frame = root.worldbody.attach(model)
            frame.pos = (x_m, y_m, 0.0)
            frame.euler = (0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
    return layout


def distractor_model(kind: Distractor, index: int) -> str:
    """Model name (and prefix) of distractor ``index`` of a kind, e.g. ``stones_3``."""
    return f"{kind.value}_{index}"


_DISTRACTOR_MODELS = {
    Distractor.TREES: "tree",
    Distractor.STONES: "stone",
    Distractor.BENCH: "bench",
}


def _tree_positions(half_x: float, half_y: float, rng: np.random.Generator) -> np.ndarray:
    """Six trees 3-10 m behind the fences at either end and along one side."""
    ends = np.column_stack(
        [
            rng.choice([-1.0, 1.0], 4) * (half_x + rng.uniform(3, 10, 4)),
            rng.uniform(-half_y, half_y, 4),
        ]
    )
    side = np.column_stack([rng.uniform(-half_x, half_x, 2), half_y + rng.uniform(3, 8, 2)])
    return np.vstack([ends, side])


def _stone_positions(
    scenario: Scenario, half_x: float, half_y: float, rng: np.random.Generator
) -> np.ndarray:
    """Eight stones on the court and run-off, at least 1 m from the robot and every ball.

    They are loose (models/distractors/stone.xml): the car pushes one in its way.
    """
    keep_clear = [scenario.robot.pose[:2]] + [b.position_m for b in scenario.balls]
    stones: list[np.ndarray] = []
    while len(stones) < 8:
        candidate = rng.uniform((-half_x + 1, -half_y + 1), (half_x - 1, half_y - 1))
        if all(np.hypot(*(candidate - np.asarray(p))) > 1.0 for p in keep_clear):
            stones.append(candidate)
    return np.array(stones)

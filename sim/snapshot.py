"""``ballbot sim snapshot``: the stereo pair a scenario's robot sees at t = 0."""

from __future__ import annotations

from pathlib import Path

import cv2

from ballbot.hal.calibration_file import save_rig_calibration
from ballbot.scenario import Scenario
from sim.calibration import rig_calibration
from sim.rendering import StereoRenderer
from sim.runner import seed_streams
from sim.scene import compile_scene
from sim.world import World


def write_snapshot(scenario: Scenario, out_dir: Path) -> list[Path]:
    """Render both cameras at t = 0; write ``left.png``, ``right.png`` and ``calibration.yaml``.

    The calibration is the rig's, read off the MJCF cameras, in OpenCV's format: what
    ``ballbot detect --calib`` takes.
    """
    scene_rng = seed_streams(scenario.seed)[0]
    world = World(compile_scene(scenario, scene_rng), scenario)
    renderer = StereoRenderer(world.model)
    try:
        images = renderer.render_pair(world.data)
    finally:
        renderer.close()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "left.png", out_dir / "right.png"]
    for path, image in zip(paths, images, strict=True):
        if not cv2.imwrite(str(path), image):
            raise OSError(0, f"OpenCV could not write {path}")
    calibration = out_dir / "calibration.yaml"
    save_rig_calibration(calibration, rig_calibration(world.model))
    return [*paths, calibration]

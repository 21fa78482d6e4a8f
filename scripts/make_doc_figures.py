"""Render the figures of docs/: the car, the left camera per lighting preset, detector stages.

.venv/bin/python scripts/make_doc_figures.py [--out docs/img]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from ballbot.hal.messages import DriveCommand, Odometry, Pickup
from ballbot.perception.ball_detector import DetectionTrace
from ballbot.perception.draw import draw_stages
from ballbot.perception.frame_detector import detect_image
from ballbot.scenario import Lighting, parse_scenario
from sim.labelled_frames import FrameGenerator
from sim.rendering import StereoRenderer
from sim.runner import seed_streams, sim_robot_config
from sim.scene import compile_scene
from sim.sim_robot import SimRobot
from sim.world import World  # importing sim sets MUJOCO_GL=egl before mujoco loads

VIEW = {  # parked beside the court, looking across it at a ball 2.9 m away
    "name": "figure",
    "duration_s": 10.0,
    "court": {"distractors": ["trees", "bench", "stones"]},
    "robot": {"start": [-6.0, -6.4, 75.0], "tilt_deg": 12.0},
    "balls": [{"position": [-5.6, -3.5]}],
    "players": [{"path": [[-1.5, -2.0], [-1.0, -2.0]]}],
}


def world_for(overrides: dict) -> World:
    """The figure's world with some scenario keys replaced."""
    scenario = parse_scenario({**VIEW, **overrides}, source="scripts/make_doc_figures.py")
    return World(compile_scene(scenario, seed_streams(1)[0]), scenario)


def free_view(
    world: World, lookat, distance: float, azimuth: float, elevation: float, size=(480, 640)
) -> np.ndarray:
    """A BGR render from a free camera orbiting ``lookat``."""
    import mujoco  # noqa: PLC0415 - after sim has chosen the GL backend

    renderer = mujoco.Renderer(world.model, height=size[0], width=size[1])
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = lookat
    camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
    renderer.update_scene(world.data, camera=camera)
    image = renderer.render()[:, :, ::-1].copy()
    renderer.close()
    return image


def car_with_balls() -> World:
    """The car after driving into two balls: both in the pickup."""
    overrides = {
        "robot": {"start": [-10.0, -3.0, 0.0]},
        "balls": [{"position": [-9.0, -3.0]}, {"position": [-8.4, -3.0]}],
        "players": [],
        "court": {},
    }
    scenario = parse_scenario({**VIEW, **overrides}, source="figure")
    scene_rng, sensor_rng = seed_streams(0)[:2]
    world = World(compile_scene(scenario, scene_rng), scenario)
    robot = SimRobot(world, sim_robot_config(scenario), sensor_rng)
    command = DriveCommand(speed_mps=0.5, steering_rad=0.0, pickup=Pickup.INTAKE)
    while robot.now_s() < 5.5:
        event = robot.next_event(1.0)
        if isinstance(event, Odometry):
            robot.send_drive(
                command if event.t_s < 4.5 else DriveCommand(speed_mps=0.0, steering_rad=0.0)
            )
    return world


PHOTO = Path(__file__).resolve().parents[2] / "shared/data/real_court_photos/dev/court_06.jpg"


def detector_stages(out: Path) -> None:
    """Fig. 9-like stages for a labelled render (calibrated) and a real dev photo (not)."""
    generator = FrameGenerator(Lighting.MIDDAY, seed=4)
    frame = generator.frame(4.0)
    generator.close()
    trace = DetectionTrace()
    found = detect_image(frame.left, frame.calibration, tilt_rad=frame.tilt_rad, trace=trace)
    stages = draw_stages(frame.left, trace, found)
    big = cv2.resize(stages, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(out / "stages_render.jpg"), big, [cv2.IMWRITE_JPEG_QUALITY, 90])
    if PHOTO.is_file():
        photo = cv2.imread(str(PHOTO))
        trace = DetectionTrace()
        found = detect_image(photo, trace=trace)
        cv2.imwrite(
            str(out / "stages_real.jpg"),
            draw_stages(photo, trace, found),
            [cv2.IMWRITE_JPEG_QUALITY, 90],
        )


SMALL_BALLS = PHOTO.with_name("court_50.jpg")
LABEL_BGR, FOUND_BGR = (0, 255, 0), (0, 0, 255)


def small_balls_real(out: Path) -> None:
    """Fig. 9-style: a real dev photo's far court, labelled balls (green), detections (red)."""
    if not SMALL_BALLS.is_file():
        return
    import json  # noqa: PLC0415

    photo = cv2.imread(str(SMALL_BALLS))
    labels = json.loads((SMALL_BALLS.parents[1] / "annotations.json").read_text())["images"]
    found = detect_image(photo).balls
    big = cv2.resize(photo, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)
    for x, y, w, h in labels["dev/" + SMALL_BALLS.name]["balls"]:
        cv2.rectangle(big, (3 * x - 4, 3 * y - 4), (3 * (x + w) + 3, 3 * (y + h) + 3), LABEL_BGR, 1)
    for ball in found:
        x, y, w, h = ball.box_xywh
        cv2.rectangle(big, (3 * x - 2, 3 * y - 2), (3 * (x + w) + 1, 3 * (y + h) + 1), FOUND_BGR, 2)
    # The far court only, where the balls are: from above the highest labelled ball.
    top = max(0, 3 * min(y for _, y, _, _ in labels["dev/" + SMALL_BALLS.name]["balls"]) - 90)
    cv2.imwrite(str(out / "small_balls_real.png"), big[top : top + 420])


def main() -> None:
    """Write every figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"))
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    world = car_with_balls()
    x, y, _ = world.car_pose()
    cv2.imwrite(str(out / "car.png"), free_view(world, (x + 0.2, y, 0.12), 0.9, 215.0, -25.0))
    cv2.imwrite(str(out / "car_side.png"), free_view(world, (x + 0.22, y, 0.08), 0.55, 270.0, -5.0))
    for lighting in ("midday", "sunset", "overcast"):
        world = world_for({"court": {**VIEW["court"], "lighting": lighting}})
        renderer = StereoRenderer(world.model)
        left, _ = renderer.render_pair(world.data)
        renderer.close()
        cv2.imwrite(str(out / f"left_{lighting}.png"), left)
    detector_stages(out)
    small_balls_real(out)
    print(f"wrote figures to {out}")


if __name__ == "__main__":
    main()

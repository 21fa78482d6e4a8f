"""Offscreen renders against the camera model, and the lighting presets."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from ballbot.hal.messages import StereoFrame
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.camera import project_points

pytestmark = [pytest.mark.sim, pytest.mark.render]
CORNER = np.array([-11.885, -5.485, 0.0])  # outer corner of the doubles court


def first_frame(robot) -> StereoFrame:
    """The frame exposed at t = 0."""
    while not isinstance(event := robot.next_event(0.0), StereoFrame):
        assert event is not None
    return event


def rendered_corner_px(image: np.ndarray, u_guess: float, v_guess: float) -> np.ndarray:
    """Where the two lines' far (outer) edges meet in the image, measured from the pixels.

    For columns either side of the guess, the upper edge of the white line is found to a
    fraction of a pixel (the 50% crossing between court and line brightness); a straight line
    fitted to each arm's edge points, intersected, is the rendered corner. The guess only picks
    the columns; it does not enter the fit.
    """
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(float)
    top = int(v_guess) - 25
    arms = []
    for columns in (
        range(int(u_guess) - 40, int(u_guess) - 6),
        range(int(u_guess) + 7, int(u_guess) + 41),
    ):
        points = []
        for u in columns:
            segment = gray[top : top + 50, u]
            mid = (segment.min() + segment.max()) / 2.0
            i = int(np.argmax(segment > mid))
            fraction = (mid - segment[i - 1]) / (segment[i] - segment[i - 1])
            points.append((u, top + i - 1 + fraction))
        arms.append(np.polyfit(*np.array(points).T, 1))
    (a1, b1), (a2, b2) = arms
    u = (b2 - b1) / (a1 - a2)
    return np.array([u, a1 * u + b1])


def test_court_corner_projects_within_2_px_of_where_it_renders(make_sim):
    start = np.array([-10.9, -4.6])
    heading = math.degrees(math.atan2(*(CORNER[:2] - start)[::-1]))
    world, robot = make_sim(
        {"robot": {"start": [*start, heading], "tilt_deg": 20.0}, "sim": {"cameras": True}}
    )
    frame = first_frame(robot)
    rig = robot.calibration()
    for side, image in ((Side.LEFT, frame.left), (Side.RIGHT, frame.right)):
        t = T_court_from_camera(world.car_pose(), rig, frame.pan_rad, frame.tilt_rad, side)
        predicted = project_points(CORNER[None], t, rig.left)[0][0]
        assert 0 < predicted[0] < 320 and 0 < predicted[1] < 240
        assert np.linalg.norm(rendered_corner_px(image, *predicted) - predicted) < 2.0


def mean_brightness(make_sim, lighting: str) -> float:
    _, robot = make_sim(
        {
            "court": {"lighting": lighting},
            "sim": {"cameras": True},
            "robot": {"start": [-8.0, -2.0, 0.0], "tilt_deg": 5.0},
        }
    )
    frame = first_frame(robot)
    return float(cv2.cvtColor(frame.left, cv2.COLOR_BGR2GRAY).mean())


def test_presets_order_brightness_midday_over_overcast_over_sunset(make_sim):
    midday, overcast, sunset = (
        mean_brightness(make_sim, name) for name in ("midday", "overcast", "sunset")
    )
    assert midday > overcast > sunset
    assert sunset > 30  # dim, not black


def test_sunset_is_warmer_than_overcast(make_sim):
    images = {}
    for lighting in ("sunset", "overcast"):
        _, robot = make_sim({"court": {"lighting": lighting}, "sim": {"cameras": True}})
        images[lighting] = first_frame(robot).left.reshape(-1, 3).mean(axis=0)
    blue, _, red = images["sunset"]
    assert red / blue > images["overcast"][2] / images["overcast"][0]


def player_part_colours(make_sim, kit: str) -> dict[str, np.ndarray]:
    """Mean BGR of each part of a player 2.5 m in front of the car, in its first left frame."""
    import mujoco

    from sim import names

    world, robot = make_sim(
        {
            "robot": {"start": [-8.0, -2.0, 0.0], "tilt_deg": -10.0},  # looking a little up
            "players": [{"path": [[-5.5, -2.0], [-9.0, -2.0]], "start_s": 100.0, "kit": kit}],
            "sim": {"cameras": True},
        }
    )
    image = first_frame(robot).left
    segmenter = mujoco.Renderer(world.model, height=240, width=320)
    segmenter.enable_segmentation_rendering()
    segmenter.update_scene(world.data, camera=names.CAMERA_LEFT)
    ids = segmenter.render()
    segmenter.close()
    parts = {
        "shirt": names.PLAYER_SHIRT_GEOMS,
        "shorts": names.PLAYER_SHORTS_GEOMS,
        "shoes": names.PLAYER_SHOE_GEOMS,
        "skin": ("leg_left", "leg_right", "forearm_left", "forearm_right", "head"),
    }
    colours = {}
    for part, geoms in parts.items():
        geom_ids = [world.model.geom(names.player_geom(0, g)).id for g in geoms]
        mask = np.isin(ids[..., 0], geom_ids) & (ids[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
        assert mask.sum() > 100, f"the {part} is not in view"
        colours[part] = image[mask].astype(float).mean(axis=0)
    return colours


def test_a_players_kit_colours_the_shirt_shorts_and_shoes_not_the_skin(make_sim):
    white, dark = (player_part_colours(make_sim, kit) for kit in ("white", "dark"))
    for part in ("shirt", "shorts", "shoes"):
        assert white[part].min() > 120, part  # bright and grey: white in the midday sun
        assert np.ptp(white[part]) < 25, part
        assert dark[part].max() < 50, part
    blue, _, red = dark["shirt"]
    assert blue > red + 10  # navy
    assert np.abs(white["skin"] - dark["skin"]).max() < 8
    blue, _, red = white["skin"]
    assert red > blue + 20  # skin is warm

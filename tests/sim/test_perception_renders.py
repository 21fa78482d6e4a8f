"""Perception measured on the twin's labelled renders (all three lighting presets)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from ballbot.geometry import ballbot_robot, itf_doubles_court, regulation_ball
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.ball_detector import detect_balls
from ballbot.perception.ball_size import CameraSizeModel
from ballbot.perception.camera import horizon_row, project_segments
from ballbot.perception.court_lines import detect_court_lines
from ballbot.perception.self_mask import self_mask
from ballbot.perception.stereo import match_stereo, stereo_position
from ballbot.scenario import Lighting
from sim.labelled_frames import FrameGenerator, LabelledFrame, LineLabel

pytestmark = [pytest.mark.sim, pytest.mark.render]
ROBOT, BALL_R = ballbot_robot(), regulation_ball().radius_m
COURT = itf_doubles_court()


@pytest.fixture(scope="module", params=list(Lighting), ids=lambda lighting: lighting.value)
def generator(request):
    made = FrameGenerator(request.param, seed=101)
    yield made
    made.close()


def stripe_centre_offset(gray: np.ndarray, label: LineLabel, fraction: float) -> float | None:
    """Distance from the projected centreline to the rendered stripe's centre, at a point."""
    u0, v0, u1, v1 = label.segment_px
    point = np.array([u0 + fraction * (u1 - u0), v0 + fraction * (v1 - v0)])
    direction = np.array([u1 - u0, v1 - v0]) / math.hypot(u1 - u0, v1 - v0)
    normal = np.array([-direction[1], direction[0]])
    reach = label.half_width_px + 5
    steps = np.linspace(-reach, reach, int(8 * reach) + 1)
    samples = point + steps[:, None] * normal
    inside = (
        (samples[:, 0] >= 0)
        & (samples[:, 0] <= 319)
        & (samples[:, 1] >= 0)
        & (samples[:, 1] <= 239)
    )
    if not inside.all():
        return None
    profile = (
        cv2.remap(
            gray,
            samples[:, 0].astype(np.float32).reshape(1, -1),
            samples[:, 1].astype(np.float32).reshape(1, -1),
            cv2.INTER_LINEAR,
        )
        .reshape(-1)
        .astype(float)
    )
    background = np.median(np.concatenate([profile[:8], profile[-8:]]))
    excess = np.clip(profile - background - 0.5 * (profile.max() - background), 0, None)
    if profile.max() - background < 15 or excess.sum() == 0:
        return None
    return float(abs((steps * excess).sum() / excess.sum()))


def stack_projection(frame: LabelledFrame, label: LineLabel) -> LineLabel:
    """The label's line as the stack's camera model projects it, over the label's extent."""
    camera = T_court_from_camera(
        np.array(frame.pose), frame.calibration, frame.pan_rad, frame.tilt_rad, Side.LEFT
    )
    line = next(line for line in COURT.lines if line.name == label.name)
    ends = np.array([[[*line.start_m, 0.0], [*line.end_m, 0.0]]])
    pixels, visible = project_segments(ends, camera, frame.calibration.left)
    assert visible[0]
    s0, s1 = pixels[0]
    d = (s1 - s0) / np.linalg.norm(s1 - s0)
    a, b = (
        s0 + ((np.array(end) - s0) @ d) * d for end in (label.segment_px[:2], label.segment_px[2:])
    )
    return LineLabel(name=label.name, segment_px=(*a, *b), half_width_px=label.half_width_px)


def test_projected_court_lines_agree_with_rendered_line_pixels():
    generator = FrameGenerator(Lighting.MIDDAY, seed=5, distractors=False)
    offsets = []
    for frame in generator.frames(20, distances_m=(2.0, 4.0)):
        gray = cv2.cvtColor(frame.left, cv2.COLOR_BGR2GRAY).astype(np.float32)
        for label in frame.lines_left:
            projected = stack_projection(frame, label)
            for fraction in np.linspace(0.1, 0.9, 9):
                offset = stripe_centre_offset(gray, projected, fraction)
                if offset is not None:
                    offsets.append(offset)
    generator.close()
    assert len(offsets) > 100
    assert np.mean(offsets) < 2.0
    assert np.median(offsets) < 1.0


def test_the_stack_places_the_cameras_where_mujoco_has_them(generator):
    for frame in generator.frames(5):
        for side, truth in (
            (Side.LEFT, frame.T_court_from_left),
            (Side.RIGHT, frame.T_court_from_right),
        ):
            stack = T_court_from_camera(
                np.array(frame.pose), frame.calibration, frame.pan_rad, frame.tilt_rad, side
            )
            np.testing.assert_allclose(stack, truth, atol=1e-6)


def camera_of(frame: LabelledFrame, side: Side) -> np.ndarray:
    return frame.T_court_from_left if side is Side.LEFT else frame.T_court_from_right


def detect_lines(frame: LabelledFrame) -> np.ndarray:
    return detect_court_lines(
        frame.left,
        horizon_row=horizon_row(frame.calibration.left, frame.tilt_rad),
        ignore=self_mask(ROBOT, frame.calibration, 0.0, frame.tilt_rad, Side.LEFT),
    )


def test_line_detector_finds_90_percent_of_visible_segments_within_3_m(generator):
    found = total = 0
    for frame in generator.frames(50, distances_m=(3.0, 3.0)):
        segments = detect_lines(frame)
        for label in frame.lines_left:
            total += 1
            found += label.found_in(segments)
    assert total >= 30
    assert found / total >= 0.90


def detect(frame: LabelledFrame, side: Side):
    intrinsics = frame.calibration.left if side is Side.LEFT else frame.calibration.right
    size = CameraSizeModel(camera_of(frame, side), intrinsics, BALL_R)
    return detect_balls(
        frame.left if side is Side.LEFT else frame.right,
        size,
        horizon_row=horizon_row(intrinsics, frame.tilt_rad),
        ignore=self_mask(ROBOT, frame.calibration, 0.0, frame.tilt_rad, side),
    )


def on_ball(detection, label, pad=2) -> bool:
    x, y, w, h = label.box_xywh
    u, v = detection.centre_px
    return x - pad <= u <= x + w + pad and y - pad <= v <= y + h + pad


@pytest.mark.parametrize("distance_m", [1.0, 3.0, 5.0])
def test_ball_detector_finds_a_ball_at_1_3_and_5_m(generator, distance_m):
    found = seen = 0
    while seen < 8:
        frame = generator.frame(distance_m)
        ball = frame.balls_left[0]
        if ball.occluded:
            continue
        seen += 1
        found += any(on_ball(d, ball) for d in detect(frame, Side.LEFT))
    assert found >= 7  # of 8


def test_stereo_range_error_is_under_5_percent_at_3_m(generator):
    errors = []
    while len(errors) < 8:
        frame = generator.frame(3.0)
        ball = frame.balls_left[0]
        left = [d for d in detect(frame, Side.LEFT) if on_ball(d, ball)]
        right = detect(frame, Side.RIGHT)
        pairs = match_stereo(left, right, frame.calibration)
        if ball.occluded or not pairs:
            continue
        i, j = pairs[0]
        position = stereo_position(
            left[i], right[j], np.array(frame.pose), frame.calibration, 0.0, frame.tilt_rad
        )
        camera = frame.T_court_from_left[:3, 3]
        truth = float(np.linalg.norm(np.array(ball.world_m) - camera))
        errors.append(abs(position.range_m - truth) / truth)
    assert np.median(errors) < 0.05 and max(errors) < 0.1

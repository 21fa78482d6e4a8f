"""The Fig. 5 observation update: the vectorized one equals a plain per-particle reading of it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.rig_frames import Side, T_court_from_robot, T_robot_from_camera
from ballbot.localization.court_model import court_model
from ballbot.localization.mcl import MonteCarloLocalization
from ballbot.localization.observation import (
    ObservationParams,
    expected_lines,
    line_likelihood,
    search_top_row,
)
from ballbot.localization.priors import corner_particles, corner_start_pose
from ballbot.perception.camera import project_camera_segments

RIG = ideal_rig_calibration(ballbot_robot())
K = RIG.left
MODEL = court_model()
# No disc cull: the reference projects every line, so the two must agree exactly.
PARAMS = ObservationParams(cull_range_m=1e3)


def camera(pan_deg: float = 30.0, tilt_deg: float = 12.0) -> np.ndarray:
    return T_robot_from_camera(RIG, math.radians(pan_deg), math.radians(tilt_deg), Side.LEFT)


def reference_thickness(segment, a, b, width, t_court_cam) -> float:
    """A line's thickness in the image at its segment's lower end, by a small step on the ground.

    The lower end's ray meets the ground; a step across the line there (1 um, scaled to the
    line's width) is projected; its move across the image segment is the thickness.
    """
    t_cam_court = np.linalg.inv(t_court_cam)
    u, v = (segment[:2], segment[2:])[int(segment[3] > segment[1])]
    ray = t_court_cam[:3, :3] @ np.array([(u - K.cx_px) / K.fx_px, (v - K.cy_px) / K.fy_px, 1.0])
    origin = t_court_cam[:3, 3]
    ground = origin - ray * origin[2] / ray[2]
    along = (b - a) / np.linalg.norm(b - a)
    step = 1e-6 * np.array([-along[1], along[0], 0.0])

    def pixel(point):
        x, y, z = (t_cam_court @ np.append(point, 1.0))[:3]
        return np.array([K.fx_px * x / z + K.cx_px, K.fy_px * y / z + K.cy_px])

    move = pixel(ground + step) - pixel(ground)
    direction = (segment[2:] - segment[:2]) / np.linalg.norm(segment[2:] - segment[:2])
    return abs(direction[0] * move[1] - direction[1] * move[0]) * width / 1e-6


def reference_expected(pose, t_robot_cam, params) -> list[tuple[np.ndarray, float]]:
    """One particle: every court line through its camera into the image, one line at a time.

    Each with how surely a line that thick in the image is found.
    """
    t_court_cam = T_court_from_robot(pose) @ t_robot_cam
    t_cam_court = np.linalg.inv(t_court_cam)
    top = search_top_row(t_robot_cam, K, params)
    out = []
    for (a, b), width in zip(MODEL.segments_m, MODEL.widths_m, strict=True):
        ends = [t_cam_court @ np.array([p[0], p[1], 0.0, 1.0]) for p in (a, b)]
        pixels, visible = project_camera_segments(
            ends[0][None, :3], ends[1][None, :3], K, top_px=top
        )
        if not visible[0]:
            continue
        (u0, v0), (u1, v1) = pixels[0]
        if math.hypot(u1 - u0, v1 - v0) >= params.min_length_px:
            segment = np.array([u0, v0, u1, v1])
            thickness = reference_thickness(segment, a, b, width, t_court_cam)
            span = params.thick_px - params.thin_px
            out.append((segment, min(1.0, max(0.0, (thickness - params.thin_px) / span))))
    return out


def reference_p(z, zhat, params) -> float:
    """p(z_j = zhat_k): perpendicular and along-line distance in pixels, and angle."""
    ex0, ey0, ex1, ey1 = zhat
    length = math.hypot(ex1 - ex0, ey1 - ey0)
    ux, uy = (ex1 - ex0) / length, (ey1 - ey0) / length
    mx, my = (z[0] + z[2]) / 2 - ex0, (z[1] + z[3]) / 2 - ey0
    perp = abs(mx * uy - my * ux)
    s0 = (z[0] - ex0) * ux + (z[1] - ey0) * uy
    s1 = (z[2] - ex0) * ux + (z[3] - ey0) * uy
    gap = max(0.0, min(s0, s1) - length, -max(s0, s1))
    diff = abs(math.atan2(z[3] - z[1], z[2] - z[0]) - math.atan2(uy, ux)) % math.pi
    diff = min(diff, math.pi - diff)
    return math.exp(
        -(perp**2 + gap**2) / (2 * params.sigma_px**2) - diff**2 / (2 * params.sigma_angle_rad**2)
    )


def reference_hidden(segment, occluders) -> float:
    """Share of nine points along a pixel segment that fall on the occluder mask."""
    if occluders is None:
        return 0.0
    height, width = occluders.shape
    on = 0
    for i in range(9):
        t = (i + 0.5) / 9
        u = segment[0] + t * (segment[2] - segment[0])
        v = segment[1] + t * (segment[3] - segment[1])
        on += 0 <= u < width and 0 <= v < height and bool(occluders[int(v), int(u)])
    return on / 9


def reference_weight(pose, detected, t_robot_cam, params, occluders=None) -> float:
    """w1 + w2 of Fig. 5 for one particle.

    Short lines are rewarded less; hidden or too thin ones are not missed.
    """
    expected = reference_expected(pose, t_robot_cam, params)
    w1 = 1.0
    for z in detected:
        r = min(1.0, math.hypot(z[2] - z[0], z[3] - z[1]) / params.full_length_px)
        w1 *= 1.0 + r * max((reference_p(z, e, params) for e, _ in expected), default=0.0)
    w2 = 1.0
    for e, seeable in expected:
        hidden = 1.0 - (1.0 - reference_hidden(e, occluders)) * seeable
        miss = params.miss + (1.0 - params.miss) * hidden
        w2 *= max([miss] + [reference_p(z, e, params) for z in detected])
    return w1 + w2


def random_case(rng: np.random.Generator, n_particles: int, n_noise: int):
    """Particles near the corner start, detections from a true pose plus noise and clutter."""
    pan, tilt = rng.uniform(-40, 40), rng.uniform(8, 20)
    t_rc = camera(pan, tilt)
    truth = np.array(corner_start_pose()) + rng.normal(0, 1, 3) * (0.5, 0.5, 0.2)
    seen = expected_lines(truth[None], MODEL, t_rc, K, PARAMS).segments
    noise = rng.uniform([0, 0, 0, 0], [K.width_px, K.height_px] * 2, (n_noise, 4))
    detected = np.vstack([seen + rng.normal(0, 3, seen.shape), noise])
    particles = truth + rng.normal(0, 1, (n_particles, 3)) * (1.0, 1.0, 0.3)
    return particles, detected, t_rc


@pytest.mark.parametrize("seed", range(6))
def test_vectorized_update_equals_the_per_particle_reference(seed):
    rng = np.random.default_rng(seed)
    particles, detected, t_rc = random_case(rng, 40, n_noise=seed % 3)
    got = line_likelihood(particles, detected, MODEL, t_rc, K, PARAMS)
    want = [reference_weight(p, detected, t_rc, PARAMS) for p in particles]
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-12)  # thickness: a 1 um step


@pytest.mark.parametrize("seed", range(3))
def test_vectorized_update_with_an_occluder_equals_the_reference(seed):
    rng = np.random.default_rng(100 + seed)
    particles, detected, t_rc = random_case(rng, 30, n_noise=1)
    occluders = np.zeros((K.height_px, K.width_px), bool)
    u, v = rng.integers(0, K.width_px - 80), rng.integers(K.height_px // 3, K.height_px - 60)
    occluders[v : v + 60, u : u + 80] = True  # someone standing in the view
    got = line_likelihood(particles, detected, MODEL, t_rc, K, PARAMS, occluders)
    want = [reference_weight(p, detected, t_rc, PARAMS, occluders) for p in particles]
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-12)  # thickness: a 1 um step


def test_the_reference_and_the_update_agree_with_no_detections():
    rng = np.random.default_rng(9)
    particles, _, t_rc = random_case(rng, 20, 0)
    got = line_likelihood(particles, np.zeros((0, 4)), MODEL, t_rc, K, PARAMS)
    want = [reference_weight(p, [], t_rc, PARAMS) for p in particles]
    np.testing.assert_allclose(got, want, rtol=1e-6)


@pytest.mark.parametrize("distance_m", [1.0, 1.5, 2.0, 3.0])
def test_a_line_across_the_view_is_foreshortened_by_height_over_distance(distance_m):
    """A 5 cm line straight across the view d ahead: f h w / d^2 thick in the image."""
    t_rc = camera(0.0, 0.0)  # level: the optical axis along the ground
    height = t_rc[2, 3]
    # the near baseline (its centreline x = -11.86) straight ahead, the camera d behind it
    pose = np.array([-11.86 - distance_m - t_rc[0, 3], 0.0, 0.0])
    seen = expected_lines(pose[None], MODEL, t_rc, K)
    thickness = seen.thickness_px[[MODEL.names[i] == "baseline_near" for i in seen.line]]
    want = K.fy_px * height * MODEL.widths_m[MODEL.names.index("baseline_near")] / distance_m**2
    np.testing.assert_allclose(thickness, want, rtol=0.02)


def test_a_line_too_thin_to_see_is_not_missed():
    """Beyond ~2.5 m a line across the view is under half a pixel thick: missing it is no cost.

    A pose that expects it weighs what one that expects nothing does.
    """
    t_rc = camera(0.0, 12.0)
    far = np.array([3.0, -2.8, math.pi / 2])  # the centre service line 2.8 m ahead, across
    seen = expected_lines(far[None], MODEL, t_rc, K)
    assert len(seen.segments) == 1 and seen.thickness_px[0] < 0.6
    nothing_expected = np.array([3.0, -8.5, -math.pi / 2])  # in the run-off, facing the fence
    assert len(expected_lines(nothing_expected[None], MODEL, t_rc, K).segments) == 0
    w = line_likelihood(np.vstack([far, nothing_expected]), np.zeros((0, 4)), MODEL, t_rc, K)
    assert w[0] == pytest.approx(w[1], rel=0.1)
    near = np.array([3.0, -1.4, math.pi / 2])  # 1.4 m: 2 px thick, and it costs when missed
    w_near = line_likelihood(near[None], np.zeros((0, 4)), MODEL, t_rc, K)[0]
    assert w_near < 0.9 * w[1]


def test_the_disc_cull_changes_nothing_the_camera_can_see():
    rng = np.random.default_rng(3)
    particles, detected, t_rc = random_case(rng, 200, 1)
    culled = line_likelihood(particles, detected, MODEL, t_rc, K)
    full = line_likelihood(particles, detected, MODEL, t_rc, K, PARAMS)
    np.testing.assert_allclose(culled, full, rtol=1e-12)


def test_the_true_pose_outweighs_poses_a_few_decimetres_off():
    t_rc = camera()
    truth = np.array(corner_start_pose()) + (0.4, 0.1, 0.02)
    detected = expected_lines(truth[None], MODEL, t_rc, K).segments
    offsets = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.3, 0], [0, 0, math.radians(8)]])
    w = line_likelihood(truth + offsets, detected, MODEL, t_rc, K)
    assert w[0] > 1.5 * w[1:].max()


def test_a_missing_expected_line_costs_only_a_little():
    """The paper: particles expecting a line the detector missed are penalized slightly."""
    t_rc = camera()
    truth = np.array(corner_start_pose()) + (0.4, 0.1, 0.02)
    detected = expected_lines(truth[None], MODEL, t_rc, K).segments
    assert len(detected) >= 3
    all_seen = line_likelihood(truth[None], detected, MODEL, t_rc, K)[0]
    one_missed = line_likelihood(truth[None], detected[1:], MODEL, t_rc, K)[0]
    nothing = line_likelihood(truth[None] + (0, 30, 0), detected[1:], MODEL, t_rc, K)[0]
    assert nothing < one_missed < all_seen
    assert one_missed > 0.4 * all_seen


segments = st.lists(st.tuples(*[st.floats(-50, 400, allow_nan=False)] * 4), min_size=0, max_size=8)


@settings(max_examples=60, deadline=None)
@given(lines=segments, seed=st.integers(0, 2**16))
def test_weights_stay_finite_and_normalized(lines, seed):
    rng = np.random.default_rng(seed)
    t_rc = camera()
    mcl = MonteCarloLocalization(corner_particles(150, rng), MODEL, rng)
    detected = np.array(lines, float).reshape(-1, 4)
    for step in range(3):
        mcl.predict(0.1, 0.01)
        mcl.update(detected, t_rc, K, t_s=0.1 * step)
        assert np.all(np.isfinite(mcl.weights)) and np.all(mcl.weights >= 0)
        assert mcl.weights.sum() == pytest.approx(1.0)
        assert np.all(np.isfinite(mcl.particles))
    estimate = mcl.estimate()
    assert estimate.pose is None or np.all(np.isfinite(estimate.pose))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**16), fake=st.tuples(*[st.floats(0, 320)] * 2, *[st.floats(0, 240)] * 2)
)
def test_a_fake_line_or_a_missing_one_changes_a_weight_by_a_bounded_factor(seed, fake):
    """An outlier costs a bounded amount: it never drags a particle's weight far either way.

    A line that is not the court multiplies w1 by at most 2 (and w2 by at most 1 / miss); a
    court line the detector missed divides w1 by at most 2 (and w2 by at most 1 / miss).
    """
    rng = np.random.default_rng(seed)
    particles, detected, t_rc = random_case(rng, 30, n_noise=0)
    base = line_likelihood(particles, detected, MODEL, t_rc, K, PARAMS)
    fake_line = np.array(fake, float).reshape(1, 4)[:, [0, 2, 1, 3]]
    with_fake = line_likelihood(particles, np.vstack([detected, fake_line]), MODEL, t_rc, K, PARAMS)
    ratio = with_fake / base
    assert np.all(ratio >= 1.0 - 1e-12) and np.all(ratio <= 2.0 / PARAMS.miss + 1e-12)
    if len(detected):
        missing = line_likelihood(particles, detected[1:], MODEL, t_rc, K, PARAMS)
        ratio = missing / base
        assert np.all(ratio >= PARAMS.miss / 2.0 - 1e-12) and np.all(ratio <= 1.0 + 1e-12)


def test_an_expected_line_hidden_behind_someone_costs_nothing():
    rng = np.random.default_rng(4)
    particles, _, t_rc = random_case(rng, 1, 0)
    expected = expected_lines(particles, MODEL, t_rc, K, PARAMS)
    assert len(expected.segments) >= 1
    hidden_everywhere = np.ones((K.height_px, K.width_px), bool)
    # Nothing detected: every expected line is missed (as surely as it is thick enough to see);
    # unless all of them are hidden.
    missed = line_likelihood(particles, np.zeros((0, 4)), MODEL, t_rc, K, PARAMS)
    hidden = line_likelihood(particles, np.zeros((0, 4)), MODEL, t_rc, K, PARAMS, hidden_everywhere)
    seeable = expected.seeable(PARAMS)
    assert seeable.max() == 1.0
    cost = np.prod(PARAMS.miss + (1.0 - PARAMS.miss) * (1.0 - seeable))
    assert missed[0] == pytest.approx(1.0 + cost)
    assert hidden[0] == pytest.approx(2.0)

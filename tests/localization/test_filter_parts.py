"""The filter's parts: court model, motion model, odometry integration, resampling, modes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.localization.court_model import court_model, half_turn, wrap_angle
from ballbot.localization.estimate import find_modes
from ballbot.localization.mcl import MonteCarloLocalization
from ballbot.localization.motion import MotionNoise, OdometryIntegrator, arc_step, sample_motion
from ballbot.localization.observation import expected_lines, line_likelihood
from ballbot.localization.priors import corner_start_pose, start_zones, uniform_particles
from ballbot.localization.resampling import effective_sample_size, systematic_resample

MODEL = court_model()
RIG = ideal_rig_calibration(ballbot_robot())
T_RC = T_robot_from_camera(RIG, math.radians(30.0), math.radians(12.0), Side.LEFT)


# --- court model -------------------------------------------------------------------------------


def test_court_model_is_the_itf_court():
    court = itf_doubles_court()
    lengths = np.linalg.norm(MODEL.segments_m[:, 1] - MODEL.segments_m[:, 0], axis=1)
    by_name = dict(zip(MODEL.names, lengths, strict=True))
    assert by_name["baseline_near"] == pytest.approx(10.97)
    assert by_name["doubles_right"] == pytest.approx(23.77)
    assert by_name["service_near"] == pytest.approx(8.23)
    assert len(MODEL.names) == len(court.lines)


def test_a_pose_and_its_half_turn_twin_see_the_same_lines():
    pose = np.array([[-9.0, -3.0, 0.4]])
    detected = expected_lines(pose, MODEL, T_RC, RIG.left).segments
    assert len(detected) >= 2
    w = line_likelihood(np.vstack([pose, half_turn(pose)]), detected, MODEL, T_RC, RIG.left)
    assert w[0] == pytest.approx(w[1], rel=1e-9)


# --- motion ------------------------------------------------------------------------------------


def test_small_arc_steps_follow_the_circle():
    """Two hundred steps along a 1 m radius arc end where the circle says."""
    pose = np.zeros(3)
    radius, angle = 1.0, math.pi / 2
    for _ in range(200):
        pose = arc_step(pose, radius * angle / 200, angle / 200)
    assert pose[0] == pytest.approx(radius * math.sin(angle), abs=1e-9)
    assert pose[1] == pytest.approx(radius * (1 - math.cos(angle)), abs=1e-9)
    assert pose[2] == pytest.approx(angle)
    # And one step of the whole arc lands on the same spot (the chord is exact).
    np.testing.assert_allclose(arc_step(np.zeros(3), radius * angle, angle), pose, atol=1e-9)


def test_motion_noise_is_centred_and_grows_with_distance():
    rng = np.random.default_rng(1)
    start = np.zeros((20000, 3))
    short = sample_motion(start, 0.1, 0.0, MotionNoise(), rng)
    long = sample_motion(start, 1.0, 0.0, MotionNoise(), rng)
    assert long[:, 0].mean() == pytest.approx(1.0, abs=0.005)
    assert long[:, 0].std() == pytest.approx(0.002 + 0.05, rel=0.05)
    assert long[:, 1].std() > 3 * short[:, 1].std()
    assert long[:, 2].std() > 3 * short[:, 2].std()


def test_motion_noise_comes_from_the_generator_passed_in():
    a = sample_motion(np.zeros((5, 3)), 0.5, 0.1, MotionNoise(), np.random.default_rng(7))
    b = sample_motion(np.zeros((5, 3)), 0.5, 0.1, MotionNoise(), np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)


def test_integrator_differences_the_encoder_and_integrates_the_gyro():
    odometry = OdometryIntegrator()
    for i in range(11):  # 1 s at 10 Hz, 0.5 rad/s, 0.8 m/s
        odometry.add(0.1 * i, 0.8 * 0.1 * i + 3.0, 0.5)
    distance, turn, gap = odometry.take()
    assert distance == pytest.approx(0.8)
    assert turn == pytest.approx(0.5)
    assert gap == 0.0
    assert odometry.take() == (0.0, 0.0, 0.0)
    odometry.add(1.1, 3.8 + 0.05, 0.7)  # trapezoid: the rate ramps 0.5 -> 0.7 over 0.1 s
    assert odometry.take() == pytest.approx((0.05, 0.06, 0.0))


def test_a_frame_between_readings_and_a_gap_of_lost_readings_are_bridged_and_counted():
    """Carried on at the last speed and rate; the next reading takes the bridge back."""
    odometry = OdometryIntegrator()
    for i in range(3):  # 50 Hz, 1 m/s, 0.5 rad/s
        odometry.add(0.02 * i, 0.02 * i, 0.5, 1.0)
    odometry.take()
    odometry.bridge_to(0.05)  # a camera frame 10 ms after the last reading
    assert odometry.peek() == pytest.approx((0.01, 0.005, 0.0))
    odometry.add(0.06, 0.06, 0.5, 1.0)
    assert odometry.take() == pytest.approx((0.02, 0.01, 0.0))  # no more, no less
    # Four readings lost: the encoder's count is cumulative, the missing time is counted.
    odometry.bridge_to(0.12)
    odometry.add(0.16, 0.16, 0.5, 1.0)
    distance, turn, gap = odometry.take()
    assert distance == pytest.approx(0.10) and turn == pytest.approx(0.05)
    assert gap == pytest.approx(0.08)


def test_a_gap_widens_the_motion_noise():
    start = np.zeros((4000, 3))
    rng = np.random.default_rng(3)
    plain = sample_motion(start, 0.5, 0.0, MotionNoise(), rng)
    gapped = sample_motion(start, 0.5, 0.0, MotionNoise(), rng, gap_s=0.2)
    assert gapped[:, 2].std() > 1.5 * plain[:, 2].std()


# --- resampling --------------------------------------------------------------------------------


@settings(max_examples=80, deadline=None)
@given(
    weights=st.lists(st.floats(0.0, 1.0, allow_nan=False), min_size=1, max_size=60).filter(
        lambda w: sum(w) > 1e-6
    ),
    seed=st.integers(0, 2**16),
)
def test_systematic_resampling_keeps_every_share_within_one_copy(weights, seed):
    w = np.array(weights) / np.sum(weights)
    counts = np.bincount(systematic_resample(w, np.random.default_rng(seed)), minlength=len(w))
    assert counts.sum() == len(w)
    assert np.all(np.abs(counts - len(w) * w) < 1.0 + 1e-9)


def test_effective_sample_size():
    assert effective_sample_size(np.full(50, 1 / 50)) == pytest.approx(50)
    assert effective_sample_size(np.r_[1.0, np.zeros(9)]) == pytest.approx(1)


def test_resampling_only_when_the_effective_sample_size_falls():
    """Particles that all explain the lines are kept as they are (the paper: resample less)."""
    rng = np.random.default_rng(2)
    truth = np.array(corner_start_pose()) + (0.4, 0.1, 0.02)
    detected = expected_lines(truth[None], MODEL, T_RC, RIG.left).segments
    tight = truth + rng.normal(0, 1, (300, 3)) * (0.01, 0.01, 0.002)
    # A tenth explains the lines, the rest expect them elsewhere: the weights degenerate.
    mixed = np.vstack([tight[:30], truth + rng.uniform(-4, 4, (270, 3)) * (1, 1, 0.2)])
    for particles, resampled in ((tight, False), (mixed, True)):
        mcl = MonteCarloLocalization(particles.copy(), MODEL, rng)
        mcl.update(detected, T_RC, RIG.left, t_s=0.0)  # one image is mild evidence (2^J + 1)
        mcl.update(detected, T_RC, RIG.left, t_s=0.1)
        kept = np.allclose(mcl.particles, particles, atol=1e-12)
        assert kept is not resampled, f"ess {mcl.estimate().ess:.0f}"
        assert np.allclose(mcl.weights, 1 / 300, rtol=1e-9, atol=0) is resampled


# --- modes -------------------------------------------------------------------------------------


def test_two_clusters_are_two_modes_not_their_average():
    rng = np.random.default_rng(3)
    a = np.array([-8.0, -3.0, 0.2]) + rng.normal(0, 0.05, (600, 3))
    b = half_turn(a[:400])
    particles = np.vstack([a, b])
    modes = find_modes(particles, np.full(len(particles), 1 / len(particles)))
    assert len(modes) == 2
    assert modes[0].weight == pytest.approx(0.6, abs=0.01)
    np.testing.assert_allclose(modes[0].pose[:2], (-8.0, -3.0), atol=0.02)
    np.testing.assert_allclose(modes[1].pose[:2], (8.0, 3.0), atol=0.02)
    assert modes[0].position_std_m == pytest.approx(0.05, rel=0.15)


def test_a_mode_across_the_heading_wrap_averages_to_pi():
    rng = np.random.default_rng(4)
    particles = np.column_stack(
        [
            rng.normal(2, 0.05, 500),
            rng.normal(1, 0.05, 500),
            wrap_angle(rng.normal(math.pi, 0.05, 500)),
        ]
    )
    (mode,) = find_modes(particles, np.full(500, 1 / 500))
    assert abs(wrap_angle(mode.pose[2] - math.pi)) < 0.01
    assert mode.heading_std_rad == pytest.approx(0.05, rel=0.15)


# --- priors ------------------------------------------------------------------------------------


def test_uniform_prior_covers_the_fenced_area_and_every_heading():
    p = uniform_particles(5000, np.random.default_rng(5))
    half_x, half_y = MODEL.half_extent_m
    assert len(p) == 5000
    assert np.all(np.abs(p[:, 0]) <= half_x) and np.all(np.abs(p[:, 1]) <= half_y)
    occupied, _, _ = np.histogram2d(p[:, 0], p[:, 1], bins=(12, 6))
    assert occupied.min() > 0.5 * occupied.mean()
    headings, _ = np.histogram(p[:, 2], bins=8, range=(-math.pi, math.pi))
    assert headings.min() > 0.8 * headings.mean()


def test_start_zones_are_mirror_images_the_lines_tell_apart():
    near, far = start_zones()
    assert near.contains(np.array(corner_start_pose()))
    assert not far.contains(np.array(corner_start_pose()))
    # Mirrored across the net (x -> -x), which is no symmetry of what the camera sees: the
    # lines on the left of the near start are on the right of the far one.
    assert far.centre[0] == pytest.approx(-near.centre[0])
    assert far.centre[1] == pytest.approx(near.centre[1])


# --- recovery ----------------------------------------------------------------------------------


def drive(mcl, truth, steps, step_m=0.1):
    """The robot drives straight on, the court in view; the filter follows. Returns the truth."""
    for _ in range(steps):
        truth = arc_step(truth, step_m, 0.0)
        mcl.predict(step_m, 0.0)
        seen = expected_lines(truth[None], MODEL, T_RC, RIG.left).segments
        mcl.update(seen, T_RC, RIG.left, t_s=mcl.t_s + 0.1)
    return truth


def weight_near(mcl, pose, radius_m=0.3) -> float:
    return float(
        mcl.weights[np.linalg.norm(mcl.particles[:, :2] - pose[:2], axis=1) < radius_m].sum()
    )


def test_a_kidnapped_filter_finds_the_robot_from_what_it_sees():
    """Carried 3 m back along the sideline, the robot is found again.

    The particles, now all in the wrong place, still explain the sidelines, so the averages of
    augmented MCL hardly move; the service line they keep failing to explain makes the filter
    look for poses that explain the window of images better, and draw them. (A look-alike
    place 5 m back along the sideline keeps a share while the views cannot rule it out: the
    answer is the truth's, and no wrong fix is claimed.)
    """
    rng = np.random.default_rng(6)
    start = np.array(corner_start_pose())
    mcl = MonteCarloLocalization(start + rng.normal(0, 0.05, (300, 3)) * (1, 1, 0.1), MODEL, rng)
    truth = drive(mcl, start, 55)
    assert weight_near(mcl, truth) > 0.8
    truth = truth - (3.0, 0.0, 0.0)
    truth = drive(mcl, truth, 5)
    assert weight_near(mcl, truth) < 0.2  # not yet
    truth = drive(mcl, truth, 15)  # 2 s after the kidnap: said lost by now
    for _ in range(5):
        truth = drive(mcl, truth, 5)
        estimate = mcl.estimate()
        wrong = np.hypot(*(estimate.pose[:2] - truth[:2])) > 0.5
        assert not (estimate.localized and wrong)
    assert np.hypot(*(estimate.pose[:2] - truth[:2])) < 0.25
    assert weight_near(mcl, truth) > 0.5


def test_a_kidnap_with_a_half_turn_is_said_within_a_second_and_no_wrong_fix_claimed():
    """Carried 3 m and turned round: it says it is lost within a second, and claims no wrong fix.

    (How often and how fast it finds the robot again is the benchmark's to measure:
    ``kidnap_turn_recovery_rate``.)
    """
    rng = np.random.default_rng(11)
    start = np.array(corner_start_pose())
    mcl = MonteCarloLocalization(start + rng.normal(0, 0.05, (300, 3)) * (1, 1, 0.1), MODEL, rng)
    truth = drive(mcl, start, 55)
    assert mcl.localized and weight_near(mcl, truth) > 0.8
    kidnapped_s = mcl.t_s
    truth = np.array([-7.0, -3.0, math.pi])  # 3 m into the court, facing the baseline
    said_lost, wrong_claims = None, 0
    for _ in range(150):
        truth = drive(mcl, truth, 1, step_m=0.05)
        estimate = mcl.estimate()
        off = estimate.pose is None or np.hypot(*(estimate.pose[:2] - truth[:2])) > 0.5
        if said_lost is None and not estimate.localized:
            said_lost = mcl.t_s - kidnapped_s
        wrong_claims += estimate.localized and off and said_lost is not None
    assert said_lost is not None and said_lost <= 1.0
    assert wrong_claims == 0


def test_a_fix_lost_standing_still_is_earned_again_as_the_mount_pans_but_not_without():
    """Only views that differ tell look-alikes apart: a panning mount gives them too.

    The fix is lost to two seconds of images that disagree (a bench filling the view), the
    car never moving; the lines then come back. Standing still with the mount fixed, the fix
    is not claimed in 10 s; with the mount sweeping 40 degrees either way it is, there.
    """
    claimed = {}
    for sweeping in (False, True):
        rng = np.random.default_rng(6)
        start = np.array(corner_start_pose())
        mcl = MonteCarloLocalization(
            start + rng.normal(0, 0.05, (300, 3)) * (1, 1, 0.1), MODEL, rng
        )
        truth = drive(mcl, start, 55)
        assert mcl.localized
        elsewhere = expected_lines((truth + (5.0, 2.0, 0.8))[None], MODEL, T_RC, RIG.left).segments
        for _ in range(20):
            mcl.predict(0.0, 0.0)
            mcl.update(elsewhere, T_RC, RIG.left, t_s=mcl.t_s + 0.1)
        assert not mcl.localized
        pan = math.radians(30.0)
        claimed[sweeping] = None
        for k in range(100):
            new_pan = math.radians(30.0 + (40.0 * math.sin(k / 4.0) if sweeping else 0.0))
            mcl.predict(0.0, 0.0)
            mcl.panned(new_pan - pan)
            pan = new_pan
            camera = T_robot_from_camera(RIG, pan, math.radians(12.0), Side.LEFT)
            mcl.update(
                expected_lines(truth[None], MODEL, camera, RIG.left).segments,
                camera,
                RIG.left,
                t_s=mcl.t_s + 0.1,
            )
            if mcl.localized and claimed[sweeping] is None:
                claimed[sweeping] = k * 0.1
                assert np.hypot(*(mcl.estimate().pose[:2] - truth[:2])) < 0.25
    assert claimed[False] is None
    assert claimed[True] is not None and claimed[True] <= 8.0

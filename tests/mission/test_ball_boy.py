"""The ball boy on the kinematic car, over scripted matches (tests/mission/ball_boy_world.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.driver import run_driver
from ballbot.mission.viewpoints import footprint_on_court
from tests.mission.ball_boy_world import (
    DELIVER,
    PARK,
    Match,
    QuietLink,
    ScriptedBall,
    ball_boy,
)

COURT, ROBOT = itf_doubles_court(), ballbot_robot()


def run(driver, robot, balls, until_s: float) -> Match:
    match = Match(robot, balls, driver)
    run_driver(robot, driver, poll_s=0.02, until_s=until_s, hooks=match)
    return match


def test_a_dead_ball_is_fetched_delivered_and_the_car_reparks():
    driver, robot, balls, _ = ball_boy([ScriptedBall(position=np.array([-3.0, -2.0]))])
    match = run(driver, robot, balls, until_s=75.0)
    assert balls.balls[0].taken
    status = driver.mission()
    assert (status.carrying, status.delivered, status.gave_up, status.attempts) == (0, 1, 0, 1)
    assert len(match.ejects) == 1  # one EJECT pulse for the one ball, at the delivery pose
    _, eject_pose = match.ejects[0]
    assert math.hypot(eject_pose[0] - DELIVER[0], eject_pose[1] - DELIVER[1]) < 0.3
    end = robot.pose()  # found from the parking spot: back there to wait, no tour
    assert math.hypot(end[0] - PARK[0], end[1] - PARK[1]) < 0.15
    assert abs(math.remainder(end[2] - PARK[2], math.tau)) < math.radians(8.0)


def test_told_to_tour_after_a_delivery_it_searches_on_from_the_delivery_pose():
    task = BallBoyTask(park=PARK, deliver=DELIVER, tour_after_delivery=True)
    driver, robot, balls, _ = ball_boy([ScriptedBall(position=np.array([-3.0, -2.0]))], task=task)
    match = run(driver, robot, balls, until_s=50.0)
    assert driver.mission().delivered == 1 and len(match.ejects) == 1
    assert driver.branch == "search"  # not back to the parking spot first
    assert driver.legs.is_("search")  # on its way to a viewpoint


def test_a_ball_is_not_dead_while_play_is_live():
    """A ball at rest while another rolls fast: no fetch until the roll has been over a while."""
    rolling = ScriptedBall(
        position=np.array([-20.0, 3.0]), roll_s=0.0, velocity=(2.5, 0.0), roll_for_s=16.0
    )
    still = ScriptedBall(position=np.array([-3.0, -2.0]))
    driver, robot, balls, _ = ball_boy([still, rolling])
    match = run(driver, robot, balls, until_s=22.0)
    moved = [t for t, pose in match.poses if math.hypot(*(pose[:2] - np.array(PARK[:2]))) > 0.2]
    quiet_from = 16.0 + driver.task.quiet_s  # longer than the first sweep from the parking spot
    assert moved and moved[0] >= quiet_from - 0.05  # waited for the point to be over
    assert driver.mission().attempts >= 1


def test_play_restarting_sends_the_car_off_the_court_and_keeps_it_off():
    far = ScriptedBall(position=np.array([-3.0, 2.5]))
    restart = ScriptedBall(  # the next point's, from past the fence (so no dead ball of ours)
        position=np.array([9.0, 10.0]), roll_s=16.0, velocity=(-0.5, -2.1), roll_for_s=10.0
    )
    driver, robot, balls, _ = ball_boy([far, restart])
    match = run(driver, robot, balls, until_s=27.5)
    on_court = [(t, footprint_on_court(COURT, ROBOT, pose)) for t, pose in match.poses]
    assert any(on for t, on in on_court if t < 16.0)  # it was out fetching when play restarted
    assert not far.taken
    # Play is live from 16 s (seen at once): backed off the court (0.5 m/s) within 9 s, kept off.
    assert not any(on for t, on in on_court if 25.0 <= t < 27.5)


def test_a_ball_that_cannot_be_taken_is_tried_three_times_then_given_up():
    stuck = ScriptedBall(position=np.array([-3.0, -2.5]), takeable=False)
    driver, robot, balls, _ = ball_boy([stuck], task=BallBoyTask(park=PARK, deliver=DELIVER))
    run(driver, robot, balls, until_s=90.0)
    status = driver.mission()
    assert status.attempts == 3
    assert status.gave_up == 1
    assert status.delivered == 0 and status.carrying == 0


def test_a_ball_seen_from_near_against_the_net_is_given_up_without_a_try():
    """Placed from afar 0.35 m off the net, it lies against it (rolled there unseen as slow)."""
    creeping = ScriptedBall(
        position=np.array([-0.4, -3.0]), roll_s=12.5, velocity=(0.1, 0.0), roll_for_s=3.5
    )
    driver, robot, balls, _ = ball_boy([creeping])
    match = run(driver, robot, balls, until_s=40.0)
    status = driver.mission()
    assert not creeping.taken and abs(creeping.position[0]) < 0.1  # against the net
    assert (status.attempts, status.gave_up, status.delivered) == (0, 1, 0)
    noses = [pose[:2] + ROBOT.length_m * np.array([math.cos(pose[2]), math.sin(pose[2])])
             for _, pose in match.poses]  # fmt: skip
    at_net = [abs(x) for x, y in noses if abs(y) < COURT.post_y_m]
    assert min(at_net) > 0.3  # stopped well short of the net
    assert not footprint_on_court(COURT, ROBOT, robot.pose())  # off the court again


def test_a_lost_fix_stops_the_car_where_it_is():
    driver, robot, balls, truth = ball_boy([ScriptedBall(position=np.array([-3.0, 1.0]))])
    truth.lost_from_s, truth.lost_for_s = 5.0, 30.0
    match = run(driver, robot, balls, until_s=12.0)
    assert driver.branch == "safety"
    later = [pose for t, pose in match.poses if t >= 8.0]
    assert np.ptp(np.array(later)[:, :2], axis=0).max() < 0.02  # standing still
    assert driver.last_command.speed_mps == 0.0


def test_an_answer_that_jumps_off_where_the_car_drove_holds_it_until_the_answer_comes_back():
    """Sweep run 9: a look-alike 8.6 m off, agreed with, was driven on into the fence."""
    ball = np.array([-3.0, 1.0])
    driver, robot, balls, truth = ball_boy([ScriptedBall(position=ball.copy())])
    clean = run(driver, robot, balls, until_s=40.0)
    moving_s = next(t for t, pose in clean.poses if np.hypot(*(pose[:2] - PARK[:2])) > 1.0)
    driver, robot, balls, truth = ball_boy([ScriptedBall(position=ball.copy())])
    truth.jump_from_s, truth.jump_for_s, truth.jump_to = moving_s, 6.0, (7.5, -1.0, 0.3)
    match = run(driver, robot, balls, until_s=moving_s + 5.0)
    assert driver.branch == "safety"
    held = [pose for t, pose in match.poses if moving_s + 2.0 <= t]
    assert np.ptp(np.array(held)[:, :2], axis=0).max() < 0.02  # standing still on the jump
    run_driver(robot, driver, poll_s=0.02, until_s=60.0, hooks=match)
    assert balls.balls[0].taken  # the answer back where the car is, it carried on
    assert driver.continuity.jumps == 1


def test_a_fix_lost_in_the_last_metre_of_a_fetch_holds_only_once_the_ball_is_taken():
    """That approach steers by the ball; a hold there would start the try over and over."""
    ball = np.array([-3.0, 1.0])
    driver, robot, balls, _ = ball_boy([ScriptedBall(position=ball.copy())])
    clean = run(driver, robot, balls, until_s=40.0)
    near_s = next(t for t, pose in clean.poses if np.hypot(*(pose[:2] - ball)) < 0.9)
    driver, robot, balls, truth = ball_boy([ScriptedBall(position=ball.copy())])
    truth.lost_from_s, truth.lost_for_s = near_s - 3.8, 60.0  # "lost" 0.2 s into that metre
    match = run(driver, robot, balls, until_s=near_s + 12.0)
    assert balls.balls[0].taken and driver.mission().carrying == 1
    assert driver.branch == "safety"  # then it holds, the ball aboard
    later = [pose for t, pose in match.poses if t >= near_s + 8.0]
    assert np.ptp(np.array(later)[:, :2], axis=0).max() < 0.02


@pytest.mark.parametrize("quiet", [(6.0, 9.0)])
def test_a_quiet_link_stops_the_car(quiet):
    driver, robot, balls, _ = ball_boy(
        [ScriptedBall(position=np.array([-3.0, 1.0]))], robot_type=QuietLink, quiet=quiet
    )
    match = run(driver, robot, balls, until_s=quiet[1] - 0.1)
    assert driver.branch == "safety"
    assert driver.last_command.speed_mps == 0.0
    moving = [t for t, pose in match.poses if t > quiet[0] + 1.5]
    speeds = np.diff(np.array([p[:2] for t, p in match.poses if t > quiet[0] + 1.5]), axis=0)
    assert moving and np.abs(speeds).max() < 1e-3


def test_a_ball_seen_from_near_off_where_the_leg_goes_is_planned_into_again():
    """It creeps 0.36 m aside just after the leg is planned (too slow for play) and lies still.

    The known ball follows its sightings there; the leg does not, until it is seen from near:
    then the approach is planned again, and the ball taken on the first try (planned to where
    it was, the car passed it by: the twin's far corner, ball_boy_far).
    """
    creeping = ScriptedBall(
        position=np.array([-3.0, -2.0]), roll_s=12.4, velocity=(0.36, 0.0), roll_for_s=1.0
    )
    driver, robot, balls, _ = ball_boy([creeping])
    run(driver, robot, balls, until_s=40.0)
    status = driver.mission()
    assert creeping.taken
    assert (status.attempts, status.gave_up) == (1, 0)
    assert driver.fetch.retargets >= 1

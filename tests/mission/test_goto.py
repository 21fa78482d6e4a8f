"""The goto driver on the kinematic car: plans from its pose, follows, arrives, replans."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from ballbot.control.stanley import Stanley
from ballbot.geometry import ballbot_robot
from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import MocapPose, Pickup
from ballbot.mission.driver import LoopHooks, run_driver
from ballbot.mission.goto import GotoDriver, GotoParts, Phase
from ballbot.mission.goto_task import GotoTask, PoseSource
from ballbot.mission.obstacle_watch import ObstacleWatch
from ballbot.perception.ball_sighting import Sighting
from ballbot.planning.costmap import Circle, CostMap
from ballbot.planning.planner import Planner
from ballbot.planning.tables import MemoryTables
from tests.control.kinematic import PARAMS

TABLES = MemoryTables()
ROBOT = ballbot_robot()


class Mocap(KinematicRobot):
    """The kinematic car with motion-capture poses of its truth after every odometry event."""

    def __init__(self, config: KinematicRobotConfig) -> None:
        super().__init__(config)
        self._pending: MocapPose | None = None

    def next_event(self, timeout_s: float):
        if self._pending is not None:
            event, self._pending = self._pending, None
            return event
        event = super().next_event(timeout_s)
        if event is not None and not isinstance(event, MocapPose):
            self._pending = MocapPose(t_s=self.now_s(), pose=tuple(float(v) for v in self.pose()))
        return event


def goto(task: GotoTask, costmap: CostMap | None = None) -> GotoDriver:
    planner = Planner(costmap or CostMap(), tables=TABLES)
    parts = GotoParts(planner=planner, law=Stanley(), localizer=None, follower=PARAMS)
    return GotoDriver(task, parts)


def drive(driver: GotoDriver, start, until_s: float, hooks: LoopHooks | None = None) -> Mocap:
    robot = Mocap(KinematicRobotConfig(start_pose=tuple(start), cameras=False))
    run_driver(robot, driver, poll_s=0.02, until_s=until_s, hooks=hooks)
    return robot


def test_it_drives_to_a_pose_and_says_it_arrived():
    task = GotoTask(goal=(-10.0, 2.0, math.pi / 2), pose=PoseSource.MOCAP)
    driver = goto(task)
    robot = drive(driver, (-6.0, -2.0, 0.0), until_s=25.0)
    assert driver.phase is Phase.ARRIVED
    pose = robot.pose()
    assert math.hypot(pose[0] + 10.0, pose[1] - 2.0) < task.tolerance_m
    assert abs(pose[2] - math.pi / 2) < task.tolerance_rad
    tracking = driver.tracking()
    assert tracking is not None and tracking.arrived and tracking.status == "arrived"
    assert tracking.goal_pose == pytest.approx([-10.0, 2.0, math.pi / 2])


def test_a_ball_is_driven_into_with_the_rollers_on():
    task = GotoTask(ball=(-6.0, -2.5), pose=PoseSource.MOCAP)
    driver = goto(task)
    pickups = []

    class Rollers(LoopHooks):
        def after_event(self, event) -> None:
            pickups.append((event.t_s, driver.last_command.pickup))

    robot = drive(driver, (-9.0, -3.0, 0.0), until_s=15.0, hooks=Rollers())
    assert driver.phase is Phase.ARRIVED
    pose = robot.pose()
    # the ball sits in the rollers' pinch, straight ahead
    ahead = np.array([math.cos(pose[2]), math.sin(pose[2])])
    to_ball = np.array([-6.0, -2.5]) - pose[:2]
    assert to_ball @ ahead == pytest.approx(driver.parts.robot.intake_x_m, abs=0.03)
    assert abs(ahead[0] * to_ball[1] - ahead[1] * to_ball[0]) < 0.03
    arrived_s = next(t for t, p in pickups if p is Pickup.INTAKE)
    assert any(p is Pickup.INTAKE for t, p in pickups if t > arrived_s)
    assert pickups[-1][1] is Pickup.OFF  # off again a while after arrival


def test_it_stands_still_until_it_has_a_pose():
    driver = goto(GotoTask(goal=(-10.0, 2.0, math.pi / 2), pose=PoseSource.MOCAP))
    robot = KinematicRobot(KinematicRobotConfig(start_pose=(-6.0, -2.0, 0.0), cameras=False))
    run_driver(robot, driver, poll_s=0.02, until_s=2.0)  # no motion capture: no pose
    assert driver.phase is Phase.WAITING and driver.tracking() is None
    assert robot.pose() == pytest.approx([-6.0, -2.0, 0.0])


def test_carried_off_its_path_it_replans_from_where_it_is_and_still_arrives():
    class Kidnap(LoopHooks):
        def __init__(self, robot_box) -> None:
            self.robot_box, self.done = robot_box, False

        def before_poll(self, now_s: float) -> None:
            robot = self.robot_box[0]
            if not self.done and now_s >= 3.0:
                self.done = True
                robot._pose = robot.pose() + np.array([0.0, 0.8, 0.0])  # pushed aside

    task = GotoTask(goal=(-10.0, 2.0, math.pi / 2), pose=PoseSource.MOCAP)
    driver = goto(task)
    robot = Mocap(KinematicRobotConfig(start_pose=(-6.0, -2.0, 0.0), cameras=False))
    run_driver(robot, driver, poll_s=0.02, until_s=30.0, hooks=Kidnap([robot]))
    assert driver.replans >= 1 and driver.plans >= 2
    assert driver.phase is Phase.ARRIVED


def test_no_way_to_the_goal_ends_in_failure_and_a_stop():
    costmap = CostMap()
    costmap.add("wall", Circle((-10.0, 2.0), 1.0))  # on the goal
    task = GotoTask(goal=(-10.0, 2.0, math.pi / 2), pose=PoseSource.MOCAP, max_replans=2)
    driver = goto(task, costmap)
    robot = drive(driver, (-6.0, -2.0, 0.0), until_s=5.0)
    assert driver.phase is Phase.FAILED
    assert robot.pose() == pytest.approx([-6.0, -2.0, 0.0])


@dataclass
class Standing:
    """A track the layer reads: standing still, ``low`` (a bench) or not (a player)."""

    track_id: int
    centre_m: np.ndarray
    low: bool
    width_m: float = 0.5
    velocity_mps: np.ndarray = field(default_factory=lambda: np.zeros(2))
    speed_mps: float = 0.0


@pytest.mark.parametrize("low", [True, False])
def test_walled_off_by_a_bench_it_gives_up_and_by_a_player_it_waits(low):
    """No path for what was seen: a player may walk off (wait), a bench never does (give up)."""
    costmap = CostMap()
    watch = ObstacleWatch(costmap, ROBOT)
    watch.layer.sync([Standing(1, np.array([-10.0, 2.0]), low)])  # on the goal
    task = GotoTask(goal=(-10.0, 2.0, math.pi / 2), pose=PoseSource.MOCAP, max_replans=2)
    planner = Planner(costmap, tables=TABLES)
    parts = GotoParts(planner=planner, law=Stanley(), localizer=None, follower=PARAMS, watch=watch)
    driver = GotoDriver(task, parts)
    drive(driver, (-6.0, -2.0, 0.0), until_s=5.0)
    if low:
        assert driver.phase is Phase.FAILED and driver.detours == 0
    else:
        assert driver.phase is not Phase.FAILED and driver.detours >= 2 and driver.replans == 0


def test_standing_with_its_nose_in_a_margin_it_backs_out_and_arrives():
    """The net at its nose after a ball (a start the planner refuses): out straight, then on."""
    front_m = ROBOT.footprint_m[1]
    costmap = CostMap(fixed=(Circle((-6.0 + front_m + 0.3, -2.0), 0.3),))  # touching the nose
    task = GotoTask(goal=(-9.0, 0.0, math.pi), pose=PoseSource.MOCAP, max_replans=2)
    driver = goto(task, costmap)
    drive(driver, (-6.0, -2.0, 0.0), until_s=30.0)
    assert driver.escapes == 1 and driver.phase is Phase.ARRIVED


def test_a_task_needs_exactly_one_goal():
    with pytest.raises(ValueError, match="one of them"):
        GotoTask()
    with pytest.raises(ValueError, match="one of them"):
        GotoTask(goal=(0.0, 0.0, 0.0), ball=(1.0, 1.0))
    with pytest.raises(ValueError, match="localizer"):
        goto(GotoTask(goal=(-10.0, 2.0, 0.0)))  # the filter's pose, and no filter


def test_put_down_on_its_goal_it_has_arrived_and_near_it_says_it_can_do_no_better():
    goal = (-10.0, 2.0, math.pi / 2)
    there = goto(GotoTask(goal=goal, pose=PoseSource.MOCAP))
    robot = drive(there, (-10.01, 2.01, math.pi / 2 + 0.01), until_s=2.0)
    assert there.phase is Phase.ARRIVED
    assert robot.pose()[:2] == pytest.approx([-10.01, 2.01])
    # 8 degrees off: inside the planner's goal region (10 deg), outside the task's 5
    near = goto(GotoTask(goal=goal, pose=PoseSource.MOCAP))
    drive(near, (-10.0, 2.0, math.pi / 2 + math.radians(8.0)), until_s=2.0)
    assert near.phase is Phase.FAILED


class Biased(Mocap):
    """Motion capture 8 cm off to the left of the car: a pose estimate with an error."""

    def next_event(self, timeout_s: float):
        event = super().next_event(timeout_s)
        if isinstance(event, MocapPose):
            x, y, theta = event.pose
            event = MocapPose(
                t_s=event.t_s,
                pose=(x - 0.08 * math.sin(theta), y + 0.08 * math.cos(theta), theta),
            )
        return event


class TrueSighter:
    """Sees the ball where it truly is, relative to the car (the frames' job, without renders)."""

    def __init__(self, robot_box, ball) -> None:
        self.robot_box, self.ball, self.calls = robot_box, np.array(ball), 0

    def sight(self, frame, rig):
        self.calls += 1
        x, y, theta = self.robot_box[0].pose()
        d = self.ball - (x, y)
        c, s = math.cos(theta), math.sin(theta)
        here = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        return [Sighting(t_s=frame.t_s, position_robot_m=here, range_m=1.0, score=1.0)]


@pytest.mark.parametrize("looking", [False, True])
def test_the_frames_put_the_rollers_on_the_ball_whatever_the_pose_error(looking):
    ball = (-6.0, -2.5)
    config = KinematicRobotConfig(start_pose=(-9.0, -3.0, 0.0), cameras=True)
    robot = Biased(config)
    sighter = TrueSighter([robot], ball) if looking else None
    planner = Planner(CostMap(), tables=TABLES)
    parts = GotoParts(planner=planner, law=Stanley(), localizer=None, follower=PARAMS)
    parts = dataclasses.replace(parts, sighter=sighter)
    driver = GotoDriver(GotoTask(ball=ball, pose=PoseSource.MOCAP), parts)
    run_driver(robot, driver, poll_s=0.02, until_s=15.0)
    assert driver.phase is Phase.ARRIVED
    x, y, theta = robot.pose()
    d = np.array(ball) - (x, y)
    lateral = abs(-math.sin(theta) * d[0] + math.cos(theta) * d[1])
    if looking:
        assert sighter.calls > 5 and lateral < 0.02  # steered onto the ball
    else:
        assert lateral > 0.06  # the estimate's 8 cm, blind


class ScriptedFilter:
    """A localizer whose estimate is the car's true pose.

    Its ``localized`` and ``n_modes`` are scripted by the distance the car has driven, its
    quality (how well the images agree) while not localized is ``quality``.
    """

    def __init__(self, robot_box, localized_until_m=None, modes_from_m=None, quality=0.3):
        self.robot_box, self.quality = robot_box, quality
        self.localized_until_m, self.modes_from_m = localized_until_m, modes_from_m

    def estimates(self):
        from ballbot.hal.messages import Estimator, PoseEstimate

        robot = self.robot_box[0]
        travelled = robot._distance_m
        localized = self.localized_until_m is not None and travelled < self.localized_until_m
        modes = 2 if self.modes_from_m is not None and travelled >= self.modes_from_m else 1
        pose = tuple(float(v) for v in robot.pose())
        quality = 1.0 if localized else self.quality
        estimate = PoseEstimate(
            t_s=0.0, pose=pose, localized=localized, n_modes=modes, quality=quality
        )
        return {Estimator.MCL: estimate}


@pytest.mark.parametrize(
    ("known_start", "localized_until_m", "modes_from_m", "stops_after_m"),
    [
        (True, None, None, 6.0),  # a surveyed start never confirmed: driven on for coast_m
        (False, None, None, 0.0),  # an unknown start not yet found: not at all
        (False, 1.0, None, 7.0),  # a fix lost after 1 m: ridden out for coast_m more
        (True, 1.0, 2.0, 7.0),  # lost at 1 m, two answers from 2 m: the reported one, 6 m
        (False, 1.0, None, None),  # lost, but the images agree (quality 0.9): all the way
    ],
    ids=["surveyed", "unknown", "lost", "two-modes", "lost-agreeing"],
)
def test_it_drives_on_the_filter_only_while_it_may(
    known_start, localized_until_m, modes_from_m, stops_after_m, request
):
    box = []
    robot = KinematicRobot(KinematicRobotConfig(start_pose=(-11.0, 0.0, 0.0), cameras=False))
    box.append(robot)
    planner = Planner(CostMap(), tables=TABLES)
    quality = 0.9 if request.node.callspec.id == "lost-agreeing" else 0.3
    localizer = ScriptedFilter(box, localized_until_m, modes_from_m, quality)
    parts = GotoParts(
        planner=planner,
        law=Stanley(),
        localizer=localizer,
        follower=PARAMS,
        known_start=known_start,
        coast_m=6.0,
    )
    driver = GotoDriver(GotoTask(goal=(9.0, 0.0, 0.0)), parts)  # 20 m straight down the court
    run_driver(robot, driver, poll_s=0.02, until_s=35.0)
    if stops_after_m is None:
        assert driver.phase is Phase.ARRIVED
    else:
        assert robot._distance_m == pytest.approx(stops_after_m, abs=0.4)
        assert driver.phase is (Phase.FAILED if stops_after_m else Phase.WAITING)

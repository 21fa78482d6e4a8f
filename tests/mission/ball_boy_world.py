"""A scripted match for the ball boy on the kinematic car: perfect perception of scripted balls.

What the twin does with physics and cameras, done by hand: balls lie where the test puts them,
roll when it says (play is live while one moves), and are taken when the true car's rollers
reach them with the pickup running (or never, for a ball that cannot be picked up). The ball
boy sees every ball on the court through a ``ScriptedBalls`` in place of its ``BallWatch``, and
the true pose through a ``TruePose`` in place of the particle filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ballbot.control.stanley import Stanley
from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import Estimator, Odometry, Pickup, PoseEstimate
from ballbot.mission import approach
from ballbot.mission.ball_boy import BallBoyDriver, BallBoyParts
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.driver import LoopHooks
from ballbot.mission.goto import GotoParts
from ballbot.planning.costmap import CostMap
from ballbot.planning.planner import Planner
from ballbot.planning.tables import MemoryTables
from tests.control.kinematic import PARAMS

TABLES = MemoryTables()
PARK = (-1.2, -6.6, math.pi / 2)
DELIVER = (-13.7, -4.5, 0.0)
PUSHED_M = 0.9  # a ball that cannot be taken is pushed this far ahead of the rear axle


@dataclass(slots=True)
class ScriptedBall:
    """A ball: where it lies, and (optionally) a roll at ``roll_s``: velocity for ``roll_for_s``."""

    position: np.ndarray
    roll_s: float | None = None
    velocity: tuple[float, float] = (0.0, 0.0)
    roll_for_s: float = 0.0
    takeable: bool = True  # False: the rollers push it away instead
    taken: bool = False


@dataclass(slots=True)
class FakeTrack:
    """What the match model reads of a ball track."""

    position_m: np.ndarray
    speed_mps: float

    @property
    def recent(self) -> list[tuple[float, np.ndarray]]:
        """Its last second: as far as it rolls in one."""
        return [(0.0, self.position_m - self.speed_mps), (1.0, self.position_m)]


@dataclass(slots=True)
class ScriptedBalls:
    """The ball watch's place: every ball not taken, seen exactly; at rest or rolling."""

    balls: list[ScriptedBall]
    now_s: float = 0.0
    tracker: ScriptedBalls | None = field(default=None)

    def __post_init__(self) -> None:
        self.tracker = self

    def _rolling(self, ball: ScriptedBall, t_s: float) -> bool:
        return ball.roll_s is not None and ball.roll_s <= t_s < ball.roll_s + ball.roll_for_s

    def advance(self, t_s: float) -> None:
        """Roll the balls that roll now."""
        dt, self.now_s = t_s - self.now_s, t_s
        for ball in self.balls:
            if self._rolling(ball, t_s) and not ball.taken:
                ball.position = ball.position + dt * np.array(ball.velocity)

    def on_frame(self, frame, rig, pose):
        """Every frame shows every ball; nothing is ever shown missing."""
        return lambda places: np.zeros(len(np.asarray(places).reshape(-1, 2)), dtype=bool)

    def targets(self, now_s: float) -> list[FakeTrack]:
        """Every ball not taken."""
        out = []
        for ball in self.balls:
            if not ball.taken:
                speed = math.hypot(*ball.velocity) if self._rolling(ball, now_s) else 0.0
                out.append(FakeTrack(position_m=ball.position.copy(), speed_mps=speed))
        return out

    def stationary(self, now_s: float) -> list[FakeTrack]:
        """The balls at rest."""
        return [t for t in self.targets(now_s) if t.speed_mps == 0.0]


class TruePose:
    """The particle filter's place: the car's true pose, localized unless told otherwise."""

    def __init__(self, robot_box: list) -> None:
        self.robot_box = robot_box
        self.lost_from_s: float | None = None
        self.lost_for_s = 0.0
        # From jump_from_s for jump_for_s the filter answers jump_to instead, unclaimed, the
        # images agreeing with it (a look-alike place); dead reckoning is the truth throughout.
        self.jump_from_s: float | None = None
        self.jump_for_s = 0.0
        self.jump_to = (0.0, 0.0, 0.0)

    def estimates(self) -> dict[Estimator, PoseEstimate]:
        robot = self.robot_box[0]
        now = robot.now_s()
        lost = self.lost_from_s is not None and self.lost_from_s <= now < (
            self.lost_from_s + self.lost_for_s
        )
        jumped = self.jump_from_s is not None and self.jump_from_s <= now < (
            self.jump_from_s + self.jump_for_s
        )
        pose = tuple(float(v) for v in robot.pose())
        mcl = PoseEstimate(t_s=now, pose=pose, localized=not lost, quality=0.1 if lost else 1.0)
        if jumped:
            mcl = PoseEstimate(t_s=now, pose=self.jump_to, localized=False, quality=0.9)
        return {
            Estimator.MCL: mcl,
            Estimator.ODOMETRY: PoseEstimate(t_s=now, pose=pose, localized=True),
        }


class Match(LoopHooks):
    """The loop's hooks: move the scripted balls, take a ball into the rollers."""

    def __init__(self, robot: KinematicRobot, balls: ScriptedBalls, driver: BallBoyDriver) -> None:
        self.robot, self.balls, self.driver = robot, balls, driver
        self.robot_geometry = ballbot_robot()
        self.taken_at: list[float] = []
        self.ejects: list[tuple[float, tuple[float, float, float]]] = []  # (t, pose)
        self.poses: list[tuple[float, np.ndarray]] = []

    def after_poll(self, now_s: float) -> None:
        self.balls.advance(now_s)
        pose = self.robot.pose()
        self.poses.append((now_s, pose.copy()))
        command = self.driver.last_command
        if command.pickup is Pickup.EJECT and (not self.ejects or now_s - self.ejects[-1][0] > 0.6):
            self.ejects.append((now_s, tuple(float(v) for v in pose)))
        if command.pickup is not Pickup.INTAKE:
            return
        for ball in self.balls.balls:
            if ball.taken or not approach.ball_taken(pose, ball.position, self.robot_geometry):
                continue
            if ball.takeable:
                ball.taken = True
                self.taken_at.append(now_s)
            else:  # pushed ahead, out of the rollers' reach
                ball.position = pose[:2] + PUSHED_M * np.array(
                    [math.cos(pose[2]), math.sin(pose[2])]
                )


class QuietLink(KinematicRobot):
    """The kinematic car whose odometry stops arriving between two times."""

    def __init__(self, config: KinematicRobotConfig, quiet: tuple[float, float]) -> None:
        super().__init__(config)
        self.quiet = quiet

    def next_event(self, timeout_s: float):
        event = super().next_event(timeout_s)
        if isinstance(event, Odometry) and self.quiet[0] <= event.t_s < self.quiet[1]:
            return None
        return event


def ball_boy(
    balls: list[ScriptedBall],
    *,
    start=PARK,
    robot_type=KinematicRobot,
    task: BallBoyTask | None = None,
    **robot_kwargs,
) -> tuple[BallBoyDriver, KinematicRobot, ScriptedBalls, TruePose]:
    """A ball boy parked at ``PARK`` over a scripted match, and the car it drives."""
    config = KinematicRobotConfig(start_pose=tuple(start), camera_rate_hz=5.0)
    robot = robot_type(config, **robot_kwargs)
    scripted = ScriptedBalls(balls)
    truth = TruePose([robot])
    court = itf_doubles_court()
    goto = GotoParts(
        planner=Planner(CostMap(court), tables=TABLES),
        law=Stanley(),
        localizer=truth,
        follower=PARAMS,
        known_start=True,
        sighter=None,
    )
    parts = BallBoyParts(goto=goto, court=court, tilt_rad=math.radians(12.0), balls=scripted)
    task = task or BallBoyTask(park=PARK, deliver=DELIVER)
    return BallBoyDriver(task, parts), robot, scripted, truth

"""The ``goto`` driver (``[driver] kind = "goto"``): localize, plan, follow, arrive.

What the paper's Fig. 8 runs did, closed into one driver: it waits for its pose source to be
sure of itself, plans with the lattice planner from that pose to the goal (a pose, or a ball to
drive into with the rollers on), and follows the plan with a steering law (Stanley, or pure
pursuit to compare) at every odometry event. The follower asks for a replan when the car is off
the path or the path stays blocked; the driver replans from where it believes it is, a bounded
number of times. A ball is approached along a straight run-in (``RUN_IN_M``) so the rollers meet
it head on whatever the search's last move was, slowly from ``contact_window_m`` before it.

The pose comes from the particle filter (``pose = "mcl"``, the default) or, in the twin, from
its motion capture (``pose = "mocap"``, like the paper's Vicon), to tell control error from
localization error. The planner and the steering law are handed in (the composition picks them).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ballbot.control.clearance import footprint_clearance_m, footprint_free
from ballbot.control.follower import FollowCommand, FollowerParams, FollowStatus, PathFollower
from ballbot.control.reference import Reference, reference_path, straight_reference
from ballbot.control.steering import SteeringLaw
from ballbot.geometry import Robot, ballbot_robot, regulation_ball
from ballbot.hal.messages import (
    DriveCommand,
    Estimator,
    Event,
    MocapPose,
    Odometry,
    Pickup,
    PoseEstimate,
    StereoFrame,
)
from ballbot.hal.robot import RobotCommands
from ballbot.localization.localizer import Localizer
from ballbot.mission.driver import Tracking
from ballbot.mission.goto_task import GotoTask, PoseSource
from ballbot.perception.ball_sighting import BallSighter, nearest_to
from ballbot.planning.costmap import Circle
from ballbot.planning.goals import Goal, pose_goal
from ballbot.planning.planner import Planner
from ballbot.planning.results import Path, PlanResult
from ballbot.telemetry import NullTelemetry, Telemetry

RUN_IN_M = 0.35  # a ball's final straight approach
PLAN_RETRY_S = 0.5  # after a failed plan, try again this much later
# A pose goal is planned to the lattice states this near (every point of the 0.175 m lattice is
# within 0.124 m of one, every heading within 22.5 deg of one of the 8); the plan's end is then
# bent onto the goal itself (``reference_path``).
GOAL_REGION_M, GOAL_REGION_RAD = 0.13, math.radians(23.0)
GOOD_QUALITY = 0.7  # an unclaimed estimate the images agree with this well is driven on
LOST_TIMEOUT_S = 10.0  # with no pose to drive on this long, mid-route, the goto gives up
# A ball is looked for while this much of the approach is left (m): from where the detector sees
# it well (4 m from the camera) to where the pickup hides it; a sighting more than SIGHT_GATE_M
# from where it is expected is another ball (or none); the median of the last SIGHTINGS is the
# ball, followed once it moves SIGHT_MOVE_M.
SIGHT_WITHIN_M = (0.5, 3.5)
SIGHT_GATE_M = 0.5
SIGHTINGS = 5
SIGHT_MOVE_M = 0.01
BALL_RADIUS_M = regulation_ball().diameter_m / 2.0
BALL_OBSTACLE = "goto_ball"  # the ball's name in the cost map while a plan is searched
STOP = DriveCommand(speed_mps=0.0, steering_rad=0.0)


class Phase(enum.Enum):
    """Where the goto driver is."""

    WAITING = "waiting"  # for a sure pose
    DRIVING = "driving"
    ARRIVED = "arrived"
    FAILED = "failed"


@dataclass(frozen=True, slots=True, kw_only=True)
class GotoParts:
    """What the goto driver is built with (the composition's choices)."""

    planner: Planner
    law: SteeringLaw
    localizer: Localizer | None
    telemetry: Telemetry | None = None
    robot: Robot = field(default_factory=ballbot_robot)
    follower: FollowerParams = field(default_factory=FollowerParams)
    sighter: BallSighter | None = field(default_factory=BallSighter)  # None: never look
    known_start: bool = False  # the brief's prior is a surveyed pose (parked, the corner)
    coast_m: float = 6.0  # a lost fix is driven on for this far (odometry drifts cm in it)
    refresh_s: float = 0.02  # the drive command is resent at least this often
    intake_after_s: float = 3.0  # a ball's rollers run on this long after arrival


class GotoDriver:
    """Plans from its pose estimate and follows the plan with the steering law it is given."""

    def __init__(self, task: GotoTask, parts: GotoParts) -> None:
        if task.pose is PoseSource.MCL and parts.localizer is None:
            raise ValueError("a goto driver on the particle filter's pose needs the localizer")
        self.task, self.parts = task, parts
        self.telemetry = parts.telemetry or NullTelemetry()
        limits = replace(
            parts.follower.limits,
            cruise_mps=task.cruise_mps,
            reverse_mps=min(parts.follower.limits.reverse_mps, task.cruise_mps),
        )
        self._params = replace(
            parts.follower,
            limits=limits,
            goal_tolerance_m=task.tolerance_m,
            goal_tolerance_rad=task.tolerance_rad,
        )
        self.phase = Phase.WAITING
        self.replans = 0
        self.plans = 0
        self.last_command = STOP
        self._sent_s = -math.inf
        self._mocap: MocapPose | None = None
        self._follower: PathFollower | None = None
        self._ref: Reference | None = None
        self._arrived_s: float | None = None
        self._blocked_since: float | None = None
        self._version = 0  # bumped by every plan and every re-bent end: the referee's path id
        self.note = ""  # why it stopped: arrived, or what made it give up
        self._no_pose_since: float | None = None
        self._crept = False  # the one straight creep onto a goal the lattice cannot improve on
        self._next_plan_s = -math.inf
        self._ball = None if task.ball is None else np.array(task.ball, dtype=float)
        self._seen: list[np.ndarray] = []  # where frames put the ball (court, by the estimate)
        self._path: Path | None = None
        self._plan_start: np.ndarray | None = None
        self._had_fix = False  # the filter has said it is localized at some time
        self._blind_m = 0.0  # travelled since the last fix without the images agreeing
        self._distance_m: float | None = None

    # --- the Driver Protocol -----------------------------------------------------------------

    def estimates(self) -> dict[Estimator, PoseEstimate]:
        """Its own pose source has none to add (the localizer's come through its wrapper)."""
        return {}

    def tracking(self) -> Tracking | None:
        """The path followed now (None before the first plan)."""
        if self._ref is None:
            return None
        status = self.phase.value
        if self.phase is Phase.DRIVING and self._follower is not None:
            status = self._follower.status.value
        return Tracking(
            path_id=self._version,
            poses=self._ref.poses,
            reverse=self._ref.reverse,
            front=self._ref.front,
            goal_pose=self._goal_pose(self._ref),
            status=status,
            arrived=self.phase is Phase.ARRIVED,
            ball_m=None if self._ball is None else self._ball.copy(),
            note=self.note,
        )

    def on_event(self, event: Event, robot: RobotCommands) -> None:
        """Control at each odometry event; look for the ball in frames; note mocap poses."""
        if isinstance(event, MocapPose):
            self._mocap = event
        elif isinstance(event, Odometry):
            self._control(event, robot)
        elif isinstance(event, StereoFrame):
            self._look(event, robot)
        self._refresh(event.t_s, robot)

    def on_tick(self, now_s: float, robot: RobotCommands) -> None:
        """Keep the watchdog fed."""
        self._refresh(now_s, robot)

    # --- the work ----------------------------------------------------------------------------

    def _pose_now(self, step_m: float = 0.0) -> np.ndarray | None:
        """The pose source's estimate now, if it is to be driven on.

        The filter's while it says it is localized. Otherwise its one-mode estimate after a fix
        (lost on the way), or from a surveyed start (the parking spot, the corner) before the
        first: the filter keeps tracking when it will not claim a fix (standing still, with
        only lines along the heading in view, or beside a post, where it waits for every rival
        place to fall behind, or along a lone line, where it holds several places along it).
        Such an estimate is driven on while the images agree with it (quality at least
        ``GOOD_QUALITY``) and, where they do not or say nothing, for ``GotoParts.coast_m`` of
        travel (``step_m``: the travel since the last call) on the answer it reports (the one
        followed: it keeps to it unless another grows twice as heavy); past that the car stops
        until a fix is found. Stopping sooner, on the first sign of a second answer, left the car
        standing for good 3-4 cm off, with nothing new in view to decide by.
        """
        if self.task.pose is PoseSource.MOCAP:
            return None if self._mocap is None else np.array(self._mocap.pose)
        assert self.parts.localizer is not None
        estimate = self.parts.localizer.estimates().get(Estimator.MCL)
        if estimate is None or estimate.pose is None:
            return None
        pose = np.array(estimate.pose)
        if estimate.localized:
            self._had_fix, self._blind_m = True, 0.0
            return pose
        if not (self._had_fix or self.parts.known_start):
            return None  # an unknown start not yet found: no pose to drive on
        if estimate.quality is not None and estimate.quality >= GOOD_QUALITY:
            return pose  # the images agree with the answer reported, however many others
        self._blind_m += step_m
        return pose if self._blind_m <= self.parts.coast_m else None

    def _control(self, odometry: Odometry, robot: RobotCommands) -> None:
        t_s = odometry.t_s
        step_m = 0.0 if self._distance_m is None else abs(odometry.distance_m - self._distance_m)
        self._distance_m = odometry.distance_m
        pose = self._pose_now(step_m)
        if self.phase in (Phase.ARRIVED, Phase.FAILED):
            self._send(t_s, robot, self._stopped(t_s))
            return
        if pose is None:  # no sure pose: stand still until there is one (or give up, mid-route)
            self._no_pose_since = t_s if self._no_pose_since is None else self._no_pose_since
            if self.plans and t_s - self._no_pose_since >= LOST_TIMEOUT_S:
                self._fail(t_s, f"no pose to drive on for {LOST_TIMEOUT_S:g} s (the fix is lost)")
            self._send(t_s, robot, self._stopped(t_s))
            return
        self._no_pose_since = None
        if self._follower is None and (t_s < self._next_plan_s or not self._plan(pose, odometry)):
            self._send(t_s, robot, self._stopped(t_s))
            return
        assert self._follower is not None
        follow = self._follower.step(t_s, pose, odometry.speed_mps, odometry.yaw_rate_radps)
        self._react(t_s, follow)
        self._publish(t_s, follow)
        pickup = self._pickup(t_s, follow)
        speed = follow.speed_mps if self.phase is Phase.DRIVING else 0.0
        self._send(
            t_s,
            robot,
            DriveCommand(speed_mps=speed, steering_rad=follow.steering_rad, pickup=pickup),
        )

    def _react(self, t_s: float, follow: FollowCommand) -> None:
        """Arrive, replan (off the path, or blocked for long), or go on."""
        if follow.status is FollowStatus.ARRIVED:
            self._arrive(t_s)
            return
        blocked = follow.status is FollowStatus.BLOCKED
        if not blocked:
            self._blocked_since = None
        elif self._blocked_since is None:
            self._blocked_since = t_s
        stuck = self._blocked_since is not None and t_s - self._blocked_since > 2.0
        if follow.status is FollowStatus.OFF_PATH or stuck:
            self._replan(t_s, follow.status.value)

    def _replan(self, t_s: float, why: str) -> None:
        self.replans += 1
        self.telemetry.text(f"goto: replanning ({why}) at {t_s:.2f} s, #{self.replans}")
        self._follower = None
        self._blocked_since = None
        if self.replans > self.task.max_replans:
            self._fail(t_s, f"gave up after {self.task.max_replans} replans (the last: {why})")

    def _arrive(self, t_s: float) -> None:
        self.phase, self._arrived_s, self.note = Phase.ARRIVED, t_s, "arrived"
        self.telemetry.text(f"goto: arrived at {t_s:.2f} s")

    def _fail(self, t_s: float, why: str) -> None:
        self.phase, self.note = Phase.FAILED, why
        self._follower = None
        self.telemetry.text(f"goto: failed at {t_s:.2f} s: {why}")

    def _plan(self, pose: np.ndarray, odometry: Odometry) -> bool:
        """Plan from ``pose``; start following. False (and FAILED after too many) if no path."""
        costmap = self.parts.planner.costmap
        if self._ball is not None and bool(costmap.occupied_at(self._ball[None])[0]):
            self._fail(
                odometry.t_s,
                f"the ball at {self._ball.round(3).tolist()} lies where "
                "the car cannot go (the net, a post, past the fence)",
            )
            return False
        result = self._search(pose)
        if not result.ok:
            assert result.failure is not None
            self.telemetry.text(f"goto: no plan: {result.failure.message}")
            self._next_plan_s = odometry.t_s + PLAN_RETRY_S
            self._replan(odometry.t_s, result.failure.kind.value)
            return False
        assert result.path is not None
        self.plans += 1
        ref = self._reference(result.path, pose)
        self._ref, self._path, self._plan_start = ref, result.path, pose
        self._version += 1
        if ref.length_m < 1e-6:  # already in the goal region: nothing the lattice can improve
            self._settled(odometry.t_s, pose)
            return False
        self._follow(ref, odometry.speed_mps)
        return True

    def _search(self, pose: np.ndarray) -> PlanResult:
        """The planner's search from ``pose``; a ball is an obstacle for it.

        The plan ends where the straight run-in into the ball starts, so the car's body keeps
        off the ball until then (turning round near it, it pushed it away a metre); the run-in
        is added after, with the ball off the map again.
        """
        planner, costmap = self.parts.planner, self.parts.planner.costmap
        if self._ball is None:
            return planner.plan(pose, self._planning_goal())
        costmap.add(
            BALL_OBSTACLE, Circle((float(self._ball[0]), float(self._ball[1])), BALL_RADIUS_M)
        )
        try:
            return planner.plan(pose, self._planning_goal())
        finally:
            costmap.remove(BALL_OBSTACLE)

    def _follow(self, ref: Reference, speed_mps: float) -> None:
        """Drive ``ref`` from here."""
        self.phase, self._ref = Phase.DRIVING, ref
        costmap = self.parts.planner.costmap
        self._follower = PathFollower(
            ref,
            self.parts.law,
            self._params,
            start_speed_mps=speed_mps,
            clearance_m=footprint_clearance_m(costmap, ref.poses, self.parts.robot),
            contact_s_m=self._contact_s(ref),
            clear=lambda poses: footprint_free(costmap, poses, self.parts.robot),
        )
        self.telemetry.line("plan", ref.poses[:, :2])

    def _look(self, frame: StereoFrame, robot: RobotCommands) -> None:
        """On a ball's last metres: where the frame shows it, through the car's own estimate.

        The median of the last ``SIGHTINGS`` places the ball is seen becomes the ball the
        approach ends on (its reference re-bent, progress kept), so the estimate's error
        cancels out of where the rollers meet it.
        """
        follower, sighter = self._follower, self.parts.sighter
        if self._ball is None or follower is None or sighter is None or self._ref is None:
            return
        remaining = self._ref.length_m - follower.progress_m
        pose = self._pose_now()
        if pose is None or follower.segment.reverse or not SIGHT_WITHIN_M[0] < remaining:
            return
        if remaining > SIGHT_WITHIN_M[1]:
            return
        c, s = math.cos(pose[2]), math.sin(pose[2])
        d = self._ball - pose[:2]
        expected = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        seen = nearest_to(sighter.sight(frame, robot.calibration()), expected, SIGHT_GATE_M)
        if seen is None:
            return
        x, y = seen.position_robot_m
        self._seen.append(pose[:2] + np.array([c * x - s * y, s * x + c * y]))
        measured = np.median(np.array(self._seen[-SIGHTINGS:]), axis=0)
        if float(np.hypot(*(measured - self._ball))) >= SIGHT_MOVE_M:
            self._ball = measured
            assert self._path is not None and self._plan_start is not None
            self._ref = self._reference(self._path, self._plan_start)
            self._version += 1
            follower.retarget(self._ref)
            self.telemetry.line("plan", self._ref.poses[:, :2])

    def _settled(self, t_s: float, pose: np.ndarray) -> None:
        """In the goal region already: arrived, or a straight creep onto the goal, or failed.

        The creep (once): when the goal lies on the car's line within the tolerance and its
        heading is within it too, forwards or backwards along the line onto it.
        """
        if self.task.goal is None:  # a ball's plan always has its run-in to drive
            self._fail(t_s, "a ball approach with nothing to drive")
            return
        goal = np.array(self.task.goal, dtype=float)
        distance = float(np.hypot(*(pose[:2] - goal[:2])))
        heading = abs(math.remainder(float(pose[2] - goal[2]), 2.0 * math.pi))
        tol_m, tol_rad = self.task.tolerance_m, self.task.tolerance_rad
        if distance <= tol_m and heading <= tol_rad:
            self._arrive(t_s)
            return
        d = goal[:2] - pose[:2]
        aside = abs(-math.sin(pose[2]) * d[0] + math.cos(pose[2]) * d[1])
        if not self._crept and aside <= 0.5 * tol_m and heading <= tol_rad:
            self._crept = True
            self._follow(straight_reference(pose, goal[:2], self.parts.robot.wheelbase_m), 0.0)
            return
        self._fail(
            t_s,
            f"stopped {distance:.3f} m and {math.degrees(heading):.1f} deg from the goal, inside "
            "the planner's goal region: no plan gets nearer",
        )

    def _planning_goal(self) -> Goal:
        """A pose goal as given; a ball: the starts of the run-in, from each lattice heading."""
        if self.task.goal is not None:  # a region a lattice state always falls in: the bend
            return pose_goal(*self.task.goal, GOAL_REGION_M, GOAL_REGION_RAD)  # does the rest
        headings = np.array(self.parts.planner.lattice.headings_rad)
        back = self._ball_ahead_m() + RUN_IN_M
        assert self._ball is not None
        bx, by = self._ball
        poses = np.column_stack(
            [bx - back * np.cos(headings), by - back * np.sin(headings), headings]
        )
        # 0.1 m: one of the 8 run-in starts is that near a lattice point all but always (each
        # misses with about 1 chance in 6); the wider region let plans end up to 13 cm off, and
        # the bend that made up for it left 2 of 50 approaches 5-8 deg off at the ball
        return Goal(poses=poses, tolerance_m=0.1)

    def _ball_ahead_m(self) -> float:
        """How far ahead of the rear axle the ball is when the car stops on it.

        Past the rollers' pinch (``Robot.intake_x_m``), so the intake has it even if the car
        stops short.
        """
        return self.parts.robot.intake_x_m

    def _reference(self, path: Path, pose: np.ndarray) -> Reference:
        """The plan made exact at both ends: from ``pose``, to the goal or into the ball."""
        wheelbase = self.parts.robot.wheelbase_m
        if self.task.goal is not None:
            goal = np.array(self.task.goal)
            return reference_path(path, wheelbase, goal_pose=goal, start_pose=pose)
        heading = float(path.poses[-1, 2])
        ahead = self._ball_ahead_m()
        assert self._ball is not None
        bx, by = self._ball
        goal = np.array([bx - ahead * math.cos(heading), by - ahead * math.sin(heading), heading])
        return reference_path(path, wheelbase, goal_pose=goal, start_pose=pose, run_in_m=RUN_IN_M)

    def _goal_pose(self, ref: Reference) -> np.ndarray:
        """Where the rear axle should stop: the task's pose, or the ball's approach pose."""
        if self.task.goal is not None:
            return np.array(self.task.goal, dtype=float)
        return ref.goal_pose

    def _contact_s(self, ref: Reference) -> float | None:
        """Where along the reference the pickup's mouth meets the ball (None: no ball)."""
        if self.task.ball is None:
            return None
        front = self.parts.robot.footprint_m[1]
        return ref.length_m - (front - self._ball_ahead_m() + BALL_RADIUS_M)

    def _pickup(self, t_s: float, follow: FollowCommand) -> Pickup:
        """Rollers on for a ball's last metre, and a while after arrival."""
        if self.task.ball is None or self._ref is None:
            return Pickup.OFF
        if self._arrived_s is not None:
            return (
                Pickup.INTAKE if t_s - self._arrived_s < self.parts.intake_after_s else Pickup.OFF
            )
        near = follow.progress_m >= self._ref.length_m - 1.0 - RUN_IN_M
        return Pickup.INTAKE if near else Pickup.OFF

    def _stopped(self, t_s: float) -> DriveCommand:
        pickup = Pickup.OFF
        if self._arrived_s is not None and self.task.ball is not None:
            pickup = (
                Pickup.INTAKE if t_s - self._arrived_s < self.parts.intake_after_s else Pickup.OFF
            )
        return DriveCommand(
            speed_mps=0.0, steering_rad=self.last_command.steering_rad, pickup=pickup
        )

    def _send(self, t_s: float, robot: RobotCommands, cmd: DriveCommand) -> None:
        self._sent_s = t_s
        self.last_command = robot.send_drive(cmd)

    def _refresh(self, now_s: float, robot: RobotCommands) -> None:
        if now_s - self._sent_s >= self.parts.refresh_s - 1e-9:
            self._send(now_s, robot, self.last_command)

    def _publish(self, t_s: float, follow: FollowCommand) -> None:
        if isinstance(self.telemetry, NullTelemetry):
            return
        self.telemetry.set_time(t_s)
        self.telemetry.scalar("series/cross_track_m", follow.cross_track_m)
        self.telemetry.scalar("series/speed_command_mps", follow.speed_mps)
        self.telemetry.scalar("series/steering_command_rad", follow.steering_rad)
        self.telemetry.point("lookahead", follow.target_xy)

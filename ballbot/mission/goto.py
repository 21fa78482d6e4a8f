"""The ``goto`` driver (``[driver] kind = "goto"``): localize, plan, follow, arrive.

What the paper's Fig. 8 runs did, closed into one driver: it waits for its pose source to be
sure of itself, plans with the lattice planner from that pose to the goal (a pose, or a ball to
drive into with the rollers on), and follows the plan with a steering law (Stanley, or pure
pursuit to compare) at every odometry event. The follower asks for a replan when the car is off
the path or the path stays blocked; the driver replans from where it believes it is, a bounded
number of times. A ball is approached along a straight run-in (``RUN_IN_M``) so the rollers meet
it head on whatever the search's last move was, slowly from ``contact_window_m`` before it.

With a watch (``obstacle_watch``), what the cameras see standing on the court is in the cost
map: a standing obstacle on the path is planned round as soon as it is seen, the follower slows
and stops before anything in the way, and a walker in the way is waited for or driven round,
whichever is quicker.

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
from ballbot.control.reference import Reference, straight_reference
from ballbot.control.steering import SteeringLaw
from ballbot.geometry import Robot, ballbot_robot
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
from ballbot.mission import approach
from ballbot.mission.approach import RUN_IN_M, approach_reference, contact_s_m
from ballbot.mission.ball_look import BallLook
from ballbot.mission.driver import Tracking
from ballbot.mission.escape import MAX_ESCAPES, Escape, escape
from ballbot.mission.goto_task import GotoTask, PoseSource
from ballbot.mission.obstacle_watch import Action, Avoidance, AvoidParams, ObstacleWatch
from ballbot.perception.ball_sighting import BallSighter
from ballbot.planning.goals import Goal
from ballbot.planning.planner import Planner
from ballbot.planning.results import FailureKind, Path, PlanResult
from ballbot.telemetry import Level, NullTelemetry, Telemetry

PLAN_RETRY_S = 0.5  # after a failed plan, try again this much later
GOOD_QUALITY = 0.7  # an unclaimed estimate the images agree with this well is driven on
LOST_TIMEOUT_S = 10.0  # with no pose to drive on this long, mid-route, the goto gives up
STUCK = (FollowStatus.OFF_PATH, FollowStatus.BLOCKED)  # with the ball in the rollers: arrived
BALL_OBSTACLE = "goto_ball"  # the ball's name in the cost map while a plan is searched
STOP = DriveCommand(speed_mps=0.0, steering_rad=0.0)
CHOOSE_EVERY_S = 0.5  # stopped for an obstacle: wait or detour, decided again this often
MAX_DETOURS = 40  # plans round obstacles (not counted as replans) before the goto gives up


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
    watch: ObstacleWatch | None = None  # the stereo obstacles (None: none looked for)
    avoid: AvoidParams = field(default_factory=AvoidParams)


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
        self.phase, self.replans, self.plans = Phase.WAITING, 0, 0
        self.last_command, self._sent_s = STOP, -math.inf
        self._mocap: MocapPose | None = None
        self._follower: PathFollower | None = None
        self._ref: Reference | None = None
        self._arrived_s = self._blocked_since = self._no_pose_since = None  # times (s)
        self._version = 0  # bumped by every plan and every re-bent end: the referee's path id
        self.note = ""  # why it stopped: arrived, or what made it give up
        self._crept = False  # the one straight creep onto a goal the lattice cannot improve on
        self._next_plan_s = -math.inf
        self._ball = None if task.ball is None else np.array(task.ball, dtype=float)
        self._look_at = None if parts.sighter is None else BallLook(parts.sighter)
        self.escapes = 0  # drives out of an obstacle's margin (``escape``)
        self._escaping: Escape | None = None  # the one under way
        self._path: Path | None = None
        self._plan_start: np.ndarray | None = None  # where the path followed was planned from
        self._had_fix = False  # the filter has said it is localized at some time
        self._blind_m = 0.0  # travelled since the last fix without the images agreeing
        self._distance_m: float | None = None
        self._speed_mps = 0.0  # the last measured speed
        self._avoid = None if parts.watch is None else Avoidance(parts.watch, parts.avoid)
        self.detours = 0  # plans round (and waits for) what the cameras saw: not replans
        self._choose_s = -math.inf  # when to decide again between waiting and a detour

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
            if self.parts.watch is not None:
                seen = self.parts.watch.on_frame(event, robot.calibration(), self._pose_now())
                self._watched(event.t_s, seen)
        self._refresh(event.t_s, robot)

    def on_tick(self, now_s: float, robot: RobotCommands) -> None:
        """Keep the watchdog fed."""
        self._refresh(now_s, robot)

    # --- the work ----------------------------------------------------------------------------

    def _pose_now(self, step_m: float = 0.0) -> np.ndarray | None:
        """The pose source's estimate now, if it is to be driven on.

        The filter's while it says it is localized. Otherwise (it keeps tracking where it will
        not claim a fix: standing still, beside a post, along a lone line) its estimate after a
        fix, or from a surveyed start before the first: driven on while the images agree with
        it (quality at least ``GOOD_QUALITY``), else for ``GotoParts.coast_m`` of travel
        (``step_m``: since the last call); past that the car stops until a fix is found
        (docs/control.md says why not sooner).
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
        self._distance_m, self._speed_mps = odometry.distance_m, odometry.speed_mps
        if self.parts.watch is not None:  # forget what has not been seen lately
            self._watched(t_s, self.parts.watch.on_time(t_s))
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
        self._react(t_s, follow, pose)
        self._publish(t_s, follow)
        pickup = self._pickup(t_s, follow)
        speed = follow.speed_mps if self.phase is Phase.DRIVING else 0.0
        self._send(
            t_s,
            robot,
            DriveCommand(speed_mps=speed, steering_rad=follow.steering_rad, pickup=pickup),
        )

    def _react(self, t_s: float, follow: FollowCommand, pose: np.ndarray) -> None:
        """Arrive, replan (off the path, or blocked for long), wait or detour, or go on."""
        status, taken = follow.status, approach.ball_taken(pose, self._ball, self.parts.robot)
        if self._escaping is not None and status in (FollowStatus.ARRIVED, *STUCK):
            self._escaping = self._follower = None  # out, or as far as it goes: plan from here
            return
        if status is FollowStatus.ARRIVED or (taken and status in STUCK):
            self._arrive(t_s)  # off the path or blocked, with the ball in the rollers: taken
            return
        if follow.status is FollowStatus.OFF_PATH:
            self._replan(t_s, follow.status.value)
            return
        if follow.status is not FollowStatus.BLOCKED:
            self._blocked_since = None
            return
        if self._blocked_since is None:
            self._blocked_since, self._choose_s = t_s, t_s
        if self._avoid is not None and self._avoid.blocked_by_seen(
            self._ref, self._follower.progress_m if self._follower else 0.0
        ):
            if t_s >= self._choose_s:  # stopped before something seen: wait, or drive round
                self._choose_s = t_s + CHOOSE_EVERY_S
                assert self._ref is not None and self._follower is not None
                choice, result = self._avoid.when_blocked(
                    self._ref, self._follower.progress_m, lambda: self._search(pose),
                    t_s - self._blocked_since, self.task.cruise_mps,
                )  # fmt: skip
                if choice is Action.DETOUR:
                    self._detour(t_s, choice, result)
        elif t_s - self._blocked_since > 2.0:
            self._replan(t_s, follow.status.value)

    # --- obstacles (``obstacle_watch``: the watch sees, the avoidance decides) -----------

    def _watched(self, t_s: float, changed: bool) -> None:
        """If the map's obstacles ``changed``: plan round one standing on the path now, or...

        ... take a shorter way that one planned round has freed.
        """
        if not changed or self.phase is not Phase.DRIVING or self._follower is None:
            return
        assert self._avoid is not None and self._ref is not None
        action = self._avoid.on_change(self._ref, self._follower.progress_m, t_s)
        if action is not Action.GO:
            self._detour(t_s, action)

    def _detour(self, t_s: float, action: Action, result: PlanResult | None = None) -> None:
        """Plan round what is in the map now (not a replan); for ``SHORTER``, if it is shorter."""
        assert self._avoid is not None and self._ref is not None and self._follower is not None
        pose = self._pose_now()
        if pose is None:
            return
        result = result or self._search(pose)
        if result.path is None or result.path.length_m < 0.05:  # none, or none to drive
            return
        progress = self._follower.progress_m
        if action is Action.SHORTER and not self._avoid.shorter(result.path, self._ref, progress):
            return
        if self._round_obstacles(t_s, action.value):
            self._start(result.path, pose, t_s, self._speed_mps)

    def _round_obstacles(self, t_s: float, what: str) -> bool:
        """Count a plan round (or a wait for) what the cameras saw; False once too many."""
        self.detours += 1
        self.telemetry.text(f"goto: {what} at {t_s:.2f} s, #{self.detours}")
        if self.detours > MAX_DETOURS:
            self._fail(t_s, f"gave up after {MAX_DETOURS} plans round obstacles (the last: {what})")
        return self.detours <= MAX_DETOURS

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
        self.telemetry.text(f"goto: failed at {t_s:.2f} s: {why}", Level.WARN)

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
            if result.failure.kind is FailureKind.START_OCCUPIED and self._escape(pose, odometry):
                return True
            self.telemetry.text(f"goto: no plan: {result.failure.message}", Level.WARN)
            self._next_plan_s = odometry.t_s + PLAN_RETRY_S
            if self._avoid is not None and self._avoid.watch.layer.may_clear():  # a player?
                self._round_obstacles(odometry.t_s, f"waiting: {result.failure.kind.value}")
            else:
                self._replan(odometry.t_s, result.failure.kind.value)
            return False
        assert result.path is not None
        return self._start(result.path, pose, odometry.t_s, odometry.speed_mps)

    def _escape(self, pose: np.ndarray, odometry: Odometry) -> bool:
        """Drive straight out of an obstacle's margin (``escape``); False if there is no way."""
        way = escape(self.parts.planner.graph, pose, self.parts.robot)
        if way is None or self.escapes >= MAX_ESCAPES:
            return False
        self.escapes, self._escaping = self.escapes + 1, way
        self.telemetry.text(f"goto: driving out of a margin at {odometry.t_s:.2f} s")
        self._follow(way.ref, odometry.speed_mps)
        return True

    def _start(self, path: Path, pose: np.ndarray, t_s: float, speed_mps: float) -> bool:
        """Follow a new plan from ``pose``; False if there is nothing to drive."""
        self.plans += 1
        ref = self._reference(path, pose)
        self._ref, self._path, self._plan_start = ref, path, pose
        self._version += 1
        self._blocked_since = self._escaping = None
        if self._avoid is not None:
            self._avoid.planned()
        if ref.length_m < 1e-6:  # already in the goal region: nothing the lattice can improve
            self._settled(t_s, pose)
            return False
        self._follow(ref, speed_mps)
        return True

    def _search(self, pose: np.ndarray) -> PlanResult:
        """The planner's search from ``pose``; a ball is an obstacle for it.

        The plan ends where the straight run-in into the ball starts, so the car's body keeps
        off the ball until then (turning round near it, it pushed it away a metre); the run-in
        is added after, with the ball off the map again.
        """
        planner, costmap = self.parts.planner, self.parts.planner.costmap
        obstacle = approach.ball_obstacle(self._ball)
        if obstacle is None:
            return planner.plan(pose, self._planning_goal())
        costmap.add(BALL_OBSTACLE, obstacle)
        try:
            return planner.plan(pose, self._planning_goal())
        finally:
            costmap.remove(BALL_OBSTACLE)

    def _follow(self, ref: Reference, speed_mps: float) -> None:
        """Drive ``ref`` from here."""
        self.phase, self._ref = Phase.DRIVING, ref
        costmap, way = self.parts.planner.costmap, self._escaping
        free = lambda poses: footprint_free(costmap, poses, self.parts.robot)  # noqa: E731
        self._follower = PathFollower(
            ref,
            self.parts.law,
            self._params,
            start_speed_mps=speed_mps,
            clearance_m=footprint_clearance_m(costmap, ref.poses, self.parts.robot),
            contact_s_m=self._contact_s(ref),
            clear=free if way is None else lambda poses: way.clear(free(poses), poses),
        )
        self.telemetry.line("plan", ref.poses[:, :2])

    def _look(self, frame: StereoFrame, robot: RobotCommands) -> None:
        """On a ball's last metres, the ball where frames show it (``ball_look``): re-bent onto."""
        follower, look, ball = self._follower, self._look_at, self._ball
        if ball is None or follower is None or look is None or self._ref is None:
            return
        pose = self._pose_now()
        if pose is None or follower.segment.reverse:
            return
        remaining_m = self._ref.length_m - follower.progress_m
        measured = look.moved(frame, robot.calibration(), pose, ball, remaining_m)
        if measured is not None:
            self._ball = measured
            assert self._path is not None and self._plan_start is not None
            self._ref = self._reference(self._path, self._plan_start)
            self._version += 1
            follower.retarget(self._ref)
            self.telemetry.line("plan", self._ref.poses[:, :2])

    def _settled(self, t_s: float, pose: np.ndarray) -> None:
        """In the goal region already: arrived, a straight creep onto the goal, or failed.

        The choice is ``approach.settle``'s; the creep is tried once.
        """
        if self.task.goal is None:  # a ball's plan always has its run-in to drive
            self._fail(t_s, "a ball approach with nothing to drive")
            return
        goal = np.array(self.task.goal, dtype=float)
        choice, why = approach.settle(goal, pose, self.task.tolerance_m, self.task.tolerance_rad)
        if choice == "arrive":
            self._arrive(t_s)
        elif choice == "creep" and not self._crept:
            self._crept = True
            self._follow(straight_reference(pose, goal[:2], self.parts.robot.wheelbase_m), 0.0)
        else:
            self._fail(t_s, why)

    def _planning_goal(self) -> Goal:
        return approach.planning_goal(
            self.task.goal, self._ball, self.parts.planner.lattice.headings_rad, self.parts.robot
        )

    def _reference(self, path: Path, pose: np.ndarray) -> Reference:
        return approach_reference(self.task.goal, self._ball, path, pose, self.parts.robot)

    def _goal_pose(self, ref: Reference) -> np.ndarray:
        """Where the rear axle should stop: the task's pose, or the ball's approach pose."""
        if self.task.goal is not None:
            return np.array(self.task.goal, dtype=float)
        return ref.goal_pose

    def _contact_s(self, ref: Reference) -> float | None:
        """Where along the reference the pickup's mouth meets the ball (None: no ball)."""
        return None if self.task.ball is None else contact_s_m(ref, self.parts.robot)

    def _pickup(self, t_s: float, follow: FollowCommand | None = None) -> Pickup:
        """Rollers on for a ball's last metre, and a while after arrival."""
        if self.task.ball is None or self._ref is None:
            return Pickup.OFF
        if self._arrived_s is not None:
            on = t_s - self._arrived_s < self.parts.intake_after_s
        else:
            on = follow is not None and follow.progress_m >= self._ref.length_m - 1.0 - RUN_IN_M
        return Pickup.INTAKE if on else Pickup.OFF

    def _stopped(self, t_s: float) -> DriveCommand:
        steering = self.last_command.steering_rad
        return DriveCommand(speed_mps=0.0, steering_rad=steering, pickup=self._pickup(t_s))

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

"""The ball boy (``[driver] kind = "ball_boy"``): wait off court, fetch, deliver, re-park.

The paper's robot never had this job done end to end (its mission waited for a keypress before
each pickup and each drive). Here a behaviour tree (``ball_boy_tree``) decides, at the task's
rate, over what perception tells it:

- the **match model** (``match_phase``): live or dead play, and the dead balls known, from the
  ball tracks (``ball_watch``) and the players the stereo obstacle watch tracks;
- the **pose** from the particle filter, trusted as a ``goto`` trusts it;
- the link: odometry arriving.

Every drive is a *leg*: a ``GotoDriver`` (plan, follow, avoid players, approach a ball with the
rollers on) made for one goal and dropped when the tree moves on. While play is live, every leg
that starts off the court plans round the court's lines (a keep-out polygon in the cost map),
so the car never drives onto the court during a point; a leg that starts on the court (after a
fetch) plans without it, and if play restarts on the way the tree sends the car off first.

Parked, the car sweeps the court with the pan/tilt mount (``mount``); a point over and
nothing seen after a sweep, it tours viewpoints round the court (``ballbot.mission.viewpoints``)
and looks from each. Times are the HAL clock's; nothing here reads any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from py_trees.common import Status

from ballbot.geometry import Court, Robot, ballbot_robot
from ballbot.hal.messages import (
    DriveCommand,
    Estimator,
    Event,
    Odometry,
    Pickup,
    PoseEstimate,
    StereoFrame,
)
from ballbot.hal.robot import RobotCommands
from ballbot.localization.localizer import Localizer
from ballbot.mission import tour, viewpoints
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.ball_boy_tree import active_branch, build_tree
from ballbot.mission.ball_watch import BallWatch
from ballbot.mission.continuity import Continuity
from ballbot.mission.driver import MissionStatus, Tracking
from ballbot.mission.fetch import Fetch
from ballbot.mission.goto import GotoParts
from ballbot.mission.goto_task import GotoTask
from ballbot.mission.legs import Legs
from ballbot.mission.match_phase import MatchModel, PhaseParams, PlayerMotion, Players
from ballbot.mission.mount import DWELL_S, SCAN_PANS_DEG, Mount
from ballbot.mission.search import Search
from ballbot.telemetry import Level, NullTelemetry, Telemetry

STOP = DriveCommand(speed_mps=0.0, steering_rad=0.0)
LINK_TIMEOUT_S = 0.6  # no odometry this long: the link is in trouble
DELIVERED = "delivered"  # the balls just ejected, in the cost map of the leg away from them
KEEP_OUT_CLEAR_M = 0.3  # a leg keeps off the court if the car starts this far off it
MOVING_MPS = 0.15  # the car is moving (for what its own motion does to the obstacle tracks)
LOST_QUALITY = 0.2  # the filter's estimate this poorly matched, and not localized: lost ...
LOST_AFTER_S = 4.0  # ... for this long
FOUND_QUALITY = 0.5  # lost, it is found again once the images agree this well
HOLD_PANS_DEG = (0.0, 45.0, 90.0, 45.0, 0.0, -45.0, -90.0, -45.0)  # lost: the mount's sweep
EJECT_S, EJECT_GAP_S = 0.5, 1.2  # one EJECT, then the next ball rolls into the pinch
PARK_TOLERANCE = (0.08, math.radians(6.0))  # a leg's arrival tolerance (m, rad) ...
# ... and the delivery's: its balls land within ``viewpoints.DELIVERED_M`` of where an eject
# from the pose itself puts them, and a tighter heading costs a loop on arrival.
DELIVER_TOLERANCE = (0.2, math.radians(20.0))
PARKED_NEAR = (0.3, math.radians(25.0))  # a re-park that stops this near is parked
REPARK_RETRY_S = 3.0  # a re-park that stopped farther is tried again this much later


@dataclass(frozen=True, slots=True, kw_only=True)
class BallBoyParts:
    """What the ball boy is built with (the composition's choices): a goto's parts, the court."""

    goto: GotoParts
    court: Court
    tilt_rad: float
    robot: Robot = field(default_factory=ballbot_robot)
    telemetry: Telemetry | None = None
    balls: BallWatch | None = None  # None: the left camera's sightings, tracked


class BallBoyDriver:
    """The ball boy (see the module docstring); a ``Driver`` and the tree's ``Mission``."""

    def __init__(self, task: BallBoyTask, parts: BallBoyParts, *, start_s: float = 0.0) -> None:
        if parts.goto.localizer is None:
            raise ValueError("the ball boy localizes: it needs the localizer")
        self.task, self.parts = task, parts
        self.telemetry = parts.telemetry or NullTelemetry()
        self.localizer: Localizer = parts.goto.localizer
        params = PhaseParams.of(task)
        self.balls = parts.balls or BallWatch(params.tracker())
        self.match = MatchModel(params, start_s, self._fetchable, self._delivered)
        self.tree = build_tree(self)
        self.legs = Legs(parts.goto, parts.court, self.telemetry)
        self.last_command, self._sent_s, self.now_s = STOP, -math.inf, start_s
        self._tick_s, self._odometry_s, self._lost_since = start_s, start_s, None
        self.continuity = Continuity()  # the filter's answers taken only where the car drove
        self._speed_mps = 0.0  # the last odometry's
        self.carrying = self.delivered = 0
        self.fetch = Fetch(self)
        self._eject_from_s: float | None = None  # at the delivery pose: the first EJECT
        self._parked, self._park_retry_s = False, -math.inf
        self.mount = Mount(parts.tilt_rad)
        self.note, self.branch = "", ""
        self.search = Search(self, tour.plan(parts.court, parts.robot, task.park, SCAN_PANS_DEG))
        self.players = Players.none()
        self._motion = PlayerMotion()

    # --- the Driver Protocol -----------------------------------------------------------------

    def estimates(self) -> dict[Estimator, PoseEstimate]:
        """None of its own (the localizer's come through its wrapper)."""
        return {}

    def tracking(self) -> Tracking | None:
        """The leg's path (None between legs)."""
        return None if self.legs.leg is None else self.legs.leg.goto.tracking()

    def mission(self) -> MissionStatus:
        """What it is doing, for the progress line, telemetry and the referee."""
        target = self.fetch.target
        return MissionStatus(
            phase=self.match.phase(self.now_s).value,
            branch=self.branch,
            target_m=None if target is None else target.position_m.copy(),
            carrying=self.carrying,
            delivered=self.delivered,
            gave_up=self.fetch.gave_up,
            known=len(self.match.known),
            attempts=self.fetch.attempts,
            note=self.note,
        )

    def on_event(self, event: Event, robot: RobotCommands) -> None:
        """Hand the event to the leg; perceive on frames; tick the tree when it is due."""
        self.now_s = event.t_s
        if isinstance(event, Odometry):
            self._odometry_s, self._speed_mps = event.t_s, event.speed_mps
        if self.legs.leg is not None:
            self.legs.leg.goto.on_event(event, robot)
            self.last_command = self.legs.leg.goto.last_command
        if isinstance(event, StereoFrame):
            self._perceive(event, robot)
        self._tick(event.t_s, robot)

    def on_tick(self, now_s: float, robot: RobotCommands) -> None:
        """Tick the tree when due; keep the watchdog fed."""
        self.now_s = now_s
        self._tick(now_s, robot)
        if self.legs.leg is not None:
            self.legs.leg.goto.on_tick(now_s, robot)
            self.last_command = self.legs.leg.goto.last_command
        elif now_s - self._sent_s >= 0.05:
            self._send(now_s, robot, self._own_command(now_s))

    # --- perception --------------------------------------------------------------------------

    def _perceive(self, frame: StereoFrame, robot: RobotCommands) -> None:
        pose = self.pose()
        watch = self.parts.goto.watch
        if watch is not None and self.legs.leg is None:  # a leg's goto runs the watch itself
            watch.on_frame(frame, robot.calibration(), pose)
        if watch is not None:
            moving = abs(self._speed_mps) > MOVING_MPS
            car = None if pose is None else pose[:2]
            court = self.parts.court
            inside = [t for t in watch.tracker.confirmed() if viewpoints.in_play(court, t.centre_m)]
            self.players = self._motion.update(frame.t_s, inside, car, moving)
        shown = self.balls.on_frame(frame, robot.calibration(), pose)
        tracker = self.balls.tracker
        was_live = self.match.live(frame.t_s)
        for ball in self.match.update(
            frame.t_s, tracker.targets(frame.t_s), tracker.stationary(frame.t_s), self.players,
            shown,
        ):  # fmt: skip
            self.say(f"dead ball #{ball.ball_id} at {ball.position_m.round(2).tolist()}")
        if self.match.live(frame.t_s) and not was_live:
            self.say(f"play is live: {self.match.cue}")
        if self.match.live(frame.t_s):  # a new point: a whole lap again after it
            self.search.on_point()

    def pose(self) -> np.ndarray | None:
        """The pose to act on: the filter's, as a goto would trust it.

        None: none yet, or the answer jumped off where the car drove and is not taken yet
        (``continuity``).
        """
        estimate = self.localizer.estimates().get(Estimator.MCL)
        if estimate is None or estimate.pose is None or self.continuity.held:
            return None
        return np.array(estimate.pose)

    def _fetchable(self, xy_m: np.ndarray) -> np.ndarray:
        """Where a dead ball may lie to be fetched: in the fence, off the net, not delivered."""
        return viewpoints.fetchable(self.parts.court, self.task.deliver, xy_m)

    def _delivered(self, xy_m: np.ndarray) -> np.ndarray:
        """Where the delivered balls lie: never play, however their sightings jump."""
        return viewpoints.delivered(self.task.deliver, xy_m)

    # --- the tree's conditions and actions (``ball_boy_tree.Mission``) -------------------------

    def trouble(self) -> str | None:
        """Why the car must hold still: the link quiet, or the fix lost for a while.

        Lost: not localized, and the images agree with the estimate less than ``LOST_QUALITY``
        for ``LOST_AFTER_S``; found again once they agree ``FOUND_QUALITY`` (or it is
        localized). An answer that jumped off where the car drove (``continuity``) holds it at
        once, until it is taken. A fix lost in a fetch's last metre (``Fetch.on_ball``) waits
        for the pickup and its confirmation: that approach steers by the ball's sightings, and
        a hold there (often facing the fence, no line in view) would start the try over and
        over.
        """
        now = self.now_s
        if now - self._odometry_s > LINK_TIMEOUT_S:
            return f"no odometry for {now - self._odometry_s:.1f} s"
        lost = self._lost_since is not None and now - self._lost_since >= LOST_AFTER_S
        estimates = self.localizer.estimates()
        estimate = estimates.get(Estimator.MCL)
        poor = estimate is None or estimate.pose is None
        if not poor and not self._taken(estimate, estimates.get(Estimator.ODOMETRY)):
            if self.fetch.on_ball():
                return None  # the last metre servos on the ball: the pickup first
            return "the pose estimate jumped"
        if not poor and not estimate.localized and estimate.quality is not None:
            poor = estimate.quality < (FOUND_QUALITY if lost else LOST_QUALITY)
        if not poor:
            self._lost_since = None
            return None
        self._lost_since = now if self._lost_since is None else self._lost_since
        if now - self._lost_since < LOST_AFTER_S or self.fetch.on_ball():
            return None  # the last metre of a fetch servos on the ball: the pickup first
        return "localization lost"

    def _taken(self, estimate: PoseEstimate, odometry: PoseEstimate | None) -> bool:
        """Whether the filter's answer is taken (``continuity``); a jump is said once."""
        held = self.continuity.held
        taken = self.continuity.judge(
            estimate.pose, estimate.localized, None if odometry is None else odometry.pose
        )
        if taken and held:
            self.say(
                f"the pose estimate is taken again at {np.round(estimate.pose[:2], 2).tolist()}"
            )
        elif not taken and not held:
            self.say(
                f"the pose estimate jumped to {np.round(estimate.pose[:2], 2).tolist()}, off"
                " where the car drove: holding until it is claimed or comes back"
            )
        return taken

    def hold_step(self) -> Status:
        """Stand still; sweep the mount round and round so the court's lines come into view."""
        self.stop_leg(self.trouble() or "trouble")
        self.mount.sweep(self.now_s, 0.0, HOLD_PANS_DEG, cycle=True)
        return Status.RUNNING

    def must_clear_court(self) -> bool:
        """Play live (or not known dead) with the footprint on the court's lines."""
        pose = self.pose()
        return pose is not None and self.match.live(self.now_s) and self._on_court(pose)

    def clear_step(self) -> Status:
        """Drive to the nearest pose off the court (no keep-out: the car is on it)."""
        pose = self.pose()
        if self.leg_is("clear court"):
            return self.leg_status()
        assert pose is not None
        exit_pose = viewpoints.nearest_exit(self.parts.court, self.parts.robot, pose)
        self.start_leg("clear court", GotoTask(goal=exit_pose, tolerance_m=0.3,
                                                tolerance_rad=math.pi), keep_out=False)  # fmt: skip
        return Status.RUNNING

    def should_deliver(self) -> bool:
        """Balls aboard, and the tube full, no fetchable ball known, or play live."""
        if self.carrying == 0:
            return False
        if self._eject_from_s is not None or self.leg_is("deliver"):
            return True
        return self.carrying >= self.task.max_balls or not self.can_fetch()

    def deliver_step(self) -> Status:
        """To the delivery pose; there, one EJECT per ball, spaced for the next to roll in."""
        now = self.now_s
        if self._eject_from_s is None:
            if not self.leg_is("deliver"):
                task = self.pose_task(self.task.deliver, DELIVER_TOLERANCE)
                self.start_leg("deliver", task)
                return Status.RUNNING
            status = self.leg_status()
            if status is not Status.SUCCESS:
                return status
            self.stop_leg("at the delivery pose")
            self._eject_from_s = now + self.task.deliver_wait_s
            self.say(f"ejecting {self.carrying}")
        if now < self._eject_from_s + self.carrying * (EJECT_S + EJECT_GAP_S):
            return Status.RUNNING
        self.delivered += self.carrying
        self.say(f"delivered {self.carrying}; {self.delivered} in all")
        search = self.search
        search.touring = search.touring or (self.task.tour_after_delivery and not search.searched)
        self.carrying, self._eject_from_s = 0, None
        return Status.SUCCESS

    def can_fetch(self) -> bool:
        """The point over, room aboard, and a ball to fetch (``fetch.Fetch``)."""
        return self.fetch.can_fetch()

    def fetch_step(self) -> Status:
        """One step of the fetch (``fetch.Fetch``)."""
        return self.fetch.step()

    def should_search(self) -> bool:
        """The point over, nothing known, a parked sweep done, not yet searched (``Search``)."""
        return self.search.should_search()

    def search_step(self) -> Status:
        """One step of the tour (``search.Search``)."""
        return self.search.step()

    def park_step(self) -> Status:
        """Back to the parking spot; SUCCESS once there.

        A re-park that fails (farther than ``PARKED_NEAR``) is tried again after
        ``REPARK_RETRY_S``.
        """
        if self._parked:
            return Status.SUCCESS
        if self.leg_is("re-park"):
            status = self.leg_status()
            if status is Status.RUNNING:
                return status
            self.stop_leg("parked")
            if status is Status.FAILURE:
                self._park_retry_s = self.now_s + REPARK_RETRY_S
                return Status.FAILURE
            self._parked = True
            return Status.SUCCESS
        if self.now_s < self._park_retry_s:
            return Status.FAILURE
        self.start_leg("re-park", self.pose_task(self.task.park))
        return Status.RUNNING

    def _near(self, goal: tuple[float, float, float]) -> bool:
        """Whether the car stands within ``PARKED_NEAR`` of ``goal`` (a leg that stopped short)."""
        pose = self.pose()
        return pose is not None and viewpoints.near(pose, goal, *PARKED_NEAR)

    def scan_step(self) -> Status:
        """Parked: look where a ball was last seen, else sweep the court (always RUNNING)."""
        self.mount.parked_sweep(self.now_s, self.pose(), self.match.candidates, self.task.park[2])
        return Status.RUNNING

    def swept(self) -> bool:
        """A whole parked sweep since play was last live, nothing left to look at."""
        swept = self.mount.swept_since(self.now_s, self.match.last_live_s)
        return swept and not self.match.candidates and self.mount.look is None

    def stop_leg(self, why: str, owner: str | None = None) -> None:
        """Drop the leg under way (``owner``'s only, if given).

        A branch preempted (``owner`` given) starts over when it runs again: a fetch from its
        approach, a delivery from its drive (the ejects, if it got that far, again: an EJECT
        with nothing in the pinch does nothing).
        """
        self.legs.stop(why, owner)
        if owner == "fetch":
            self.fetch.reset()
        elif owner == "deliver":
            self._eject_from_s = None
        elif owner == "search":
            self.search.reset()  # the viewpoint's look again, when the tour goes on

    # --- the work ----------------------------------------------------------------------------

    def _tick(self, now_s: float, robot: RobotCommands) -> None:
        if now_s - self._tick_s < 1.0 / self.task.tick_hz - 1e-9:
            return
        self._tick_s = now_s
        self.mount.robot = robot
        self.tree.tick()
        branch = active_branch(self.tree)
        self.branch = branch
        self._publish(now_s)

    def start_leg(self, name: str, task: GotoTask, *, keep_out: bool | None = None) -> None:
        """Start a drive, pan forward; off the court, it plans round it (``legs``)."""
        self._parked = False
        self.mount.left_park()
        if keep_out is None:  # the car near the court: its estimate may be on it (no keep-out)
            pose = self.pose()
            near = pose is not None and viewpoints.footprint_on_court(
                self.parts.court, self.parts.robot, pose, KEEP_OUT_CLEAR_M
            )
            keep_out = not near
        avoid = None
        if self.delivered and self._near(self.task.deliver):  # not over the balls just ejected
            avoid = {DELIVERED: viewpoints.delivered_zone(self.task.deliver)}
        self.legs.start(name, task, keep_out=keep_out, avoid=avoid)

    def leg_is(self, name: str) -> bool:
        """Whether ``name``'s leg is under way."""
        return self.legs.is_(name)

    def leg_status(self) -> Status:
        """The leg's status; a failure is said and the leg dropped.

        A pose leg that gave up near enough its goal (``PARKED_NEAR``: the lattice's goal region
        is coarser than a leg's tolerance) has arrived.
        """
        assert self.legs.leg is not None
        goal = self.legs.leg.goto.task.goal
        status, note = self.legs.status()
        if status is Status.FAILURE and goal is not None and self._near(goal):
            self.say(f"stopped short of the goal, near enough ({note})")
            return Status.SUCCESS
        if status is Status.FAILURE:
            self.say(f"the leg failed: {note}", Level.WARN)
        return status

    def pose_task(
        self, goal: tuple[float, float, float], tolerance: tuple[float, float] = PARK_TOLERANCE
    ) -> GotoTask:
        """A leg to ``goal``, reached within ``tolerance`` (m, rad), at the brief's speed."""
        tolerance_m, tolerance_rad = tolerance
        return GotoTask(
            goal=goal,
            cruise_mps=self.task.cruise_mps,
            tolerance_m=tolerance_m,
            tolerance_rad=tolerance_rad,
            max_replans=8,
        )

    def _on_court(self, pose: np.ndarray) -> bool:
        return viewpoints.footprint_on_court(self.parts.court, self.parts.robot, pose)

    def sweep_mount(
        self, since_s: float, pans_deg: tuple[float, ...], dwell_s: float = DWELL_S
    ) -> bool:
        """Point the mount at ``pans_deg`` in turn from ``since_s``; True once all were held."""
        return self.mount.sweep(self.now_s, since_s, pans_deg, dwell_s=dwell_s)

    def point_mount(self, pan_rad: float) -> None:
        """Pan the mount to ``pan_rad`` (at the brief's tilt), if not there already."""
        self.mount.point(pan_rad)

    def _own_command(self, now_s: float) -> DriveCommand:
        """Between legs: standing still; at the delivery pose, an EJECT pulse per ball."""
        pickup = Pickup.OFF
        if self._eject_from_s is not None and now_s >= self._eject_from_s:
            period = EJECT_S + EJECT_GAP_S
            k, into = divmod(now_s - self._eject_from_s, period)
            if k < self.carrying and into < EJECT_S:
                pickup = Pickup.EJECT
        return replace(STOP, pickup=pickup)

    def _send(self, t_s: float, robot: RobotCommands, cmd: DriveCommand) -> None:
        self._sent_s = t_s
        self.last_command = robot.send_drive(cmd)

    def say(self, message: str, level: Level = Level.INFO) -> None:
        """Note a decision, for the log panel and the mission's status."""
        self.note = message
        self.telemetry.set_time(self.now_s)
        self.telemetry.text(f"ball boy: {message}", level)

    def _publish(self, now_s: float) -> None:
        """The match phase, the branch, the balls it tracks and knows, the target."""
        if isinstance(self.telemetry, NullTelemetry):
            return
        t = self.telemetry
        t.set_time(now_s)
        t.state("mission/phase", self.match.phase(now_s).value)
        t.state("mission/branch", self.branch or "-")
        t.scalar("mission/live_flag", float(self.match.live(now_s)))
        t.scalar("mission/carrying_count", float(self.carrying))
        t.scalar("mission/known_count", float(len(self.match.known)))
        tracks = [track.position_m for track in self.balls.tracker.targets(now_s)]
        t.balls("tracked", np.array(tracks).reshape(-1, 2))
        known = [b.position_m for b in self.match.known]
        t.outlines("mission/known", [viewpoints.mark(p) for p in known])

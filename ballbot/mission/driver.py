"""The stack's seam: the Driver interface and the one event loop that runs it against a Robot.

Everything the stack does on a robot is a ``Driver``: it is handed each HAL event in time order
and the robot to command, and it says what it last commanded and where it believes it is. The
loop (``run_driver``) pulls events from any ``Robot`` (the twin's, the serial base controller
with its cameras, a replayed log) and feeds them to the driver until told to stop. Callers add
what they need around it through ``LoopHooks``: the twin samples ground truth, kidnaps the robot
and prints progress; the robot's runtime records and watches for Ctrl-C. Nothing in here reads
a clock but the robot's.

Drivers are built from a ``Brief`` (``ballbot.mission.brief``) by the composition code
(``ballbot.cli.compose``): the scripted driver now; a path follower, a ``goto`` and the ball
boy plug in the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import (
    DriveCommand,
    Estimator,
    Event,
    MountCommand,
    Odometry,
    PoseEstimate,
    StereoFrame,
)
from ballbot.hal.robot import CommandLimits, Robot, RobotCommands


@dataclass(frozen=True, slots=True, kw_only=True)
class Tracking:
    """What a path-following driver is doing: the path it tracks and how far it got.

    Produced on request (``Driver.tracking``) for whoever runs the stack: the twin's referee
    measures the true car against it, telemetry draws it. Never read back by the stack.

    Attributes:
        path_id: which plan (a new one each time the driver plans or replans).
        poses: (K, 3) the rear axle's reference poses (x_m, y_m, theta_rad).
        reverse: (K,) whether each sample is driven backwards.
        front: (K, 2) the front axle's trace (the forward parts' reference, Stanley's).
        goal_pose: (3,) where the rear axle should stop.
        status: the follower's (``ballbot.control.follower.FollowStatus`` values), or
            ``waiting`` / ``failed``.
        arrived: whether it has arrived (and stays).
        ball_m: (2,) the ball it drives into, where it believes the ball is (None: a pose goal);
            the goal pose is the car's with that ball in its rollers' pinch.
        note: why it stopped (arrived, or what made it give up), in words; "" while driving.
    """

    path_id: int
    poses: np.ndarray
    reverse: np.ndarray
    front: np.ndarray
    goal_pose: np.ndarray
    status: str
    arrived: bool
    ball_m: np.ndarray | None = None
    note: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionStatus:
    """What a mission driver (the ball boy) is doing and has done, in its own words.

    Produced on request (``mission_status``) for whoever runs the stack: the progress line,
    telemetry, and the referee's ``gave_up``. Never read back by the stack.

    Attributes:
        phase: the match as the robot reads it (``live``, ``dead``, ``unknown``).
        branch: the behaviour tree's active branch (``safety``, ``wait``, ``fetch``, ...).
        target_m: (2,) the ball it is after, where it believes it is (None: none).
        carrying: balls it believes are in its pickup.
        delivered: balls it has ejected at the delivery pose.
        gave_up: balls it gave up on (after its retries).
        known: dead balls it knows of and has not fetched.
        attempts: pickups it has tried (each approach into a ball).
        note: its last decision, in words.
    """

    phase: str
    branch: str
    target_m: np.ndarray | None = None
    carrying: int = 0
    delivered: int = 0
    gave_up: int = 0
    known: int = 0
    attempts: int = 0
    note: str = ""


def mission_status(driver: object) -> MissionStatus | None:
    """A driver's mission status, if it runs a mission (offers ``mission()``), else None."""
    mission = getattr(driver, "mission", None)
    return mission() if callable(mission) else None


class Driver(Protocol):
    """The stack's side of a run: reacts to each event by commanding the robot."""

    def on_event(self, event: Event, robot: RobotCommands) -> None:
        """Handle one event (odometry or a stereo frame), commanding ``robot`` as it sees fit.

        Called for every event, in time order, from the loop's thread. The loop hands the
        robot's commands, clock, limits and calibration, nothing else (no events, no backend
        behind them). Expected trouble (a lost fix, a dropped frame) is handled here, never
        raised.
        """
        ...

    def on_tick(self, now_s: float, robot: RobotCommands) -> None:
        """The loop's own clock: called after every poll, whether or not an event came.

        A driver refreshes its drive command here (and on events) at least every 250 ms, or
        the base controller's watchdog stops the car: a lossy link drops odometry, and a
        driver that commanded only on odometry would starve the car of commands too.
        """
        ...

    @property
    def last_command(self) -> DriveCommand:
        """The last drive command it sent, as the robot applied it (after limits)."""
        ...

    def estimates(self) -> dict[Estimator, PoseEstimate]:
        """What the driver's pose estimators believe now (empty if it does not localize)."""
        ...

    def tracking(self) -> Tracking | None:
        """The path it follows now and how far it got (None: it follows none)."""
        ...


class CommandPort:
    """A robot as a driver sees it: the ``RobotCommands`` of the robot behind, and no more.

    So a driver cannot pull events out of the loop, close the robot, or reach through a
    backend to what only the twin knows (a ``SimRobot``'s world).
    """

    __slots__ = ("_robot",)

    def __init__(self, robot: Robot) -> None:
        self._robot = robot

    @property
    def limits(self) -> CommandLimits:
        """The robot's command limits."""
        return self._robot.limits

    def now_s(self) -> float:
        """The robot's clock."""
        return self._robot.now_s()

    def calibration(self) -> RigCalibration:
        """The robot's rig calibration."""
        return self._robot.calibration()

    def send_drive(self, cmd: DriveCommand) -> DriveCommand:
        """Send a drive command; what was applied."""
        return self._robot.send_drive(cmd)

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """Send a mount setpoint; what was applied."""
        return self._robot.send_mount(cmd)


class LoopHooks:
    """What a caller adds around the loop; every hook does nothing unless overridden.

    The hooks run on the loop's thread, between polls: they may move the world (the twin's
    referee kidnaps the robot in ``before_poll``) but never hand anything to the driver.
    """

    def before_poll(self, now_s: float) -> None:
        """Before each wait for an event, at the robot's time ``now_s``."""

    def after_event(self, event: Event) -> None:
        """After the driver has handled ``event``."""

    def after_poll(self, now_s: float) -> None:
        """After each wait, whether or not an event came, at the robot's time ``now_s``."""


@dataclass(frozen=True, slots=True, kw_only=True)
class LoopResult:
    """What the loop saw: odometry and stereo frames, and the robot's time when it stopped."""

    odometry: int
    frames: int
    end_s: float


def run_driver(
    robot: Robot,
    driver: Driver,
    *,
    poll_s: float,
    until_s: float | None = None,
    should_stop: Callable[[], bool] | None = None,
    hooks: LoopHooks | None = None,
) -> LoopResult:
    """Feed ``robot``'s events to ``driver`` until ``until_s`` or until ``should_stop()``.

    After every poll (an event or none) the driver's ``on_tick`` runs on the robot's clock.

    Args:
        robot: any backend of the Robot Protocol.
        driver: the stack; it is handed the robot's ``CommandPort``.
        poll_s: the longest wait for an event (HAL-clock seconds); the hooks run at least this
            often. Waits are cut short so as not to pass ``until_s``.
        until_s: stop once the robot's clock reaches it (None: no end).
        should_stop: asked before each wait (a signal, a mission that is done).
        hooks: the caller's additions.

    Returns:
        The events seen and the time it stopped. The robot is left open: closing it is the
        caller's (it may have more to read from it, such as link counters).
    """
    if not (poll_s > 0.0 and math.isfinite(poll_s)):
        raise ValueError(f"poll_s must be positive and finite, got {poll_s!r}")
    if until_s is not None and not math.isfinite(until_s):
        raise ValueError(f"until_s must be finite (None: no end), got {until_s!r}")
    hooks = hooks or LoopHooks()
    port = CommandPort(robot)
    odometry = frames = 0
    while True:
        now_s = robot.now_s()
        if until_s is not None and now_s >= until_s - 1e-9:
            break
        if should_stop is not None and should_stop():
            break
        hooks.before_poll(now_s)
        wait_s = poll_s if until_s is None else min(poll_s, until_s - now_s)
        event = robot.next_event(wait_s)
        if event is not None:
            if isinstance(event, Odometry):
                odometry += 1
            elif isinstance(event, StereoFrame):
                frames += 1
            driver.on_event(event, port)
            hooks.after_event(event)
        now_s = robot.now_s()
        driver.on_tick(now_s, port)
        hooks.after_poll(now_s)
    return LoopResult(odometry=odometry, frames=frames, end_s=robot.now_s())

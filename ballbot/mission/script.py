"""The scripted driver: an open-loop sequence of held commands (``[driver] kind = "script"``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

from ballbot.hal.messages import (
    DriveCommand,
    Event,
    MountCommand,
    Pickup,
    PoseEstimate,
    StereoFrame,
)
from ballbot.hal.robot import RobotCommands
from ballbot.telemetry import NullTelemetry, Telemetry

STOP = DriveCommand(speed_mps=0.0, steering_rad=0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class ScriptStep:
    """One step of an open-loop script: hold a command for a duration."""

    duration_s: float
    speed_mps: float
    steering_rad: float
    pickup: Pickup
    mount_rad: tuple[float, float] | None  # (pan_rad, tilt_rad), or None to leave it

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"a script step lasts a positive time, got {self.duration_s!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class ScriptTask:
    """The stack's task when it is told to play a script: these steps, in order."""

    kind: ClassVar[str] = "script"
    steps: tuple[ScriptStep, ...]


class ScriptedDriver:
    """Plays script steps in order on the stack's own clock.

    The drive command is sent when a step begins and refreshed every ``refresh_s`` on every
    event and loop tick, whatever arrives, so a link that loses odometry does not also starve
    the car of commands: every 20 ms by default, a dozen chances in each of the firmware's
    250 ms watchdog windows, of which a link corrupting 2% of its bytes loses a few. A step's
    mount setpoint is sent when the step begins, and again every ``mount_refresh_s`` until a
    camera frame shows the mount within ``mount_tolerance_rad`` of it (a lost setpoint would
    leave the cameras looking elsewhere for the rest of the script). After the last step the
    driver keeps commanding a stop. Each step's start is a line in ``telemetry``'s log.
    """

    def __init__(
        self,
        steps: Sequence[ScriptStep],
        *,
        start_s: float = 0.0,
        refresh_s: float = 0.02,
        mount_refresh_s: float = 0.1,
        mount_tolerance_rad: float = math.radians(1.0),
        telemetry: Telemetry | None = None,
    ) -> None:
        if not math.isfinite(start_s):
            raise ValueError(f"a script starts at a finite time, got {start_s!r}")
        if not (math.isfinite(refresh_s) and 0.0 < refresh_s <= 0.2):
            raise ValueError(f"refresh_s must be in (0, 0.2] s, got {refresh_s!r}")
        if not (math.isfinite(mount_refresh_s) and mount_refresh_s > 0.0):
            raise ValueError(f"mount_refresh_s must be a positive time, got {mount_refresh_s!r}")
        if not (math.isfinite(mount_tolerance_rad) and mount_tolerance_rad > 0.0):
            raise ValueError(f"mount_tolerance_rad must be positive, got {mount_tolerance_rad!r}")
        self._refresh_s = refresh_s
        self.telemetry = telemetry or NullTelemetry()
        self._mount_refresh_s = mount_refresh_s
        self._mount_tolerance_rad = mount_tolerance_rad
        self._mount: MountCommand | None = None  # the setpoint in force, until a frame shows it
        self._mount_sent_s = -math.inf
        self._sent_s = -math.inf
        self._steps = tuple(steps)
        self._start_s = start_s
        ends, total = [], 0.0
        for step in self._steps:
            total += step.duration_s
            ends.append(total)
        self._ends_s = tuple(ends)
        self._current = -1
        self.last_command = STOP

    @property
    def duration_s(self) -> float:
        """Length of the whole script."""
        return self._ends_s[-1] if self._ends_s else 0.0

    def step_index(self, now_s: float) -> int | None:
        """Index of the step in force at ``now_s``, or None before the start and after the end."""
        elapsed = now_s - self._start_s
        if elapsed < 0.0:
            return None
        for index, end in enumerate(self._ends_s):
            if elapsed < end - 1e-9:
                return index
        return None

    def command_at(self, now_s: float) -> DriveCommand:
        """The drive command the script holds at ``now_s``."""
        index = self.step_index(now_s)
        if index is None:
            return STOP
        step = self._steps[index]
        return DriveCommand(
            speed_mps=step.speed_mps, steering_rad=step.steering_rad, pickup=step.pickup
        )

    def estimates(self) -> dict[str, PoseEstimate]:
        """A script knows nothing of where it is."""
        return {}

    def tracking(self) -> None:
        """A script follows no path."""
        return None

    def on_event(self, event: Event, robot: RobotCommands) -> None:
        """Refresh the drive command (at the event's time); a frame shows where the mount is."""
        if isinstance(event, StereoFrame) and self._mount is not None:
            tolerance = self._mount_tolerance_rad
            there = (
                abs(event.pan_rad - self._mount.pan_rad) <= tolerance
                and abs(event.tilt_rad - self._mount.tilt_rad) <= tolerance
            )
            if there:
                self._mount = None
        self._refresh(event.t_s, robot)

    def on_tick(self, now_s: float, robot: RobotCommands) -> None:
        """Refresh the drive command (on the loop's clock)."""
        self._refresh(now_s, robot)

    def _announce(self, now_s: float, index: int | None) -> None:
        """Say in the log which step begins (or that the script is over)."""
        self.telemetry.set_time(now_s)
        if index is None:
            if now_s >= self._start_s:
                self.telemetry.text(f"script: done at {now_s:.2f} s, stopped")
            return
        step = self._steps[index]
        self.telemetry.text(
            f"script: step {index + 1}/{len(self._steps)} at {now_s:.2f} s: "
            f"{step.speed_mps:+.2f} m/s, steering {math.degrees(step.steering_rad):+.0f} deg, "
            f"pickup {step.pickup.name.lower()} for {step.duration_s:g} s"
        )

    def _refresh(self, now_s: float, robot: RobotCommands) -> None:
        """Send a new step's mount setpoint and command; repeat either when it is due."""
        index = self.step_index(now_s)
        new_step = index != self._current
        if new_step:
            self._current = index
            self._announce(now_s, index)
            mount = None if index is None else self._steps[index].mount_rad
            if mount is not None:
                self._mount = MountCommand(pan_rad=mount[0], tilt_rad=mount[1])
                self._mount_sent_s = -math.inf
        if self._mount is not None and now_s - self._mount_sent_s >= self._mount_refresh_s - 1e-9:
            self._mount_sent_s = now_s
            self._mount = robot.send_mount(self._mount)  # what the robot applies (its limits)
        if new_step or now_s - self._sent_s >= self._refresh_s - 1e-9:
            self._sent_s = now_s
            self.last_command = robot.send_drive(self.command_at(now_s))

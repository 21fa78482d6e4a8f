"""Recording the stack as it runs: a driver that writes down what it is handed and what it sends.

``RecordingDriver`` wraps the stack's driver. Everything the stack consumes passes through it:
each event, each tick of the loop's clock, the robot's calibration and limits; and everything
it sends: each command, with what the robot applied. After each stereo frame it writes what the
stack believes (its estimates) and, for a mission, its status. The loop, the robot and the
driver inside are unchanged, so the same wrapper records in the twin and on the robot, and a
replay (``ballbot.mission.replay``) can hand the same things to a fresh stack and compare what
it sends. ``recording_factory`` also writes what the stack was made from (the Brief, the
generator's state) before the driver is built.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import (
    DriveCommand,
    Estimator,
    Event,
    MountCommand,
    PoseEstimate,
    StereoFrame,
)
from ballbot.hal.robot import CommandLimits, RobotCommands
from ballbot.mission.brief import Brief
from ballbot.mission.driver import Driver, MissionStatus, Tracking, mission_status
from ballbot.telemetry.run_log import RunRecorder


class _RecordingPort:
    """The robot as the wrapped driver sees it: every command it sends is recorded."""

    __slots__ = ("_owner", "_robot")

    def __init__(self, owner: RecordingDriver, robot: RobotCommands) -> None:
        self._owner, self._robot = owner, robot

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
        """Send, then record what was sent and applied."""
        applied = self._robot.send_drive(cmd)
        owner = self._owner
        owner.recorder.drive(self._robot.now_s(), owner.poll, cmd, applied)
        return applied

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """Send, then record what was sent and applied."""
        applied = self._robot.send_mount(cmd)
        owner = self._owner
        owner.recorder.mount(self._robot.now_s(), owner.poll, cmd, applied)
        return applied


class RecordingDriver:
    """A driver that records the wrapped one's inputs and outputs.

    It owns no file: the caller closes the recorder.

    Args:
        driver: the stack's driver.
        recorder: where it goes.
    """

    def __init__(self, driver: Driver, recorder: RunRecorder) -> None:
        self.driver, self.recorder = driver, recorder
        self.poll = 0  # the loop's polls so far: one ``on_tick`` each
        self._port: _RecordingPort | None = None

    def _port_for(self, robot: RobotCommands) -> _RecordingPort:
        if self._port is None:
            self.recorder.rig(robot.now_s(), robot.calibration(), robot.limits)
            self._port = _RecordingPort(self, robot)
        return self._port

    @property
    def last_command(self) -> DriveCommand:
        """The wrapped driver's."""
        return self.driver.last_command

    def on_event(self, event: Event, robot: RobotCommands) -> None:
        """Record the event, hand it on; after a frame, record what the stack believes."""
        port = self._port_for(robot)
        self.recorder.event(event)
        self.driver.on_event(event, port)
        if isinstance(event, StereoFrame):
            self.recorder.estimates(event.t_s, self.driver.estimates())
            status = mission_status(self.driver)
            if status is not None:
                self.recorder.mission(event.t_s, status)

    def on_tick(self, now_s: float, robot: RobotCommands) -> None:
        """Record the clock the stack is handed, hand it on; the poll ends here."""
        port = self._port_for(robot)
        self.recorder.tick(now_s, self.poll)
        self.driver.on_tick(now_s, port)
        self.poll += 1

    def estimates(self) -> dict[Estimator, PoseEstimate]:
        """The wrapped driver's."""
        return self.driver.estimates()

    def tracking(self) -> Tracking | None:
        """The wrapped driver's."""
        return self.driver.tracking()

    def mission(self) -> MissionStatus | None:
        """The wrapped driver's (None: it runs no mission)."""
        return mission_status(self.driver)


def recording_factory(
    make: Callable[[Brief, np.random.Generator], Driver],
    recorder: RunRecorder,
    *,
    source: str,
    stack: dict[str, Any],
) -> Callable[[Brief, np.random.Generator], Driver]:
    """``make``, recording what each driver is made from, and the driver it makes.

    Args:
        make: builds the stack's driver from a brief and a generator.
        recorder: where it goes.
        source: where the run happens (``sim``, ``robot``), for people.
        stack: how ``make`` builds it besides the brief and the generator (the composition's
            keyword arguments: ``start_s``, ...), for the replay to do the same.
    """

    def recorded(brief: Brief, rng: np.random.Generator) -> Driver:
        recorder.run(
            source=source,
            start_s=float(stack.get("start_s", 0.0)),
            brief=brief,
            rng_state=rng.bit_generator.state,  # before the stack draws its first particle
            stack=stack,
        )
        return RecordingDriver(make(brief, rng), recorder)

    return recorded

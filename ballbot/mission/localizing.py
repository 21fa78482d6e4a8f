"""A driver that localizes as it goes: any driver's commands, the localizer listening in."""

from __future__ import annotations

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import DriveCommand, Estimator, Event, PoseEstimate
from ballbot.hal.robot import RobotCommands
from ballbot.localization.localizer import Localizer
from ballbot.mission.driver import Driver, MissionStatus, Tracking, mission_status


class LocalizingDriver:
    """Feeds every event to the localizer first, then to the wrapped driver.

    Args:
        driver: what commands the robot (its own estimates, if any, are replaced).
        localizer: what listens.
    """

    def __init__(self, driver: Driver, localizer: Localizer) -> None:
        self.driver = driver
        self.localizer = localizer
        self._calibration: RigCalibration | None = None

    @property
    def last_command(self) -> DriveCommand:
        """The wrapped driver's."""
        return self.driver.last_command

    def on_event(self, event: Event, robot: RobotCommands) -> None:
        """Localize, then command."""
        if self._calibration is None:
            self._calibration = robot.calibration()
        self.localizer.on_event(event, self._calibration)
        self.driver.on_event(event, robot)

    def on_tick(self, now_s: float, robot: RobotCommands) -> None:
        """The wrapped driver's clock."""
        self.driver.on_tick(now_s, robot)

    def estimates(self) -> dict[Estimator, PoseEstimate]:
        """The localizer's."""
        return self.localizer.estimates()

    def tracking(self) -> Tracking | None:
        """The wrapped driver's."""
        return self.driver.tracking()

    def mission(self) -> MissionStatus | None:
        """The wrapped driver's (None: it runs no mission)."""
        return mission_status(self.driver)

"""A driver that localizes as it goes: any driver's commands, the localizer listening in."""

from __future__ import annotations

from typing import Any, Protocol

from ballbot.hal.messages import Event, PoseEstimate
from ballbot.hal.robot import Robot
from ballbot.localization.localizer import Localizer


class CommandingDriver(Protocol):
    """What is wrapped: something that commands the robot on events."""

    last_command: Any

    def on_event(self, event: Event, robot: Robot) -> None:
        """Handle one event."""
        ...


class LocalizingDriver:
    """Feeds every event to the localizer first, then to the wrapped driver."""

    def __init__(self, driver: CommandingDriver, localizer: Localizer) -> None:
        self.driver = driver
        self.localizer = localizer
        self._calibration = None

    @property
    def last_command(self) -> Any:
        """The wrapped driver's."""
        return self.driver.last_command

    def on_event(self, event: Event, robot: Robot) -> None:
        """Localize, then command."""
        if self._calibration is None:
            self._calibration = robot.calibration()
        self.localizer.on_event(event, self._calibration)
        self.driver.on_event(event, robot)

    def estimates(self) -> dict[str, PoseEstimate]:
        """The localizer's."""
        return self.localizer.estimates()

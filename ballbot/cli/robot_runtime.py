"""The robot's runtime: the config's devices assembled into a Robot, the stack run on it.

``run_robot`` opens the rig's calibration and the two cameras (``StereoCapture``), then the
base controller's serial link (``SerialRobot``, with the cameras as its rig), makes the stack's
driver from the config's Brief with the composition's ``make_driver`` (the twin's and a
replay's), and runs it in the stack's one loop (``run_driver``) on the wall clock, recording
it if asked (``--record``, as ``sim run``). The mount is sent the Brief's setpoint first; each
stereo frame carries the last setpoint sent (the servos report none).

SIGINT (Ctrl-C) and SIGTERM (systemd's stop) ask the loop to stop; a second SIGINT interrupts
at once. However the loop ends, the car is sent a stop (``SerialRobot.close``: a zero drive),
the port, the cameras and the recording are closed. Under systemd (``Type=notify``) it says
READY=1 once the link is up and the stack made, feeds the watchdog from the loop, and says
STOPPING=1 on the way out (``systemd_notify``).
"""

from __future__ import annotations

import contextlib
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from ballbot.cli.compose import make_driver
from ballbot.cli.record import recorded
from ballbot.cli.robot_config import CamerasConfig, RobotConfig
from ballbot.cli.systemd_notify import SystemdNotifier
from ballbot.hal.calibration_file import load_rig_calibration
from ballbot.hal.clock import WallClock
from ballbot.hal.messages import MountCommand
from ballbot.hal.robot import Clock
from ballbot.hal.serial_robot import LinkStats, SerialRobot
from ballbot.hal.stereo_capture import StereoCapture, open_camera
from ballbot.mission.brief import Brief
from ballbot.mission.driver import Driver, LoopHooks, mission_status, run_driver

POLL_S = 0.02  # the loop's longest wait: the firmware's odometry period
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """While entered, SIGINT and SIGTERM ask the loop to stop instead of killing the process.

    A second SIGINT raises KeyboardInterrupt at once (a loop that does not stop). Leaving puts
    the previous handlers back.
    """

    def __init__(self) -> None:
        self.received: str | None = None  # the first signal's name
        self._previous: dict[int, Any] = {}

    def requested(self) -> bool:
        """Whether a stop was asked for."""
        return self.received is not None

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        del frame
        if self.received is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.received = self.received or signal.Signals(signum).name

    def __enter__(self) -> StopSignals:
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()


def open_rig(
    config: CamerasConfig, clock: Clock, mount_rad: Callable[[], tuple[float, float]]
) -> StereoCapture:
    """The two cameras and their calibration as the robot's rig.

    Raises:
        ConfigError: the calibration file is missing or invalid.
        CameraNotFound: a camera is not there or cannot be opened.
        CameraModeRefused: a camera refuses the mode, or the calibration is for another size.
    """
    calibration = load_rig_calibration(config.calibration)
    with contextlib.ExitStack() as opened:
        cameras = []
        for side, spec in (("left", config.left), ("right", config.right)):
            camera = open_camera(side, spec, config.mode, clock)
            opened.callback(camera.close)
            cameras.append(camera)
        rig = StereoCapture(
            (cameras[0], cameras[1]),
            calibration,
            clock,
            pairing=config.pairing(),
            mount_rad=mount_rad,
        )
        opened.pop_all()  # the rig owns them now
    return rig


@contextlib.contextmanager
def opened_robot(config: RobotConfig, clock: WallClock) -> Iterator[SerialRobot]:
    """The cameras, then the base linked over its port; closed (the car stopped) on leaving."""
    robot: SerialRobot | None = None

    def mount_now() -> tuple[float, float]:
        return robot.mount_rad if robot is not None else config.brief.mount_rad

    rig = open_rig(config.cameras, clock, mount_now)
    try:
        robot = SerialRobot(config.base, clock=clock, camera_rig=rig)
    except BaseException:
        rig.close()
        raise
    try:
        yield robot
    finally:
        robot.close()  # a zero drive first, then the port and the cameras


class RuntimeHooks(LoopHooks):
    """The runtime's additions to the loop: the watchdog; a line when the driver's state changes."""

    def __init__(
        self, notifier: SystemdNotifier, driver: Driver, start_s: float, say: Callable[[str], None]
    ) -> None:
        self._notifier, self._driver, self._start_s, self._say = notifier, driver, start_s, say
        self._state: str | None = None

    def after_poll(self, now_s: float) -> None:
        """Feed the watchdog; say what the driver is doing when it changes."""
        self._notifier.feed_watchdog(now_s)
        state = driver_state(self._driver)
        if state is not None and state != self._state:
            self._state = state
            self._say(f"{now_s - self._start_s:7.2f} s  {state}")


def driver_state(driver: Driver) -> str | None:
    """What a driver is doing, in a few words: its mission's branch or its path's status."""
    status = mission_status(driver)
    if status is not None:
        return f"{status.branch} ({status.phase}): {status.note}" if status.note else status.branch
    tracking = driver.tracking()
    if tracking is None:
        return None
    return f"{tracking.status}: {tracking.note}" if tracking.note else tracking.status


@dataclass(frozen=True, slots=True, kw_only=True)
class RunSummary:
    """What a run of the robot did: its events, its time, why it stopped, the link's counters."""

    odometry: int
    frames: int
    duration_s: float
    stopped_by: str
    link: LinkStats
    notified: dict[str, int]


def _stack_factory(config: RobotConfig, start_s: float) -> tuple[Callable[..., Driver], dict]:
    """The driver factory of the composition, and its options (recorded for a replay)."""
    stack: dict[str, float] = {"start_s": start_s}
    if config.planner_timeout_s is not None:
        stack["planner_timeout_s"] = config.planner_timeout_s

    def factory(brief: Brief, rng: np.random.Generator) -> Driver:
        return make_driver(brief, rng, start_s=start_s, planner_timeout_s=config.planner_timeout_s)

    return factory, stack


def run_robot(
    config: RobotConfig,
    *,
    record_path: Path | None,
    compression: str,
    duration_s: float | None = None,
    notifier: SystemdNotifier | None = None,
    say: Callable[[str], None] = print,
) -> RunSummary:
    """Run the config's stack on the robot until a signal (or ``duration_s``); then stop it.

    Raises:
        ConfigError: the calibration file is missing or invalid.
        CameraError: a camera is missing, busy or refuses the mode, or the calibration does
            not match the cameras' size.
        SerialLinkError: the port is missing or busy, or the base controller does not answer.
        SettingError: the brief names a driver that cannot be made.
        CliError: the recording cannot be written.
    """
    notifier = notifier or SystemdNotifier(None)
    clock = WallClock()
    brief = config.brief
    with StopSignals() as stop, contextlib.ExitStack() as closing:
        robot = closing.enter_context(opened_robot(config, clock))
        say(f"base      {config.base.port} linked ({config.base.baud} baud)")
        cameras = config.cameras
        say(f"cameras   {cameras.left}, {cameras.right}: {cameras.mode.said()}")
        robot.send_mount(MountCommand(pan_rad=brief.mount_rad[0], tilt_rad=brief.mount_rad[1]))
        start_s = clock.now_s()
        factory, stack = _stack_factory(config, start_s)
        factory, recorder = recorded(factory, record_path, compression, source="robot", stack=stack)
        if recorder is not None:
            closing.callback(recorder.close)  # what was written stays readable
            say(f"recording {record_path}")
        driver = factory(brief, np.random.default_rng(config.seed))
        say(f"driver    {brief.task.kind}: Ctrl-C or SIGTERM stops the car")
        notifier.notify("READY=1")
        closing.callback(notifier.notify, "STOPPING=1")  # first thing on the way out
        seen = run_driver(
            robot,
            driver,
            poll_s=POLL_S,
            until_s=None if duration_s is None else start_s + duration_s,
            should_stop=stop.requested,
            hooks=RuntimeHooks(notifier, driver, start_s, say),
        )
        stats = robot.stats
    notifier.close()
    return RunSummary(
        odometry=seen.odometry,
        frames=seen.frames,
        duration_s=seen.end_s - start_s,
        stopped_by=stop.received or "the duration",
        link=stats,
        notified=dict(notifier.sent),
    )


def default_record_path(config: RobotConfig) -> Path | None:
    """A new file in the config's record folder, named by the local time (None: no folder)."""
    folder = config.record.folder
    if folder is None:
        return None
    return folder / time.strftime("run-%Y%m%d-%H%M%S.mcap")

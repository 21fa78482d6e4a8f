"""The robot's config (``ballbot robot run | check CONFIG.toml``), loaded strictly.

TOML in, a frozen ``RobotConfig`` out. An unknown or misspelt key, a wrong type, a missing
required key or a value out of range is a ConfigError naming the file and the dotted key
(``ballbot.config``), as for scenario files. What the stack is told is read by the same
readers as a scenario's (``ballbot.scenario.briefing``, ``ballbot.scenario.tasks``): the
``[court]`` surface, the ``[robot]`` prior and mount, ``[localization]``, the ``[driver]``
(``goto``, ``ball_boy`` or ``script``). The ball boy's parking spot is its ``[driver] park``,
said once: it is also where the parked prior puts the robot at start.

Paths to files (the calibration, cameras played from files, the record folder) are relative to
the config's folder; ``/dev/...`` names a device. The format is documented in docs/deploy.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from ballbot.config import ConfigError, Table
from ballbot.hal.protocol import MAX_BAUD, MIN_BAUD
from ballbot.hal.serial_robot import SerialRobotConfig
from ballbot.hal.stereo_capture import CameraMode, is_device
from ballbot.hal.stereo_pairing import PairingParams
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.brief import Brief
from ballbot.mission.goto_task import GotoTask, PoseSource
from ballbot.scenario.briefing import read_localization, read_start_told, read_surface
from ballbot.scenario.loader import read_toml_file
from ballbot.scenario.tasks import read_task
from ballbot.telemetry.run_log import COMPRESSIONS

MAX_ROBOT_CONFIG_BYTES = 64 * 1024  # a robot's config is a page
MAX_CAMERA_RATE_HZ = 187.0  # the PS Eye's fastest mode (ov534)
STACK_RATE_HZ = 15.0  # the pairs a second the stack is handed by default (paper §IV)


@dataclass(frozen=True, slots=True, kw_only=True)
class CamerasConfig:
    """The stereo cameras: where each is, the rig's calibration, the mode asked for.

    Attributes:
        left: the left camera: a ``/dev/...`` device, or a video file or image folder (an
            absolute path: resolved against the config's folder on load).
        right: the right camera, the same way.
        calibration: the rig's calibration file (OpenCV YAML).
        mode: the size and rate asked of both cameras.
        stack_rate_hz: the most stereo pairs a second handed to the stack.
    """

    left: str
    right: str
    calibration: Path
    mode: CameraMode
    stack_rate_hz: float

    def pairing(self) -> PairingParams:
        """How the two cameras' frames are paired (every pair if the stack takes them all)."""
        every = self.stack_rate_hz >= self.mode.rate_hz
        return PairingParams(
            rate_hz=self.mode.rate_hz, output_rate_hz=None if every else self.stack_rate_hz
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class RecordConfig:
    """What ``robot run`` records without ``--record``: a new file per run in ``folder``."""

    folder: Path | None = None  # None: nothing recorded
    compression: str = "none"


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotConfig:
    """A whole robot config, loaded.

    Attributes:
        source: the file it was read from (for messages).
        base: the base controller's serial port and line rate.
        cameras: the stereo cameras and their calibration.
        brief: what the stack is told (court, prior, mount, task, localization).
        record: what is recorded by default.
        seed: the stack's generator's seed (None: fresh entropy each run; the recording keeps
            its state either way).
        planner_timeout_s: the planner's wall-clock guard (None: the expansion budget alone).
    """

    source: str
    base: SerialRobotConfig
    cameras: CamerasConfig
    brief: Brief
    record: RecordConfig
    seed: int | None
    planner_timeout_s: float | None


def load_robot_config(path: Path | str) -> RobotConfig:
    """Load and validate a robot config.

    Raises:
        ConfigError: the file is missing, not TOML, or not a valid robot config; the message
            names the file, the key and what was expected.
    """
    path = Path(path)
    data = read_toml_file(path, "robot config", MAX_ROBOT_CONFIG_BYTES)
    return parse_robot_config(data, source=str(path), folder=path.parent)


def parse_robot_config(data: dict, *, source: str, folder: Path) -> RobotConfig:
    """Validate a robot config parsed from TOML; relative paths are taken from ``folder``."""
    top = Table(source, data)
    base = _base(top.table("base"))
    cameras = _cameras(top.table("cameras"), folder)
    brief = _brief(top)
    record = _record(top.table("record", {}), folder)
    runtime = top.table("runtime", {})
    seed = runtime.integer("seed", minimum=0, maximum=2**32 - 1) if runtime.has("seed") else None
    timeout_s = (
        runtime.number("planner_timeout_s", minimum=0.0, maximum=60.0, exclusive_minimum=True)
        if runtime.has("planner_timeout_s")
        else None
    )
    runtime.finish()
    top.finish()
    return RobotConfig(
        source=source,
        base=base,
        cameras=cameras,
        brief=brief,
        record=record,
        seed=seed,
        planner_timeout_s=timeout_s,
    )


def _base(table: Table) -> SerialRobotConfig:
    port = table.string("port")
    if not port:
        raise table.error("port", "no serial port given (e.g. /dev/ballbot-base)")
    config = SerialRobotConfig(
        port=port, baud=table.integer("baud", 115200, minimum=MIN_BAUD, maximum=MAX_BAUD)
    )
    table.finish()
    return config


def _where(table: Table, name: str, folder: Path) -> str:
    """A device (``/dev/...``) as it is, a file or folder from the config's folder."""
    spec = table.string(name)
    if not spec:
        raise table.error(name, "empty: give a /dev/... device, a video file or an image folder")
    return spec if is_device(spec) else str(folder / spec)


def _cameras(table: Table, folder: Path) -> CamerasConfig:
    left, right = _where(table, "left", folder), _where(table, "right", folder)
    if left == right:
        raise table.error("right", f"the same camera as the left one ({left})")
    calibration = table.string("calibration")
    mode = CameraMode(
        width_px=table.integer("width_px", 320, minimum=16, maximum=4096),
        height_px=table.integer("height_px", 240, minimum=16, maximum=4096),
        rate_hz=table.number("rate_hz", 60.0, minimum=1.0, maximum=MAX_CAMERA_RATE_HZ),
    )
    stack_rate_hz = table.number(
        "stack_rate_hz", min(STACK_RATE_HZ, mode.rate_hz), minimum=1.0, maximum=mode.rate_hz
    )
    table.finish()
    return CamerasConfig(
        left=left,
        right=right,
        calibration=folder / calibration,
        mode=mode,
        stack_rate_hz=stack_rate_hz,
    )


def _brief(top: Table) -> Brief:
    """The stack's brief: the ``[driver]`` first (the ball boy's park is the parking spot)."""
    task = read_task(top.table("driver"))
    localization = read_localization(top.table("localization", {}))
    court = top.table("court", {})
    surface = read_surface(court)
    court.finish()
    robot = top.table("robot", {})
    told = read_start_told(robot, parking=task.park if isinstance(task, BallBoyTask) else None)
    robot.finish()
    if isinstance(task, GotoTask) and task.pose is PoseSource.MOCAP:
        raise top.error("driver.pose", "the robot has no motion capture: pose = 'mcl'")
    if isinstance(task, GotoTask | BallBoyTask) and not localization.enabled:
        raise top.error(
            "localization.enabled",
            f"the {task.kind} drives on the particle filter's pose: set [localization] "
            "enabled = true",
        )
    return Brief(
        prior=told.prior,
        parked_at=told.parked_at,
        prior_spread=told.prior_spread,
        surface=surface,
        mount_rad=(told.pan_rad, told.tilt_rad),
        task=task,
        localization=localization,
    )


def _record(table: Table, folder: Path) -> RecordConfig:
    where = table.string("folder") if table.has("folder") else None
    compression = table.string("compression", "none")
    if compression not in COMPRESSIONS:
        raise table.error(
            "compression",
            f"unknown compression {compression!r}; expected one of {', '.join(COMPRESSIONS)}",
        )
    table.finish()
    if where == "":
        raise table.error("folder", "empty: give a folder, or leave the key out to record nothing")
    return RecordConfig(folder=None if where is None else folder / where, compression=compression)


def with_port(config: RobotConfig, port: str | None) -> RobotConfig:
    """``config`` with its base on ``port`` instead (``--port``; None: as configured)."""
    if port is None:
        return config
    if not port:
        raise ConfigError(f"{config.source}: --port: no serial port given (an empty path)")
    return dataclasses.replace(config, base=SerialRobotConfig(port=port, baud=config.base.baud))

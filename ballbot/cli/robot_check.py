"""``ballbot robot check CONFIG.toml``: the preflight of the robot's devices, as a table.

Each device the config names is opened as ``robot run`` would open it, and what it gives is
measured: the base controller's link (handshake, then PINGs: the round trip), the rig's
calibration, each camera's mode, the cameras' frame rates over a couple of seconds and how
their frames pair, and whether the calibration was made at the cameras' image size. Every
check runs even when an earlier one failed, so one run names every problem; the exit status
is 1 if any did.
"""

from __future__ import annotations

import contextlib
import math
import statistics
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from ballbot.cli.robot_config import RobotConfig
from ballbot.config import ConfigError
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.calibration_file import load_rig_calibration
from ballbot.hal.clock import WallClock
from ballbot.hal.protocol import PROTOCOL_VERSION
from ballbot.hal.serial_robot import SerialLinkError, SerialRobot
from ballbot.hal.stereo_capture import (
    Camera,
    CameraError,
    check_calibration_size,
    is_device,
    open_camera,
)
from ballbot.hal.stereo_pairing import SIDES, PairingParams, StereoPairer

PINGS = 5
PING_TIMEOUT_S = 0.5
RATE_TOLERANCE = 0.1  # a camera giving 10% more or fewer frames than asked is a problem
UNPAIRED_TOLERANCE = 0.1  # so is one whose frames find no partner one time in ten
FIRST_FRAME_S = 2.0  # a camera with no frame by then is silent
STATUS_WAIT_S = 1.5  # the firmware sends STATUS once a second


@dataclass(frozen=True, slots=True, kw_only=True)
class CheckRow:
    """One line of the preflight's table: what was checked, on what, how it went."""

    check: str
    where: str
    ok: bool
    said: str


class Preflight:
    """The checks of one config, each adding its row; devices opened are closed on leaving."""

    def __init__(self, config: RobotConfig, clock: WallClock | None = None) -> None:
        self.config = config
        self.clock = clock or WallClock()
        self.rows: list[CheckRow] = []
        self.robot: SerialRobot | None = None
        self.cameras: dict[str, Camera] = {}
        self._closing = contextlib.ExitStack()

    def __enter__(self) -> Preflight:
        return self

    def __exit__(self, *exc: object) -> None:
        self._closing.close()

    def row(self, check: str, where: str, ok: bool, said: str) -> None:
        """Add a row."""
        self.rows.append(CheckRow(check=check, where=where, ok=ok, said=said))

    def base(self) -> None:
        """Handshake with the base controller, then time PINGs."""
        base = self.config.base
        try:
            self.robot = SerialRobot(base, clock=self.clock)
        except SerialLinkError as error:
            self.row("base", base.port, False, f"{type(error).__name__}: {error}")
            return
        self._closing.callback(self.robot.close)
        said = f"linked at {base.baud} baud, protocol v{PROTOCOL_VERSION}"
        self.row("base", base.port, True, said)
        rtts = [self.robot.ping(PING_TIMEOUT_S) for _ in range(PINGS)]
        answered = [rtt for rtt in rtts if rtt is not None]
        said = f"{len(answered)} of {PINGS} PINGs answered"
        if answered:
            said += (
                f", round trip {1e3 * statistics.median(answered):.1f} ms median, "
                f"{1e3 * max(answered):.1f} ms max"
            )
        self.row("link", base.port, len(answered) == PINGS, said)

    def calibration(self) -> RigCalibration | None:
        """Read the rig's calibration."""
        path = self.config.cameras.calibration
        try:
            rig = load_rig_calibration(path)
        except ConfigError as error:
            self.row("calibration", str(path), False, str(error))
            return None
        baseline_m = float(math.hypot(*rig.stereo_T_m))
        said = (
            f"{rig.left.width_px}x{rig.left.height_px}, focal {rig.left.camera_matrix[0, 0]:.1f} "
            f"px, baseline {baseline_m:.3f} m"
        )
        self.row("calibration", str(path), True, said)
        return rig

    def open_cameras(self) -> None:
        """Open each camera in the config's mode."""
        cameras = self.config.cameras
        for side, spec in (("left", cameras.left), ("right", cameras.right)):
            try:
                camera = open_camera(side, spec, cameras.mode, self.clock)
            except CameraError as error:
                self.row(f"camera {side}", spec, False, f"{type(error).__name__}: {error}")
                continue
            self._closing.callback(camera.close)
            self.cameras[side] = camera
            given = getattr(camera, "actual", camera.mode)  # a device's own report
            kind = "device" if is_device(spec) else "file"
            self.row(f"camera {side}", spec, True, f"{given.said()} ({kind})")

    def calibration_match(self, rig: RigCalibration) -> None:
        """Whether the calibration was made at each camera's image size."""
        where = str(self.config.cameras.calibration)
        for side, camera in self.cameras.items():
            try:
                check_calibration_size(rig, camera.mode, side)
            except CameraError as error:
                self.row(f"calibration {side}", where, False, str(error))
                continue
            said = f"made for {rig.left.width_px}x{rig.left.height_px}, as the camera gives"
            self.row(f"calibration {side}", where, True, said)

    def frame_rates(self, seconds: float) -> None:
        """Both cameras' frames for ``seconds`` (after each gave one): their rates, the pairing."""
        mode = self.config.cameras.mode
        pairer = StereoPairer(PairingParams(rate_hz=mode.rate_hz))
        pairer.start(self.clock.now_s())
        first = self._gather(pairer, FIRST_FRAME_S, until=lambda: all(pairer.stats.frames.values()))
        for side in SIDES:
            if not pairer.stats.frames[side]:
                where = self.config.cameras.left if side == "left" else self.config.cameras.right
                self.row(f"rate {side}", where, False, f"no frame in {FIRST_FRAME_S:g} s")
        if not first:
            return
        before = pairer.stats.flat()
        self._gather(pairer, seconds)
        after = pairer.stats.flat()
        counted = {name: after[name] - before[name] for name in after}
        for side in SIDES:
            rate_hz = counted[f"{side}_frames"] / seconds
            ok = abs(rate_hz - mode.rate_hz) <= RATE_TOLERANCE * mode.rate_hz
            where = self.config.cameras.left if side == "left" else self.config.cameras.right
            said = f"{rate_hz:.1f} fps measured over {seconds:g} s (asked {mode.rate_hz:g})"
            self.row(f"rate {side}", where, ok, said)
        self._pairing_row(counted, seconds)

    def _pairing_row(self, counted: dict[str, int], seconds: float) -> None:
        frames = min(counted["left_frames"], counted["right_frames"])
        unpaired = counted["left_unpaired"] + counted["right_unpaired"]
        dropped = counted["left_dropped"] + counted["right_dropped"]
        stalls = counted["left_stalls"] + counted["right_stalls"]
        ok = stalls == 0 and frames > 0 and unpaired <= UNPAIRED_TOLERANCE * frames
        said = (
            f"{counted['pairs']} pairs ({counted['pairs'] / seconds:.1f}/s), {unpaired} unpaired, "
            f"{dropped} dropped, {stalls} stalls"
        )
        self.row("pairing", "left + right", ok, said)

    def _gather(
        self, pairer: StereoPairer, seconds: float, until: Callable[[], bool] | None = None
    ) -> bool:
        """Feed the cameras' frames to ``pairer`` for ``seconds`` (or until ``until()``)."""
        end_s = self.clock.now_s() + seconds
        while (now_s := self.clock.now_s()) < end_s:
            for side, camera in self.cameras.items():
                for t_s, image in camera.take(now_s):
                    pairer.add(side, t_s, image)
            pairer.pairs(now_s)
            if until is not None and until():
                return True
            if self.robot is not None:
                self.robot.next_event(0.005)  # the base's odometry is read, not left to pile up
            else:
                time.sleep(0.005)
        return until is None

    def battery(self) -> None:
        """The battery's voltage from the base's last STATUS (sent once a second)."""
        if self.robot is None:
            return
        end_s = self.clock.now_s() + STATUS_WAIT_S
        while "battery_mv" not in self.robot.stats.firmware and self.clock.now_s() < end_s:
            self.robot.next_event(0.05)
        millivolts = self.robot.stats.firmware.get("battery_mv")
        said = "no STATUS received" if millivolts is None else f"{millivolts / 1000:.2f} V"
        self.row("battery", self.config.base.port, millivolts is not None, said)


def run_checks(config: RobotConfig, seconds: float = 2.0) -> list[CheckRow]:
    """Every check of the preflight, in order; the rows of its table."""
    with Preflight(config) as preflight:
        preflight.base()
        rig = preflight.calibration()
        preflight.open_cameras()
        if rig is not None:
            preflight.calibration_match(rig)
        if len(preflight.cameras) == 2:
            preflight.frame_rates(seconds)
        preflight.battery()
        return preflight.rows


def table(rows: list[CheckRow]) -> Iterator[str]:
    """The rows for people: check, device, ok or FAIL, what was found."""
    header = CheckRow(check="check", where="device", ok=True, said="result")
    width_check = max(len(r.check) for r in [header, *rows])
    width_where = max(len(r.where) for r in [header, *rows])
    for index, r in enumerate([header, *rows]):
        verdict = "" if index == 0 else ("ok" if r.ok else "FAIL")
        yield f"{r.check:<{width_check}}  {r.where:<{width_where}}  {verdict:<4}  {r.said}"

"""SerialRobot: the HAL backend for the real robot, over the serial protocol and a camera rig.

It opens the port with pyserial, handshakes, sends DRIVE and MOUNT, and turns ODOMETRY into HAL
events on its clock. It survives a firmware reset (detected by the firmware clock restarting or
the LINKED flag dropping) and a disconnect (the port vanishing) without a jump in odometry: the
16-bit encoder counter and the 32-bit firmware clock are unwrapped, and the count carries on
from where it was. Every frame that crosses the link is counted (LinkStats); odometry no sensor
could give is dropped. Frames come from a CameraRig; without one the robot has no cameras.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import math
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import serial

from ballbot.config import SettingError
from ballbot.geometry import Robot as RobotGeometry
from ballbot.geometry import ballbot_robot
from ballbot.hal import protocol
from ballbot.hal.calibration import RigCalibration, ideal_rig_calibration
from ballbot.hal.clock import WaitingClock, WallClock
from ballbot.hal.messages import DriveCommand, Event, MountCommand, Odometry, Pickup, StereoFrame
from ballbot.hal.robot import CommandLimits, command_limits
from ballbot.hal.serial_port import HandshakeFailed as HandshakeFailed
from ballbot.hal.serial_port import NotASerialPort as NotASerialPort
from ballbot.hal.serial_port import PortBusy as PortBusy
from ballbot.hal.serial_port import PortNotFound as PortNotFound
from ballbot.hal.serial_port import PortNotPermitted as PortNotPermitted
from ballbot.hal.serial_port import ProtocolVersionMismatch as ProtocolVersionMismatch
from ballbot.hal.serial_port import SerialLinkError as SerialLinkError
from ballbot.hal.serial_port import check_port_kind, open_error

PICKUP_CODES = {
    Pickup.OFF: protocol.PickupCode.OFF,
    Pickup.INTAKE: protocol.PickupCode.INTAKE,
    Pickup.EJECT: protocol.PickupCode.EJECT,
}


_FAULT_CODES = frozenset(protocol.FaultCode)


class CameraRig(Protocol):
    """The stereo cameras, separate from the serial link (V4L2 on the robot)."""

    def calibration(self) -> RigCalibration:
        """The rig's calibration."""
        ...

    def poll(self) -> list[StereoFrame]:
        """Frames exposed since the last poll, oldest first, stamped on the HAL clock."""
        ...

    def close(self) -> None:
        """Release the cameras."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class SerialRobotConfig:
    """Where and how to talk to the base controller.

    Attributes:
        port: serial port path (/dev/ttyO3 on the PandaBoard, a pty in the twin).
        baud: line rate.
        handshake_timeout_s: wait this long for HELLO_ACK per attempt.
        handshake_attempts: HELLOs before giving up at startup.
        rehello_interval_s: while unlinked in operation, resend HELLO this often.
        reconnect_interval_s: after a disconnect, try to reopen the port this often.
    """

    port: str
    baud: int = 115200
    handshake_timeout_s: float = 0.5
    handshake_attempts: int = 5
    rehello_interval_s: float = 0.2
    reconnect_interval_s: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.port, str) or not self.port:
            raise SettingError(f"no serial port given ({self.port!r})", key="port")
        whole = {"baud": self.baud, "handshake_attempts": self.handshake_attempts}
        for name, value in whole.items():
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise SettingError(f"{name} must be a whole number >= 1, got {value!r}", key=name)
        if not protocol.MIN_BAUD <= self.baud <= protocol.MAX_BAUD:
            raise SettingError(
                f"{self.baud} baud cannot work: the protocol's odometry needs 11760, the "
                f"ATmega2560 goes up to {protocol.MAX_BAUD}",
                key="baud",
                hint=f"{protocol.MIN_BAUD} to {protocol.MAX_BAUD}; the firmware runs at 115200",
            )
        for name in ("handshake_timeout_s", "rehello_interval_s", "reconnect_interval_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise SettingError(f"{name} must be a positive time, got {value!r}", key=name)


@dataclass(slots=True)
class LinkStats:
    """Counters of the link, host side, plus the firmware's own from its last STATUS."""

    frames_sent: int = 0
    frames_received: int = 0
    dropped_crc: int = 0
    dropped_framing: int = 0
    unknown: int = 0
    lost: int = 0  # gaps in the firmware's sequence numbers
    implausible: int = 0  # odometry with readings no sensor gives (protocol.odometry_problem)
    firmware_resets: int = 0
    reconnects: int = 0
    write_errors: int = 0
    faults: dict[str, int] = field(default_factory=dict)
    firmware: dict[str, int] = field(default_factory=dict)
    cameras: dict[str, int] = field(default_factory=dict)  # the rig's, if it counts (counters())

    def as_dict(self) -> dict[str, Any]:
        """Plain data for a report."""
        return asdict(self)


class _Unwrap:
    """Unwraps a modular counter into a signed cumulative value."""

    def __init__(self, bits: int) -> None:
        self._modulus = 1 << bits
        self._half = self._modulus // 2
        self.previous: int | None = None
        self.total = 0

    def update(self, raw: int) -> int:
        if self.previous is not None:
            delta = (raw - self.previous + self._half) % self._modulus - self._half
            self.total += delta
        else:
            self.total += raw
        self.previous = raw
        return self.total


class SerialRobot:
    """The Robot Protocol over the serial link to the base controller."""

    def __init__(
        self,
        config: SerialRobotConfig,
        *,
        clock: WaitingClock | None = None,
        camera_rig: CameraRig | None = None,
        robot: RobotGeometry | None = None,
    ) -> None:
        self.config = config
        self._clock = clock or WallClock()
        self._rig = camera_rig
        self._robot = robot or ballbot_robot()
        self._limits = command_limits(self._robot)
        self.stats = LinkStats()
        self._decoder = protocol.FrameDecoder()
        self._tx_seq = 0
        self._rx_seq: int | None = None
        self._pending: list[tuple[float, int, Event]] = []
        self._order = itertools.count()
        self._linked = False
        self._boot_count: int | None = None
        self._next_hello_s = 0.0
        self._next_reconnect_s = 0.0
        self._encoder = _Unwrap(16)
        self._fw_time = _Unwrap(32)
        self._offset_s: float | None = None
        self._last_t_s = -float("inf")
        self._version_error: str | None = None
        self._pong: int | None = None
        self._mount_rad = (0.0, 0.0)  # the last mount setpoint applied (the servos report none)
        self._port: serial.Serial | None = self._open()  # pyserial flushes what waited on it
        self._handshake()

    # --- Robot Protocol ---------------------------------------------------------------------

    @property
    def limits(self) -> CommandLimits:
        """Command limits."""
        return self._limits

    @property
    def linked(self) -> bool:
        """Whether the firmware has acknowledged our HELLO since its last boot."""
        return self._linked

    @property
    def mount_rad(self) -> tuple[float, float]:
        """The last mount setpoint sent (pan_rad, tilt_rad), after limits; (0, 0) before any."""
        return self._mount_rad

    def now_s(self) -> float:
        """The HAL clock."""
        return self._clock.now_s()

    def calibration(self) -> RigCalibration:
        """The camera rig's calibration, or the designed rig without one."""
        return self._rig.calibration() if self._rig else ideal_rig_calibration(self._robot)

    def send_drive(self, cmd: DriveCommand) -> DriveCommand:
        """Send DRIVE (after limits); the firmware acts on it at its next loop."""
        applied = self._limits.clamp_drive(cmd)
        self._send(
            protocol.Drive(
                speed_mps=applied.speed_mps,
                steering_rad=applied.steering_rad,
                pickup=PICKUP_CODES[applied.pickup],
            )
        )
        return applied

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """Send MOUNT (after limits)."""
        applied = self._limits.clamp_mount(cmd)
        self._send(protocol.Mount(pan_rad=applied.pan_rad, tilt_rad=applied.tilt_rad))
        self._mount_rad = (applied.pan_rad, applied.tilt_rad)
        return applied

    def next_event(self, timeout_s: float) -> Event | None:
        """The next odometry or frame, waiting at most ``timeout_s`` on the HAL clock."""
        deadline = self._clock.now_s() + max(0.0, timeout_s)
        while True:
            self._service()
            self._receive()
            if self._rig is not None:
                for frame in self._rig.poll():
                    self._push(frame.t_s, frame)
                counters = getattr(self._rig, "counters", None)
                if counters is not None:
                    self.stats.cameras = counters()
            if self._pending:
                return heapq.heappop(self._pending)[2]
            remaining = deadline - self._clock.now_s()
            if timeout_s <= 0.0 or remaining <= 0.0:
                return None
            self._clock.wait(min(remaining, 0.05), self._fileno())

    def close(self) -> None:
        """Stop the motors (best effort) and close the port and the cameras."""
        if self._port is not None:
            self._send(protocol.Drive(speed_mps=0.0, steering_rad=0.0))  # may lose the port
        if self._port is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                self._port.close()
            self._port = None
        if self._rig is not None:
            self._rig.close()
            self._rig = None

    # --- the link -----------------------------------------------------------------------------

    def ping(self, timeout_s: float = 0.5) -> float | None:
        """Round-trip time of a PING on the HAL clock, or None if no PONG came back."""
        nonce = next(self._order) & 0xFFFFFFFF
        start = self._clock.now_s()
        self._pong = None
        self._send(protocol.Ping(nonce=nonce))
        while self._clock.now_s() - start < timeout_s:
            self._receive()
            if self._pong == nonce:
                return self._clock.now_s() - start
            self._clock.wait(timeout_s, self._fileno())
        return None

    def _open(self) -> serial.Serial:
        path = self.config.port
        check_port_kind(path)
        try:
            return serial.Serial(
                path, self.config.baud, timeout=0, write_timeout=0.1, exclusive=True
            )
        except serial.SerialException as error:
            raise open_error(path, error) from None

    def _handshake(self) -> None:
        cfg = self.config
        for _ in range(cfg.handshake_attempts):
            self._send(protocol.Hello(protocol_version=protocol.PROTOCOL_VERSION))
            deadline = self._clock.now_s() + cfg.handshake_timeout_s
            while not self._linked and self._clock.now_s() < deadline - 1e-9:  # float steps
                self._receive()
                if self._version_error is not None:
                    self.close()
                    raise ProtocolVersionMismatch(self._version_error)
                if not self._linked:
                    self._clock.wait(deadline - self._clock.now_s(), self._fileno())
            if self._linked:
                return
        why = (
            "the port failed while handshaking"
            if self._port is None
            else f"expected the base controller speaking protocol v{protocol.PROTOCOL_VERSION} "
            f"at {cfg.baud} baud; {self.stats.frames_received} frames came intact, "
            f"{self.stats.dropped_crc + self.stats.dropped_framing} broken"
        )
        self.close()
        raise HandshakeFailed(
            f"no HELLO_ACK from {cfg.port} after {cfg.handshake_attempts} HELLOs "
            f"{cfg.handshake_timeout_s:g} s apart ({why})"
        )

    def _fileno(self) -> int | None:
        return self._port.fileno() if self._port is not None else None

    def _send(self, message: protocol.Message) -> None:
        if self._port is None:
            return
        try:
            self._port.write(protocol.encode_frame(message, self._tx_seq))
            self.stats.frames_sent += 1
        except (serial.SerialException, OSError):
            self.stats.write_errors += 1
            self._disconnected()
        self._tx_seq = (self._tx_seq + 1) & 0xFFFF

    def _receive(self) -> None:
        if self._port is None:
            return
        try:
            data = self._port.read(4096)
        except (serial.SerialException, OSError):
            self._disconnected()
            return
        for received in self._decoder.feed(data):
            self.stats.lost += protocol.sequence_gap(self._rx_seq, received.seq)
            self._rx_seq = received.seq
            self._dispatch(received.message)
        decoded = self._decoder.stats
        self.stats.frames_received = decoded.frames
        self.stats.dropped_crc = decoded.dropped_crc
        self.stats.dropped_framing = decoded.dropped_framing
        self.stats.unknown = decoded.unknown

    def _disconnected(self) -> None:
        if self._port is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                self._port.close()
        self._port = None
        self._linked = False
        self._next_reconnect_s = self._clock.now_s()

    def _service(self) -> None:
        """Reopen a lost port; re-handshake an unlinked firmware."""
        now = self._clock.now_s()
        if self._port is None and now >= self._next_reconnect_s:
            self._next_reconnect_s = now + self.config.reconnect_interval_s
            try:
                self._port = self._open()
            except SerialLinkError:
                return
            self.stats.reconnects += 1
            self._decoder = protocol.FrameDecoder(stats=self._decoder.stats)
            self._next_hello_s = now
        if self._version_error is not None and not self._linked:  # reflashed, say, after a reset
            raise ProtocolVersionMismatch(self._version_error)
        if self._port is not None and not self._linked and now >= self._next_hello_s:
            self._next_hello_s = now + self.config.rehello_interval_s
            self._send(protocol.Hello(protocol_version=protocol.PROTOCOL_VERSION))

    # --- messages -------------------------------------------------------------------------------

    def _dispatch(self, message: protocol.Message) -> None:
        if isinstance(message, protocol.Odometry):
            self._on_odometry(message)
        elif isinstance(message, protocol.HelloAck):
            self._on_hello_ack(message)
        elif isinstance(message, protocol.Status):
            self.stats.firmware |= {
                k: getattr(message, k)
                for k in (
                    "battery_mv",
                    "watchdog_trips",
                    "rx_frames",
                    "rx_dropped_crc",
                    "rx_dropped_framing",
                    "rx_unknown",
                    "reset_cause",
                )
            }
            if self._linked and not message.flags & protocol.Flags.LINKED:
                self._firmware_rebooted()
        elif isinstance(message, protocol.Fault):
            known = message.code in _FAULT_CODES
            name = protocol.FaultCode(message.code).name if known else f"code_{message.code}"
            self.stats.faults[name] = self.stats.faults.get(name, 0) + 1
            if message.code == protocol.FaultCode.RX_OVERFLOW:
                self.stats.firmware["rx_overflow_bytes"] = message.detail  # since its boot
        elif isinstance(message, protocol.Pong):
            self._pong = message.nonce
        else:  # a host-to-firmware message coming back: not for us
            self.stats.unknown += 1

    def _on_hello_ack(self, ack: protocol.HelloAck) -> None:
        if ack.protocol_version != protocol.PROTOCOL_VERSION:
            self._version_error = (
                f"firmware {ack.firmware_name!r} on {self.config.port} speaks protocol "
                f"v{ack.protocol_version}; this driver speaks v{protocol.PROTOCOL_VERSION}"
            )
            return
        self._version_error = None
        if self._boot_count is not None and ack.boot_count != self._boot_count:
            self._firmware_rebooted()
        self._boot_count = ack.boot_count
        self._linked = True

    def _firmware_rebooted(self) -> None:
        """The firmware restarted: its counter and clock began again from zero."""
        self.stats.firmware_resets += 1
        self._linked = False
        self._boot_count = None  # the next HELLO_ACK names the new boot
        self._next_hello_s = self._clock.now_s()
        self._encoder.previous = 0
        self._fw_time = _Unwrap(32)
        self._offset_s = None

    def _on_odometry(self, odo: protocol.Odometry) -> None:
        if protocol.odometry_problem(odo.speed_mps, odo.yaw_rate_radps) is not None:
            self.stats.implausible += 1  # a NaN yaw rate would poison every estimate after
            return
        previous_us = self._fw_time.previous
        wrapped_back = previous_us is not None and (
            (odo.firmware_time_us - previous_us) % (1 << 32) > (1 << 31)
        )
        if wrapped_back or (self._linked and not odo.flags & protocol.Flags.LINKED):
            self._firmware_rebooted()
        firmware_s = self._fw_time.update(odo.firmware_time_us) / 1e6
        # The firmware's clock mapped onto ours: receipt time minus firmware time, at its
        # smallest (the least-delayed frame), per boot. Spacing stays the firmware's.
        offset = self._clock.now_s() - firmware_s
        self._offset_s = offset if self._offset_s is None else min(self._offset_s, offset)
        t_s = max(firmware_s + self._offset_s, self._last_t_s)
        self._last_t_s = t_s
        count = self._encoder.update(odo.encoder_count)
        self._push(
            t_s,
            Odometry(
                t_s=t_s,
                encoder_count=count,
                distance_m=count / self._robot.encoder_counts_per_m,
                speed_mps=odo.speed_mps,
                yaw_rate_radps=odo.yaw_rate_radps,
            ),
        )

    def _push(self, t_s: float, event: Event) -> None:
        heapq.heappush(self._pending, (t_s, next(self._order), event))

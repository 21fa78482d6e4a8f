"""The base-controller firmware: the message loop around the base controller (paper §III-A).

Each ``step`` is one pass of the Arduino's ``loop()`` at the control rate: read the UART and
act on whole frames, run the base controller (PID, servos, relays, watchdog), drive the board,
send ODOMETRY every other tick (a fixed interval, so the host sees constant spacing), STATUS
once a second, FAULT when something happens. DRIVE and MOUNT are obeyed only after a HELLO with
the right protocol version; a reset (power-on, brown-out) forgets the link, so after a reboot the
motors stay off until the host handshakes again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ballbot.hal.protocol import (
    PROTOCOL_VERSION,
    Drive,
    Fault,
    FaultCode,
    Flags,
    FrameDecoder,
    Hello,
    HelloAck,
    Message,
    Mount,
    Odometry,
    PickupCode,
    Ping,
    Pong,
    ResetCause,
    Status,
    encode_frame,
)
from firmware_emulator.base_controller import (
    ActuatorOutputs,
    BaseController,
    BaseControllerConfig,
)
from firmware_emulator.board import Board
from firmware_emulator.link import ByteLink

FIRMWARE_ID = b"ballbot-fw 1.0.0"
_PICKUP_CODES = frozenset(PickupCode)


@dataclass(frozen=True, slots=True, kw_only=True)
class FirmwareConfig:
    """Firmware parameters.

    Attributes:
        controller: the base controller's.
        odometry_every_ticks: ODOMETRY period in control ticks (2 at 100 Hz: 50 Hz).
        status_period_s: STATUS period.
        low_battery_mv: below this, STATUS and ODOMETRY carry LOW_BATTERY.
        brownout_mv: below this the board resets (the paper's brown-outs at ~75% charge).
    """

    controller: BaseControllerConfig = field(default_factory=BaseControllerConfig)
    odometry_every_ticks: int = 2
    status_period_s: float = 1.0
    low_battery_mv: int = 6600
    brownout_mv: int = 6000


class Firmware:
    """The firmware on a board, talking over a byte link. Call ``step`` every control period."""

    def __init__(self, board: Board, link: ByteLink, config: FirmwareConfig | None = None) -> None:
        self.board = board
        self.link = link
        self.config = config or FirmwareConfig()
        self.boot_count = 0
        self._boot(ResetCause.POWER_ON)

    def _boot(self, cause: ResetCause) -> None:
        self.boot_count += 1
        self.reset_cause = cause
        self.controller = BaseController(self.config.controller)
        self.controller.set_mount_position(*self.board.mount_angles_rad())
        self.linked = False
        self.decoder = FrameDecoder()
        self._boot_s = self.board.now_s()
        self._encoder_origin = self.board.encoder_count()
        self._tx_seq = 0
        self._ticks = 0
        self._next_status_s = self._boot_s
        self._reported_trips = 0

    def reset(self, cause: ResetCause = ResetCause.BROWN_OUT) -> None:
        """Reboot: all state is lost, the encoder counter and the clock restart at zero."""
        # During the reset the pins float low: motor controller and relays off.
        held = self.controller.outputs
        pan, tilt = self.board.mount_angles_rad()
        self.board.apply(ActuatorOutputs(0.0, held.steering_rad, 0, 0, pan, tilt))
        self._boot(cause)

    @property
    def firmware_time_us(self) -> int:
        """micros() since boot, wrapping at 2^32 like the Arduino's."""
        return round((self.board.now_s() - self._boot_s) * 1e6) & 0xFFFFFFFF

    def step(self) -> None:
        """One pass of the main loop."""
        if self.board.battery_mv() < self.config.brownout_mv:
            self.reset(ResetCause.BROWN_OUT)
        now = self.board.now_s()
        for received in self.decoder.feed(self.link.read()):
            self._handle(received.message, now)
        outputs = self.controller.tick(now, self.board.encoder_count() - self._encoder_origin)
        self.board.apply(outputs)
        if self._ticks % self.config.odometry_every_ticks == 0:
            self._send(
                Odometry(
                    firmware_time_us=self.firmware_time_us,
                    encoder_count=(self.board.encoder_count() - self._encoder_origin) & 0xFFFF,
                    speed_mps=self.controller.speed_mps,
                    yaw_rate_radps=self.board.yaw_rate_radps(),
                    flags=self._flags(),
                )
            )
        if now >= self._next_status_s - 1e-9:
            self._send(self._status())
            self._next_status_s += self.config.status_period_s
        while self._reported_trips < len(self.controller.trips):
            self._reported_trips += 1
            self._send(
                Fault(
                    firmware_time_us=self.firmware_time_us,
                    code=FaultCode.DRIVE_WATCHDOG,
                    detail=self._reported_trips,
                )
            )
        self._ticks += 1

    def _handle(self, message: Message, now: float) -> None:
        if isinstance(message, Hello):
            if message.protocol_version == PROTOCOL_VERSION:
                self.linked = True
            else:
                self._send(
                    Fault(
                        firmware_time_us=self.firmware_time_us,
                        code=FaultCode.BAD_VERSION,
                        detail=message.protocol_version,
                    )
                )
            self._send(
                HelloAck(
                    protocol_version=PROTOCOL_VERSION,
                    firmware_id=FIRMWARE_ID,
                    boot_count=self.boot_count & 0xFFFF,
                    reset_cause=self.reset_cause,
                )
            )
        elif isinstance(message, Drive | Mount) and not self.linked:
            self._send(
                Fault(
                    firmware_time_us=self.firmware_time_us,
                    code=FaultCode.NOT_LINKED,
                    detail=message.ID,
                )
            )
        elif isinstance(message, Drive):
            if message.pickup not in _PICKUP_CODES:
                self.decoder.stats.unknown += 1  # a value no host would send: ignore the frame
                return
            self.controller.on_drive(
                now, message.speed_mps, message.steering_rad, PickupCode(message.pickup)
            )
        elif isinstance(message, Mount):
            self.controller.on_mount(message.pan_rad, message.tilt_rad)
        elif isinstance(message, Ping):
            self._send(Pong(nonce=message.nonce, firmware_time_us=self.firmware_time_us))
        else:  # a firmware-to-host message arriving here: not for us
            self.decoder.stats.unknown += 1

    def _flags(self) -> int:
        flags = Flags.NONE
        if self.controller.watchdog_tripped:
            flags |= Flags.WATCHDOG_TRIPPED
        if self.linked:
            flags |= Flags.LINKED
        if self.board.battery_mv() < self.config.low_battery_mv:
            flags |= Flags.LOW_BATTERY
        return int(flags)

    def _status(self) -> Status:
        stats = self.decoder.stats
        return Status(
            firmware_time_us=self.firmware_time_us,
            flags=self._flags(),
            reset_cause=self.reset_cause,
            battery_mv=self.board.battery_mv() & 0xFFFF,
            watchdog_trips=self.controller.watchdog_trips & 0xFFFF,
            rx_frames=stats.frames & 0xFFFF,
            rx_dropped_crc=stats.dropped_crc & 0xFFFF,
            rx_dropped_framing=stats.dropped_framing & 0xFFFF,
            rx_unknown=stats.unknown & 0xFFFF,
        )

    def _send(self, message: Message) -> None:
        self.link.write(encode_frame(message, self._tx_seq))
        self._tx_seq = (self._tx_seq + 1) & 0xFFFF

"""The base-controller firmware: the message loop around the base controller (paper §III-A).

Each ``step`` is one pass of the Arduino's ``loop()`` at the control rate: take what the line
brought into the UART's receive ring and act on whole frames, within a fixed budget of bytes and
frames per pass (the rest waits in the ring; what arrives while the ring is full is lost and
reported as FAULT RX_OVERFLOW), run the base controller (PID, servos, relays, watchdog), drive
the board, send ODOMETRY every other tick (a fixed interval, so the host sees constant spacing),
STATUS once a second, FAULT when something happens. However much a host sends, a pass does
bounded work, so the control tick, the odometry and the watchdog keep their times; replies
(HELLO_ACK, PONG, NOT_LINKED) never take the transmit room kept for the loop's own messages.
DRIVE and MOUNT are obeyed only after a HELLO with the right protocol version; a reset
(power-on, brown-out) forgets the link, so after a reboot the motors stay off until the host
handshakes again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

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
    wire_bytes,
)
from firmware_emulator.base_controller import (
    ActuatorOutputs,
    BaseController,
    BaseControllerConfig,
)
from firmware_emulator.board import Board
from firmware_emulator.link import ByteLink
from firmware_emulator.uart import Uart, UartConfig

FIRMWARE_ID = b"ballbot-fw 1.0.0"
_PICKUP_CODES = frozenset(PickupCode)
# Transmit room replies may not take: one pass's own messages (ODOMETRY, STATUS and two FAULTs).
TELEMETRY_RESERVE_BYTES = wire_bytes(Odometry) + wire_bytes(Status) + 2 * wire_bytes(Fault)


@dataclass(frozen=True, slots=True, kw_only=True)
class FirmwareConfig:
    """Firmware parameters.

    Attributes:
        controller: the base controller's.
        odometry_every_ticks: ODOMETRY period in control ticks (2 at 100 Hz: 50 Hz).
        status_period_s: STATUS period.
        low_battery_mv: below this, STATUS and ODOMETRY carry LOW_BATTERY.
        brownout_mv: below this the board resets (the paper's brown-outs at ~75% charge).
        uart: the serial port.
        rx_bytes_per_pass: most bytes parsed from the receive ring in one pass; above what the
            line brings in one (115 bytes per 10 ms at 115200 baud), so the loop keeps up with
            a busy line and catches up after a late pass.
        rx_frames_per_pass: most messages acted on in one pass (each may cost a reply); eight
            times what the host sends (a DRIVE and a MOUNT every other pass).
        fault_interval_s: RX_OVERFLOW and NOT_LINKED faults are sent at most this often.
    """

    controller: BaseControllerConfig = field(default_factory=BaseControllerConfig)
    odometry_every_ticks: int = 2
    status_period_s: float = 1.0
    low_battery_mv: int = 6600
    brownout_mv: int = 6000
    uart: UartConfig = field(default_factory=UartConfig)
    rx_bytes_per_pass: int = 192
    rx_frames_per_pass: int = 8
    fault_interval_s: float = 0.1

    def __post_init__(self) -> None:
        if self.rx_bytes_per_pass < 1 or self.rx_frames_per_pass < 1:
            raise ValueError(
                "FirmwareConfig.rx_bytes_per_pass and rx_frames_per_pass must be at least 1, got "
                f"{self.rx_bytes_per_pass} and {self.rx_frames_per_pass}"
            )
        needed = TELEMETRY_RESERVE_BYTES + wire_bytes(HelloAck)
        if self.uart.tx_buffer_bytes < needed:
            raise ValueError(
                f"FirmwareConfig.uart.tx_buffer_bytes must hold a pass's telemetry and a reply "
                f"({needed} bytes), got {self.uart.tx_buffer_bytes}"
            )


@dataclass(frozen=True, slots=True)
class PassWork:
    """What one pass of the loop parsed (bounded by the budgets in FirmwareConfig).

    Attributes:
        rx_bytes: bytes taken from the receive ring.
        frames: messages acted on.
    """

    rx_bytes: int
    frames: int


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
        self.uart = Uart(self.link, self.config.uart, self._boot_s)  # its rings are RAM
        self._encoder_origin = self.board.encoder_count()
        self._tx_seq = 0
        self._ticks = 0
        self._next_status_s = self._boot_s
        self._reported_trips = 0
        self._reported_overflow = 0
        self._next_overflow_fault_s = self._boot_s
        self._next_not_linked_s = self._boot_s

    def reset(self, cause: ResetCause = ResetCause.BROWN_OUT) -> None:
        """Reboot: all state is lost, the encoder counter and the clock restart at zero."""
        # During the reset the pins float low: motor controller and relays off.
        held = self.controller.outputs
        pan, tilt = self.board.mount_angles_rad()
        self.board.apply(ActuatorOutputs(0.0, held.steering_rad, 0, 0, pan, tilt))
        self._boot(cause)

    def watchdog_trips(self) -> list[tuple[float, float]]:
        """(last DRIVE, motors stopped) for every watchdog trip since the last boot."""
        return list(self.controller.trips)

    def link_counters(self) -> dict[str, Any]:
        """The firmware's own counters, for the twin's report."""
        decoded = self.decoder.stats
        return {
            "firmware_rx": {
                "frames": decoded.frames,
                "dropped_crc": decoded.dropped_crc,
                "dropped_framing": decoded.dropped_framing,
                "unknown": decoded.unknown,
                "overflow_bytes": self.uart.rx_overflow_bytes,
            },
            "firmware_tx_dropped": self.uart.tx_dropped_frames,
            "firmware_boots": self.boot_count,
        }

    def close(self) -> None:
        """Nothing to release (the binary's counterpart stops its simulator)."""

    @property
    def firmware_time_us(self) -> int:
        """micros() since boot, wrapping at 2^32 like the Arduino's."""
        return round((self.board.now_s() - self._boot_s) * 1e6) & 0xFFFFFFFF

    def step(self) -> PassWork:
        """One pass of the main loop; what it parsed."""
        if self.board.battery_mv() < self.config.brownout_mv:
            self.reset(ResetCause.BROWN_OUT)
        now = self.board.now_s()
        self.uart.service(now)
        work = self._read_commands(now)
        outputs = self.controller.tick(now, self.board.encoder_count() - self._encoder_origin)
        self.board.apply(outputs)
        self._send_telemetry(now)
        self._ticks += 1
        return work

    def _read_commands(self, now: float) -> PassWork:
        """Parse the receive ring within the pass's budget; the rest waits for the next pass."""
        budget = self.config.rx_bytes_per_pass
        frames = 0
        while budget > 0 and frames < self.config.rx_frames_per_pass:
            piece = self.uart.take_frame(budget)
            if not piece:
                break
            budget -= len(piece)
            for received in self.decoder.feed(piece):  # one piece ends at most one frame
                frames += 1
                self._handle(received.message, now)
        return PassWork(rx_bytes=self.config.rx_bytes_per_pass - budget, frames=frames)

    def _send_telemetry(self, now: float) -> None:
        if self._ticks % self.config.odometry_every_ticks == 0:
            self._report(
                Odometry(
                    firmware_time_us=self.firmware_time_us,
                    encoder_count=(self.board.encoder_count() - self._encoder_origin) & 0xFFFF,
                    speed_mps=self.controller.speed_mps,
                    yaw_rate_radps=self.board.yaw_rate_radps(),
                    flags=self._flags(),
                )
            )
        if now >= self._next_status_s - 1e-9:
            self._report(self._status())
            self._next_status_s += self.config.status_period_s
        while self._reported_trips < len(self.controller.trips):
            self._reported_trips += 1
            self._report(self._fault(FaultCode.DRIVE_WATCHDOG, self._reported_trips))
        self._report_overflow(now)

    def _report_overflow(self, now: float) -> None:
        lost = self.uart.rx_overflow_bytes
        if lost == self._reported_overflow or now < self._next_overflow_fault_s - 1e-9:
            return
        # detail: bytes lost since boot (saturating), so a host that missed a FAULT knows them all
        if self._report(self._fault(FaultCode.RX_OVERFLOW, min(lost, 0xFFFF))):
            self._reported_overflow = lost
            self._next_overflow_fault_s = now + self.config.fault_interval_s

    def _handle(self, message: Message, now: float) -> None:
        if isinstance(message, Hello):
            self._on_hello(message)
        elif isinstance(message, Drive | Mount) and not self.linked:
            if now >= self._next_not_linked_s - 1e-9:
                self._next_not_linked_s = now + self.config.fault_interval_s
                self._reply(self._fault(FaultCode.NOT_LINKED, message.ID))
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
            self._reply(Pong(nonce=message.nonce, firmware_time_us=self.firmware_time_us))
        else:  # a firmware-to-host message arriving here: not for us
            self.decoder.stats.unknown += 1

    def _on_hello(self, hello: Hello) -> None:
        if hello.protocol_version == PROTOCOL_VERSION:
            self.linked = True
        else:
            self._reply(self._fault(FaultCode.BAD_VERSION, hello.protocol_version))
        self._reply(
            HelloAck(
                protocol_version=PROTOCOL_VERSION,
                firmware_id=FIRMWARE_ID,
                boot_count=self.boot_count & 0xFFFF,
                reset_cause=self.reset_cause,
            )
        )

    def _fault(self, code: FaultCode, detail: int) -> Fault:
        return Fault(firmware_time_us=self.firmware_time_us, code=code, detail=detail)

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

    def _report(self, message: Message) -> bool:
        """Send one of the loop's own messages: the whole transmit ring is theirs."""
        return self._send(message, keep_free=0)

    def _reply(self, message: Message) -> bool:
        """Send an answer to the host, leaving the room kept for the loop's own messages."""
        return self._send(message, keep_free=TELEMETRY_RESERVE_BYTES)

    def _send(self, message: Message, *, keep_free: int) -> bool:
        sent = self.uart.send(encode_frame(message, self._tx_seq), keep_free=keep_free)
        if sent:  # a sequence gap the host sees is a frame lost on the wire
            self._tx_seq = (self._tx_seq + 1) & 0xFFFF
        return sent

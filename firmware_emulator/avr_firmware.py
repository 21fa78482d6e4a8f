"""The AVR binary as a firmware on a board and a line: ``step`` every control period.

The same seams as ``firmware_emulator.firmware.Firmware`` (a Board, a ByteLink, ``step``,
``reset``, ``boot_count``, ``watchdog_trips``, ``link_counters``), so ``VirtualHost`` and the
twin's firmware in the loop run either. The lock-step is described in firmware_emulator/avr.py.
"""

from __future__ import annotations

import math
from typing import Any

from ballbot.hal.protocol import Drive, Fault, FaultCode, FrameDecoder, ResetCause, Status
from firmware_emulator import mega
from firmware_emulator.avr import PHASE_S, Harness, Pins, cycles, parse_pins, reset_flag
from firmware_emulator.base_controller import ActuatorOutputs
from firmware_emulator.board import Board
from firmware_emulator.firmware import FirmwareConfig
from firmware_emulator.link import ByteLink


class LineMonitor:
    """Both directions of the line, decoded passively: what only the wire tells of the binary.

    Attributes:
        last_drive_s: board time of the step that carried the last intact DRIVE to the MCU
            (the tick at that time acts on it).
        trips: (last DRIVE, the tick that stopped the motors, from FAULT DRIVE_WATCHDOG's
            firmware time) board times, since the last boot.
        boot_s: board time of the firmware's time zero (its first tick).
        status: the firmware's last STATUS (its receive counters), or None.
        overflow_bytes: the detail of its last FAULT RX_OVERFLOW (bytes lost since boot).
    """

    def __init__(self) -> None:
        self._to_firmware = FrameDecoder()
        self._from_firmware = FrameDecoder()
        self.last_drive_s: float | None = None
        self.trips: list[tuple[float, float]] = []
        self.status: Status | None = None
        self.overflow_bytes = 0
        self.boot_s = 0.0

    def host_sent(self, data: bytes, now_s: float) -> None:
        """Bytes that went onto the line towards the MCU during the step ending at ``now_s``."""
        for received in self._to_firmware.feed(data):
            if isinstance(received.message, Drive):
                self.last_drive_s = now_s

    def firmware_sent(self, data: bytes, now_s: float) -> None:
        """Bytes USART0 sent during the step ending at ``now_s``."""
        for received in self._from_firmware.feed(data):
            message = received.message
            if isinstance(message, Status):
                self.status = message
            elif isinstance(message, Fault) and message.code == FaultCode.DRIVE_WATCHDOG:
                stopped_s = self.boot_s + message.firmware_time_us * 1e-6
                last = self.last_drive_s if self.last_drive_s is not None else self.boot_s
                self.trips.append((last, stopped_s))
            elif isinstance(message, Fault) and message.code == FaultCode.RX_OVERFLOW:
                self.overflow_bytes = message.detail

    def rebooted(self, boot_s: float) -> None:
        """The MCU reset and boots at ``boot_s``: its trips and counters start again."""
        self.boot_s = boot_s
        self.trips = []
        self.status = None
        self.overflow_bytes = 0
        self.last_drive_s = None


class AvrFirmware:
    """The binary in simavr on a board, over a byte link. Call ``step`` every control period.

    Args:
        board: the board (advanced by the caller, as for ``Firmware``).
        link: the firmware's end of the line.
        config: the firmware's parameters: the binary was built from the defaults (generated
            header), so only what the board side uses is read here (period, brown-out, baud).
        harness: the simavr process (a fresh one by default).
    """

    def __init__(
        self,
        board: Board,
        link: ByteLink,
        config: FirmwareConfig | None = None,
        harness: Harness | None = None,
    ) -> None:
        self.board = board
        self.link = link
        self.config = config or FirmwareConfig()
        self._period_s = self.config.controller.control_period_s
        self._line_room = math.ceil(self.config.uart.bytes_per_s * self._period_s)
        self._harness = harness or Harness()
        self._origin = board.encoder_count()  # the harness's quadrature starts from here
        self._queued = 0
        self.monitor = LineMonitor()
        self.monitor.boot_s = board.now_s()
        self.boot_count = 1
        self.reset_cause = ResetCause.POWER_ON
        self.tick_cycles_max = 0
        self.decode_cycles_max = 0
        self.outputs = ActuatorOutputs(0.0, 0.0, 0, 0, *board.mount_angles_rad())
        self._run(cycles(PHASE_S), within=0)  # boot: the first tick samples this count

    def step(self) -> Pins:
        """One control period: the tick at the board's time, the pins half a tick later."""
        if self.board.battery_mv() < self.config.brownout_mv:
            self.reset(ResetCause.BROWN_OUT)
        period = cycles(self._period_s)
        return self._run(period, within=period - cycles(PHASE_S))

    def reset(self, cause: ResetCause = ResetCause.BROWN_OUT) -> None:
        """Reset the MCU; it boots after its start-up delay, on the tick grid."""
        # Held until the next tick time after the start-up delay: the firmware's ticks stay
        # where the board's steps end.
        hold_s = (
            math.ceil((PHASE_S + mega.STARTUP_DELAY_S) / self._period_s - 1e-9) * self._period_s
            - PHASE_S
        )
        self._harness.command(f"reset {reset_flag(cause)} {cycles(hold_s)}")
        self._queued = 0
        self.boot_count += 1
        self.reset_cause = cause
        self.monitor.rebooted(self.board.now_s() + PHASE_S + hold_s)
        held = self.outputs  # the pins float: motor driver and relays off, servos hold
        self.outputs = ActuatorOutputs(0.0, held.steering_rad, 0, 0, held.pan_rad, held.tilt_rad)
        self.board.apply(self.outputs)

    def watchdog_trips(self) -> list[tuple[float, float]]:
        """(last DRIVE sent to it, FAULT DRIVE_WATCHDOG from it) since its boot, board time."""
        return list(self.monitor.trips)

    def link_counters(self) -> dict[str, Any]:
        """The firmware's own counters, as far as the wire shows them (its last STATUS)."""
        status = self.monitor.status
        return {
            "firmware_rx": {
                "frames": status.rx_frames if status else 0,
                "dropped_crc": status.rx_dropped_crc if status else 0,
                "dropped_framing": status.rx_dropped_framing if status else 0,
                "unknown": status.rx_unknown if status else 0,
                "overflow_bytes": self.monitor.overflow_bytes,
            },
            "firmware_tx_dropped": None,  # counted inside the MCU, never sent
            "firmware_boots": self.boot_count,
        }

    def close(self) -> None:
        """Stop the simulator."""
        self._harness.close()

    def _run(self, n: int, *, within: int) -> Pins:
        board = self.board
        now = board.now_s()
        rx = self.link.read(max(0, self._line_room - self._queued))
        self.monitor.host_sent(rx, now)
        count = board.encoder_count() - self._origin
        gyro = mega.gyro_raw(board.yaw_rate_radps())
        battery = round(mega.battery_pin_mv(board.battery_mv()))
        pins = parse_pins(
            self._harness.command(f"step {n} {within} {count} {gyro} {battery} {rx.hex() or '-'}")
        )
        self._queued = pins.queued
        self.tick_cycles_max = max(self.tick_cycles_max, pins.tick_cycles)
        self.decode_cycles_max = max(self.decode_cycles_max, pins.decode_cycles)
        self.outputs = outputs_of(pins, self.outputs)
        board.apply(self.outputs)
        if pins.tx:
            self.link.write(pins.tx)
            self.monitor.firmware_sent(pins.tx, now)
        return pins


def _angle(wave: tuple[int, int], servo: mega.ServoCalibration, held: float) -> float:
    high, period = wave
    if period <= 1:  # no pulses: a hobby servo holds where it is
        return held
    return servo.angle_rad(high * 1e6 / mega.F_CPU_HZ)


def outputs_of(pins: Pins, held: ActuatorOutputs) -> ActuatorOutputs:
    """What the pins drive: angles from pulse widths, duty from the PWM and INA/INB."""
    ina, inb, top, top_reverse, bottom = pins.levels
    high, period = pins.motor
    direction = 1 if (ina and not inb) else -1 if (inb and not ina) else 0
    duty = direction * high / period if period else 0.0
    steering, pan, tilt = pins.servos
    return ActuatorOutputs(
        duty=duty,
        steering_rad=_angle(steering, mega.STEERING_SERVO, held.steering_rad),
        top_roller=(-1 if top_reverse else 1) if top else 0,
        bottom_roller=1 if bottom else 0,
        pan_rad=_angle(pan, mega.MOUNT_SERVO, held.pan_rad),
        tilt_rad=_angle(tilt, mega.MOUNT_SERVO, held.tilt_rad),
    )

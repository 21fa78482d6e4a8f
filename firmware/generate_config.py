"""Write the C firmware's constants from their one definition on the Python side.

    python firmware/generate_config.py OUT.h

The wire format (ballbot/hal/protocol.py), the firmware's parameters (firmware_emulator:
FirmwareConfig, BaseControllerConfig) and the board (firmware_emulator/mega.py) become
``#define``s; times become whole control ticks, and a time that is not a whole number of ticks
is an error here, not a rounding in C. The Makefile runs this before compiling; nothing in
firmware/src types a number that is defined here.
"""

from __future__ import annotations

import math
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ballbot.hal import protocol  # noqa: E402
from firmware_emulator import mega  # noqa: E402
from firmware_emulator.firmware import (  # noqa: E402
    FIRMWARE_ID,
    TELEMETRY_RESERVE_BYTES,
    FirmwareConfig,
)

FIRMWARE = FirmwareConfig()
CONTROLLER = FIRMWARE.controller
UART = FIRMWARE.uart


def ticks(seconds: float, what: str) -> int:
    """``seconds`` as whole control ticks; refuses a time between two ticks."""
    count = seconds * CONTROLLER.control_rate_hz
    if abs(count - round(count)) > 1e-9:
        raise SystemExit(f"generate_config: {what} ({seconds} s) is not a whole number of ticks")
    return round(count)


def float_offsets(fmt: str) -> list[int]:
    """Byte offsets of the float fields in a little-endian struct format."""
    offsets, at = [], 0
    for code in fmt.lstrip("<"):
        if code.isdigit():  # only '16s' appears: a count before a code
            continue
        size = struct.calcsize("<" + code) if code != "s" else 16
        if code == "f":
            offsets.append(at)
        at += size
    return offsets


def message_lines() -> list[str]:
    """Ids, body sizes and the table of every message the decoder knows."""
    lines, table = [], []
    for cls in protocol.MESSAGES.values():
        name = _snake(cls.__name__).upper()
        size = protocol.BODY_BYTES[cls.ID]
        lines += [f"#define MSG_{name} 0x{cls.ID:02X}", f"#define BODY_{name} {size}"]
        mask = sum(1 << (offset // 4) for offset in float_offsets(cls.FORMAT))
        table.append(f"{{0x{cls.ID:02X}, {size}, 0x{mask:02X}}}")
        lines.append(f"#define WIRE_{name} {protocol.wire_bytes(cls)}")
    lines.append(f"#define KNOWN_MESSAGE_COUNT {len(table)}")
    # float_mask bit i: a float at body offset 4 i (every float of the protocol is 4-aligned)
    lines.append(f"#define KNOWN_MESSAGES {{{', '.join(table)}}}")
    return lines


def _snake(name: str) -> str:
    return "".join(f"_{c}" if c.isupper() and i else c for i, c in enumerate(name))


def enum_lines() -> list[str]:
    """Flags, fault codes, reset causes and pickup codes."""
    lines = []
    for prefix, enum in (
        ("FLAG", protocol.Flags),
        ("FAULT", protocol.FaultCode),
        ("RESET", protocol.ResetCause),
        ("PICKUP", protocol.PickupCode),
    ):
        named = [m for m in enum if m.name != "NONE"]  # Flags.NONE is no bit
        lines += [f"#define {prefix}_{member.name} {int(member)}" for member in named]
    lines.append(f"#define PICKUP_CODE_COUNT {len(protocol.PickupCode)}")
    return lines


def link_lines() -> list[str]:
    """The framing and the loop's budgets."""
    assert len(FIRMWARE_ID) == 16, "HELLO_ACK carries a 16-byte firmware id"
    return [
        f"#define PROTOCOL_VERSION {protocol.PROTOCOL_VERSION}",
        f'#define FIRMWARE_ID "{FIRMWARE_ID.decode("ascii")}"',
        f"#define MAX_FRAME_BYTES {protocol.MAX_FRAME_BYTES}",
        f"#define HEADER_BYTES {protocol.HEADER.size}",
        f"#define CRC_BYTES {protocol.CRC.size}",
        f"#define BAUD {UART.baud}UL",
        f"#define RX_BUFFER_BYTES {UART.rx_buffer_bytes}",
        f"#define TX_BUFFER_BYTES {UART.tx_buffer_bytes}",
        f"#define RX_BYTES_PER_PASS {FIRMWARE.rx_bytes_per_pass}",
        f"#define RX_FRAMES_PER_PASS {FIRMWARE.rx_frames_per_pass}",
        f"#define TELEMETRY_RESERVE_BYTES {TELEMETRY_RESERVE_BYTES}",
        f"#define ODOMETRY_EVERY_TICKS {FIRMWARE.odometry_every_ticks}",
        f"#define STATUS_PERIOD_TICKS {ticks(FIRMWARE.status_period_s, 'status_period_s')}",
        f"#define FAULT_INTERVAL_TICKS {ticks(FIRMWARE.fault_interval_s, 'fault_interval_s')}",
        f"#define LOW_BATTERY_MV {FIRMWARE.low_battery_mv}",
    ]


def controller_lines() -> list[str]:
    """The base controller's parameters (floats as C float literals)."""
    c = CONTROLLER
    floats = {
        "CONTROL_PERIOD_S": c.control_period_s,
        "COUNTS_PER_M": c.counts_per_m,
        "FF_DUTY_PER_MPS": c.feedforward_duty_per_mps,
        "FF_DUTY_PER_MPS2": c.feedforward_duty_per_mps2,
        "MAX_ACCEL_MPS2": c.max_accel_mps2,
        "KP_DUTY_PER_MPS": c.kp_duty_per_mps,
        "KI_DUTY_PER_M": c.ki_duty_per_m,
        "INTEGRAL_LIMIT_DUTY": c.integral_limit_duty,
        "STOPPED_SPEED_MPS": c.stopped_speed_mps,
        "MAX_SPEED_MPS": c.max_speed_mps,
        "MAX_STEERING_RAD": c.max_steering_rad,
        "STEERING_RATE_RADPS": c.steering_rate_radps,
        "MOUNT_RATE_RADPS": c.mount_rate_radps,
        "MAX_MOUNT_RAD": c.max_mount_rad,
    }
    lines = [f"#define {name} {value!r}f" for name, value in floats.items()]
    period_us = 1e6 / c.control_rate_hz
    assert period_us == round(period_us), "the tick is a whole number of microseconds"
    return lines + [
        f"#define TICK_PERIOD_US {round(period_us)}UL",
        f"#define SPEED_WINDOW_TICKS {ticks(c.speed_window_s, 'speed_window_s')}",
        f"#define WATCHDOG_TICKS {ticks(c.watchdog_timeout_s, 'watchdog_timeout_s')}",
        f"#define EJECT_PULSE_TICKS {ticks(c.eject_pulse_s, 'eject_pulse_s')}",
    ]


def board_lines() -> list[str]:
    """The clock, timers, servo and sensor calibrations, and the pin map."""
    servo_counts_per_us = mega.F_CPU_HZ / mega.SERVO_TIMER_PRESCALER / 1e6
    lines = [
        f"#define F_CPU {mega.F_CPU_HZ}UL",
        f"#define SERVO_TIMER_PRESCALER {mega.SERVO_TIMER_PRESCALER}",
        f"#define SERVO_PERIOD_COUNTS {round(mega.SERVO_PERIOD_S * servo_counts_per_us * 1e6)}",
        f"#define SERVO_COUNTS_PER_US {servo_counts_per_us!r}f",
        f"#define MOTOR_PWM_TOP {mega.F_CPU_HZ // mega.MOTOR_PWM_HZ - 1}",
        f"#define STEERING_CENTRE_US {mega.STEERING_SERVO.centre_us!r}f",
        f"#define STEERING_US_PER_RAD {mega.STEERING_SERVO.us_per_rad!r}f",
        f"#define MOUNT_CENTRE_US {mega.MOUNT_SERVO.centre_us!r}f",
        f"#define MOUNT_US_PER_RAD {mega.MOUNT_SERVO.us_per_rad!r}f",
        f"#define BATTERY_MV_PER_COUNT "
        f"{mega.ADC_REFERENCE_MV * mega.BATTERY_DIVIDER / mega.ADC_COUNTS!r}f",
        f"#define GYRO_RADPS_PER_LSB {math.radians(1.0) / mega.GYRO_LSB_PER_DPS!r}f",
        f"#define GYRO_I2C_ADDRESS 0x{mega.GYRO_I2C_ADDRESS:02X}",
        f"#define GYRO_ZOUT_H 0x{mega.GYRO_ZOUT_H:02X}",
        f"#define GYRO_DLPF_FS 0x{mega.GYRO_DLPF_FS:02X}",
        f"#define GYRO_DLPF_FS_VALUE 0x{mega.GYRO_DLPF_FS_VALUE:02X}",
        f"#define GYRO_I2C_HZ {mega.GYRO_I2C_HZ}UL",
        f"#define ENCODER_FORWARD {{{', '.join(str(s) for s in mega.ENCODER_FORWARD)}}}",
    ]
    for pin in mega.PINS:
        name = pin.name.upper()
        lines += [
            f"#define {name}_PORT PORT{pin.port}",
            f"#define {name}_DDR DDR{pin.port}",
            f"#define {name}_PIN PIN{pin.port}",
            f"#define {name}_BIT {pin.bit}",
            f"#define {name}_PORT_LETTER '{pin.port}'",
        ]
        if pin.timer:
            timer, channel = pin.timer[0], pin.timer[1]
            lines += [
                f"#define {name}_OCR OCR{pin.timer}",
                f"#define {name}_TIMER {timer}",
                f"#define {name}_CHANNEL {ord(channel) - ord('A')}",
            ]
    return lines


def header() -> str:
    """The whole header."""
    sections = (link_lines(), message_lines(), enum_lines(), controller_lines(), board_lines())
    body = "\n\n".join("\n".join(section) for section in sections)
    return (
        "/* Generated by firmware/generate_config.py from the Python definitions: do not edit. */\n"
        "#ifndef BALLBOT_CONFIG_H\n#define BALLBOT_CONFIG_H\n\n" + body + "\n\n#endif\n"
    )


def main(argv: list[str]) -> int:
    """Write the header to the path given."""
    if len(argv) != 1:
        print("usage: generate_config.py OUT.h", file=sys.stderr)
        return 2
    out = Path(argv[0])
    out.parent.mkdir(parents=True, exist_ok=True)
    text = header()
    if not out.exists() or out.read_text() != text:  # keep make's timestamps honest
        out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

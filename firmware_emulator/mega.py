"""The Arduino Mega 2560 the C firmware runs on: its clock, its pin map, what hangs off the pins.

One definition for the firmware in C (``firmware/generate_config.py`` writes these into its
header), for the simavr harness's Python side (``firmware_emulator/avr.py``, which turns pulse
widths back into angles) and for docs/firmware.md's pin map (checked against ``PINS`` by the
tests). Datasheet facts: ATmega2560 (Atmel doc2549), ITG-3200 (InvenSense PS-ITG-3200A),
VNH2SP30 (ST, the monster moto driver's INA/INB/PWM inputs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

F_CPU_HZ = 16_000_000  # the Mega's crystal
# The fuse-selected start-up delay after a reset (Arduino's low fuse 0xFF: 16K CK + 65 ms):
# a reset holds the MCU this long before its first instruction.
STARTUP_DELAY_S = 0.065


@dataclass(frozen=True, slots=True)
class Pin:
    """One pin the firmware uses.

    Attributes:
        name: what it is for (a C identifier once upper-cased).
        port: the AVR port letter.
        bit: the bit in that port.
        arduino: the Mega board's label for it.
        what: what is wired there.
        timer: the output compare that drives it ("3A": OC3A), or "" for a plain pin.
    """

    name: str
    port: str
    bit: int
    arduino: str
    what: str
    timer: str = ""


PINS: tuple[Pin, ...] = (
    Pin("uart_rx", "E", 0, "D0 (RX0)", "PandaBoard UART TX, 115200 8N1 (through a level shifter)"),
    Pin("uart_tx", "E", 1, "D1 (TX0)", "PandaBoard UART RX"),
    Pin("steering_servo", "E", 3, "D5", "steering servo signal (OC3A, 50 Hz)", "3A"),
    Pin("pan_servo", "E", 4, "D2", "pan servo signal (OC3B, 50 Hz)", "3B"),
    Pin("tilt_servo", "E", 5, "D3", "tilt servo signal (OC3C, 50 Hz)", "3C"),
    Pin("motor_pwm", "H", 3, "D6", "drive motor driver PWM (OC4A, 20 kHz)", "4A"),
    Pin("motor_ina", "H", 4, "D7", "drive motor driver INA (forward)"),
    Pin("motor_inb", "H", 5, "D8", "drive motor driver INB (reverse); both low: brake"),
    Pin("encoder_a", "D", 2, "D19", "wheel encoder channel A (INT2, both edges)"),
    Pin("encoder_b", "D", 3, "D18", "wheel encoder channel B (INT3, both edges)"),
    Pin("gyro_scl", "D", 0, "D21 (SCL)", "ITG-3200 gyro I2C clock (SparkFun 9DOF)"),
    Pin("gyro_sda", "D", 1, "D20 (SDA)", "ITG-3200 gyro I2C data"),
    Pin("battery", "F", 0, "A0", "battery through a 20k/10k divider (a third of the pack)"),
    Pin("top_roller", "A", 0, "D22", "top roller relay (on)"),
    Pin("top_roller_reverse", "A", 1, "D23", "top roller reversing relay (DPDT: eject)"),
    Pin("bottom_roller", "A", 2, "D24", "bottom roller relay (on)"),
    Pin("tick_busy", "C", 0, "D37", "high while a control tick runs (for a scope; timing)"),
    Pin("decode_busy", "C", 1, "D36", "high while a frame is decoded (for a scope; timing)"),
)


@dataclass(frozen=True, slots=True, kw_only=True)
class ServoCalibration:
    """A hobby servo: pulse width for an angle, linear about the centre.

    Attributes:
        centre_us: pulse width at zero angle.
        us_per_rad: pulse width change per radian (positive: a longer pulse is more left/down).
    """

    centre_us: float
    us_per_rad: float

    def pulse_us(self, angle_rad: float) -> float:
        """The pulse width that sets ``angle_rad``."""
        return self.centre_us + self.us_per_rad * angle_rad

    def angle_rad(self, pulse_us: float) -> float:
        """The angle a pulse of ``pulse_us`` sets."""
        return (pulse_us - self.centre_us) / self.us_per_rad


# Steering: the servo's +/-45 degrees through the linkage give the wheels +/-0.5 rad.
STEERING_SERVO = ServoCalibration(centre_us=1500.0, us_per_rad=1000.0)
# Pan and tilt: 180-degree servos, 500 to 2500 us for -pi/2 to +pi/2.
MOUNT_SERVO = ServoCalibration(centre_us=1500.0, us_per_rad=2000.0 / math.pi)
SERVO_PERIOD_S = 0.020  # 50 Hz frames
SERVO_TIMER_PRESCALER = 8  # Timer3 counts at 2 MHz: 0.5 us a count
MOTOR_PWM_HZ = 20_000  # above hearing; the VNH2SP30 takes up to 20 kHz
# The battery reaches A0 through a 20k/10k divider; the ADC's reference is AVcc (5 V).
BATTERY_DIVIDER = 3.0
ADC_REFERENCE_MV = 5000
ADC_COUNTS = 1024
# ITG-3200: 14.375 LSB per deg/s at its +/-2000 deg/s range; I2C address 0x68 (AD0 low).
GYRO_LSB_PER_DPS = 14.375
GYRO_I2C_ADDRESS = 0x68
GYRO_ZOUT_H = 0x21  # register of the z rate's high byte (the low byte follows)
GYRO_DLPF_FS = 0x16  # full scale and low-pass register
GYRO_DLPF_FS_VALUE = 0x1B  # FS_SEL=3 (+/-2000 deg/s), DLPF_CFG=3 (42 Hz)
GYRO_I2C_HZ = 400_000


# The quadrature states (A << 1 | B) in the order a forward-turning wheel steps through them:
# A leads B. One step is one count (x4 decoding: every edge of either channel counts).
ENCODER_FORWARD = (0b00, 0b10, 0b11, 0b01)


def gyro_raw(yaw_rate_radps: float) -> int:
    """The ITG-3200's z reading (signed 16 bits, saturating) for a yaw rate."""
    raw = round(math.degrees(yaw_rate_radps) * GYRO_LSB_PER_DPS)
    return max(-32768, min(32767, raw))


def battery_pin_mv(battery_mv: float) -> float:
    """What the ADC pin sees of the pack."""
    return battery_mv / BATTERY_DIVIDER


def pin_table() -> str:
    """The pin map as a Markdown table (docs/firmware.md carries it verbatim)."""
    rows = ["| Mega pin | AVR pin | use | wired to |", "|---|---|---|---|"]
    rows += [f"| {p.arduino} | P{p.port}{p.bit} | {p.name} | {p.what} |" for p in PINS]
    return "\n".join(rows)

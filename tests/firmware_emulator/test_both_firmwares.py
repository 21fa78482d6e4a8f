"""One behaviour, two implementations: the Python emulator and the C binary in simavr.

Each test drives a firmware through the wire only (frames in, frames out) and watches the
board's pins, so it holds for both. Where they must differ, the test says why: the binary's
servo pulses come in 0.5 us counts and its PWM in 1/800 steps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.hal import protocol
from firmware_emulator import mega
from firmware_emulator.board import KinematicBoard
from firmware_emulator.firmware import Firmware
from firmware_emulator.link import CorruptingLink, MemoryLine
from tests.firmware_emulator.test_firmware import of_type

PERIOD_S = 0.01


@pytest.fixture(params=["python", "avr"])
def make_firmware(request):
    """Build a firmware of the parametrized kind on a board and a line; closed at teardown."""
    made = []
    if request.param == "avr":
        request.getfixturevalue("avr_binary")
        from firmware_emulator.avr_firmware import AvrFirmware

        kind = AvrFirmware
    else:
        kind = Firmware

    def build(board, link):
        made.append(kind(board, link))
        return made[-1]

    yield build
    for firmware in made:
        firmware.close()


def run(firmware, seconds, each=None):
    """Let ``seconds`` pass a period at a time, as VirtualHost does: world, then loop."""
    for _ in range(round(seconds / PERIOD_S)):
        if each is not None:
            each()
        firmware.board.advance(PERIOD_S)
        firmware.step()


def handshake(line, firmware):
    line.send(protocol.Hello())
    run(firmware, 0.05)
    acks = of_type(line.received(), protocol.HelloAck)
    assert acks and acks[-1].protocol_version == protocol.PROTOCOL_VERSION
    return acks[-1]


def drive(line, speed_mps=1.0, steering_rad=0.0):
    return lambda: line.send(protocol.Drive(speed_mps=speed_mps, steering_rad=steering_rad))


def test_the_watchdog_stops_the_motor_250_ms_after_the_link_goes_quiet(make_firmware):
    line, board = MemoryLine(), KinematicBoard()
    firmware = make_firmware(board, line)
    handshake(line, firmware)
    run(firmware, 1.0, drive(line))
    last_drive_s = board.now_s()  # the loop at this time took the last DRIVE
    stopped_s = None
    for _ in range(50):
        run(firmware, PERIOD_S)
        if stopped_s is None and board.duty == 0.0:
            stopped_s = board.now_s()
    assert stopped_s - last_drive_s == pytest.approx(0.25, abs=0.01)
    faults = of_type(line.received(), protocol.Fault)
    assert [f.code for f in faults] == [protocol.FaultCode.DRIVE_WATCHDOG]
    ((drive_s, tripped_s),) = firmware.watchdog_trips()
    assert tripped_s - drive_s == pytest.approx(0.25, abs=0.01)


def test_corrupted_frames_are_dropped_and_counted_by_the_firmware(make_firmware):
    line, board = MemoryLine(), KinematicBoard()
    # Bit flips on the way to the firmware only: its answers arrive whole, to be read.
    corrupted = CorruptingLink(line, 0.05, np.random.default_rng(7), writes=False)
    firmware = make_firmware(board, corrupted)
    for _ in range(20):  # HELLO until one gets through both ways
        line.send(protocol.Hello())
        run(firmware, 0.05)
    run(firmware, 3.0, drive(line, 0.5, 0.1))
    status = of_type(line.received(), protocol.Status)[-1]  # the firmware's own counters
    assert status.rx_dropped_crc + status.rx_dropped_framing > 0
    assert status.rx_frames > 20
    # What got through was obeyed, what did not was never acted on. The binary's steering
    # comes back from its 0.5 us servo counts (5e-4 rad a count); the emulator's is exact.
    assert board.steering_rad == pytest.approx(0.1, abs=1e-3)
    assert board.speed_mps == pytest.approx(0.5, rel=0.1)


def test_a_reset_mid_run_forgets_the_link_until_the_host_says_hello_again(make_firmware):
    line, board = MemoryLine(), KinematicBoard()
    firmware = make_firmware(board, line)
    assert handshake(line, firmware).boot_count == 1
    run(firmware, 0.5, drive(line))
    firmware.reset(protocol.ResetCause.BROWN_OUT)
    duties = []
    run(firmware, 1.0, lambda: (drive(line)(), duties.append(board.duty)))  # not greeted
    assert max(duties[1:]) == 0.0  # the motor stays off from the reset on
    messages = line.received()
    assert protocol.FaultCode.NOT_LINKED in {f.code for f in of_type(messages, protocol.Fault)}
    status = of_type(messages, protocol.Status)[-1]
    assert status.reset_cause == protocol.ResetCause.BROWN_OUT
    assert not status.flags & protocol.Flags.LINKED
    ack = handshake(line, firmware)
    assert ack.boot_count == 2 and ack.reset_cause == protocol.ResetCause.BROWN_OUT
    run(firmware, 1.0, drive(line))
    assert board.speed_mps > 0.5


def test_the_pid_holds_1_mps_within_2_percent_on_the_twins_motor(make_firmware):
    line, board = MemoryLine(), KinematicBoard()  # the twin's motor: 6.45 m/s, 0.74 s lag
    firmware = make_firmware(board, line)
    handshake(line, firmware)
    run(firmware, 4.0, drive(line))
    speeds = []
    run(firmware, 2.0, lambda: (drive(line)(), speeds.append(board.speed_mps)))
    assert np.mean(speeds) == pytest.approx(1.0, rel=0.02)
    assert max(abs(s - 1.0) for s in speeds) < 0.02
    odometry = of_type(line.received(), protocol.Odometry)
    assert odometry[-1].speed_mps == pytest.approx(1.0, rel=0.05)  # counts over 60 ms


def test_odometry_comes_every_20_ms_of_firmware_time(make_firmware):
    line, board = MemoryLine(), KinematicBoard()
    firmware = make_firmware(board, line)
    handshake(line, firmware)
    run(firmware, 1.0, drive(line, 0.5))
    times = [o.firmware_time_us for o in of_type(line.received(), protocol.Odometry)]
    assert set(np.diff(times)) == {20000}


def test_odometrys_yaw_rate_is_the_gyros(make_firmware):
    line, board = MemoryLine(), KinematicBoard()
    firmware = make_firmware(board, line)
    handshake(line, firmware)
    run(firmware, 4.0, drive(line, 0.5, -0.2))  # turning clockwise, at a steady speed by now
    assert board.yaw_rate_radps() < -0.3
    odometry = of_type(line.received(), protocol.Odometry)[-1]
    # The binary reads the ITG-3200's z register over TWI: in steps of one LSB, 1.2e-3 rad/s.
    lsb_radps = math.radians(1.0) / mega.GYRO_LSB_PER_DPS
    assert odometry.yaw_rate_radps == pytest.approx(board.yaw_rate_radps(), abs=lsb_radps)

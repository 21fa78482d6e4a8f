"""SerialRobot against the firmware emulator on a real pty, through pyserial.

Virtual time: the driver's clock is the firmware's loop (VirtualHost), so nothing sleeps; one
test runs the emulator as a separate process on the wall clock.
"""

from __future__ import annotations

import contextlib
import errno
import os
import subprocess
import sys
import tty

import numpy as np
import pytest
import serial

from ballbot.config import SettingError
from ballbot.hal import protocol
from ballbot.hal.messages import DriveCommand, Odometry
from ballbot.hal.serial_port import open_error
from ballbot.hal.serial_robot import (
    HandshakeFailed,
    NotASerialPort,
    PortBusy,
    PortNotFound,
    PortNotPermitted,
    ProtocolVersionMismatch,
    SerialRobot,
    SerialRobotConfig,
)
from firmware_emulator.board import KinematicBoard
from firmware_emulator.firmware import Firmware
from firmware_emulator.host import VirtualHost
from firmware_emulator.link import CorruptingLink, FdLink

DRIVE = DriveCommand(speed_mps=0.8, steering_rad=0.0)


class Line:
    """A pty, the firmware on its master side, the driver on its slave path."""

    def __init__(self, corruption: float = 0.0, seed: int = 0, after_tick=None) -> None:
        self.master, self.slave = os.openpty()
        for fd in (self.master, self.slave):
            tty.setraw(fd)
        self.path = os.ttyname(self.slave)
        link = FdLink(self.master)
        if corruption:
            link = CorruptingLink(link, corruption, np.random.default_rng(seed))
        self.board = KinematicBoard()
        self.firmware = Firmware(self.board, link)
        self.host = VirtualHost(self.firmware, self.board, after_tick)

    def robot(self, attempts: int = 5) -> SerialRobot:
        return SerialRobot(
            SerialRobotConfig(port=self.path, handshake_attempts=attempts), clock=self.host
        )

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


@pytest.fixture
def line():
    made = Line()
    yield made
    made.close()


def drive(robot, seconds, command=DRIVE):
    seen = []
    end = robot.now_s() + seconds
    while robot.now_s() < end:
        event = robot.next_event(end - robot.now_s())
        if isinstance(event, Odometry):
            seen.append(event)
            if command is not None:
                robot.send_drive(command)
    return seen


def test_handshake_links_and_odometry_comes_at_constant_spacing(line):
    robot = line.robot()
    assert robot.linked and line.firmware.linked
    odometry = drive(robot, 2.0)
    spacing = np.diff([o.t_s for o in odometry])
    assert len(odometry) == pytest.approx(100, abs=2)
    assert spacing.mean() == pytest.approx(0.02, abs=1e-9)
    assert spacing.std() < 1e-9  # jitter in sim time: none
    robot.close()


def test_drive_moves_the_car_and_the_encoder_tracks_it(line):
    robot = line.robot()
    odometry = drive(robot, 3.0)
    assert line.board.speed_mps == pytest.approx(0.8, rel=0.05)
    assert odometry[-1].speed_mps == pytest.approx(0.8, rel=0.1)
    assert odometry[-1].distance_m == pytest.approx(line.board._distance_m, abs=0.03)
    assert robot.stats.lost == 0 and robot.stats.dropped_crc == 0


def test_watchdog_stops_the_car_250_ms_after_the_last_drive(line):
    robot = line.robot()
    drive(robot, 2.0)
    odometry = drive(robot, 3.0, command=None)
    ((last_drive_s, stopped_s),) = line.firmware.controller.trips
    assert stopped_s - last_drive_s == pytest.approx(0.25, abs=0.02)
    assert abs(odometry[-1].speed_mps) < 0.05
    assert robot.stats.faults == {"DRIVE_WATCHDOG": 1}


def test_a_firmware_reset_is_survived_without_a_jump_in_odometry(line):
    robot = line.robot()
    before = drive(robot, 2.0)
    line.firmware.reset(protocol.ResetCause.BROWN_OUT)
    after = drive(robot, 3.0)
    assert robot.stats.firmware_resets == 1
    assert robot.linked and line.firmware.linked and line.firmware.boot_count == 2
    distances = [o.distance_m for o in before + after]
    steps = np.diff(distances)
    assert steps.min() >= -1e-9 and steps.max() < 0.05  # continuous, never backwards
    times = np.diff([o.t_s for o in before + after])
    assert times.min() >= 0.0
    assert line.board.speed_mps > 0.5  # driving again after the re-handshake


def test_a_disconnect_is_survived_without_a_jump_in_odometry(line):
    robot = line.robot()
    before = drive(robot, 1.5)
    os.close(robot._port.fd)  # the cable is pulled: the driver's descriptor goes bad
    after = drive(robot, 3.0)
    assert robot.stats.reconnects >= 1 and robot.linked
    steps = np.diff([o.distance_m for o in before + after])
    assert steps.min() >= -1e-9 and steps.max() < 0.1
    assert after[-1].distance_m == pytest.approx(line.board._distance_m, abs=0.03)


def test_a_missing_port_names_itself(tmp_path):
    path = str(tmp_path / "ttyNONE")
    with pytest.raises(PortNotFound, match=path):
        SerialRobot(SerialRobotConfig(port=path))


def test_a_busy_port_is_reported(line):
    holder = serial.Serial(line.path, exclusive=True)
    try:
        with pytest.raises(PortBusy, match=line.path):
            line.robot()
    finally:
        holder.close()


class SilentClock:
    """Virtual time on a line nobody answers: waiting just moves the clock."""

    def __init__(self) -> None:
        self.t = 0.0

    def now_s(self) -> float:
        return self.t

    def wait(self, timeout_s: float, fileno: int | None = None) -> None:
        self.t += max(timeout_s, 1e-3)


def test_a_device_that_never_answers_fails_the_handshake_in_bounded_time(line):
    clock = SilentClock()
    with pytest.raises(HandshakeFailed, match=line.path) as caught:
        SerialRobot(SerialRobotConfig(port=line.path), clock=clock)
    assert "HELLO_ACK" in str(caught.value) and "protocol v1" in str(caught.value)
    assert clock.t == pytest.approx(5 * 0.5, abs=0.01)


def test_a_firmware_speaking_another_version_is_refused(line, monkeypatch):
    import firmware_emulator.firmware as firmware_module

    monkeypatch.setattr(firmware_module, "PROTOCOL_VERSION", 2)
    with pytest.raises(ProtocolVersionMismatch, match="v2") as caught:
        line.robot()
    assert "v1" in str(caught.value)


def test_a_firmware_that_comes_back_speaking_another_version_is_said_not_rehelloed_forever(
    line, monkeypatch
):
    import firmware_emulator.firmware as firmware_module

    robot = line.robot()
    drive(robot, 1.0)
    monkeypatch.setattr(firmware_module, "PROTOCOL_VERSION", 2)  # reflashed while it was down
    line.firmware.reset(protocol.ResetCause.POWER_ON)
    with pytest.raises(ProtocolVersionMismatch, match="speaks protocol v2"):
        drive(robot, 3.0)


def test_corruption_both_ways_costs_frames_not_correctness():
    corrupted = Line(corruption=0.02, seed=3)
    try:
        robot = corrupted.robot(attempts=20)  # a bad line loses HELLOs too
        odometry = drive(robot, 5.0)
        assert robot.stats.dropped_crc + robot.stats.dropped_framing > 10
        assert robot.stats.lost > 0
        assert corrupted.firmware.decoder.stats.dropped_crc > 0
        assert len(odometry) > 150  # most of the 250 still arrive
        assert corrupted.board.speed_mps == pytest.approx(0.8, rel=0.1)
        assert odometry[-1].distance_m == pytest.approx(corrupted.board._distance_m, abs=0.05)
    finally:
        corrupted.close()


def test_garbage_and_truncated_frames_from_the_device_are_counted(line):
    robot = line.robot()
    frame = protocol.encode_frame(protocol.Pong(nonce=1, firmware_time_us=0), 9)
    os.write(line.master, b"\x17\x42garbage\x00" + frame[:4] + b"\x00" + b"\xff" * 100 + b"\x00")
    drive(robot, 0.2)
    assert robot.stats.dropped_framing >= 3
    assert robot.linked


def test_odometry_no_sensor_could_give_is_dropped_and_counted(line):
    """A yaw rate past the gyro's range passes the CRC (a fault): it must not reach the filter.

    (A NaN or an infinity never gets this far: the decoder drops it as a framing error.)
    """
    robot = line.robot()
    drive(robot, 0.2)
    honest = line.board.yaw_rate_radps
    line.board.yaw_rate_radps = lambda: 1e4  # rad/s: past the ITG-3200's 2000 deg/s
    during = drive(robot, 0.2)
    line.board.yaw_rate_radps = honest
    after = drive(robot, 0.4)
    assert during == [] and robot.stats.implausible == pytest.approx(10, abs=1)
    assert len(after) >= 8 and robot.linked  # the honest ones after them come through
    assert all(abs(o.yaw_rate_radps) < 1.0 for o in after)
    assert protocol.odometry_problem(45.0, 0.0) == "speed 45.0 m/s (at most 30)"


def test_ping_round_trip_is_one_control_period_in_virtual_time(line):
    robot = line.robot()
    assert robot.ping() == pytest.approx(0.01, abs=1e-9)


def test_the_emulator_process_serves_a_pty_in_real_time():
    process = subprocess.Popen(
        [sys.executable, "-m", "firmware_emulator", "--pty"], stdout=subprocess.PIPE, text=True
    )
    try:
        banner = process.stdout.readline()
        path = banner.split("serving ")[1].split(" ")[0]
        robot = SerialRobot(SerialRobotConfig(port=path, handshake_timeout_s=1.0))
        odometry = drive(robot, 1.0)
        robot.close()
        spacing = np.diff([o.t_s for o in odometry])
        assert len(odometry) > 30  # 50 Hz, minus a start-up
        assert np.median(spacing) == pytest.approx(0.02, abs=0.002)
    finally:
        process.terminate()
        process.wait(timeout=5)


def test_the_16_bit_counter_and_32_bit_clock_are_unwrapped(line):
    # Start the firmware's counter and clock just short of their wraps.
    line.firmware._encoder_origin = line.board.encoder_count() - (65536 - 60)
    line.firmware._boot_s = line.board.now_s() - (2**32 - 500_000) / 1e6
    robot = line.robot()
    odometry = drive(robot, 3.0)
    counts = [o.encoder_count for o in odometry]
    assert counts[0] < 65536 < counts[-1]  # carried on through the wrap
    assert np.diff(counts).min() >= 0
    spacing = np.diff([o.t_s for o in odometry])
    assert spacing == pytest.approx(np.full(len(spacing), 0.02), abs=1e-6)  # through 2^32 us


NOISE = b"\x17\x42 line noise, no delimiter"


def test_line_noise_from_the_firmware_side_costs_no_frame_after_it(line):
    robot = line.robot()
    drive(robot, 0.2)
    os.write(line.master, NOISE)  # noise on the line, then the firmware's next frames
    drive(robot, 0.5)
    assert robot.stats.lost == 0  # the very next frame was received
    assert robot.stats.dropped_framing == 1  # the noise, ended by that frame's delimiter


def test_line_noise_from_the_host_side_costs_no_drive_after_it(line):
    robot = line.robot()
    drive(robot, 0.2)
    line.host.wait(0.01)  # every frame sent so far has reached the firmware
    received_before = line.firmware.decoder.stats.frames
    sent_before = robot.stats.frames_sent
    os.write(line.slave, NOISE)  # noise towards the firmware, then the driver's next DRIVE
    drive(robot, 0.5)
    line.host.wait(0.01)  # the last DRIVE reaches the firmware
    fw = line.firmware.decoder.stats
    assert fw.frames - received_before == robot.stats.frames_sent - sent_before
    assert fw.dropped_framing + fw.dropped_crc == 1


def test_an_overflow_of_the_firmwares_receive_ring_reaches_the_host_as_a_fault():
    pings = b"".join(protocol.encode_frame(protocol.Ping(nonce=i), i) for i in range(100))
    flooding = Line(after_tick=lambda t_s: _pour(flooding.slave, pings))
    try:
        robot = flooding.robot()
        os.set_blocking(flooding.slave, False)
        odometry = drive(robot, 1.0, command=None)  # a host gone mad: PINGs, no DRIVE
        assert robot.stats.faults.get("RX_OVERFLOW", 0) >= 1
        lost = flooding.firmware.uart.rx_overflow_bytes
        assert 0 < robot.stats.firmware["rx_overflow_bytes"] <= lost
        spacing = np.diff([o.t_s for o in odometry])
        assert len(odometry) >= 45 and spacing == pytest.approx(np.full(len(spacing), 0.02))
    finally:
        flooding.close()


def _pour(fd: int, data: bytes) -> None:
    """Write what the pty takes (a host writing as fast as it can), without blocking."""
    if not os.get_blocking(fd):
        with contextlib.suppress(BlockingIOError):
            os.write(fd, data)


def test_a_port_that_vanishes_mid_run_is_retried_until_it_returns(line, tmp_path):
    path = tmp_path / "ttyBASE"  # a udev symlink to the adapter, as on the robot
    path.symlink_to(line.path)
    robot = SerialRobot(SerialRobotConfig(port=str(path)), clock=line.host)
    drive(robot, 0.5)
    path.unlink()  # the USB adapter is unplugged: its node goes, its descriptor fails
    os.close(robot._port.fd)
    assert drive(robot, 2.0) == []  # no odometry, no exception, next_event still returns
    assert not robot.linked and robot.stats.reconnects == 0
    assert len(line.firmware.controller.trips) == 1  # the firmware stopped the car
    path.symlink_to(line.path)  # plugged back in
    odometry = drive(robot, 2.0)
    assert robot.stats.reconnects == 1 and robot.linked and len(odometry) > 50
    robot.close()


def test_closing_after_the_port_failed_does_not_raise(line):
    robot = line.robot()
    drive(robot, 0.2)
    os.close(line.master)  # the far end is gone: the closing DRIVE cannot be written
    line.master = os.open(os.devnull, os.O_RDONLY)  # something for Line.close to close
    robot.close()
    robot.close()  # twice is fine too


@pytest.mark.parametrize("kind", ["directory", "regular file"])
def test_a_path_that_is_not_a_serial_port_is_refused_by_name(tmp_path, kind):
    path = tmp_path / "ttyX"
    if kind == "directory":
        path.mkdir()
    else:
        path.write_bytes(b"")
    with pytest.raises(NotASerialPort, match=f"{path} is a {kind}, not a serial port"):
        SerialRobot(SerialRobotConfig(port=str(path)), clock=SilentClock())


def test_a_device_that_is_not_a_terminal_is_refused_by_name():
    with pytest.raises(NotASerialPort, match="/dev/null is not a terminal device"):
        SerialRobot(SerialRobotConfig(port="/dev/null"), clock=SilentClock())


@pytest.mark.parametrize(
    ("settings", "key"),
    [
        ({"port": ""}, "port"),
        ({"baud": 0}, "baud"),
        ({"baud": -3}, "baud"),
        ({"baud": 9600}, "baud"),  # the odometry alone needs 11760
        ({"baud": 1.5}, "baud"),
        ({"baud": 2**31}, "baud"),  # pyserial's termios call overflowed: a traceback
        ({"handshake_attempts": 0}, "handshake_attempts"),
        ({"handshake_timeout_s": float("nan")}, "handshake_timeout_s"),
        ({"reconnect_interval_s": 0.0}, "reconnect_interval_s"),
    ],
)
def test_settings_that_cannot_work_are_refused_naming_the_setting(settings, key):
    with pytest.raises(SettingError) as caught:
        SerialRobotConfig(**{"port": "/dev/ttyO3", **settings})
    assert caught.value.key == key


def test_a_port_lost_while_handshaking_is_said_so(line, monkeypatch):
    def lose_the_port(self, message):
        self._disconnected()

    monkeypatch.setattr(SerialRobot, "_send", lose_the_port)
    with pytest.raises(HandshakeFailed, match="the port failed while handshaking"):
        SerialRobot(SerialRobotConfig(port=line.path), clock=SilentClock())


def test_a_firmware_nobody_talks_to_keeps_running_and_links_at_once_when_a_host_comes(line):
    for _ in range(3000):  # 30 s with the port closed: 35 KB of odometry, more than a pty holds
        line.host.wait(0.01)
    assert line.firmware.link.bytes_lost > 0  # what did not fit was dropped, never blocked
    assert line.firmware.controller.trips == [] and line.board.speed_mps == 0.0  # never armed
    robot = line.robot()
    odometry = drive(robot, 0.5)
    assert robot.linked and robot.stats.dropped_framing == 0  # no stale half frame read
    assert odometry[0].distance_m == pytest.approx(0.0, abs=0.01)


@pytest.mark.parametrize(
    ("code", "kind", "said"),
    [
        (errno.EACCES, PortNotPermitted, "dialout group"),
        (errno.EBUSY, PortBusy, "another program"),
        (errno.ENOENT, PortNotFound, "vanished"),
        (errno.ENOTTY, NotASerialPort, "not a terminal device"),
    ],
)
def test_each_way_pyserial_fails_to_open_becomes_its_typed_one_line_error(code, kind, said):
    # Running as root, a permission error cannot be made for real: map pyserial's exception.
    error = open_error("/dev/ttyO3", serial.SerialException(code, os.strerror(code)))
    assert type(error) is kind and said in str(error) and "/dev/ttyO3" in str(error)
    assert "\n" not in str(error)

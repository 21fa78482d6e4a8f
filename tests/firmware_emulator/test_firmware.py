"""The firmware's message loop on the kinematic board, over an in-memory line."""

from __future__ import annotations

import pytest

from ballbot.hal import protocol
from firmware_emulator.board import KinematicBoard
from firmware_emulator.firmware import Firmware
from firmware_emulator.link import CorruptingLink


class MemoryLine:
    """Both ends of a line in memory: the host writes ``to_firmware``, reads ``from_firmware``."""

    def __init__(self) -> None:
        self.to_firmware = bytearray()
        self.from_firmware = bytearray()
        self.decoder = protocol.FrameDecoder()
        self.seq = 0

    # the firmware's end (ByteLink)
    def read(self) -> bytes:
        data, self.to_firmware = bytes(self.to_firmware), bytearray()
        return data

    def write(self, data: bytes) -> None:
        self.from_firmware += data

    # the host's end
    def send(self, message: protocol.Message) -> None:
        self.to_firmware += protocol.encode_frame(message, self.seq)
        self.seq += 1

    def received(self) -> list[protocol.Message]:
        data, self.from_firmware = bytes(self.from_firmware), bytearray()
        return [r.message for r in self.decoder.feed(data)]


def run(firmware: Firmware, seconds: float) -> None:
    for _ in range(round(seconds / 0.01)):
        firmware.step()
        firmware.board.advance(0.01)


def of_type(messages, cls):
    return [m for m in messages if isinstance(m, cls)]


@pytest.fixture
def line():
    return MemoryLine()


@pytest.fixture
def firmware(line):
    return Firmware(KinematicBoard(), line)


def handshake(line, firmware):
    line.send(protocol.Hello())
    run(firmware, 0.02)
    acks = of_type(line.received(), protocol.HelloAck)
    assert acks and acks[0].protocol_version == protocol.PROTOCOL_VERSION
    return acks[0]


def test_drive_before_the_handshake_is_ignored_and_reported(line, firmware):
    line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0))
    run(firmware, 0.5)
    assert firmware.board.speed_mps == 0.0
    faults = of_type(line.received(), protocol.Fault)
    assert faults[0].code == protocol.FaultCode.NOT_LINKED


def test_a_wrong_protocol_version_is_refused(line, firmware):
    line.send(protocol.Hello(protocol_version=9))
    run(firmware, 0.02)
    messages = line.received()
    assert of_type(messages, protocol.Fault)[0].code == protocol.FaultCode.BAD_VERSION
    assert of_type(messages, protocol.HelloAck)[0].protocol_version == 1
    assert not firmware.linked


def test_after_the_handshake_drive_moves_the_car_and_odometry_flows_at_50_hz(line, firmware):
    ack = handshake(line, firmware)
    assert ack.firmware_name.startswith("ballbot-fw")
    for _ in range(100):
        line.send(protocol.Drive(speed_mps=0.8, steering_rad=0.0))
        run(firmware, 0.01)
    odometry = of_type(line.received(), protocol.Odometry)
    assert len(odometry) == 50
    times = [o.firmware_time_us for o in odometry]
    assert {b - a for a, b in zip(times, times[1:], strict=False)} == {20000}
    assert odometry[-1].flags & protocol.Flags.LINKED
    assert firmware.board.speed_mps == pytest.approx(0.8, rel=0.1)


def test_watchdog_stops_the_motors_250_ms_after_the_last_drive(line, firmware):
    handshake(line, firmware)
    for _ in range(50):
        line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0, pickup=1))
        run(firmware, 0.01)
    run(firmware, 0.4)
    ((last_drive_s, stopped_s),) = firmware.controller.trips
    assert stopped_s - last_drive_s == pytest.approx(0.25, abs=0.02)
    messages = line.received()
    assert any(
        f.code == protocol.FaultCode.DRIVE_WATCHDOG for f in of_type(messages, protocol.Fault)
    )
    assert of_type(messages, protocol.Odometry)[-1].flags & protocol.Flags.WATCHDOG_TRIPPED


def test_the_encoder_counter_is_16_bits_and_wraps(line):
    board = KinematicBoard()
    firmware = Firmware(board, line)
    handshake(line, firmware)
    board._distance_m += (65536 - 50) / 204.0  # as if it had driven 321 m since boot
    line.received()
    for _ in range(250):
        line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0))
        run(firmware, 0.01)
    counts = [o.encoder_count for o in of_type(line.received(), protocol.Odometry)]
    assert max(counts) < 65536
    assert counts[-1] < counts[0]  # wrapped (the firmware counts from its own boot)


def test_a_brown_out_reboots_the_firmware_which_forgets_the_link(line, firmware):
    handshake(line, firmware)
    line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0))
    run(firmware, 0.1)
    firmware.board.battery = 5500  # the drive motor's current sags a weak pack
    run(firmware, 0.01)
    firmware.board.battery = 7000
    assert firmware.boot_count == 2 and not firmware.linked
    assert firmware.reset_cause is protocol.ResetCause.BROWN_OUT
    status = of_type(line.received(), protocol.Status)[-1]
    assert status.reset_cause == protocol.ResetCause.BROWN_OUT
    assert not status.flags & protocol.Flags.LINKED
    line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0))
    run(firmware, 1.0)
    assert firmware.board.speed_mps < 0.2  # no DRIVE obeyed until a new HELLO
    ack = handshake(line, firmware)
    assert ack.boot_count == 2 and ack.reset_cause == protocol.ResetCause.BROWN_OUT


def test_ping_is_answered_with_the_nonce(line, firmware):
    line.send(protocol.Ping(nonce=0xDEADBEEF))
    run(firmware, 0.01)
    assert of_type(line.received(), protocol.Pong)[0].nonce == 0xDEADBEEF


def test_corrupted_commands_are_dropped_and_counted_never_applied(line, rng):
    firmware = Firmware(KinematicBoard(), CorruptingLink(line, 0.05, rng))
    line.send(protocol.Hello())
    for _ in range(20):
        run(firmware, 0.05)
        line.send(protocol.Hello())
    for _ in range(300):
        line.send(protocol.Drive(speed_mps=0.5, steering_rad=0.1))
        run(firmware, 0.01)
    stats = firmware.decoder.stats
    assert stats.dropped_crc + stats.dropped_framing > 0
    assert stats.frames > 0
    assert firmware.controller.outputs.steering_rad == pytest.approx(0.1, abs=1e-6)
    assert firmware.board.speed_mps == pytest.approx(0.5, rel=0.1)


def test_a_drive_with_an_impossible_pickup_code_is_ignored(line, firmware):
    handshake(line, firmware)
    line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0, pickup=7))
    run(firmware, 0.1)
    assert firmware.board.speed_mps == 0.0
    assert firmware.decoder.stats.unknown == 1

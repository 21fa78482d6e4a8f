"""The firmware's message loop on the kinematic board, over an in-memory line."""

from __future__ import annotations

import numpy as np
import pytest

from ballbot.hal import protocol
from firmware_emulator.board import KinematicBoard
from firmware_emulator.firmware import Firmware, FirmwareConfig
from firmware_emulator.link import CorruptingLink, MemoryLine
from firmware_emulator.uart import UartConfig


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
    run(firmware, 0.02)  # the line carries it during the first loop; the second answers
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


def test_a_link_corrupting_reads_only_leaves_writes_whole(line, rng):
    link = CorruptingLink(line, 1.0, rng, writes=False)  # every byte read has a bit flipped
    line.to_firmware += bytes(64)
    assert all(byte != 0 for byte in link.read(64))
    link.write(bytes(64))
    assert bytes(line.from_firmware) == bytes(64)
    assert link.bytes_corrupted == 64


def test_a_drive_with_an_impossible_pickup_code_is_ignored(line, firmware):
    handshake(line, firmware)
    line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0, pickup=7))
    run(firmware, 0.1)
    assert firmware.board.speed_mps == 0.0
    assert firmware.decoder.stats.unknown == 1


# What a pass of the emulator's loop costs on the project's 2-core machine, rounded up
# (Firmware.step fed a flood): a fixed part, each byte parsed, each message acted on.
PASS_COST_S, BYTE_COST_S, FRAME_COST_S = 50e-6, 2e-6, 30e-6
PTY_BUFFER_BYTES = 65536  # a host writing as fast as it can keeps the pty this full


def run_charged(firmware, line, seconds, flood=b""):
    """Run the loop on a clock that charges each pass for its work, as micros() would.

    A pass that overruns its 10 ms starts the next one late (the Arduino's loop()). While
    ``flood`` is given, the host keeps the line's buffer full of it. Returns each pass's work.
    """
    board = firmware.board
    end = board.now_s() + seconds
    passes = []
    while board.now_s() < end - 1e-9:
        while flood and len(line.to_firmware) < PTY_BUFFER_BYTES:
            line.to_firmware += flood
        work = firmware.step()
        passes.append(work)
        cost = PASS_COST_S + BYTE_COST_S * work.rx_bytes + FRAME_COST_S * work.frames
        board.advance(max(0.01, cost))
    return passes


def flood_of_pings_mounts_and_noise():
    messages = [protocol.Ping(nonce=i) for i in range(40)]
    messages += [protocol.Mount(pan_rad=0.2, tilt_rad=0.1)] * 10
    frames = [protocol.encode_frame(m, i) for i, m in enumerate(messages)]
    return b"".join(frames) + b"\x17\x42 line noise"


FAST_LINE = FirmwareConfig(uart=UartConfig(baud=1_000_000, rx_buffer_bytes=4096))


@pytest.mark.parametrize(
    "config", [FirmwareConfig(), FAST_LINE], ids=["115200 baud", "1 Mbaud into a 4 KB ring"]
)
def test_a_flood_from_the_host_leaves_the_watchdog_and_odometry_on_time(line, config):
    firmware = Firmware(KinematicBoard(), line, config)
    handshake(line, firmware)
    for _ in range(50):
        line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0))
        run(firmware, 0.01)
    line.received()
    passes = run_charged(firmware, line, 3.0, flood_of_pings_mounts_and_noise())
    latencies = [stopped - last_drive for last_drive, stopped in firmware.controller.trips]
    messages = line.received()
    odometry_us = [o.firmware_time_us for o in of_type(messages, protocol.Odometry)]
    assert len(latencies) == 1 and 0.25 - 1e-9 <= max(latencies) <= 0.25 + 0.01 + 1e-9
    assert len(odometry_us) == 150 and set(np.diff(odometry_us)) == {20000}  # 50 Hz, no gap
    assert max(w.rx_bytes for w in passes) <= firmware.config.rx_bytes_per_pass
    assert max(w.frames for w in passes) <= firmware.config.rx_frames_per_pass
    assert firmware.board.speed_mps < 0.05  # stopped by the watchdog, however busy the line
    faults = of_type(messages, protocol.Fault)
    assert protocol.FaultCode.DRIVE_WATCHDOG in {f.code for f in faults}


def test_what_overflows_the_receive_ring_is_counted_and_reported_as_a_fault(line, firmware):
    handshake(line, firmware)
    pings = b"".join(protocol.encode_frame(protocol.Ping(nonce=i), i) for i in range(100))
    run_charged(firmware, line, 1.0, pings)  # 9.6 PINGs a pass arrive, 8 are handled
    lost = firmware.uart.rx_overflow_bytes
    messages = line.received()
    faults = of_type(messages, protocol.Fault)
    overflows = [f for f in faults if f.code == protocol.FaultCode.RX_OVERFLOW]
    assert lost > 0
    assert 1 <= len(overflows) <= 1.0 / firmware.config.fault_interval_s  # rate-limited
    assert overflows[-1].detail <= lost  # bytes lost since boot, as of that FAULT
    details = [f.detail for f in overflows]
    assert details == sorted(details) and len(set(details)) == len(details)


def test_replies_to_a_flood_never_take_the_room_kept_for_odometry(line, firmware):
    handshake(line, firmware)
    pings = b"".join(protocol.encode_frame(protocol.Ping(nonce=i), i) for i in range(100))
    run_charged(firmware, line, 1.0, pings)  # 8 PONGs a pass: more than the line carries
    messages = line.received()
    assert firmware.uart.tx_dropped_frames > 0  # some PONGs were not sent
    odometry_us = [o.firmware_time_us for o in of_type(messages, protocol.Odometry)]
    assert set(np.diff(odometry_us)) == {20000}
    assert 0 < len(of_type(messages, protocol.Pong)) < 800


def test_drives_before_the_handshake_are_answered_by_rate_limited_faults(line, firmware):
    for _ in range(100):  # 1 s of eight DRIVEs a pass
        for _ in range(8):
            line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0))
        run(firmware, 0.01)
    faults = of_type(line.received(), protocol.Fault)
    assert all(f.code == protocol.FaultCode.NOT_LINKED for f in faults)
    assert 5 <= len(faults) <= 11  # one per 100 ms, not one per DRIVE


def test_a_reset_loses_what_waited_in_the_receive_ring(line, firmware):
    handshake(line, firmware)
    line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.0))
    firmware.uart.service(firmware.board.now_s() + 0.01)  # arrived, not yet parsed
    assert firmware.uart.rx_pending > 0
    firmware.reset(protocol.ResetCause.SOFTWARE)
    assert firmware.uart.rx_pending == 0 and firmware.uart.rx_overflow_bytes == 0

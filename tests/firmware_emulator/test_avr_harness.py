"""What only the AVR binary has: simavr's timing of its peripherals, as the harness sets it.

The harness (firmware/harness/harness.c) corrects simavr 1.6 where it departs from the
datasheet (docs/firmware.md); this holds USART0's byte time to it. The TWI fixes show in
test_both_firmwares.py (ODOMETRY's yaw rate is the gyro's).
"""

from __future__ import annotations

import pytest

from ballbot.hal import protocol
from firmware_emulator.board import KinematicBoard
from firmware_emulator.firmware import FirmwareConfig
from firmware_emulator.link import MemoryLine
from tests.firmware_emulator.test_firmware import of_type

PERIOD_S = 0.01


@pytest.fixture
def binary(avr_binary):
    from firmware_emulator.avr_firmware import AvrFirmware

    line, board = MemoryLine(), KinematicBoard()
    firmware = AvrFirmware(board, line)
    yield line, firmware
    firmware.close()


def test_usart0_sends_a_backlog_at_the_line_rate(binary):
    line, firmware = binary
    line.send(protocol.Hello())
    sent = []
    for _ in range(30):  # more PINGs than the line carries: PONGs back up in the transmit ring
        for nonce in range(12):
            line.send(protocol.Ping(nonce=nonce))
        firmware.board.advance(PERIOD_S)
        sent.append(len(firmware.step().tx))
    assert of_type(line.received(), protocol.Pong)
    # 115200 baud from 16 MHz is UBRR 16 with U2X: 117647 baud, 2.1% fast, 10 bits a byte
    # (8N1). simavr 1.6 alone would send 53 bytes a period (half speed and a parity bit).
    line_bytes = FirmwareConfig().uart.bytes_per_s * PERIOD_S
    assert min(sent[5:]) == pytest.approx(line_bytes, rel=0.03)
    assert max(sent[5:]) == pytest.approx(line_bytes, rel=0.03)

"""Consistent Overhead Byte Stuffing (Cheshire and Baker, IEEE/ACM ToN 7(2), 1999).

COBS removes every zero byte from a frame at a cost of one byte per 254, so a zero can delimit
frames on the wire: a receiver that loses sync resynchronizes at the next zero.
"""

from __future__ import annotations


class CobsError(ValueError):
    """The bytes are not a valid COBS encoding."""


def cobs_encode(data: bytes) -> bytes:
    """Encode ``data``; the result contains no zero byte (append the 0x00 delimiter yourself)."""
    out = bytearray()
    block = bytearray()
    for byte in data:
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(encoded: bytes) -> bytes:
    """Decode one frame (without its delimiter).

    Raises:
        CobsError: a zero byte inside, or a code byte pointing past the end.
    """
    out = bytearray()
    i, n = 0, len(encoded)
    while i < n:
        code = encoded[i]
        if code == 0:
            raise CobsError(f"zero byte at offset {i} inside a COBS frame")
        end = i + code
        if end > n:
            raise CobsError(f"code {code} at offset {i} runs past the frame's {n} bytes")
        block = encoded[i + 1 : end]
        if 0 in block:
            raise CobsError(f"zero byte inside the block at offset {i}")
        out += block
        if code != 255 and end < n:
            out.append(0)
        i = end
    return bytes(out)

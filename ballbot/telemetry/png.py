"""A lossless PNG of a camera image, written for speed: one filter, Huffman-only deflate.

A general PNG encoder (libpng, behind ``cv2.imencode``) tries every row filter on every row and
picks the best; on the twin's noisy 320x240 images that search is most of its 4.2 ms. Camera
images are smooth but for their noise, so the "Sub" filter (each byte less the same channel's
byte one pixel to the left, PNG spec section 9.2, filter type 1) on every row leaves mostly
small residuals, and Huffman coding alone (zlib's ``Z_HUFFMAN_ONLY``, no match search) packs
them: the same pixels to the bit in about a quarter of the time, some 5% larger (measured in
``benchmarks/robot_runtime.py``). Any PNG decoder reads it (``cv2.imdecode``, Foxglove).
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FILTER_SUB = 1
# PNG colour types (spec section 11.2.2): greyscale and truecolour (RGB).
_COLOUR_TYPE = {1: 0, 3: 2}


def _chunk(kind: bytes, data: bytes) -> bytes:
    """A PNG chunk: length, type, data, CRC-32 over type and data (spec section 5.3)."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def sub_filtered_rows(image: np.ndarray) -> np.ndarray:
    """The image's scanlines, each led by the filter byte 1 and Sub-filtered.

    Args:
        image: uint8 ``(H, W, 3)`` BGR (OpenCV's order; PNG's RGB is written) or ``(H, W)``
            greyscale.

    Returns:
        uint8 ``(H, 1 + W * channels)``, C-contiguous: what PNG's IDAT deflates.
    """
    pixels = image[:, :, ::-1] if image.ndim == 3 else image[:, :, None]
    height, width, channels = pixels.shape
    flat = pixels.reshape(height, width * channels)  # RGB, contiguous (a copy for BGR)
    rows = np.empty((height, width * channels + 1), np.uint8)
    rows[:, 0] = FILTER_SUB
    rows[:, 1 : 1 + channels] = flat[:, :channels]
    # uint8 arithmetic wraps modulo 256, as the spec's filter does.
    np.subtract(flat[:, channels:], flat[:, :-channels], out=rows[:, 1 + channels :])
    return rows


def encode_png(image: np.ndarray) -> bytes:
    """A PNG of ``image``, lossless: Sub filter on every row, Huffman-only deflate.

    Args:
        image: uint8 ``(H, W, 3)`` BGR or ``(H, W)`` greyscale, H and W at least 1.

    Returns:
        The PNG file's bytes (8-bit RGB or greyscale, no interlace).

    Raises:
        ValueError: an image of another type or shape.
    """
    if image.dtype != np.uint8 or image.ndim not in (2, 3) or 0 in image.shape:
        raise ValueError(f"a PNG needs a uint8 HxW or HxWx3 image, got {image.dtype} {image.shape}")
    channels = 1 if image.ndim == 2 else image.shape[2]
    if channels not in _COLOUR_TYPE:
        raise ValueError(f"a PNG here is greyscale or BGR, got {channels} channels")
    height, width = image.shape[:2]
    header = struct.pack(">IIBBBBB", width, height, 8, _COLOUR_TYPE[channels], 0, 0, 0)
    deflate = zlib.compressobj(1, zlib.DEFLATED, 15, 9, zlib.Z_HUFFMAN_ONLY)
    data = deflate.compress(sub_filtered_rows(image)) + deflate.flush()
    return PNG_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", data) + _chunk(b"IEND", b"")

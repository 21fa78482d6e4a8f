"""The recorder's PNG: any decoder gives back the very pixels; bad images are refused."""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbot.telemetry.png import PNG_SIGNATURE, encode_png, sub_filtered_rows


def decoded(png: bytes, flags: int = cv2.IMREAD_UNCHANGED) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(png, np.uint8), flags)
    assert image is not None, "OpenCV cannot read it"
    return image


@settings(max_examples=60)
@given(
    height=st.integers(1, 17),
    width=st.integers(1, 17),
    seed=st.integers(0, 2**32 - 1),
    colour=st.booleans(),
)
def test_opencv_decodes_every_image_to_the_very_pixels(height, width, seed, colour):
    shape = (height, width, 3) if colour else (height, width)
    image = np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)
    np.testing.assert_array_equal(decoded(encode_png(image)), image)


def test_a_camera_sized_view_with_strides_round_trips():
    """A 320x240 BGR crop of a larger image (not contiguous) comes back exactly."""
    rng = np.random.default_rng(3)
    smooth = cv2.GaussianBlur(rng.integers(0, 256, (300, 400, 3), dtype=np.uint8), (9, 9), 3)
    noisy = np.clip(smooth + rng.normal(0, 4, smooth.shape), 0, 255).astype(np.uint8)
    view = noisy[30:270, 40:360]
    png = encode_png(view)
    np.testing.assert_array_equal(decoded(png, cv2.IMREAD_COLOR), view)
    # Smooth-plus-noise (a camera image) packs to well under the raw 230 kB.
    assert len(png) < 0.8 * view.size


def test_the_file_is_signature_ihdr_idat_iend_with_correct_crcs():
    image = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    png = encode_png(image)
    assert png.startswith(PNG_SIGNATURE)
    at, kinds = len(PNG_SIGNATURE), []
    while at < len(png):
        (length,) = struct.unpack(">I", png[at : at + 4])
        kind, data = png[at + 4 : at + 8], png[at + 8 : at + 8 + length]
        (crc,) = struct.unpack(">I", png[at + 8 + length : at + 12 + length])
        assert crc == zlib.crc32(kind + data), kind
        kinds.append(kind)
        at += 12 + length
    assert kinds == [b"IHDR", b"IDAT", b"IEND"]
    width, height, depth, colour_type = struct.unpack(">IIBB", png[16:26])
    assert (width, height, depth, colour_type) == (3, 2, 8, 2)


def test_rows_are_rgb_each_less_its_left_neighbour_modulo_256():
    """PNG's Sub filter (type 1) on every row, the channels in RGB order."""
    image = np.array([[[10, 20, 30], [5, 250, 31]]], dtype=np.uint8)  # one row, BGR
    assert sub_filtered_rows(image).tolist() == [[1, 30, 20, 10, 1, 230, 251]]


@pytest.mark.parametrize(
    "image",
    [
        np.zeros((4, 4, 3), np.float32),
        np.zeros((4, 4, 4), np.uint8),
        np.zeros((0, 4, 3), np.uint8),
        np.zeros(4, np.uint8),
    ],
    ids=["float", "four-channels", "empty", "one-dimensional"],
)
def test_images_that_are_not_8_bit_grey_or_bgr_are_refused(image):
    with pytest.raises(ValueError, match="PNG"):
        encode_png(image)

"""Sensor models: the wheel encoder, the gyro and the camera, as corruptors of the truth.

Rates and latency are the SimRobot scheduler's business; here each model turns a true value
into a reading with the sensor's noise, bias drift and quantization. MuJoCo's own sensor noise
is ignored since 3.1.4, so all of it is added here, with the scenario's generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


def encoder_count(distance_m: float, counts_per_m: float) -> int:
    """Cumulative quadrature count for a signed rolled distance (one count per slot edge)."""
    return math.floor(distance_m * counts_per_m)


@dataclass(frozen=True, slots=True, kw_only=True)
class GyroModel:
    """A MEMS yaw-rate gyro: white noise, a random-walk bias, and an LSB.

    Defaults are the ITG-3200 on SparkFun's 9DOF IMU (the paper's, §II-D2): 14.375 LSB per
    degree/s, 0.38 degree/s rms noise at its 42 Hz filter setting; the initial bias after a
    still calibration and its drift are typical of consumer MEMS gyros.

    Attributes:
        noise_std_radps: white noise per reading.
        initial_bias_std_radps: spread of the bias left after the startup calibration.
        bias_walk_radps_per_sqrt_s: bias random walk.
        lsb_radps: quantization step.
    """

    noise_std_radps: float = math.radians(0.38)
    initial_bias_std_radps: float = math.radians(0.2)
    bias_walk_radps_per_sqrt_s: float = math.radians(0.01)
    lsb_radps: float = math.radians(1.0 / 14.375)


class Gyro:
    """A gyro with its bias state; ``read`` is called at the odometry rate."""

    def __init__(self, model: GyroModel, rng: np.random.Generator) -> None:
        self.model = model
        self._rng = rng
        self.bias_radps = float(rng.normal(0.0, model.initial_bias_std_radps))

    def read(self, true_radps: float, dt_s: float) -> float:
        """Return a reading of ``true_radps``, advancing the bias by ``dt_s``."""
        m = self.model
        self.bias_radps += float(
            self._rng.normal(0.0, m.bias_walk_radps_per_sqrt_s * math.sqrt(max(dt_s, 0.0)))
        )
        noisy = true_radps + self.bias_radps + float(self._rng.normal(0.0, m.noise_std_radps))
        return round(noisy / m.lsb_radps) * m.lsb_radps


@dataclass(frozen=True, slots=True, kw_only=True)
class ImageModel:
    """What the PS Eye does to the scene the renderer draws: optics, sensor and colour pipeline.

    MuJoCo renders a perfect pinhole with no anti-aliasing: every edge a step, every far ball a
    few pure-colour pixels. A real camera records less than that, in this order:

    1. the lens blurs (a Gaussian of about 0.6 px at 320x240: the luma edges of the real photos'
       5-12 px balls fit 0.4-0.6 px, the renders' 0.5-0.6 px with it);
    2. the small sensor adds noise (a few digital numbers, more in the dark);
    3. the colour pipeline mutes and smears colour: a cheap sensor's colour filters leak into one
       another and its colour matrix does not undo all of it, so colours come out paler than the
       scene's (``saturation``: chroma scaled about the grey of the same luma); the PS Eye sends
       YUV 4:2:2 (one chroma sample per two pixels, interpolated from a Bayer mosaic), so its
       chroma is wider than its luma (``chroma_blur_sigma_px``, a Gaussian on Cr and Cb).

    Measured on far balls 5-12 px across (``benchmarks/render_realism.py``, docs/models.md): the
    photos' balls and court have about half the renders' saturation, and their chroma edges are
    1.7-2.0 px wide against luma's 0.4-0.6 px; a far ball is pale and fuzzy in colour, sharp in
    brightness. ``PHOTO_MATCHED`` is that colour stage. The default leaves colour as rendered:
    on photo-matched renders the ball detector misses most balls beyond 6 m (docs/perception.md,
    Renders against photos), so the twin keeps the renders its targets were set on until the
    detector handles them.

    Attributes:
        blur_sigma_px: Gaussian blur standard deviation (0: none).
        noise_std: additive Gaussian noise, digital numbers (0-255).
        saturation: chroma kept (Cr and Cb about 128 scaled by it; 1: as rendered).
        chroma_blur_sigma_px: Gaussian blur of the chroma channels (0: none).
    """

    blur_sigma_px: float = 0.6
    noise_std: float = 2.0
    saturation: float = 1.0
    chroma_blur_sigma_px: float = 0.0

    def apply(self, image_bgr: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The image as the camera would record it (a new uint8 array)."""
        return self.corrupt(image_bgr, self.noise(image_bgr.shape, rng))

    def noise(self, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray | None:
        """The sensor noise of one image, float32 digital numbers (None without noise).

        Drawing it apart from ``corrupt`` lets a camera draw an image's noise in its place in
        the generator's stream and make the image later (sim/camera_rig.py).
        """
        if self.noise_std <= 0:
            return None
        noise = rng.standard_normal(shape, dtype=np.float32)
        noise *= self.noise_std  # in place: the float32 product ``noise * noise_std`` would give
        return noise

    def corrupt(self, image_bgr: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Blur ``image_bgr``, add ``noise`` (from ``noise``; consumed), mute its colour: uint8."""
        out = image_bgr
        if self.blur_sigma_px > 0:
            out = cv2.GaussianBlur(out, (0, 0), self.blur_sigma_px)
        if noise is not None:
            # In place, the same float32 sums as ``clip(out.astype(float32) + noise, 0, 255)``.
            noise += out
            np.clip(noise, 0, 255, out=noise)
            out = noise.astype(np.uint8)
        return self.colour(out)

    def colour(self, image_bgr: np.ndarray) -> np.ndarray:
        """The colour pipeline of step 3 on a uint8 image (the image itself when it is neutral)."""
        if self.saturation == 1.0 and self.chroma_blur_sigma_px <= 0:
            return image_bgr
        luma, *chroma = cv2.split(cv2.cvtColor(image_bgr, cv2.COLOR_BGR2YCrCb))
        for i, channel in enumerate(chroma):
            if self.chroma_blur_sigma_px > 0:
                channel = cv2.GaussianBlur(channel, (0, 0), self.chroma_blur_sigma_px)
            # 128 + saturation (c - 128), rounded and saturated to uint8.
            beta = 128.0 * (1.0 - self.saturation)
            chroma[i] = cv2.convertScaleAbs(channel, alpha=self.saturation, beta=beta)
        return cv2.cvtColor(cv2.merge([luma, *chroma]), cv2.COLOR_YCrCb2BGR)


# The colour stage the real photos' far balls call for (docs/models.md): not yet the default.
PHOTO_MATCHED = ImageModel(saturation=0.5, chroma_blur_sigma_px=1.6)

"""Sensor models: the wheel encoder and the gyro, as corruptors of the true value.

Rates and latency are the SimRobot scheduler's business; here each model turns a true value
into a reading with the sensor's noise, bias drift and quantization. MuJoCo's own sensor noise
is ignored since 3.1.4, so all of it is added here, with the scenario's generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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

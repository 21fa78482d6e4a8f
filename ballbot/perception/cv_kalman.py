"""The constant-velocity Kalman filter both trackers run (balls, obstacles), court frame.

State (x, y, vx, vy), measurement (x, y); white acceleration as the process noise.

filterpy's ``KalmanFilter`` equations (the Joseph form of the covariance update), with
products summed in one order (ballbot/products.py): filterpy multiplies with ``np.dot``, which
numpy hands to BLAS, and BLAS libraries round differently by machine.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import ballbot.products as pr

H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


@dataclass(slots=True)
class KalmanFilter:
    """A linear Kalman filter (filterpy's attribute names), state (4, 1), measurement (2, 1)."""

    x: np.ndarray = field(default_factory=lambda: np.zeros((4, 1)))
    P: np.ndarray = field(default_factory=lambda: np.eye(4))
    F: np.ndarray = field(default_factory=lambda: np.eye(4))
    Q: np.ndarray = field(default_factory=lambda: np.eye(4))
    H: np.ndarray = field(default_factory=lambda: H.copy())
    R: np.ndarray = field(default_factory=lambda: np.eye(2))

    def predict(self) -> None:
        """X = F x, P = F P F' + Q."""
        self.x = pr.matmul(self.F, self.x)
        self.P = pr.matmul(pr.matmul(self.F, self.P), self.F.T) + self.Q

    def update(self, z: np.ndarray, R: np.ndarray | None = None) -> None:  # noqa: N803
        """Fold in a measurement ``z`` (2, 1) of covariance ``R`` (default: ``self.R``)."""
        R = self.R if R is None else np.asarray(R, dtype=float)  # noqa: N806
        y = np.reshape(z, (2, 1)) - pr.matmul(self.H, self.x)
        pht = pr.matmul(self.P, self.H.T)
        gain = pr.matmul(pht, pr.inverse_2x2(pr.matmul(self.H, pht) + R))
        self.x = self.x + pr.matmul(gain, y)
        i_kh = np.eye(4) - pr.matmul(gain, self.H)
        self.P = pr.matmul(pr.matmul(i_kh, self.P), i_kh.T) + pr.matmul(pr.matmul(gain, R), gain.T)


def cv_filter(xy: np.ndarray, position_cov: np.ndarray, speed_std_mps: float) -> KalmanFilter:
    """A filter at ``xy``, standing, its velocity ``speed_std_mps`` uncertain either way.

    ``position_cov`` (2, 2) is both the position's covariance and the measurements' (R).
    """
    kf = KalmanFilter()
    kf.x = np.array([[xy[0]], [xy[1]], [0.0], [0.0]])
    kf.P = np.diag([0.0, 0.0, speed_std_mps**2, speed_std_mps**2])
    kf.P[:2, :2] = position_cov
    kf.R = np.array(position_cov, dtype=float)
    return kf


def cv_predict(kf: KalmanFilter, dt: float, accel_std_mps2: float) -> None:
    """Predict ``dt`` ahead at constant velocity, white acceleration ``accel_std_mps2``."""
    kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    g = np.array([[dt**2 / 2, 0], [0, dt**2 / 2], [dt, 0], [0, dt]])
    kf.Q = pr.matmul(g, g.T) * (accel_std_mps2 * accel_std_mps2)
    kf.predict()

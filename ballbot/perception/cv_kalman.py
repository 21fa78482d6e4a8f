"""The constant-velocity Kalman filter both trackers run (balls, obstacles), court frame.

State (x, y, vx, vy), measurement (x, y); white acceleration as the process noise.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import KalmanFilter

H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def cv_filter(xy: np.ndarray, position_cov: np.ndarray, speed_std_mps: float) -> KalmanFilter:
    """A filter at ``xy``, standing, its velocity ``speed_std_mps`` uncertain either way.

    ``position_cov`` (2, 2) is both the position's covariance and the measurements' (R).
    """
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = np.array([[xy[0]], [xy[1]], [0.0], [0.0]])
    kf.H = H.copy()
    kf.P = np.diag([0.0, 0.0, speed_std_mps**2, speed_std_mps**2])
    kf.P[:2, :2] = position_cov
    kf.R = np.array(position_cov, dtype=float)
    return kf


def cv_predict(kf: KalmanFilter, dt: float, accel_std_mps2: float) -> None:
    """Predict ``dt`` ahead at constant velocity, white acceleration ``accel_std_mps2``."""
    kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    g = np.array([[dt**2 / 2, 0], [0, dt**2 / 2], [dt, 0], [0, dt]])
    kf.Q = g @ g.T * accel_std_mps2**2
    kf.predict()

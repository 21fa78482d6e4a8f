"""Telemetry: the stack publishes its state through this Protocol, passed in, never imported.

Backends: ``NullTelemetry`` (nothing, the default), ``ballbot.telemetry.rerun_backend`` (a rerun
recording; the ``viz`` extra). Names mirror frames: poses (``truth``, ``mcl``, ``odometry``),
the particles, the court lines, paths and points are in the court frame (the rerun backend
puts them under ``court/``); images and what is drawn on them are named
``camera/left[/...]``; scalars ``series/<name>``. The time is the HAL clock's.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Telemetry(Protocol):
    """Where the stack's state goes."""

    def set_time(self, t_s: float) -> None:
        """Stamp what follows with this (HAL clock) time."""
        ...

    def court_lines(self, segments_m: np.ndarray) -> None:
        """The court's lines (L, 2, 2), once."""
        ...

    def pose(self, name: str, pose: np.ndarray, covariance: np.ndarray | None = None) -> None:
        """A pose (3,) estimate or truth, named."""
        ...

    def particles(self, particles: np.ndarray, weights: np.ndarray) -> None:
        """The particle set (N, 3) and its normalized weights (N,)."""
        ...

    def line(self, name: str, points_m: np.ndarray) -> None:
        """A line strip (K >= 2, 2) in the court frame, named (``plan``: the path followed)."""
        ...

    def point(self, name: str, xy_m: np.ndarray) -> None:
        """A point (2,) in the court frame, named (``lookahead``: the steering law's aim)."""
        ...

    def outlines(self, name: str, outlines_m: list[np.ndarray]) -> None:
        """Closed outlines (each (K, 2)) in the court frame, replacing the last ones of the name.

        ``obstacles``: the live layer's shapes.
        """
        ...

    def image(self, name: str, image_bgr: np.ndarray) -> None:
        """A camera image."""
        ...

    def image_segments(
        self, name: str, segments_px: np.ndarray, colour: tuple[int, int, int]
    ) -> None:
        """Pixel segments (K, 4) drawn on an image, colour RGB."""
        ...

    def scalar(self, name: str, value: float) -> None:
        """A number over time."""
        ...

    def text(self, message: str) -> None:
        """A log line."""
        ...


class NullTelemetry:
    """Discards everything."""

    def set_time(self, t_s: float) -> None:
        """Nothing."""

    def court_lines(self, segments_m: np.ndarray) -> None:
        """Nothing."""

    def pose(self, name: str, pose: np.ndarray, covariance: np.ndarray | None = None) -> None:
        """Nothing."""

    def particles(self, particles: np.ndarray, weights: np.ndarray) -> None:
        """Nothing."""

    def line(self, name: str, points_m: np.ndarray) -> None:
        """Nothing."""

    def point(self, name: str, xy_m: np.ndarray) -> None:
        """Nothing."""

    def outlines(self, name: str, outlines_m: list[np.ndarray]) -> None:
        """Nothing."""

    def image(self, name: str, image_bgr: np.ndarray) -> None:
        """Nothing."""

    def image_segments(
        self, name: str, segments_px: np.ndarray, colour: tuple[int, int, int]
    ) -> None:
        """Nothing."""

    def scalar(self, name: str, value: float) -> None:
        """Nothing."""

    def text(self, message: str) -> None:
        """Nothing."""

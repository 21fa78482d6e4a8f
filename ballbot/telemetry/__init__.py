"""Telemetry: the stack publishes its state through this Protocol, passed in, never imported.

Backends: ``NullTelemetry`` (nothing, the default), ``ballbot.telemetry.rerun_backend`` (a rerun
recording; the ``viz`` extra). Names mirror frames: poses (``truth``, ``mcl``, ``odometry``),
the particles, the court, balls, paths and points are in the court frame (the rerun backend
puts them under ``court/``); a camera is named on a pose (its frame in the robot's); images and
what is drawn on them are named ``camera/left[/...]``. A scalar's name ends in its unit where it
has one (``series/position_error_m/mcl``, ``series/speed_mps/truth``, ``series/ess_particles``,
``series/localized_flag``; ``_count`` or no suffix: a count, ``mission/carrying``), which is how
a viewer puts each unit on its own axis. Text is a log line with a ``Level``; a ``state`` is a
named word that changes now and then (``mission/phase``: ``live``, ``dead``). The time is the
HAL clock's.
"""

from __future__ import annotations

import enum
from typing import Protocol

import numpy as np

from ballbot.court_raster import SurfaceColours
from ballbot.geometry import Court
from ballbot.hal.calibration import CameraIntrinsics


class Level(enum.Enum):
    """How much a log line matters (the viewer colours and filters by it)."""

    DEBUG = "DEBUG"
    INFO = "INFO"
    WARN = "WARN"
    ERROR = "ERROR"


class Telemetry(Protocol):
    """Where the stack's state goes."""

    def set_time(self, t_s: float) -> None:
        """Stamp what follows with this (HAL clock) time."""
        ...

    def court_lines(self, segments_m: np.ndarray) -> None:
        """The court's lines (L, 2, 2), once."""
        ...

    def surface(self, court: Court, colours: SurfaceColours) -> None:
        """The court's surface, once: the run-off, the court, its lines and the net, coloured."""
        ...

    def pose(self, name: str, pose: np.ndarray, covariance: np.ndarray | None = None) -> None:
        """A pose (3,) estimate or truth, named."""
        ...

    def particles(self, particles: np.ndarray, weights: np.ndarray) -> None:
        """The particle set (N, 3) and its normalized weights (N,)."""
        ...

    def camera(
        self,
        name: str,
        pose_name: str,
        T_robot_from_camera: np.ndarray,
        intrinsics: CameraIntrinsics,
    ) -> None:
        """A camera on the robot at pose ``pose_name``: its optical frame (4, 4), its intrinsics.

        ``cam_left`` / ``cam_right`` on ``truth``: where the rig looks (mount pan and tilt).
        """
        ...

    def balls(self, name: str, positions_m: np.ndarray) -> None:
        """Balls (K, 2) or (K, 3) in the court frame, replacing the last ones of the name.

        ``truth``: where they are; ``tracked``: the stack's tracks; ``target``: the one it is
        after, where it believes it is.
        """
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

    def text(self, message: str, level: Level = Level.INFO) -> None:
        """A log line: a decision or an event, in words."""
        ...

    def state(self, name: str, value: str) -> None:
        """A named state's value now (``mission/phase``, ``mission/branch``); logged on change."""
        ...


class NullTelemetry:
    """Discards everything."""

    def set_time(self, t_s: float) -> None:
        """Nothing."""

    def court_lines(self, segments_m: np.ndarray) -> None:
        """Nothing."""

    def surface(self, court: Court, colours: SurfaceColours) -> None:
        """Nothing."""

    def pose(self, name: str, pose: np.ndarray, covariance: np.ndarray | None = None) -> None:
        """Nothing."""

    def particles(self, particles: np.ndarray, weights: np.ndarray) -> None:
        """Nothing."""

    def camera(
        self,
        name: str,
        pose_name: str,
        T_robot_from_camera: np.ndarray,
        intrinsics: CameraIntrinsics,
    ) -> None:
        """Nothing."""

    def balls(self, name: str, positions_m: np.ndarray) -> None:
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

    def text(self, message: str, level: Level = Level.INFO) -> None:
        """Nothing."""

    def state(self, name: str, value: str) -> None:
        """Nothing."""

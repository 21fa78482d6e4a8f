"""Offscreen stereo rendering of the rig's cameras, with one mujoco.Renderer for both."""

from __future__ import annotations

import os

import mujoco
import numpy as np

from sim import names


class RenderingUnavailable(RuntimeError):
    """Offscreen rendering could not start (no EGL/Mesa, or another GL backend failed)."""


class StereoRenderer:
    """Renders the left and right cameras of the car into BGR images (OpenCV's order).

    One GL context serves both cameras; MUJOCO_GL (egl by default, set in sim/__init__.py)
    picks the platform. Render only at the camera rate: each frame costs ~10 ms here.
    """

    def __init__(self, model: mujoco.MjModel, *, width_px: int = 320, height_px: int = 240):
        try:
            self._renderer = mujoco.Renderer(model, height=height_px, width=width_px)
        except Exception as error:  # MuJoCo raises FatalError or a GL error class per backend
            backend = os.environ.get("MUJOCO_GL", "default")
            raise RenderingUnavailable(
                f"offscreen rendering failed with MUJOCO_GL={backend} ({error}); install "
                "Debian's libegl1 libegl-mesa0 libgl1-mesa-dri (scripts/ensure_egl.sh), or set "
                "cameras = false in the scenario's [sim] table"
            ) from error
        self._cameras = (model.camera(names.CAMERA_LEFT).id, model.camera(names.CAMERA_RIGHT).id)

    def render_pair(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Return (left, right) BGR uint8 images of the current state."""
        left, right = (self._render(data, camera) for camera in self._cameras)
        return left, right

    def _render(self, data: mujoco.MjData, camera: int) -> np.ndarray:
        self._renderer.update_scene(data, camera=camera)
        # render() reuses its buffer: the reversed-channel view is copied by ascontiguousarray.
        return np.ascontiguousarray(self._renderer.render()[:, :, ::-1])

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

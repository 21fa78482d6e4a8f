"""Offscreen stereo rendering of the rig's cameras, with one mujoco.Renderer for both."""

from __future__ import annotations

import os

import cv2
import mujoco
import numpy as np

from sim import names


class RenderingUnavailable(RuntimeError):
    """Offscreen rendering could not start (no EGL/Mesa, or another GL backend failed)."""


class StereoRenderer:
    """Renders the left and right cameras of the car into BGR images (OpenCV's order).

    One GL context serves both cameras; MUJOCO_GL (egl by default, set in sim/__init__.py)
    picks the platform. Render only at the camera rate, and only what is read: each 320x240
    image costs ~4 ms here (Mesa llvmpipe, one core), so the camera rig takes the right
    camera's view with ``hold_right`` and draws it only if the stack reads the image.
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

    def render_left(self, data: mujoco.MjData) -> np.ndarray:
        """The left camera's BGR uint8 image of the current state."""
        return self._render(data, self._cameras[0])

    def hold_right(self, data: mujoco.MjData) -> None:
        """Take the right camera's view of the current state, to draw later with ``render_held``.

        The view (the scene's geoms, lights and camera) is copied out of ``data`` now, so the
        physics may advance before it is drawn; the next ``render_*`` or ``hold_right`` call
        replaces it.
        """
        self._renderer.update_scene(data, camera=self._cameras[1])

    def render_held(self) -> np.ndarray:
        """The BGR uint8 image of the view ``hold_right`` took (the same as rendering it then)."""
        return self._bgr(self._renderer.render())

    def _render(self, data: mujoco.MjData, camera: int) -> np.ndarray:
        self._renderer.update_scene(data, camera=camera)
        return self._bgr(self._renderer.render())

    @staticmethod
    def _bgr(rgb: np.ndarray) -> np.ndarray:
        # render() reuses its buffer: cvtColor copies it, channels swapped (the same bytes as
        # ascontiguousarray(rgb[:, :, ::-1]), some forty times faster).
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

"""The twin's stereo camera rig: renders the pair at the camera rate, on the sim clock."""

from __future__ import annotations

import math

import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from sim.calibration import rig_calibration
from sim.rendering import StereoRenderer
from sim.sensors import ImageModel
from sim.world import World


class SimCameraRig:
    """A CameraRig over the World: frame k is exposed at the first physics step >= k / rate.

    Each rendered image goes through the camera's image model (blur, noise).

    The board calls ``capture`` when ``next_due_step`` comes; the HAL backend drains ``poll``.
    """

    def __init__(
        self,
        world: World,
        rate_hz: float,
        image_model: ImageModel | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self._world = world
        self._rate_hz = rate_hz
        self._image_model = image_model or ImageModel()
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._renderer = StereoRenderer(world.model)
        self._calibration = rig_calibration(world.model)
        self._frames: list[StereoFrame] = []
        self.captured = 0

    def calibration(self) -> RigCalibration:
        """Read off the MJCF cameras."""
        return self._calibration

    def next_due_step(self) -> int:
        """Physics step index (time / timestep) at which the next frame is exposed."""
        return math.ceil(self.captured / self._rate_hz / self._world.timestep_s - 1e-9)

    def capture(self) -> None:
        """Render the pair now and queue it."""
        left, right = (
            self._image_model.apply(image, self._rng)
            for image in self._renderer.render_pair(self._world.data)
        )
        pan, tilt = self._world.mount_angles_rad()
        self._frames.append(
            StereoFrame(t_s=self._world.time_s, left=left, right=right, pan_rad=pan, tilt_rad=tilt)
        )
        self.captured += 1

    def poll(self) -> list[StereoFrame]:
        """Frames captured since the last poll."""
        frames, self._frames = self._frames, []
        return frames

    def close(self) -> None:
        """Free the renderer."""
        self._renderer.close()

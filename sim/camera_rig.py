"""The twin's stereo camera rig: renders the pair at the camera rate, on the sim clock."""

from __future__ import annotations

import functools
import math
import weakref

import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from sim.calibration import rig_calibration
from sim.deferred_frame import DeferredStereoFrame
from sim.rendering import StereoRenderer
from sim.sensors import ImageModel
from sim.world import World


class SimCameraRig:
    """A CameraRig over the World: frame k is exposed at the first physics step >= k / rate.

    Each rendered image goes through the camera's image model (blur, noise).

    The right image is rendered only when a consumer reads it (a ``DeferredStereoFrame``): the
    rig holds the right camera's view of the exposure and draws its noise in the generator's
    stream at exposure, as the eager rig did, so the image is the same whenever it is made. A
    pair still alive with its right image unmade when the next pair is exposed gets it made
    first, before its held view is replaced.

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
        self._unmade: weakref.ref[DeferredStereoFrame] | None = None
        self.captured = 0
        self.right_images_made = 0

    def calibration(self) -> RigCalibration:
        """Read off the MJCF cameras."""
        return self._calibration

    def next_due_step(self) -> int:
        """Physics step index (time / timestep) at which the next frame is exposed."""
        return math.ceil(self.captured / self._rate_hz / self._world.timestep_s - 1e-9)

    def capture(self) -> None:
        """Render the left image now, hold the right camera's view, and queue the pair."""
        self._settle()
        data = self._world.data
        left = self._image_model.apply(self._renderer.render_left(data), self._rng)
        self._renderer.hold_right(data)
        noise = self._image_model.noise(left.shape, self._rng)  # the eager rig's order of draws
        pan, tilt = self._world.mount_angles_rad()
        frame = DeferredStereoFrame(
            t_s=self._world.time_s,
            left=left,
            pan_rad=pan,
            tilt_rad=tilt,
            make_right=functools.partial(self._make_right, noise),
        )
        self._unmade = weakref.ref(frame)
        self._frames.append(frame)
        self.captured += 1

    def _make_right(self, noise: np.ndarray | None) -> np.ndarray:
        self.right_images_made += 1
        return self._image_model.corrupt(self._renderer.render_held(), noise)

    def _settle(self) -> None:
        """Make the last pair's right image if the pair is still held somewhere."""
        frame = self._unmade() if self._unmade is not None else None
        self._unmade = None
        if frame is not None and not frame.right_made:
            frame.right  # noqa: B018 - reading it makes it, from the view held for it

    def poll(self) -> list[StereoFrame]:
        """Frames captured since the last poll."""
        frames, self._frames = self._frames, []
        return frames

    def close(self) -> None:
        """Free the renderer (the last pair, if still held, gets its right image first)."""
        self._settle()
        self._renderer.close()

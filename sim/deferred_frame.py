"""A stereo frame whose right image is made only if someone reads it.

Most of the stack looks at the left image alone (the court-line localizer, the ball finder);
only stereo (the obstacle watch) reads the right one. Rendering an image costs more than all the
stack's work on a frame, so the twin's camera rig (sim/camera_rig.py) hands out this subclass of
``StereoFrame``: ``right`` is made on first access by a callable the rig gave it, and is the
same array the eager rig would have made (the rig keeps the view and the noise of the moment of
exposure; tests/sim/test_deferred_frame.py checks it bit for bit).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ballbot.hal.messages import StereoFrame

# The dataclass's own slot for the right image, under the property that fills it.
_RIGHT_SLOT = StereoFrame.__dict__["right"]


class DeferredStereoFrame(StereoFrame):
    """A ``StereoFrame`` whose right image comes from ``make_right`` when first read.

    Everything else is a frozen ``StereoFrame``: ``isinstance`` holds, ``dataclasses.replace``
    and pickling see the made image. ``make_right`` is called at most once.
    """

    __slots__ = ("_make_right", "__weakref__")

    def __init__(
        self,
        *,
        t_s: float,
        left: np.ndarray,
        pan_rad: float,
        tilt_rad: float,
        right: np.ndarray | None = None,
        make_right: Callable[[], np.ndarray] | None = None,
    ) -> None:
        """Hold ``right``, or ``make_right`` to make it (exactly one of them)."""
        if (right is None) == (make_right is None):
            raise ValueError("DeferredStereoFrame needs exactly one of right and make_right")
        # The left image stands in for the right one while StereoFrame checks the pair.
        super().__init__(
            t_s=t_s,
            left=left,
            right=left if right is None else right,
            pan_rad=pan_rad,
            tilt_rad=tilt_rad,
        )
        object.__setattr__(self, "_make_right", make_right)

    @property
    def right(self) -> np.ndarray:
        """BGR uint8 image, shape (H, W, 3), same shape as ``left`` (made on first read)."""
        make = getattr(self, "_make_right", None)
        if make is not None:
            image = make()
            if image.dtype != np.uint8 or image.shape != self.left.shape:
                raise ValueError(
                    f"the deferred right image is {image.dtype} {image.shape}, "
                    f"the left {self.left.dtype} {self.left.shape}"
                )
            _RIGHT_SLOT.__set__(self, image)
            object.__setattr__(self, "_make_right", None)
        return _RIGHT_SLOT.__get__(self)

    @right.setter
    def right(self, image: np.ndarray) -> None:
        # Only StereoFrame's __init__ and unpickling get here: assignment is frozen.
        _RIGHT_SLOT.__set__(self, image)

    @property
    def right_made(self) -> bool:
        """Whether the right image exists yet (reading ``right`` makes it)."""
        return getattr(self, "_make_right", None) is None

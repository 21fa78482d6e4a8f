"""Dense disparity of the stereo pair: rectification from the rig's calibration, then StereoSGBM.

The pair is rectified once per calibration (``cv2.stereoRectify`` and remap tables): both
images then share one pinhole camera, rows are epipolar lines, and a point at depth Z along the
rectified optical axis shows the disparity d = f b / Z. Semi-global matching (Hirschmueller
2008) in OpenCV's 3-way mode fills in what a block matcher leaves empty on a court's weak
texture, in about 5 ms for 320x240 with 64 disparities on one x86 core (docs/obstacles.md
measures the choices).

SGBM cannot search the full range for the leftmost ``num_disparities`` columns of the left
image (their match would lie off the right image) and leaves them empty: a fifth of the view.
Both images are padded on the left by that many columns first, so these columns get the
disparities that are possible there (a far player at the image's left edge is still seen); the
padding is cut off again.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import cv2
import numpy as np

from ballbot.hal.calibration import RigCalibration

INVALID = 0.0  # where no disparity was found


class SgbmMode(enum.Enum):
    """StereoSGBM's aggregation: the 3-way variant, one pass of 5 paths, or 8 (HH).

    One pass of 5 paths is the default: OpenCV 4.6 (the robot's, Debian bookworm's) and
    OpenCV 5 (a PC's) give the same disparities for it and for HH, pixel for pixel, not for
    the 3-way variant (a few dozen pixels a frame differ), and a twin run must replay on the
    robot to the bit (``scripts/armhf_check.sh``). It costs ~4% more than the 3-way variant, and
    smooths a slope less at the same penalties (``MatcherParams.p1``).
    """

    THREE_WAY = "3way"
    SGBM = "sgbm"
    HH = "hh"


_CV_MODES = {
    SgbmMode.THREE_WAY: cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    SgbmMode.SGBM: cv2.STEREO_SGBM_MODE_SGBM,
    SgbmMode.HH: cv2.STEREO_SGBM_MODE_HH,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class MatcherParams:
    """StereoSGBM's settings (OpenCV's names; penalties per block pixel and channel).

    Attributes:
        num_disparities: the search range, a multiple of 16 (64: ranges from 0.66 m).
        block_size: the matched block's side, odd.
        p1, p2: the smoothness penalties for a change of 1 and of more, per block pixel.
        uniqueness_ratio: the best cost must beat the second by this percentage.
        speckle_window: disparity islands smaller than this (pixels) are removed ...
        speckle_range: ... where they differ from their neighbours by more than this.
        max_lr_diff: the left-right consistency check's tolerance (pixels; -1: off).
        min_texture: a pixel whose block's mean horizontal gradient (Sobel, grey levels per
            pixel) is below this gets no disparity: SGBM fills featureless areas (the sky) with
            its neighbours' disparities, which would stand there as obstacles.
        texture_blur_px: the texture is measured on the image smoothed by this (Gaussian sigma).
        pad_left: pad the pair on the left so the leftmost columns are matched too.
        mode: the aggregation (benchmarks/obstacles.py measures the three).
    """

    num_disparities: int = 64
    block_size: int = 5
    # 16, not OpenCV's suggested 8: one pass of 5 paths then measures the receding court as the
    # 3-way variant did with 8 (median error 0.52 px against 0.54; 8 gives 0.76, and the twin's
    # ball boy lost its fix touring the far court: tests/sim/test_obstacle_renders.py).
    p1: int = 16
    p2: int = 32
    uniqueness_ratio: int = 10
    speckle_window: int = 50
    speckle_range: int = 2
    max_lr_diff: int = 1
    min_texture: float = 3.0
    texture_blur_px: float = 1.0
    pad_left: bool = True
    mode: SgbmMode = SgbmMode.SGBM

    def __post_init__(self) -> None:
        if self.num_disparities <= 0 or self.num_disparities % 16:
            raise ValueError(
                f"num_disparities must be a positive multiple of 16, got {self.num_disparities}"
            )
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise ValueError(f"block_size must be odd and positive, got {self.block_size}")
        if not isinstance(self.mode, SgbmMode):
            raise ValueError(f"mode must be a SgbmMode, got {self.mode!r}")


@dataclass(frozen=True, slots=True)
class Rectified:
    """The rectified left camera: one pinhole model for both images of the pair.

    Attributes:
        focal_px: f, both axes.
        cx_px, cy_px: the principal point.
        baseline_m: b.
        R_rect_from_left: (3, 3) the rectified frame's rotation from the left optical frame.
        width_px, height_px: the image size.
    """

    focal_px: float
    cx_px: float
    cy_px: float
    baseline_m: float
    R_rect_from_left: np.ndarray = field(repr=False)
    width_px: int = 320
    height_px: int = 240

    def depth_m(self, disparity_px: np.ndarray) -> np.ndarray:
        """Depth along the rectified axis for disparities (inf where not positive)."""
        d = np.asarray(disparity_px, dtype=float)
        with np.errstate(divide="ignore"):
            return np.where(d > 0.0, self.focal_px * self.baseline_m / d, np.inf)

    def disparity_px(self, depth_m: np.ndarray) -> np.ndarray:
        """The disparity a point at this depth shows."""
        return self.focal_px * self.baseline_m / np.asarray(depth_m, dtype=float)

    def rays(self, u_px: np.ndarray, v_px: np.ndarray) -> np.ndarray:
        """(N, 3) rays (z = 1) through rectified pixels."""
        u, v = np.asarray(u_px, dtype=float), np.asarray(v_px, dtype=float)
        return np.stack(
            [(u - self.cx_px) / self.focal_px, (v - self.cy_px) / self.focal_px, np.ones_like(u)],
            axis=-1,
        )


class StereoMatcher:
    """Rectifies a pair with the rig's calibration and computes the left image's disparity.

    Args:
        rig: the stereo calibration (intrinsics, distortion, R, T).
        params: SGBM's settings.

    Raises:
        ValueError: the two cameras' image sizes differ.
    """

    def __init__(self, rig: RigCalibration, params: MatcherParams | None = None) -> None:
        self.params = params or MatcherParams()
        left, right = rig.left, rig.right
        if (left.width_px, left.height_px) != (right.width_px, right.height_px):
            raise ValueError(
                f"the cameras' image sizes differ: {left.width_px}x{left.height_px} and "
                f"{right.width_px}x{right.height_px}"
            )
        size = (left.width_px, left.height_px)
        r1, r2, p1, p2, *_ = cv2.stereoRectify(
            left.camera_matrix,
            left.distortion,
            right.camera_matrix,
            right.distortion,
            size,
            rig.stereo_R,
            rig.stereo_T_m.reshape(3, 1),
            flags=cv2.CALIB_ZERO_DISPARITY,
            alpha=0.0,
        )
        self.rectified = Rectified(
            focal_px=float(p1[0, 0]),
            cx_px=float(p1[0, 2]),
            cy_px=float(p1[1, 2]),
            baseline_m=rig.baseline_m,
            R_rect_from_left=np.array(r1),
            width_px=size[0],
            height_px=size[1],
        )
        self._identity = np.allclose(r1, np.eye(3)) and np.allclose(r2, np.eye(3))
        self._identity &= np.allclose(p1[:, :3], left.camera_matrix) and not (
            np.any(left.distortion) or np.any(right.distortion)
        )
        self._identity &= np.allclose(p2[:, :3], right.camera_matrix)
        self._maps = [
            cv2.initUndistortRectifyMap(camera.camera_matrix, camera.distortion, r, p, size, 0)
            for camera, r, p in ((left, r1, p1), (right, r2, p2))
        ]
        b = self.params.block_size
        self._sgbm = cv2.StereoSGBM_create(
            minDisparity=0,
            numDisparities=self.params.num_disparities,
            blockSize=b,
            P1=self.params.p1 * b * b,
            P2=self.params.p2 * b * b,
            disp12MaxDiff=self.params.max_lr_diff,
            uniquenessRatio=self.params.uniqueness_ratio,
            speckleWindowSize=self.params.speckle_window,
            speckleRange=self.params.speckle_range,
            mode=_CV_MODES[self.params.mode],
        )

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both images (BGR or gray) as gray, rectified (unchanged for an ideal rig)."""
        grays = [cv2.cvtColor(i, cv2.COLOR_BGR2GRAY) if i.ndim == 3 else i for i in (left, right)]
        if self._identity:
            return grays[0], grays[1]
        return tuple(
            cv2.remap(gray, mx, my, cv2.INTER_LINEAR)
            for gray, (mx, my) in zip(grays, self._maps, strict=True)
        )

    def rectify_mask(self, mask: np.ndarray) -> np.ndarray:
        """A left-image mask carried into the rectified left image."""
        if self._identity:
            return mask
        mx, my = self._maps[0]
        return cv2.remap(mask.astype(np.uint8), mx, my, cv2.INTER_NEAREST).astype(bool)

    def disparity(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """(H, W) float32 disparity of the rectified left image, ``INVALID`` where none.

        Raises:
            ValueError: the images are not the calibration's size.
        """
        rect = self.rectified
        for name, image in (("left", left), ("right", right)):
            if image.shape[:2] != (rect.height_px, rect.width_px):
                raise ValueError(
                    f"the {name} image is {image.shape[1]}x{image.shape[0]}, the calibration's "
                    f"{rect.width_px}x{rect.height_px}"
                )
        gray_left, gray_right = self.rectify(left, right)
        pad = self.params.num_disparities if self.params.pad_left else 0
        if pad:
            gray_left, gray_right = (
                cv2.copyMakeBorder(g, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
                for g in (gray_left, gray_right)
            )
        raw = self._sgbm.compute(gray_left, gray_right)[:, pad:]
        disparity = raw.astype(np.float32) / 16.0
        disparity[raw <= 0] = INVALID
        if self.params.min_texture > 0.0:
            disparity[self.texture(gray_left[:, pad:]) < self.params.min_texture] = INVALID
        return disparity

    def texture(self, gray: np.ndarray) -> np.ndarray:
        """(H, W) float32 mean absolute horizontal gradient over each pixel's block.

        Taken on the image smoothed by ``texture_blur_px``: the sensor's noise alone makes a
        gradient of several grey levels a pixel, which is no texture to match on.
        """
        smooth = gray
        if self.params.texture_blur_px > 0.0:
            smooth = cv2.GaussianBlur(gray, (0, 0), self.params.texture_blur_px)
        gradient = np.abs(cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3))
        b = self.params.block_size
        return cv2.boxFilter(gradient, -1, (b, b))

"""The stereo PS Eyes through OpenCV: capture, stamping on arrival, pairing; files in their place.

``StereoCapture`` is the robot's ``CameraRig`` (``ballbot.hal.serial_robot``): two cameras,
each read by OpenCV's ``VideoCapture``, each frame stamped on the HAL clock when it arrives,
left and right paired by time (``ballbot.hal.stereo_pairing``), what does not pair counted.

A camera is a device or a file, the same code after the ``VideoCapture``:

- a device (``/dev/video0``, ``/dev/ballbot-left``): the V4L2 backend, the mode asked for
  (the PS Eye's ov534 driver: 320x240 at 15-187 fps; 60-100 fps fits two cameras on one USB
  2.0 bus, 187 does not), a small buffer; a thread per camera blocks in ``grab`` and stamps
  each frame as it returns (``DeviceCamera``);
- a video file or a folder of ``000000.png``, ``000001.png``, ... (OpenCV's image-sequence
  reader): frame k arrives at the capture's start plus k periods, or plus the k-th line of the
  folder's ``times.txt`` (seconds), so a test replays jitter, drops and a stalled camera on
  any clock, deterministically (``FileCamera``). A file's end is a camera gone silent.

Setup errors are typed and name the camera and the fix: ``CameraNotFound``,
``CameraModeRefused``.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from ballbot.hal.robot import Clock
from ballbot.hal.stereo_pairing import SIDES, CaptureStats, PairingParams, StereoPairer

TIMES_FILE = "times.txt"  # a folder's arrival times, one a line, seconds from the start
SEQUENCE_PATTERN = "%06d.png"  # a folder's frames, as OpenCV's image-sequence reader names them
DEVICE_BUFFER_FRAMES = 2  # V4L2's queue and ours: an old frame is worse than a dropped one


class CameraError(ConnectionError):
    """A camera could not be set up."""


class CameraNotFound(CameraError):
    """The camera's device or file is not there, or cannot be opened."""


class CameraModeRefused(CameraError):
    """The camera does not give the mode asked for (its size or its rate)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraMode:
    """What a camera is asked for (and what ``robot check`` reports it gives)."""

    width_px: int = 320
    height_px: int = 240
    rate_hz: float = 60.0

    def said(self) -> str:
        """``320x240 @ 60 fps``."""
        return f"{self.width_px}x{self.height_px} @ {self.rate_hz:g} fps"


class Camera(Protocol):
    """One camera's frames as they arrive, stamped on the HAL clock."""

    name: str
    mode: CameraMode

    def take(self, now_s: float) -> list[tuple[float, np.ndarray]]:
        """The frames arrived by ``now_s`` since the last call, oldest first: (stamp, BGR)."""
        ...

    def close(self) -> None:
        """Release the device or file."""
        ...


def is_device(spec: str) -> bool:
    """Whether ``spec`` names a V4L2 device (``/dev/...``) rather than a file."""
    return spec.startswith("/dev/")


def _opened(capture: cv2.VideoCapture, name: str, why: str) -> cv2.VideoCapture:
    if not capture.isOpened():
        capture.release()
        raise CameraNotFound(f"camera {name}: {why}")
    return capture


class FileCamera:
    """A camera played from a video file or a folder of frames, paced on the HAL clock.

    Args:
        name: the camera's name (``left``, ``right``).
        path: a video file, or a folder of ``000000.png``... (with ``times.txt`` optionally).
        mode: the mode expected: frames of another size are refused.
        start_s: the HAL-clock time of frame 0.
    """

    def __init__(self, name: str, path: str, mode: CameraMode, start_s: float) -> None:
        self.name, self.mode = name, mode
        folder = Path(path)
        source = str(folder / SEQUENCE_PATTERN) if folder.is_dir() else path
        if not (folder.is_dir() or folder.is_file()):
            raise CameraNotFound(f"camera {name}: no device or file {path}")
        backend = cv2.CAP_IMAGES if folder.is_dir() else cv2.CAP_ANY
        why = f"OpenCV cannot read {path} (a video file, or a folder of {SEQUENCE_PATTERN})"
        self._capture = _opened(cv2.VideoCapture(source, backend), name, why)
        self._times = _arrival_times(folder / TIMES_FILE) if folder.is_dir() else None
        # A folder's length is known: reading past it only makes OpenCV warn.
        self._count = int(self._capture.get(cv2.CAP_PROP_FRAME_COUNT)) if folder.is_dir() else None
        self._start_s = start_s
        self._k = 0
        self._next: np.ndarray | None = self._read()
        if self._next is None:
            raise CameraNotFound(f"camera {name}: {path} holds no frame")
        height, width = self._next.shape[:2]
        if (width, height) != (mode.width_px, mode.height_px):
            raise CameraModeRefused(
                f"camera {name}: {path} has {width}x{height} frames, not the "
                f"{mode.width_px}x{mode.height_px} asked for"
            )

    def _read(self) -> np.ndarray | None:
        if (
            self._count is not None
            and int(self._capture.get(cv2.CAP_PROP_POS_FRAMES)) >= self._count
        ):
            return None
        ok, image = self._capture.read()
        return image if ok and image is not None else None

    def _arrival_s(self, k: int) -> float | None:
        if self._times is None:
            return self._start_s + k / self.mode.rate_hz
        return self._start_s + self._times[k] if k < len(self._times) else None

    def take(self, now_s: float) -> list[tuple[float, np.ndarray]]:
        """The file's frames due by ``now_s``."""
        taken = []
        while self._next is not None:
            arrival = self._arrival_s(self._k)
            if arrival is None or arrival > now_s:
                break
            taken.append((arrival, self._next))
            self._k += 1
            self._next = self._read()
        return taken

    def close(self) -> None:
        """Release the file."""
        self._capture.release()


def _arrival_times(path: Path) -> list[float] | None:
    """A folder's ``times.txt`` (None: there is none); increasing, finite, or CameraNotFound."""
    if not path.is_file():
        return None
    try:
        times = [float(line) for line in path.read_text().split()]
    except ValueError:
        raise CameraNotFound(f"{path}: not one time (seconds) a line") from None
    if not all(math.isfinite(t) for t in times) or any(np.diff(times) < 0.0):
        raise CameraNotFound(f"{path}: the times must be finite and never decrease")
    return times


class DeviceCamera:
    """A V4L2 camera read by a thread of its own, each frame stamped as ``grab`` returns.

    Raises:
        CameraNotFound: no such device, or it cannot be opened (busy with another program).
        CameraModeRefused: it gives another size or rate than asked.
    """

    def __init__(self, name: str, device: str, mode: CameraMode, clock: Clock) -> None:
        self.name, self.mode, self._clock = name, mode, clock
        if not os.path.exists(device):
            raise CameraNotFound(
                f"camera {name}: no device {device} (is it plugged in? see deploy/99-ballbot."
                "rules for the /dev/ballbot-* names)"
            )
        why = f"cannot open {device} (busy with another program, or not a camera)"
        self._capture = _opened(cv2.VideoCapture(device, cv2.CAP_V4L2), name, why)
        self.actual = self._set_mode(device)
        self._frames: deque[tuple[float, np.ndarray]] = deque(maxlen=DEVICE_BUFFER_FRAMES)
        self.overflows = 0  # frames pushed out of the buffer before anyone took them
        self._lock = threading.Lock()
        self._running = True
        self._thread = threading.Thread(target=self._run, name=f"camera-{name}", daemon=True)
        self._thread.start()

    def _set_mode(self, device: str) -> CameraMode:
        cap, mode = self._capture, self.mode
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, mode.width_px)
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, mode.height_px)
        cap.set(cv2.CAP_PROP_FPS, mode.rate_hz)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, DEVICE_BUFFER_FRAMES)
        actual = CameraMode(
            width_px=int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
            height_px=int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)),
            rate_hz=float(cap.get(cv2.CAP_PROP_FPS)),
        )
        size_ok = (actual.width_px, actual.height_px) == (mode.width_px, mode.height_px)
        if not size_ok or abs(actual.rate_hz - mode.rate_hz) > 0.5:
            cap.release()
            raise CameraModeRefused(
                f"camera {self.name}: {device} gives {actual.said()}, not the {mode.said()} "
                "asked for (the PS Eye: 320x240 at 15, 30, 60, 75, 100, 125, 150 or 187 fps)"
            )
        return actual

    def _run(self) -> None:
        while self._running:
            if not self._capture.grab():  # unplugged: the pairer sees a silent camera
                self._running = False
                break
            t_s = self._clock.now_s()
            ok, image = self._capture.retrieve()
            if ok and image is not None:
                with self._lock:
                    self.overflows += len(self._frames) == self._frames.maxlen
                    self._frames.append((t_s, image))

    def take(self, now_s: float) -> list[tuple[float, np.ndarray]]:
        """The frames grabbed since the last call."""
        with self._lock:
            taken = list(self._frames)
            self._frames.clear()
        return taken

    def close(self) -> None:
        """Stop the thread and release the device."""
        self._running = False
        self._thread.join(timeout=1.0)
        self._capture.release()


def open_camera(name: str, spec: str, mode: CameraMode, clock: Clock) -> Camera:
    """A device camera for ``/dev/...``, a file camera otherwise (started now on ``clock``)."""
    if is_device(spec):
        return DeviceCamera(name, spec, mode, clock)
    return FileCamera(name, spec, mode, clock.now_s())


class StereoCapture:
    """The robot's camera rig: two cameras, frames paired by time, each pair a StereoFrame.

    Args:
        cameras: the left and the right camera (``open_camera``).
        calibration: the rig's calibration (its image size must be the cameras').
        clock: the HAL clock.
        pairing: how frames are paired (default: at the cameras' rate, every pair).
        mount_rad: the mount's (pan_rad, tilt_rad) now, for each pair: the last setpoint the
            base controller applied (the servos report no angle).

    Raises:
        CameraModeRefused: the calibration is for another image size than the cameras give.
    """

    def __init__(
        self,
        cameras: tuple[Camera, Camera],
        calibration: RigCalibration,
        clock: Clock,
        *,
        pairing: PairingParams | None = None,
        mount_rad: Callable[[], tuple[float, float]] = lambda: (0.0, 0.0),
    ) -> None:
        self._cameras = dict(zip(SIDES, cameras, strict=True))
        self._calibration, self._clock, self._mount_rad = calibration, clock, mount_rad
        for camera in cameras:
            check_calibration_size(calibration, camera.mode, camera.name)
        self._pairer = StereoPairer(pairing or PairingParams(rate_hz=cameras[0].mode.rate_hz))
        self._pairer.start(clock.now_s())

    @property
    def stats(self) -> CaptureStats:
        """The capture's counters."""
        return self._pairer.stats

    def stalled(self, side: str) -> bool:
        """Whether a camera has been silent for the stall time."""
        return self._pairer.stalled(side)

    def calibration(self) -> RigCalibration:
        """The rig's calibration."""
        return self._calibration

    def poll(self) -> list[StereoFrame]:
        """Pairs completed since the last poll, oldest first, with the mount's angles now."""
        now_s = self._clock.now_s()
        for side, camera in self._cameras.items():
            for t_s, image in camera.take(now_s):
                self._pairer.add(side, t_s, image)
        pan, tilt = self._mount_rad()
        return [
            StereoFrame(t_s=p.t_s, left=p.left, right=p.right, pan_rad=pan, tilt_rad=tilt)
            for p in self._pairer.pairs(now_s)
        ]

    def counters(self) -> dict[str, int]:
        """The counters in the link statistics' form (``left_dropped``, ``pairs``, ...)."""
        counts = self._pairer.stats.flat()
        for side, camera in self._cameras.items():
            counts[f"{side}_dropped"] += getattr(camera, "overflows", 0)
        return counts

    def close(self) -> None:
        """Release both cameras; safe to call twice."""
        for camera in self._cameras.values():
            with contextlib.suppress(cv2.error):
                camera.close()
        self._cameras = {}


def check_calibration_size(calibration: RigCalibration, mode: CameraMode, name: str) -> None:
    """Refuse a calibration made at another image size than the camera's mode."""
    for side in (calibration.left, calibration.right):
        if (side.width_px, side.height_px) != (mode.width_px, mode.height_px):
            raise CameraModeRefused(
                f"camera {name}: the calibration is for {side.width_px}x{side.height_px} "
                f"images, the camera gives {mode.width_px}x{mode.height_px} (recalibrate: "
                "ballbot calibrate stereo)"
            )

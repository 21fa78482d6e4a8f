"""Write the file-backed robot of ``deploy/examples/robot_files.toml``: its cameras and rig.

    python scripts/make_robot_files.py [--out deploy/examples/robot_files]

The cameras are image folders (``left/000000.png``, ...; ``ballbot.hal.stereo_capture``
reads them in place of the PS Eyes): the court as the designed rig sees it from the config's
parking spot with the mount at its tilt (``ballbot.hal.flat_court_camera``: the ground
plane's lines, no net), the same frame over and over, ``FRAMES`` of them (3 s at 15 fps: the
preflight measures 2 s). ``rig.yaml`` is the designed rig's calibration
(``ideal_rig_calibration``), in the OpenCV YAML a stereo calibration writes.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import cv2
import numpy as np

from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.calibration_file import save_rig_calibration
from ballbot.hal.flat_court_camera import FlatCourtCamera
from ballbot.hal.rig_frames import Side, T_court_from_camera

PARKED = (-1.2, -6.6, math.radians(90.0))  # deploy/examples/robot_files.toml's parked_at
TILT_RAD = math.radians(12.0)  # its [robot] tilt_deg
FRAMES = 45
OUT = Path(__file__).resolve().parent.parent / "deploy" / "examples" / "robot_files"


def camera_views() -> dict[str, np.ndarray]:
    """What each camera sees from the parking spot: (240, 320, 3) BGR, by side."""
    rig = ideal_rig_calibration(ballbot_robot())
    camera = FlatCourtCamera(itf_doubles_court())
    pose = np.array(PARKED)
    return {
        side.value: camera.render(
            T_court_from_camera(pose, rig, 0.0, TILT_RAD, side),
            rig.left if side is Side.LEFT else rig.right,
        )
        for side in (Side.LEFT, Side.RIGHT)
    }


def write_robot_files(out: Path, frames: int = FRAMES) -> list[Path]:
    """Write ``left/``, ``right/`` and ``rig.yaml`` into ``out``; the paths written."""
    written = []
    for side, image in camera_views().items():
        folder = out / side
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.glob("*.png"):
            old.unlink()
        for k in range(frames):
            path = folder / f"{k:06d}.png"
            if not cv2.imwrite(str(path), image):
                raise OSError(f"cannot write {path}")
            written.append(path)
    save_rig_calibration(out / "rig.yaml", ideal_rig_calibration(ballbot_robot()))
    return [*written, out / "rig.yaml"]


def main() -> None:
    """Write the files (by default into deploy/examples/robot_files)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="where to write them")
    args = parser.parse_args()
    written = write_robot_files(args.out)
    print(f"wrote {len(written)} files into {args.out}")


if __name__ == "__main__":
    main()

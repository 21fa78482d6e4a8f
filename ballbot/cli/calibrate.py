"""``ballbot calibrate stereo``: the rig's calibration file from photos of a chessboard.

DIR holds ``left/`` and ``right/``, one photo of each pair in each, under the same name
(``left/000000.png`` and ``right/000000.png``: the folders a file-backed camera reads, see
``ballbot.hal.stereo_capture``). The measurement is ``ballbot.hal.stereo_calibration``'s; the
file is ``ballbot.hal.calibration_file``'s format, with the mount's pan/tilt geometry as
designed (``ballbot.geometry``: no chessboard sees it). Runs on the robot: no twin needed.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ballbot.cli.args import bounded
from ballbot.cli.detect import image_problem
from ballbot.cli.errors import EXIT_OK, CliError
from ballbot.cli.output import IMAGE_SUFFIXES, check_outputs
from ballbot.hal.calibration import CameraIntrinsics, ideal_rig_calibration
from ballbot.hal.chessboard import MAX_SQUARE_M, MIN_SQUARE_M, Chessboard
from ballbot.hal.stereo_calibration import (
    CalibrationFailed,
    StereoCalibration,
    TooFewPairs,
    calibrate_stereo,
    quality_warnings,
)

SIDES = ("left", "right")
NAMES_SAID = 8  # skipped pairs named in the summary; the rest counted


def board_size(text: str) -> tuple[int, int]:
    """An argparse type: ``COLSxROWS`` inner corners, e.g. ``9x6``."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if match is None:
        raise argparse.ArgumentTypeError(
            f"expected COLSxROWS inner corners (e.g. 9x6 for a board of 10x7 squares), got {text!r}"
        )
    return int(match.group(1)), int(match.group(2))


def image_pairs(folder: Path) -> tuple[list[str], list[str]]:
    """(names in both ``left/`` and ``right/``, names in only one), sorted; CliError if none."""
    if not folder.is_dir():
        raise CliError(f"{folder}: no such folder (it should hold left/ and right/ photos)")
    names = {}
    for side in SIDES:
        if not (folder / side).is_dir():
            raise CliError(
                f"{folder}: no {side}/ folder (photos go in {folder}/left/ and {folder}/right/, "
                "a pair under the same name, e.g. 000000.png)"
            )
        names[side] = {
            p.name for p in (folder / side).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES
        }
    both = sorted(names["left"] & names["right"])
    if not both:
        raise CliError(
            f"{folder}: no image pairs (a PNG or JPEG in left/ and one of the same name in "
            f"right/); {len(names['left'])} left and {len(names['right'])} right images"
        )
    return both, sorted(names["left"] ^ names["right"])


def _read(path: Path) -> np.ndarray | None:
    """A photo, BGR; None (said on stderr) for a file that cannot or should not be decoded."""
    problem = image_problem(path)
    image = cv2.imread(str(path), cv2.IMREAD_COLOR) if problem is None else None
    if image is None:
        print(f"ballbot: skipping {path}: {problem or 'not a readable image'}", file=sys.stderr)
    return image


def read_pairs(folder: Path, names: list[str]) -> tuple[list[tuple[Any, Any]], list[str]]:
    """The pairs that read, and their names; unreadable ones said and left out."""
    pairs, read = [], []
    for name in names:
        left, right = (_read(folder / side / name) for side in SIDES)
        if left is not None and right is not None:
            pairs.append((left, right))
            read.append(name)
    return pairs, read


def _board(args: argparse.Namespace) -> Chessboard:
    columns, rows = args.board
    try:
        return Chessboard(columns=columns, rows=rows, square_m=args.square_mm / 1000.0)
    except ValueError as error:
        raise CliError(f"--board {columns}x{rows}: {error}") from None


def _said_names(names: list[str]) -> str:
    more = len(names) - NAMES_SAID
    return ", ".join(names[:NAMES_SAID]) + (f" and {more} more" if more > 0 else "")


def _camera_line(side: str, camera: CameraIntrinsics, rms_px: float) -> str:
    k1, k2, p1, p2, k3 = camera.distortion
    return (
        f"{side + ':':7s}fx {camera.fx_px:.2f} fy {camera.fy_px:.2f} cx {camera.cx_px:.2f} "
        f"cy {camera.cy_px:.2f} px; k1 {k1:.4f} k2 {k2:.4f} p1 {p1:.5f} p2 {p2:.5f} "
        f"k3 {k3:.4f}; RMS {rms_px:.3f} px"
    )


def summary(calibration: StereoCalibration) -> list[str]:
    """What was measured, a line per camera and one for the pair."""
    angle_deg = math.degrees(np.linalg.norm(_rotation_vector(calibration.stereo_R)))
    t_mm = ", ".join(f"{v * 1000:.2f}" for v in calibration.stereo_T_m)
    return [
        _camera_line("left", calibration.left, calibration.rms_left_px),
        _camera_line("right", calibration.right, calibration.rms_right_px),
        f"stereo: baseline {calibration.baseline_m * 1000:.2f} mm, T ({t_mm}) mm, "
        f"R {angle_deg:.2f} deg from parallel; RMS {calibration.rms_stereo_px:.3f} px",
    ]


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    return cv2.Rodrigues(rotation)[0].reshape(3)


def cmd_stereo(args: argparse.Namespace) -> int:
    """Calibrate the stereo rig from chessboard pairs in a folder and write its file."""
    from ballbot.geometry import ballbot_robot  # noqa: PLC0415
    from ballbot.hal.calibration_file import save_rig_calibration  # noqa: PLC0415

    board = _board(args)
    folder, out = Path(args.dir), Path(args.out)
    names, unpaired = image_pairs(folder)
    check_outputs([folder / side / name for name in names for side in SIDES], [out])
    pairs, read = read_pairs(folder, names)
    print(
        f"{folder}: {len(names)} pairs, {len(names) - len(read)} unreadable, "
        f"{len(unpaired)} photos without a partner"
        + (f" ({_said_names(unpaired)})" if unpaired else "")
    )
    try:
        calibration = calibrate_stereo(pairs, board, labels=read)
    except TooFewPairs as error:
        raise CliError(
            f"{folder}: {error} (--board counts inner corners: a board of 10x7 squares is 9x6)"
        ) from None
    except CalibrationFailed as error:
        raise CliError(f"{folder}: {error}") from None
    skipped = [read[i] for i in calibration.skipped]
    print(
        f"board {board.columns}x{board.rows}, {args.square_mm:g} mm squares: found in both "
        f"images of {len(calibration.used)} of {len(read)} pairs"
        + (f"; skipped {_said_names(skipped)}" if skipped else "")
    )
    for line in summary(calibration):
        print(line)
    robot = ballbot_robot()
    for warning in quality_warnings(calibration, design_baseline_m=robot.stereo_baseline_m):
        print(f"ballbot: warning: {warning}", file=sys.stderr)
    try:
        save_rig_calibration(out, calibration.rig(ideal_rig_calibration(robot)))
    except OSError as error:
        raise CliError(f"cannot write {out}: {error}") from None
    print(f"wrote {out} (the mount's pan/tilt geometry: as designed, ballbot.geometry)")
    return EXIT_OK


def add_commands(commands: Any) -> None:
    """``ballbot calibrate ...`` on the command's subparsers."""
    calibrate = commands.add_parser(
        "calibrate", help="calibrate the robot's sensors"
    ).add_subparsers(dest="calibrate_command", required=True)
    stereo = calibrate.add_parser(
        "stereo", help="the stereo rig's calibration from chessboard photos (OpenCV YAML)"
    )
    stereo.add_argument("dir", help="folder with left/ and right/ photos, a pair under one name")
    stereo.add_argument(
        "--board",
        type=board_size,
        required=True,
        metavar="COLSxROWS",
        help="the board's inner corners, e.g. 9x6 (a board of 10x7 squares)",
    )
    stereo.add_argument(
        "--square-mm",
        type=bounded(MIN_SQUARE_M * 1000.0, MAX_SQUARE_M * 1000.0),
        required=True,
        metavar="S",
        help="side of a square as printed, millimetres (measure it)",
    )
    stereo.add_argument("--out", required=True, help="write the calibration here (YAML)")
    stereo.set_defaults(func=cmd_stereo)

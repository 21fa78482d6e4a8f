"""``ballbot detect``: the line and ball detectors on image files (photos or renders)."""

from __future__ import annotations

import argparse
import math
import stat
import struct
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ballbot.cli.args import bounded
from ballbot.cli.errors import EXIT_OK, CliError
from ballbot.cli.output import (
    IMAGE_SUFFIXES,
    check_outputs,
    unique_names,
    write_json,
    write_png,
)
from ballbot.config import ConfigError

MAX_IMAGE_PIXELS = 64_000_000  # a 48-megapixel phone photo decodes; a 20000x20000 one does not
MAX_IMAGE_BYTES = 256 << 20


def image_files(paths: Sequence[str]) -> list[Path]:
    """The files named, directories expanded to their images."""
    files: list[Path] = []
    for name in paths:
        path = Path(name)
        if path.is_dir():
            files += sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        else:
            files.append(path)  # a missing or unreadable file is reported when it is read
    return files


def cmd_detect(args: argparse.Namespace) -> int:
    """Run the detectors on image files; report each; skip (and count) the bad ones."""
    from ballbot.hal.calibration_file import load_rig_calibration  # noqa: PLC0415

    if args.tilt_deg is not None and not args.calib:
        raise CliError("--tilt-deg is the calibrated camera's tilt: give --calib too")
    tilt_rad = math.radians(12.0 if args.tilt_deg is None else args.tilt_deg)
    try:
        calibration = load_rig_calibration(args.calib) if args.calib else None
    except ConfigError as error:
        raise CliError(str(error)) from None
    files = image_files(args.paths)
    json_path = Path(args.json) if args.json is not None else None
    drawings = (
        [Path(args.draw) / n for n in unique_names(files, "_detections.png")]
        if args.draw
        else [None] * len(files)
    )
    calib = [Path(args.calib)] if args.calib else []
    check_outputs([*files, *calib], [json_path, *drawings])
    results: dict[str, Any] = {}
    skipped = 0
    for path, drawing in zip(files, drawings, strict=True):
        outcome = _detect_one(path, calibration, tilt_rad)
        if isinstance(outcome, str):
            print(f"ballbot: skipping {path}: {outcome}", file=sys.stderr)
            skipped += 1
            continue
        image, detections = outcome
        results[str(path)] = detections.to_json()
        print(f"{path}: {len(detections.balls)} balls, {len(detections.lines)} lines")
        if drawing is not None:
            from ballbot.perception.draw import draw_detections  # noqa: PLC0415

            write_png(drawing, draw_detections(image, detections))
    if json_path is not None:
        write_json(json_path, {"calibration": args.calib, "images": results, "skipped": skipped})
    if not results:
        raise CliError("no readable images among the inputs")
    return EXIT_OK


def _detect_one(path: Path, calibration: Any, tilt_rad: float) -> tuple[Any, Any] | str:
    """(image, detections) for one file, or why it was skipped; never raises for a bad file."""
    import cv2  # noqa: PLC0415 - only this command reads images

    from ballbot.perception.frame_detector import ImageSizeMismatch, detect_image  # noqa: PLC0415

    problem = image_problem(path)
    if problem is not None:
        return problem
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        return "not a readable image"
    try:
        return image, detect_image(image, calibration, tilt_rad=tilt_rad)
    except ImageSizeMismatch as error:
        return str(error)
    except MemoryError:
        return f"out of memory for a {image.shape[1]}x{image.shape[0]} image"


def image_problem(path: Path) -> str | None:
    """Why ``path`` should not be decoded (not a file, too large), or None.

    The size is read from the PNG or JPEG header, before anything is decoded: a 20000x20000
    image would take gigabytes.
    """
    try:
        info = path.stat()
    except OSError as error:
        return f"cannot read: {error.strerror}"
    if not stat.S_ISREG(info.st_mode):
        return "not a regular file"
    if info.st_size > MAX_IMAGE_BYTES:
        return f"{info.st_size} bytes is too large (at most {MAX_IMAGE_BYTES})"
    size = image_header_size(path)
    if size is not None and size[0] * size[1] > MAX_IMAGE_PIXELS:
        return (
            f"{size[0]}x{size[1]} is too large to decode "
            f"(at most {MAX_IMAGE_PIXELS // 1_000_000} megapixels)"
        )
    return None


def image_header_size(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG's IHDR or a JPEG's start-of-frame marker; None if not found."""
    with path.open("rb") as file:
        head = file.read(1 << 16)
    if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
        width, height = struct.unpack(">II", head[16:24])
        return width, height
    if head[:2] != b"\xff\xd8":
        return None
    at = 2
    while at + 9 <= len(head) and head[at] == 0xFF:
        marker, length = head[at + 1], struct.unpack(">H", head[at + 2 : at + 4])[0]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):  # a start of frame
            height, width = struct.unpack(">HH", head[at + 5 : at + 9])
            return width, height
        at += 2 + length
    return None


def add_commands(commands: Any) -> None:
    """``ballbot detect`` on the command's subparsers."""
    detect = commands.add_parser("detect", help="run the line and ball detectors on images")
    detect.add_argument("paths", nargs="+", help="image files (PNG/JPEG) or directories")
    detect.add_argument("--calib", help="rig calibration (OpenCV YAML, see ballbot sim snapshot)")
    detect.add_argument(
        "--tilt-deg",
        type=bounded(-90.0, 90.0),
        help="camera tilt for the calibrated path, with --calib (default 12)",
    )
    detect.add_argument("--json", help="write detections here")
    detect.add_argument("--draw", help="write annotated images into this directory")
    detect.set_defaults(func=cmd_detect)

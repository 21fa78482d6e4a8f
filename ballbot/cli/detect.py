"""``ballbot detect``: the line and ball detectors on image files (photos or renders)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ballbot.cli.errors import EXIT_OK, CliError
from ballbot.cli.output import write_json, write_png
from ballbot.config import ConfigError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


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
    """Run the detectors on image files; report each; skip the unreadable ones."""
    import cv2  # noqa: PLC0415 - only this command reads images

    from ballbot.hal.calibration_file import load_rig_calibration  # noqa: PLC0415
    from ballbot.perception.draw import draw_detections  # noqa: PLC0415
    from ballbot.perception.frame_detector import ImageSizeMismatch, detect_image  # noqa: PLC0415

    try:
        calibration = load_rig_calibration(args.calib) if args.calib else None
    except ConfigError as error:
        raise CliError(str(error)) from None
    results: dict[str, Any] = {}
    skipped = 0
    for path in image_files(args.paths):
        image = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
        if image is None:
            print(f"ballbot: skipping {path}: not a readable image", file=sys.stderr)
            skipped += 1
            continue
        try:
            detections = detect_image(image, calibration, tilt_rad=math.radians(args.tilt_deg))
        except ImageSizeMismatch as error:
            print(f"ballbot: skipping {path}: {error}", file=sys.stderr)
            skipped += 1
            continue
        results[str(path)] = detections.to_json()
        print(f"{path}: {len(detections.balls)} balls, {len(detections.lines)} lines")
        if args.draw:
            write_png(
                Path(args.draw) / f"{path.stem}_detections.png", draw_detections(image, detections)
            )
    if args.json:
        write_json(
            Path(args.json), {"calibration": args.calib, "images": results, "skipped": skipped}
        )
    if not results:
        raise CliError("no readable images among the inputs")
    return EXIT_OK


def add_commands(commands: Any) -> None:
    """``ballbot detect`` on the command's subparsers."""
    detect = commands.add_parser("detect", help="run the line and ball detectors on images")
    detect.add_argument("paths", nargs="+", help="image files (PNG/JPEG) or directories")
    detect.add_argument("--calib", help="rig calibration (OpenCV YAML, see ballbot sim snapshot)")
    detect.add_argument(
        "--tilt-deg",
        type=float,
        default=12.0,
        help="camera tilt for the calibrated path (default 12)",
    )
    detect.add_argument("--json", help="write detections here")
    detect.add_argument("--draw", help="write annotated images into this directory")
    detect.set_defaults(func=cmd_detect)

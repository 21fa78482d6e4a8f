"""Write the twin's chessboard photos to a folder, to try ``ballbot calibrate stereo`` on.

.venv/bin/python scripts/chessboard_views.py --out DIR [--board 9x6] [--square-mm 25]

DIR gets ``left/000000.png``, ``right/000000.png``, ... (one pair a view of
``sim.chessboard_views.VIEWS``: the board held by the car's own stereo cameras, rendered at
their 320x240) and ``twin_rig.yaml``, the rig the model defines, to compare with what the
command measures:

    ballbot calibrate stereo DIR --board 9x6 --square-mm 25 --out rig.yaml
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2

from ballbot.cli.args import bounded
from ballbot.cli.calibrate import board_size
from ballbot.hal.calibration_file import save_rig_calibration
from ballbot.hal.chessboard import MAX_SQUARE_M, MIN_SQUARE_M, Chessboard
from sim.chessboard_views import render_views  # importing sim sets MUJOCO_GL=egl first

TRUTH_FILE = "twin_rig.yaml"


def write_views(out: Path, board: Chessboard) -> int:
    """Render every view into ``out``; return how many pairs were written."""
    pairs, _, rig = render_views(board)
    for side in ("left", "right"):
        (out / side).mkdir(parents=True, exist_ok=True)
    for index, pair in enumerate(pairs):
        for side, image in zip(("left", "right"), pair, strict=True):
            path = out / side / f"{index:06d}.png"
            if not cv2.imwrite(str(path), image):
                raise OSError(f"OpenCV could not write {path}")
    save_rig_calibration(out / TRUTH_FILE, rig)
    return len(pairs)


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments and write the views."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder to write left/, right/ into")
    parser.add_argument("--board", type=board_size, default=(9, 6), metavar="COLSxROWS")
    parser.add_argument(
        "--square-mm",
        type=bounded(MIN_SQUARE_M * 1000.0, MAX_SQUARE_M * 1000.0),
        default=25.0,
        metavar="S",
    )
    args = parser.parse_args(argv)
    columns, rows = args.board
    try:
        board = Chessboard(columns=columns, rows=rows, square_m=args.square_mm / 1000.0)
    except ValueError as error:
        parser.error(f"--board {columns}x{rows}: {error}")
    count = write_views(Path(args.out), board)
    print(f"{args.out}: {count} pairs of a {columns}x{rows} board, {args.square_mm:g} mm squares")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

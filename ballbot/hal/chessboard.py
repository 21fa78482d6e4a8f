"""The chessboard calibration target: where its inner corners are, and its picture.

One definition of the board for everything that uses one: the stereo calibration
(``ballbot.hal.stereo_calibration``: the corners' coordinates that OpenCV matches to the found
ones), the twin's board model (``sim/chessboard_views.py`` textures it with ``board_image``) and
a picture to print for the real robot.

Board frame (OpenCV's ``calibrateCamera`` convention): origin at the first inner corner,
x along the picture's rows (to the right of the printed picture), y down its columns, z into
the board (away from whoever looks at its printed face). The corners are listed in
``findChessboardCorners``' order: row by row, each row left to right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MIN_CORNERS = 3  # OpenCV's findChessboardCorners needs more than 2 inner corners a side
MAX_CORNERS = 50
MIN_SQUARE_M = 0.001
MAX_SQUARE_M = 1.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Chessboard:
    """A flat chessboard target, as the person calibrating describes it (``--board 9x6``).

    Attributes:
        columns: inner corners along a row (the squares a row has, less one).
        rows: inner corners along a column.
        square_m: side of one square.

    A square board (``columns == rows``) is refused: turned by 90 degrees it looks the same, so
    the two cameras could number its corners differently.
    """

    columns: int
    rows: int
    square_m: float

    def __post_init__(self) -> None:
        for name in ("columns", "rows"):
            count = getattr(self, name)
            if not (isinstance(count, int) and MIN_CORNERS <= count <= MAX_CORNERS):
                raise ValueError(
                    f"a chessboard needs {MIN_CORNERS} to {MAX_CORNERS} inner corners a side "
                    f"(OpenCV finds none on fewer), got {name} = {count!r}"
                )
        if self.columns == self.rows:
            raise ValueError(
                f"a {self.columns}x{self.rows} board is square: turned a quarter it looks the "
                "same, so its corners cannot be numbered alike in both cameras (use e.g. 9x6)"
            )
        if not (math.isfinite(self.square_m) and MIN_SQUARE_M <= self.square_m <= MAX_SQUARE_M):
            raise ValueError(
                f"a chessboard's squares must be {MIN_SQUARE_M * 1000:g} to "
                f"{MAX_SQUARE_M * 1000:g} mm, got {self.square_m * 1000:g} mm"
            )

    @property
    def pattern_size(self) -> tuple[int, int]:
        """(columns, rows): OpenCV's ``patternSize``."""
        return (self.columns, self.rows)

    @property
    def corner_count(self) -> int:
        """How many inner corners the board has."""
        return self.columns * self.rows

    def object_points(self) -> np.ndarray:
        """(columns * rows, 3) float32: each inner corner in the board frame, metres.

        In ``findChessboardCorners``' order, z = 0 (float32: what ``calibrateCamera`` takes).
        """
        row, column = np.divmod(np.arange(self.corner_count), self.columns)
        points = np.column_stack([column, row, np.zeros_like(row)]) * self.square_m
        return points.astype(np.float32)

    def grid_centre_m(self) -> np.ndarray:
        """(3,) the middle of the inner corners, in the board frame."""
        return np.array([(self.columns - 1) / 2.0, (self.rows - 1) / 2.0, 0.0]) * self.square_m

    def picture_size_m(self, margin_squares: float = 1.0) -> tuple[float, float]:
        """(width, height) of the printed picture with a white margin around the squares."""
        squares = (self.columns + 1 + 2 * margin_squares, self.rows + 1 + 2 * margin_squares)
        return (squares[0] * self.square_m, squares[1] * self.square_m)


def board_image(board: Chessboard, *, px_per_square: int, margin_squares: int = 1) -> np.ndarray:
    """The board's picture: grey uint8, (rows + 1 + 2 margin) x (columns + 1 + 2 margin) squares.

    The top-left square is black; a white margin (``findChessboardCorners`` needs a light
    border around the squares) surrounds them. Inner corner (column c, row r) sits at pixel
    ((c + 1 + margin) px_per_square - 1/2, (r + 1 + margin) px_per_square - 1/2), pixel
    centres at integers (OpenCV's convention).

    Args:
        board: the board.
        px_per_square: pixels to a square's side (print at ``px_per_square / square_m`` dpm).
        margin_squares: width of the white margin, in squares.
    """
    if px_per_square < 1 or margin_squares < 0:
        raise ValueError(
            f"need px_per_square >= 1 and margin_squares >= 0, got {px_per_square}, "
            f"{margin_squares}"
        )
    squares_y, squares_x = board.rows + 1, board.columns + 1
    parity = np.add.outer(np.arange(squares_y), np.arange(squares_x)) % 2
    squares = np.where(parity == 0, 0, 255).astype(np.uint8)
    picture = np.kron(squares, np.ones((px_per_square, px_per_square), dtype=np.uint8))
    margin = margin_squares * px_per_square
    return np.pad(picture, margin, constant_values=255)

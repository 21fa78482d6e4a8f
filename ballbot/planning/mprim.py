"""SBPL's ``.mprim`` motion-primitive files, read and written.

The format (SBPL's ``genmprim`` scripts write it; Nav2's Smac lattice planner reads a JSON
sibling)::

    resolution_m: 0.175000
    numberofangles: 8
    totalnumberofprimitives: 64
    primID: 0
    startangle_c: 0
    endpose_c: 1 0 0
    additionalactioncostmult: 1
    intermediateposes: 10
    0.0000 0.0000 0.0000
    ...

``endpose_c`` is the end cell and angle index; intermediate poses are x_m, y_m, theta_rad
from the origin. What the format does not hold is derived on reading: the heading of each
angle index (from the first pose of the primitives that start there: SBPL's 16 headings are
evenly spaced, ours and Nav2's point at lattice points), whether a primitive reverses (it
moves against its heading), and its curvature (the heading change over the signed distance
between poses). Numbers are written in Python's shortest round-trip form, so reading a
written file gives back exactly what was written.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ballbot.planning.primitives import (
    Lattice,
    Primitive,
    grid_headings,
    uniform_headings,
    wrap,
)


class MprimError(ValueError):
    """A malformed .mprim file: the message names the line and what was expected."""


def _number(value: float) -> str:
    text = repr(float(value))
    return "0.0" if text == "-0.0" else text


def format_mprim(lattice: Lattice, primitives: tuple[Primitive, ...]) -> str:
    """The .mprim text of a primitive set."""
    lines = [
        f"resolution_m: {_number(lattice.resolution_m)}",
        f"numberofangles: {lattice.num_angles}",
        f"totalnumberofprimitives: {len(primitives)}",
    ]
    for p in primitives:
        lines += [
            f"primID: {p.primitive_id}",
            f"startangle_c: {p.start_angle}",
            f"endpose_c: {p.end_cell[0]} {p.end_cell[1]} {p.end_angle}",
            f"additionalactioncostmult: {p.cost_mult}",
            f"intermediateposes: {len(p.poses)}",
        ]
        lines += [" ".join(_number(v) for v in pose) for pose in p.poses]
    return "\n".join(lines) + "\n"


def save_mprim(path: Path | str, lattice: Lattice, primitives: tuple[Primitive, ...]) -> None:
    """Write a primitive set."""
    Path(path).write_text(format_mprim(lattice, primitives), encoding="ascii")


def derived_motion(poses: np.ndarray) -> tuple[bool, np.ndarray]:
    """(reverse, curvature per step) of a pose sequence: see the module docstring."""
    step = np.diff(poses[:, :2], axis=0)
    heading = poses[:-1, 2]
    along = step[:, 0] * np.cos(heading) + step[:, 1] * np.sin(heading)
    reverse = bool(along.sum() < 0)
    distance = np.hypot(step[:, 0], step[:, 1]) * (-1.0 if reverse else 1.0)
    turn = np.array([wrap(b - a) for a, b in zip(poses[:-1, 2], poses[1:, 2], strict=True)])
    with np.errstate(divide="ignore", invalid="ignore"):
        curvature = np.where(np.abs(distance) > 1e-12, turn / distance, np.inf * np.sign(turn))
    curvature[np.isnan(curvature)] = 0.0
    return reverse, curvature


class _Lines:
    def __init__(self, text: str, source: str) -> None:
        self._lines = [(i + 1, line.strip()) for i, line in enumerate(text.splitlines())]
        self._lines = [(n, line) for n, line in self._lines if line]
        self._at = 0
        self._source = source

    def error(self, message: str) -> MprimError:
        n = self._lines[min(self._at, len(self._lines) - 1)][0] if self._lines else 0
        return MprimError(f"{self._source}:{n}: {message}")

    def error_before(self, message: str) -> MprimError:
        """An error in the line just read."""
        return MprimError(f"{self._source}:{self._lines[self._at - 1][0]}: {message}")

    def field(self, key: str) -> str:
        if self._at >= len(self._lines):
            raise self.error(f"ended early: expected '{key}:'")
        n, line = self._lines[self._at]
        name, sep, value = line.partition(":")
        if not sep or name.strip() != key:
            raise MprimError(f"{self._source}:{n}: expected '{key}: ...', got {line!r}")
        self._at += 1
        return value.strip()

    def integers(self, key: str, count: int) -> list[int]:
        value = self.field(key)
        try:
            numbers = [int(v) for v in value.split()]
        except ValueError:
            numbers = []
        if len(numbers) != count:
            self._at -= 1
            raise self.error(f"'{key}' needs {count} integer(s), got {value!r}")
        return numbers

    def floats(self, count: int) -> list[float]:
        if self._at >= len(self._lines):
            raise self.error(f"ended early: expected {count} numbers")
        n, line = self._lines[self._at]
        try:
            numbers = [float(v) for v in line.split()]
        except ValueError:
            numbers = []
        if len(numbers) != count or not all(math.isfinite(v) for v in numbers):
            raise MprimError(f"{self._source}:{n}: expected {count} numbers, got {line!r}")
        self._at += 1
        return numbers

    def done(self) -> None:
        if self._at < len(self._lines):
            raise self.error("unexpected text after the last primitive")


def _headings(angles: int, raw: list, source: str) -> tuple[float, ...]:
    """The heading of each angle index, as the file's primitives start out.

    Every primitive of a start angle must start at the same heading. A known set
    (grid-aligned or evenly spaced) that they fit is taken exactly (files round the poses);
    else the file's, which must then give every angle.
    """
    seen: dict[int, tuple[float, int]] = {}
    for pid, start, _, _, _, poses in raw:
        heading = float(poses[0, 2])
        if start in seen and abs(wrap(heading - seen[start][0])) > 1e-6:
            raise MprimError(
                f"{source}: primitive {pid} of angle {start} starts at heading {heading:.6f}, "
                f"primitive {seen[start][1]} at {seen[start][0]:.6f}"
            )
        seen.setdefault(start, (heading, pid))
    known = [uniform_headings(angles)]
    if angles in (8, 16):
        known.insert(0, grid_headings(angles))
    for candidate in known:
        if all(abs(wrap(candidate[a] - h)) <= 1e-6 for a, (h, _) in seen.items()):
            return candidate
    missing = sorted(set(range(angles)) - set(seen))
    if missing:
        raise MprimError(
            f"{source}: no primitive starts at angle(s) {missing}, and the others' headings "
            "are neither evenly spaced nor grid-aligned: the missing headings are unknown"
        )
    return tuple(seen[a][0] for a in range(angles))


def parse_mprim(text: str, source: str = "<mprim>") -> tuple[Lattice, tuple[Primitive, ...]]:
    """The lattice and primitives of a .mprim text.

    Raises:
        MprimError: the text is not a valid primitive file; the message names the line.
    """
    lines = _Lines(text, source)
    try:
        resolution = float(lines.field("resolution_m"))
    except ValueError as error:
        raise lines.error_before(f"resolution_m must be a number ({error})") from None
    (angles,) = lines.integers("numberofangles", 1)
    if angles < 4:
        raise lines.error_before(f"numberofangles must be at least 4, got {angles}")
    (total,) = lines.integers("totalnumberofprimitives", 1)
    raw = []
    for _ in range(total):
        (pid,) = lines.integers("primID", 1)
        (start,) = lines.integers("startangle_c", 1)
        if not 0 <= start < angles:
            raise lines.error_before(f"primitive {pid}: bad start angle {start} of {angles}")
        dx, dy, end = lines.integers("endpose_c", 3)
        (mult,) = lines.integers("additionalactioncostmult", 1)
        (count,) = lines.integers("intermediateposes", 1)
        if count < 2:
            raise lines.error_before(f"primitive {pid}: {count} poses (at least 2)")
        raw.append(
            (
                pid,
                start,
                (dx, dy),
                end % angles,
                mult,
                np.array([lines.floats(3) for _ in range(count)]),
            )
        )
    lines.done()
    headings = _headings(angles, raw, source)
    try:
        lattice = Lattice(resolution_m=resolution, num_angles=angles, headings_rad=headings)
    except ValueError as error:
        raise MprimError(f"{source}: {error}") from None
    prims = []
    for pid, start, end_cell, end, mult, poses in raw:
        reverse, curvature = derived_motion(poses)
        prims.append(
            Primitive(
                primitive_id=pid,
                start_angle=start,
                end_cell=end_cell,
                end_angle=end,
                cost_mult=mult,
                poses=poses,
                reverse=reverse,
                curvature=curvature,
            )
        )
    return lattice, tuple(prims)


def load_mprim(path: Path | str) -> tuple[Lattice, tuple[Primitive, ...]]:
    """Read a .mprim file (see ``parse_mprim``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="ascii")
    except OSError as error:
        raise MprimError(f"{path}: cannot read: {error.strerror}") from None
    except UnicodeDecodeError:
        raise MprimError(f"{path}: not a text file") from None
    return parse_mprim(text, str(path))

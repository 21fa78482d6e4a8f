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

A file read is checked before it is used, as SBPL checks one and more (``parse_mprim``): a file
whose header disagrees with its poses, or that asks for what the planner cannot do (a negative
cost, no primitives, a heading beyond its angles), is an ``MprimError`` naming the file, the
line and the primitive, never a path that jumps between poses or a search that never ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import ballbot.transcendental as tm
from ballbot.planning.primitives import (
    Lattice,
    Primitive,
    grid_headings,
    uniform_headings,
    wrap,
)


class MprimError(ValueError):
    """A malformed .mprim file: the message names the line and what was expected."""


# A lattice cell larger than this is not a lattice for a 0.44 m car (the built-in one is
# 0.175 m); 5 m cells made the value iteration fail and 1e5 m ones ran out of memory.
MAX_RESOLUTION_M = 1.0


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
    along = step[:, 0] * tm.cos(heading) + step[:, 1] * tm.sin(heading)
    reverse = bool(along.sum() < 0)
    distance = tm.hypot(step[:, 0], step[:, 1]) * (-1.0 if reverse else 1.0)
    turn = np.array([wrap(b - a) for a, b in zip(poses[:-1, 2], poses[1:, 2], strict=True)])
    with np.errstate(divide="ignore", invalid="ignore"):
        curvature = np.where(np.abs(distance) > 1e-12, turn / distance, np.inf * np.sign(turn))
    curvature[np.isnan(curvature)] = 0.0
    return reverse, curvature


# Bounds on what a file may ask for: beyond them it is not a primitive set but a mistake (or an
# allocation the planner could not make).
MAX_FILE_BYTES = 64 * 2**20
MAX_ANGLES = 64
MAX_PRIMITIVES = 100_000
MAX_POSES = 10_000
MAX_COST_MULT = 10_000
MAX_END_CELLS = 10_000
MAX_HEADING_RAD = 4.0 * math.pi  # a pose's theta, unwrapped over at most two turns either way


def _shown(line: str) -> str:
    return repr(line if len(line) <= 60 else line[:57] + "...")


class _Lines:
    def __init__(self, text: str, source: str) -> None:
        self._lines = [(i + 1, line.strip()) for i, line in enumerate(text.splitlines())]
        self._lines = [(n, line) for n, line in self._lines if line]
        self._at = 0
        self.source = source

    @property
    def line(self) -> int:
        """The number of the line to be read next (of the last, at the end; 0: no lines)."""
        return self._lines[min(self._at, len(self._lines) - 1)][0] if self._lines else 0

    @property
    def left(self) -> str | None:
        """The line to be read next (None: none left)."""
        return self._lines[self._at][1] if self._at < len(self._lines) else None

    @property
    def line_read(self) -> int:
        """The number of the line just read (of the next, before any)."""
        return self._lines[self._at - 1][0] if self._at else self.line

    def error(self, message: str) -> MprimError:
        return MprimError(f"{self.source}:{self.line}: {message}")

    def error_before(self, message: str) -> MprimError:
        """An error in the line just read."""
        return MprimError(f"{self.source}:{self.line_read}: {message}")

    def field(self, key: str) -> str:
        if self._at >= len(self._lines):
            raise self.error(f"ended early: expected '{key}:'")
        n, line = self._lines[self._at]
        name, sep, value = line.partition(":")
        if not sep or name.strip() != key:
            raise MprimError(f"{self.source}:{n}: expected '{key}: ...', got {_shown(line)}")
        self._at += 1
        return value.strip()

    def integer(self, key: str, low: int, high: int, what: str = "") -> int:
        """One integer in [low, high]; the error names ``what`` (the primitive) and the bound."""
        (value,) = self.integers(key, 1)
        if not low <= value <= high:
            raise self.error_before(f"{what}'{key}' must be in [{low}, {high}], got {value}")
        return value

    def integers(self, key: str, count: int) -> list[int]:
        value = self.field(key)
        try:
            numbers = [int(v) for v in value.split()]
        except ValueError:
            numbers = []
        if len(numbers) != count:
            self._at -= 1
            raise self.error(f"'{key}' needs {count} integer(s), got {_shown(value)}")
        return numbers

    def floats(self, count: int) -> list[float]:
        if self._at >= len(self._lines):
            raise self.error(f"ended early: expected {count} numbers")
        n, line = self._lines[self._at]
        numbers = _numbers(line)
        if numbers is None or len(numbers) != count or not all(math.isfinite(v) for v in numbers):
            raise MprimError(
                f"{self.source}:{n}: expected {count} finite numbers, got {_shown(line)}"
            )
        self._at += 1
        return numbers


def _numbers(line: str) -> list[float] | None:
    try:
        return [float(v) for v in line.split()]
    except ValueError:
        return None


def _headings(angles: int, raw: list, source: str) -> tuple[float, ...]:
    """The heading of each angle index, as the file's primitives start out.

    Every primitive of a start angle must start at the same heading. A known set
    (grid-aligned or evenly spaced) that they fit is taken exactly (files round the poses);
    else the file's, which must then give every angle.
    """
    seen: dict[int, tuple[float, int]] = {}
    for prim in raw:
        heading = float(prim.poses[0, 2])
        first = seen.get(prim.start)
        if first is not None and abs(wrap(heading - first[0])) > 1e-6:
            raise MprimError(
                f"{source}:{prim.line}: primitive {prim.pid} of angle {prim.start} starts at "
                f"heading {heading:.6f}, primitive {first[1]} at {first[0]:.6f}"
            )
        seen.setdefault(prim.start, (heading, prim.pid))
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


@dataclass(frozen=True, slots=True)
class _Raw:
    """A primitive as read, before it is checked: where it is in the file, what it says."""

    line: int  # of its primID
    last_line: int  # of its last pose
    pid: int
    start: int
    end_cell: tuple[int, int]
    end: int
    mult: int
    poses: np.ndarray


def _read_primitive(lines: _Lines, angles: int) -> _Raw:
    line = lines.line
    pid = lines.integer("primID", 0, MAX_PRIMITIVES)
    what = f"primitive {pid}: "
    start = lines.integer("startangle_c", 0, angles - 1, what)
    what = f"primitive {pid} of angle {start}: "
    dx, dy, end = lines.integers("endpose_c", 3)
    if max(abs(dx), abs(dy)) > MAX_END_CELLS:
        raise lines.error_before(f"{what}'endpose_c' cells must be within +-{MAX_END_CELLS}")
    mult = lines.integer("additionalactioncostmult", 1, MAX_COST_MULT, what)
    count = lines.integer("intermediateposes", 2, MAX_POSES, what)
    rows = []
    for _ in range(count):
        following = lines.left
        if following is not None and ":" in following and _numbers(following) is None:
            raise lines.error(f"{what}fewer poses than the {count} 'intermediateposes' gives")
        rows.append(lines.floats(3))
    poses = np.array(rows)
    last_line = lines.line_read
    if np.abs(poses[:, 2]).max() > MAX_HEADING_RAD:
        raise MprimError(f"{lines.source}:{line}: {what}a pose's heading is beyond +-4 pi rad")
    following = lines.left
    if following is not None and (found := _numbers(following)) is not None and len(found) == 3:
        raise lines.error(f"{what}more poses than the {count} 'intermediateposes' gives")
    return _Raw(line, last_line, pid, start, (dx, dy), end % angles, mult, poses)


def _check_geometry(prim: _Raw, lattice: Lattice, source: str) -> None:
    """SBPL's check and more: the poses start at the origin and end at the end cell and angle.

    Within half a cell (at the file's resolution) and half the gap to the next heading.
    """
    res = lattice.resolution_m
    what = f"primitive {prim.pid} of angle {prim.start}"
    x0, y0 = prim.poses[0, :2]
    if max(abs(x0), abs(y0)) > res / 2:
        raise MprimError(
            f"{source}:{prim.line}: {what}: its first pose ({x0:g}, {y0:g}) is not at the origin "
            f"(within half a cell, {res / 2:g} m)"
        )
    end_m = np.array(prim.end_cell, dtype=float) * res
    x1, y1, theta = prim.poses[-1]
    if max(abs(x1 - end_m[0]), abs(y1 - end_m[1])) > res / 2:
        raise MprimError(
            f"{source}:{prim.last_line}: {what}: its last pose ({x1:g}, {y1:g}) m is not in its "
            f"end cell {prim.end_cell} = ({end_m[0]:g}, {end_m[1]:g}) m within half a cell "
            f"({res / 2:g} m): do the poses fit resolution_m {res:g}?"
        )
    headings = lattice.headings_rad
    gaps = [abs(wrap(h - headings[prim.end])) for h in headings]
    half_gap = 0.5 * min(g for k, g in enumerate(gaps) if k != prim.end)
    off = abs(wrap(theta - headings[prim.end]))
    if off > half_gap:
        raise MprimError(
            f"{source}:{prim.last_line}: {what}: its last heading {math.degrees(theta):.2f} deg "
            f"is not that of its end angle {prim.end} "
            f"({math.degrees(headings[prim.end]):.2f} deg)"
        )


def _read_all(lines: _Lines, angles: int, total: int) -> list[_Raw]:
    """Every primitive the header counts, no fewer, no more, each (start angle, primID) once."""
    raw: list[_Raw] = []
    seen: dict[tuple[int, int], int] = {}
    for _ in range(total):
        if lines.left is None:
            raise lines.error(
                f"ended early: 'totalnumberofprimitives' gives {total} primitives, the file "
                f"holds {len(raw)}"
            )
        prim = _read_primitive(lines, angles)
        if (prim.start, prim.pid) in seen:
            raise MprimError(
                f"{lines.source}:{prim.line}: primitive {prim.pid} of angle {prim.start} is "
                f"given twice (first at line {seen[prim.start, prim.pid]})"
            )
        seen[prim.start, prim.pid] = prim.line
        raw.append(prim)
    if lines.left is not None:
        more = lines.left.startswith("primID")
        raise lines.error(
            f"more than the {total} primitives 'totalnumberofprimitives' gives"
            if more
            else f"unexpected text after the last primitive: {_shown(lines.left)}"
        )
    return raw


def _header(lines: _Lines) -> tuple[float, int, int]:
    """(resolution_m, numberofangles, totalnumberofprimitives), each in its bounds."""
    text = lines.field("resolution_m")
    try:
        resolution = float(text)
    except ValueError:
        resolution = math.nan
    if not (math.isfinite(resolution) and 0.0 < resolution <= MAX_RESOLUTION_M):
        raise lines.error_before(
            f"resolution_m must be a number in (0, {MAX_RESOLUTION_M:g}] m, got {_shown(text)}"
        )
    angles = lines.integer("numberofangles", 4, MAX_ANGLES)
    total = lines.integer("totalnumberofprimitives", 1, MAX_PRIMITIVES)
    return resolution, angles, total


def parse_mprim(text: str, source: str = "<mprim>") -> tuple[Lattice, tuple[Primitive, ...]]:
    """The lattice and primitives of a .mprim text.

    Checked as SBPL checks a file and more: the header's bounds (``MAX_*``), its counts against
    what follows, every pose finite, positive cost multipliers, each primitive's poses from the
    origin to its end cell (within half a cell) and to its end angle's heading, no primitive
    given twice. A set may leave start angles out (if its headings are a known set); the
    planner refuses one that does (``LatticeGraph``).

    Raises:
        MprimError: the text is not a valid primitive file; the message names the file, the
            line (and the primitive) and what is wrong.
    """
    lines = _Lines(text, source)
    if lines.left is None:
        raise MprimError(f"{source}: empty: expected 'resolution_m: ...'")
    resolution, angles, total = _header(lines)
    raw = _read_all(lines, angles, total)
    headings = _headings(angles, raw, source)
    try:
        lattice = Lattice(resolution_m=resolution, num_angles=angles, headings_rad=headings)
    except ValueError as error:
        raise MprimError(f"{source}: {error}") from None
    prims = []
    for prim in raw:
        _check_geometry(prim, lattice, source)
        reverse, curvature = derived_motion(prim.poses)
        prims.append(
            Primitive(
                primitive_id=prim.pid,
                start_angle=prim.start,
                end_cell=prim.end_cell,
                end_angle=prim.end,
                cost_mult=prim.mult,
                poses=prim.poses,
                reverse=reverse,
                curvature=curvature,
            )
        )
    return lattice, tuple(prims)


def load_mprim(path: Path | str) -> tuple[Lattice, tuple[Primitive, ...]]:
    """Read a .mprim file (see ``parse_mprim``); at most ``MAX_FILE_BYTES`` of it."""
    path = Path(path)
    if path.exists() and not (path.is_file() or path.is_dir()):  # a folder: open() says so
        raise MprimError(f"{path}: not a regular file (a FIFO or a device): not a primitive file")
    try:
        with path.open("rb") as source:
            data = source.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise MprimError(f"{path}: cannot read: {error.strerror or error}") from None
    if len(data) > MAX_FILE_BYTES:
        raise MprimError(f"{path}: larger than {MAX_FILE_BYTES // 2**20} MiB: not a primitive file")
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        raise MprimError(f"{path}: not a text file") from None
    if "\0" in text:
        raise MprimError(f"{path}: not a text file")
    return parse_mprim(text, str(path))

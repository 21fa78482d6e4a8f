"""The heuristic's tables, computed once per primitive set and map (and kept, if asked).

- ``cost_to_go_tables``: the obstacle-free lattice cost-to-go to the origin at each goal
  heading, over a window (value iteration over the primitives);
- ``crossing_tables``: for a goal across the net, the cost to pass the net's line beyond one of
  its posts, per side, gate and heading (value iteration over the map).

Both take the first quadrant's part and reflect it when the primitive set is mirror-symmetric.
They take seconds (20 s for 16 headings); a ``TableStore``, passed in, can keep what was
computed, keyed by everything the tables depend on (and ``FORMAT``): ``MemoryTables`` for the
planners of one process, ``ballbot.table_files.TableFiles`` so that a later process
(``ballbot plan``, the robot at boot) reads them instead. This module does no I/O itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ballbot.planning.primitives import wrap

FORMAT = 1  # bump when what the tables hold changes: kept tables of other formats are not read


class TableStore(Protocol):
    """Somewhere to keep computed tables between processes.

    ``ballbot.table_files.TableFiles`` keeps them in a folder. The planner asks; the store
    decides whether to compute.
    """

    def get(
        self,
        kind: str,
        key: tuple,
        compute: Callable[[], dict[str, np.ndarray]],
        valid: Callable[[dict[str, np.ndarray]], bool],
    ) -> dict[str, np.ndarray]:
        """The kept arrays of ``kind`` for ``key``, if any and ``valid``.

        Else ``compute()``'s, kept for next time if it can be.
        """
        ...


class MemoryTables:
    """A ``TableStore`` in memory: the planners of one process, given the same one, share it.

    Nothing is shared by default: a planner given no store computes its own tables.
    """

    def __init__(self) -> None:
        self._kept: dict[tuple[str, tuple], dict[str, np.ndarray]] = {}

    def get(
        self,
        kind: str,
        key: tuple,
        compute: Callable[[], dict[str, np.ndarray]],
        valid: Callable[[dict[str, np.ndarray]], bool],
    ) -> dict[str, np.ndarray]:
        """The arrays kept for (``kind``, ``key``), computed the first time."""
        found = self._kept.get((kind, key))
        if found is None or not valid(found):
            found = compute()
            for array in found.values():
                array.setflags(write=False)  # shared: no planner may change another's tables
            self._kept[kind, key] = found
        return found

    def __len__(self) -> int:
        return len(self._kept)


def _bellman(ctg: np.ndarray, moves: tuple, spans: list[tuple[int, int]] | None = None) -> None:
    """Bellman updates ``ctg[..., a, s] <= cost + ctg[..., b, s + d]`` until none changes.

    ``ctg``: (..., A, sx, sy), in place (leading axes: independent tables). ``spans[i]``: the
    source columns [lo, hi) where move i may be taken (None: everywhere). Moves off the array
    are never taken.
    """
    sx, sy = ctg.shape[-2:]
    while True:
        before = ctg.copy()
        for i, (a, b, dx, dy, cost) in enumerate(moves):
            lo, hi = (0, sx) if spans is None else spans[i]
            lo, hi = max(lo, -dx, 0), min(hi, sx - max(0, dx))
            if lo >= hi:
                continue
            ys = slice(max(0, -dy), sy - max(0, dy))
            yd = slice(max(0, dy), sy - max(0, -dy))
            target = ctg[..., a, lo:hi, ys]
            np.minimum(
                target, ctg[..., b, lo + dx : hi + dx, yd] + ctg.dtype.type(cost), out=target
            )
        if np.array_equal(before, ctg):
            return


def cost_to_go(moves: tuple, num_angles: int, wx: int, wy: int, goal_angle: int) -> np.ndarray:
    """(2wx+1, 2wy+1, A) lattice cost-to-go to the centre at ``goal_angle``, by value iteration.

    ``moves``: (start angle, end angle, dx, dy, cost) of every primitive. Unreachable: 0.
    Float32 (the table is large), scaled down by 1e-5 so that its rounding never overestimates.
    """
    ctg = np.full((num_angles, 2 * wx + 1, 2 * wy + 1), np.inf, dtype=np.float32)
    ctg[goal_angle, wx, wy] = 0.0  # heading first: contiguous
    _bellman(ctg, moves)
    ctg[~np.isfinite(ctg)] = 0.0
    ctg *= np.float32(1.0 - 1e-5)
    return np.ascontiguousarray(ctg.transpose(1, 2, 0))


@dataclass(frozen=True, slots=True)
class Crossing:
    """The net's bound for one side, one gate and one heading (see ``crossing_tables``).

    Attributes:
        to_gate: (2ex+1, 2ey+1, A) the obstacle-free cost from a state on the start side to the
            end of a first edge that passes the net's line beyond the gate and ends at the
            heading (inf: none).
        ends: (ix, iy, angle) arrays: the end states of such edges.
    """

    to_gate: np.ndarray
    ends: tuple[np.ndarray, np.ndarray, np.ndarray]

    def reflected(self, by_x: bool, mirror: list[int]) -> Crossing:
        """The same in x = 0 (``by_x``) or y = 0 mirrored; ``mirror[h]``: heading h's image."""
        xs, ys, angles = self.ends
        flip = (
            (slice(None, None, -1), slice(None)) if by_x else (slice(None), slice(None, None, -1))
        )
        table = np.ascontiguousarray(self.to_gate[flip][:, :, mirror])
        mirrored = np.asarray(mirror)[angles]
        ends = (-xs, ys, mirrored) if by_x else (xs, -ys, mirrored)
        return Crossing(table, ends)


def crossing_tables(
    moves: tuple,
    shapes: tuple,
    headings: tuple[float, ...],
    extent: tuple[int, int],
    res: float,
    y_end: float,
    store: TableStore | None = None,
) -> dict[tuple[int, int, int], Crossing]:
    """The cost to pass the net, for each (side, gate, heading).

    Side +1: states with x < 0 and a goal at x >= 0 (-1: mirrored); gate +1: the net's line
    crossed at y >= y_end (-1: at y <= -y_end); heading: that of the crossing edge's end.

    A path from the start side to the goal side has a first edge that touches x = 0 (every edge
    before it stays on the start side); the car's rear axle meets x = 0 where that edge first
    touches it, beyond one of the gates (nearer the middle it would be in the net). So the
    path costs at least ``to_gate`` of its start plus the least cost-to-go from one of
    ``ends``, for one of the (gate, heading) pairs: a bound that knows the car's heading,
    unlike a distance around the post. Obstacles but the net are left out. Consistent: along
    an edge on the start side ``to_gate`` falls by at most the edge's cost, and an edge that
    passes a gate ends in its ``ends``. ``shapes``: the primitives' (x, y) poses.

    Computed for side +1 by value iteration over the map; the other side by reflection in x = 0
    and the other gate by reflection in y = 0 when the primitive set is mirror-symmetric.
    """
    n = len(headings)
    symmetric = mirror_symmetric(moves, headings, shapes)
    out = {}
    for side in (1,) if symmetric else (1, -1):
        for gate in (1,) if symmetric else (1, -1):
            args = (moves, shapes, n, extent, res, side, gate * y_end)
            for b, crossing in _stored_through_gate(args, store):
                out[side, gate, b] = crossing
    if symmetric:
        by_y, by_x = _mirrors(n)
        for (_, _, b), crossing in list(out.items()):
            out[1, -1, by_y[b]] = crossing.reflected(False, by_y)
        for (_, gate, b), crossing in list(out.items()):
            out[-1, gate, by_x[b]] = crossing.reflected(True, by_x)
    return out


def through_gate(
    moves: tuple,
    shapes: tuple,
    n: int,
    extent: tuple[int, int],
    res: float,
    side: int,
    gate_y: float,
) -> list[tuple[int, Crossing]]:
    """``crossing_tables`` for one side and one gate (``gate_y``: its signed end), per heading."""
    ex, ey = extent
    xs_cells = np.arange(-ex, ex + 1)
    iy = np.arange(-ey, ey + 1)
    spans: list[tuple[int, int]] = []  # per move, the start columns where it stays on this side
    base = np.full((n, n, 2 * ex + 1, 2 * ey + 1), np.inf, dtype=np.float32)  # end heading first
    ends: list[list[np.ndarray]] = [[] for _ in range(n)]
    for (a, b, dx, dy, cost), poses in zip(moves, shapes, strict=True):
        wx = side * (xs_cells[:, None] * res + poses[None, :, 0])  # (start x, sample)
        touches = wx >= -1e-9
        stays = np.flatnonzero(~touches.any(axis=1))  # one run: the samples shift with the start
        spans.append((int(stays.min()), int(stays.max()) + 1) if stays.size else (0, 0))
        first = touches.argmax(axis=1)
        for row in np.flatnonzero(touches.any(axis=1) & (first > 0)):
            if abs(xs_cells[row] + dx) > ex:
                continue
            k = first[row]
            t = -wx[row, k - 1] / (wx[row, k] - wx[row, k - 1])
            y_cross = iy * res + poses[k - 1, 1] + t * (poses[k, 1] - poses[k - 1, 1])
            through = (np.abs(iy + dy) <= ey) & (
                math.copysign(1.0, gate_y) * y_cross >= abs(gate_y)
            )
            cells = np.flatnonzero(through)
            base[b, a, row, cells] = np.minimum(base[b, a, row, cells], np.float32(cost))
            ends[b].append(
                np.column_stack(
                    [
                        np.full(cells.size, xs_cells[row] + dx),
                        iy[cells] + dy,
                        np.full(cells.size, b),
                    ]
                )
            )
    reached = [b for b in range(n) if ends[b]]
    tables = base[reached]
    _bellman(tables, moves, spans)
    tables *= np.float32(1.0 - 1e-5)  # float32 rounding never overestimates
    out = []
    for table, b in zip(tables, reached, strict=True):
        found = np.unique(np.vstack(ends[b]), axis=0)
        crossing = Crossing(
            np.ascontiguousarray(table.transpose(1, 2, 0)),
            (found[:, 0], found[:, 1], found[:, 2]),
        )
        out.append((b, crossing))
    return out


def _stored_cost_to_go(
    moves: tuple, n: int, wx: int, wy: int, goal_angle: int, store: TableStore | None
) -> np.ndarray:
    if store is None:
        return cost_to_go(moves, n, wx, wy, goal_angle)
    shape = (2 * wx + 1, 2 * wy + 1, n)
    found = store.get(
        "cost-to-go",
        (FORMAT, moves, n, wx, wy, goal_angle),
        lambda: {"table": cost_to_go(moves, n, wx, wy, goal_angle)},
        lambda arrays: "table" in arrays and arrays["table"].shape == shape,
    )
    return found["table"]


def _stored_through_gate(args: tuple, store: TableStore | None) -> list[tuple[int, Crossing]]:
    if store is None:
        return through_gate(*args)
    moves, shapes, *rest = args
    key = (FORMAT, moves, tuple(s.tobytes() for s in shapes), *rest)

    def compute() -> dict[str, np.ndarray]:
        arrays = {}
        for b, crossing in through_gate(*args):
            arrays[f"to_gate_{b}"] = crossing.to_gate
            arrays[f"ends_{b}"] = np.column_stack(crossing.ends)
        return arrays

    ex, ey = args[3]
    shape = (2 * ex + 1, 2 * ey + 1, args[2])

    def valid(arrays: dict[str, np.ndarray]) -> bool:
        tables = [name for name in arrays if name.startswith("to_gate_")]
        ends = [arrays.get(name.replace("to_gate_", "ends_")) for name in tables]
        return bool(tables) and all(
            arrays[name].shape == shape
            and end is not None
            and end.shape[1:] == (3,)
            and end.dtype.kind in "iu"  # indices
            for name, end in zip(tables, ends, strict=True)
        )

    found = store.get("net-crossing", key, compute, valid)
    headings = sorted(
        int(name.removeprefix("to_gate_")) for name in found if name.startswith("to_gate_")
    )
    out = []
    for b in headings:
        ends = found[f"ends_{b}"]
        out.append((b, Crossing(found[f"to_gate_{b}"], (ends[:, 0], ends[:, 1], ends[:, 2]))))
    return out


def _mirrors(n: int) -> tuple[list[int], list[int]]:
    """The heading indices' images in y = 0 and in x = 0 (for a symmetric heading set)."""
    return [(-h) % n for h in range(n)], [(n // 2 - h) % n for h in range(n)]


def mirror_symmetric(moves: tuple, headings: tuple[float, ...], shapes: tuple = ()) -> bool:
    """Whether the primitive set is the same reflected in x = 0 and in y = 0.

    The headings must be (the image of heading h in y = 0 is heading -h, in x = 0 heading
    n/2 - h), and so the moves (and the ``shapes``, their (x, y) poses, when given).
    """
    n = len(headings)
    if n % 4:
        return False
    by_y, by_x = _mirrors(n)
    for h in range(n):
        if abs(wrap(headings[by_y[h]] + headings[h])) > 1e-9:
            return False
        if abs(wrap(headings[by_x[h]] - math.pi + headings[h])) > 1e-9:
            return False
    shapes = shapes or ((None,) * len(moves))

    def key(points) -> tuple:
        return () if points is None else tuple(np.round(points, 9).ravel().tolist())

    def flipped(points, axis: int):
        if points is None:
            return None
        return points * np.where(np.arange(2) == axis, -1.0, 1.0) + 0.0

    moves_and_shapes = list(zip(moves, shapes, strict=True))
    costs = {(a, b, dx, dy, key(p)): round(c, 9) for (a, b, dx, dy, c), p in moves_and_shapes}
    flip_y = {
        (by_y[a], by_y[b], dx, -dy, key(flipped(p, 1))): round(c, 9)
        for (a, b, dx, dy, c), p in moves_and_shapes
    }
    flip_x = {
        (by_x[a], by_x[b], -dx, dy, key(flipped(p, 0))): round(c, 9)
        for (a, b, dx, dy, c), p in moves_and_shapes
    }
    return flip_y == costs and flip_x == costs


def cost_to_go_tables(
    moves: tuple, headings: tuple[float, ...], wx: int, wy: int, store: TableStore | None = None
) -> list[np.ndarray]:
    """The cost-to-go table of every goal heading.

    For a mirror-symmetric set, those of the first quadrant's headings are computed and the
    rest reflected (3 of 8, 5 of 16).
    """
    n = len(headings)
    if not mirror_symmetric(moves, headings):
        return [_stored_cost_to_go(moves, n, wx, wy, a, store) for a in range(n)]
    by_y, by_x = _mirrors(n)  # heading h of a mirrored table reads heading by_*[h]
    tables: list[np.ndarray | None] = [None] * n
    first = range(n // 4 + 1)
    for a in first:
        tables[a] = _stored_cost_to_go(moves, n, wx, wy, a, store)
    for a in first:
        images = (
            (by_y[a], lambda t: t[:, ::-1, by_y]),
            (by_x[a], lambda t: t[::-1, :, by_x]),
            (by_y[by_x[a]], lambda t: t[::-1, ::-1][:, :, by_x][:, :, by_y]),
        )
        for b, reflect in images:
            if tables[b] is None:
                tables[b] = reflect(tables[a])
    return [np.ascontiguousarray(t) for t in tables]

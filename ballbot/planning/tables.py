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

A store that reads what it did not compute asks ``check`` of it: ``cost_to_go_problem`` and
``crossing_problem`` say what is wrong with tables read back (shape, dtype, values that are not
finite, negative or beyond any path's cost, and whether one step of value iteration gives them
back: the proof that they are the cost-to-go of these moves, in the time of one sweep).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ballbot.planning.bellman import backup, bellman_mismatch, relax_until_fixed
from ballbot.planning.primitives import wrap

FORMAT = 1  # bump when what the tables hold changes: kept tables of other formats are not read
# Float32 rounding would let a table overestimate by a hair: the tables are scaled by this.
SCALE = np.float32(1.0 - 1e-5)
ABSOLUTE_ZERO = 1e-6  # a cost-to-go this small is 0 (moves that cost nothing)


Arrays = dict[str, np.ndarray]
Check = Callable[[Arrays], "str | None"]  # what is wrong with kept arrays (None: nothing)


class TableStore(Protocol):
    """Somewhere to keep computed tables between processes.

    ``ballbot.table_files.TableFiles`` keeps them in a folder. The planner asks; the store
    decides whether to compute.
    """

    def get(self, kind: str, key: tuple, compute: Callable[[], Arrays], check: Check) -> Arrays:
        """The kept arrays of ``kind`` for ``key``, if any and ``check`` finds nothing wrong.

        Else ``compute()``'s, kept for next time if it can be. ``check(arrays)`` says what is
        wrong with arrays read back (None: nothing): a store that keeps what others may have
        written (files) asks it of every read; ``compute()``'s arrays need no check.
        """
        ...


class MemoryTables:
    """A ``TableStore`` in memory: the planners of one process, given the same one, share it.

    Nothing is shared by default: a planner given no store computes its own tables. What it
    keeps it computed itself and made read-only, so it is never checked again.
    """

    def __init__(self) -> None:
        self._kept: dict[tuple[str, tuple], Arrays] = {}

    def get(self, kind: str, key: tuple, compute: Callable[[], Arrays], check: Check) -> Arrays:
        """The arrays kept for (``kind``, ``key``), computed the first time."""
        found = self._kept.get((kind, key))
        if found is None:
            found = compute()
            for array in found.values():
                array.setflags(write=False)  # shared: no planner may change another's tables
            self._kept[kind, key] = found
        return found

    def __len__(self) -> int:
        return len(self._kept)


class CachedTables:
    """A ``MemoryTables`` in front of another store: each table is read (or computed) once.

    For the planners one process makes run after run (a benchmark's, a sweep worker's): the
    first reads the files, the rest share what it read.
    """

    def __init__(self, backing: TableStore) -> None:
        self._memory = MemoryTables()
        self._backing = backing

    def get(self, kind: str, key: tuple, compute: Callable[[], Arrays], check: Check) -> Arrays:
        """From memory; the first time, from the backing store (which checks and computes)."""
        return self._memory.get(
            kind, key, lambda: self._backing.get(kind, key, compute, check), check
        )


def most_a_path_costs(moves: tuple, states: int) -> float:
    """An upper bound on any table value: a cheapest path visits no state twice."""
    return states * max((float(np.float32(m[4])) for m in moves), default=0.0)


def _value_problem(values: np.ndarray, bound: float, inf_allowed: bool) -> str | None:
    """What is implausible about a table's values: NaN, inf, negative, beyond ``bound``."""
    if np.isnan(values).any() or (not inf_allowed and np.isinf(values).any()):
        return "values that are not finite"
    if (values < 0).any():
        return f"a negative value ({float(values.min()):.6g})"
    finite = values[np.isfinite(values)]
    if finite.size and float(finite.max()) > bound:
        return (
            f"a value of {float(finite.max()):.6g}, more than any path in the table can cost "
            f"({bound:.6g})"
        )
    return None


def _mismatch_problem(count: int, worst: int | None, shape: tuple, values, expected) -> str | None:
    if not count:
        return None
    where = np.unravel_index(worst, shape)
    index = tuple(int(i) for i in where)
    return (
        f"{count} values that are not the cost-to-go of these moves (value iteration gives "
        f"{float(expected[where]):.6g} at [heading, x, y] {index}, the table "
        f"{float(values[where]):.6g})"
    )


def cost_to_go_problem(
    table: np.ndarray, moves: tuple, num_angles: int, wx: int, wy: int, goal_angle: int
) -> str | None:
    """What is wrong with a ``cost_to_go`` table read back (None: it is the one computed).

    Its shape and dtype; finite, non-negative and bounded values; 0 at the goal; and one step of
    value iteration over ``moves`` gives it back (a state at 0 but the goal's: none of its moves
    leads anywhere that reaches the goal, or only at no cost).
    """
    shape = (2 * wx + 1, 2 * wy + 1, num_angles)
    if table.shape != shape or table.dtype != np.float32:
        return f"a {table.dtype} table of shape {table.shape}, not float32 {shape}"
    problem = _value_problem(table, most_a_path_costs(moves, table.size), inf_allowed=False)
    if problem is not None:
        return problem
    if table[wx, wy, goal_angle] != 0.0:
        return f"{float(table[wx, wy, goal_angle]):.6g} at the goal, not 0"
    values = np.ascontiguousarray(table.transpose(2, 0, 1), dtype=np.float64)  # as computed
    reached = values > 0.0
    reached[goal_angle, wx, wy] = True
    while True:  # a state at 0 but the goal's: unreached, or reached at no cost
        expected = backup(np.where(reached, values, np.inf), moves, scale=float(SCALE))
        expected[goal_angle, wx, wy] = 0.0
        free = ~reached & (expected <= ABSOLUTE_ZERO)
        if not free.any():
            break
        reached |= free  # moves of cost 0 (a turn on the spot) lead on to the goal
    # Unreached: none of its moves may lead to a reached state.
    expected[~reached & np.isinf(expected)] = 0.0
    count, worst = bellman_mismatch(values, expected)
    return _mismatch_problem(count, worst, values.shape, values, expected)


def cost_to_go(moves: tuple, num_angles: int, wx: int, wy: int, goal_angle: int) -> np.ndarray:
    """(2wx+1, 2wy+1, A) lattice cost-to-go to the centre at ``goal_angle``, by value iteration.

    ``moves``: (start angle, end angle, dx, dy, cost) of every primitive. Unreachable: 0.
    Float32 (the table is large), scaled down by 1e-5 so that its rounding never overestimates.
    """
    ctg = np.full((num_angles, 2 * wx + 1, 2 * wy + 1), np.inf, dtype=np.float32)
    ctg[goal_angle, wx, wy] = 0.0  # heading first: contiguous
    relax_until_fixed(ctg, moves)
    ctg[~np.isfinite(ctg)] = 0.0
    ctg *= SCALE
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


def _gate_edges(
    moves: tuple,
    shapes: tuple,
    n: int,
    extent: tuple[int, int],
    res: float,
    side: int,
    gate_y: float,
) -> tuple[np.ndarray, list[np.ndarray | None], list[tuple[int, int]]]:
    """The first edges through a gate: (cost, ends, spans) before the value iteration.

    ``cost``: (n, n, 2ex+1, 2ey+1), end heading first, the cost of the cheapest such edge from
    each state (inf: none); ``ends[b]``: (ix, iy, b) rows, sorted, of the edges' ends at heading
    b (None: none); ``spans[i]``: the start columns where move i stays on this side.
    """
    ex, ey = extent
    xs_cells = np.arange(-ex, ex + 1)
    iy = np.arange(-ey, ey + 1)
    spans: list[tuple[int, int]] = []
    base = np.full((n, n, 2 * ex + 1, 2 * ey + 1), np.inf, dtype=np.float32)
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
    found = [np.unique(np.vstack(e), axis=0) if e else None for e in ends]
    return base, found, spans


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
    base, ends, spans = _gate_edges(moves, shapes, n, extent, res, side, gate_y)
    reached = [b for b in range(n) if ends[b] is not None]
    tables = base[reached]
    relax_until_fixed(tables, moves, spans)
    tables *= SCALE  # float32 rounding never overestimates
    out = []
    for table, b in zip(tables, reached, strict=True):
        found = ends[b]
        crossing = Crossing(
            np.ascontiguousarray(table.transpose(1, 2, 0)),
            (found[:, 0], found[:, 1], found[:, 2]),
        )
        out.append((b, crossing))
    return out


def crossing_problem(arrays: Arrays, args: tuple) -> str | None:
    """What is wrong with a ``through_gate``'s arrays read back (None: they are the ones computed).

    ``args``: ``through_gate``'s. The first edges are found again (some 2% of the work): the
    arrays must be one ``to_gate_<b>`` and ``ends_<b>`` per heading b that such an edge ends at,
    the ends those edges', the tables of the right shape with non-negative values (inf: no way
    through) bounded by any path's cost, and one step of value iteration must give them back.
    """
    moves, _, n, (ex, ey), *_ = args
    base, ends, spans = _gate_edges(*args)
    reached = [b for b in range(n) if ends[b] is not None]
    names = {f"{kind}_{b}" for b in reached for kind in ("to_gate", "ends")}
    if set(arrays) != names:
        return f"arrays {sorted(arrays)}, not {sorted(names)}"
    shape = (2 * ex + 1, 2 * ey + 1, n)
    for b in reached:
        table, found = arrays[f"to_gate_{b}"], arrays[f"ends_{b}"]
        if table.shape != shape or table.dtype != np.float32:
            return f"to_gate_{b}: a {table.dtype} table of shape {table.shape}, not float32 {shape}"
        if found.dtype.kind not in "iu" or not np.array_equal(found, ends[b]):
            return f"ends_{b}: not the ends of the edges through the gate"
        problem = _value_problem(table, most_a_path_costs(moves, table.size), inf_allowed=True)
        if problem is not None:
            return f"to_gate_{b}: {problem}"
    for b in reached:  # one heading at a time: a few MB, not the whole set in float64
        values = np.ascontiguousarray(arrays[f"to_gate_{b}"].transpose(2, 0, 1), dtype=np.float64)
        expected = np.minimum(
            float(SCALE) * base[b].astype(np.float64),
            backup(values, moves, spans, scale=float(SCALE)),
        )
        problem = _mismatch_problem(
            *bellman_mismatch(values, expected), values.shape, values, expected
        )
        if problem is not None:
            return f"to_gate_{b}: {problem}"
    return None


def _stored_cost_to_go(
    moves: tuple, n: int, wx: int, wy: int, goal_angle: int, store: TableStore | None
) -> np.ndarray:
    if store is None:
        return cost_to_go(moves, n, wx, wy, goal_angle)

    def check(arrays: Arrays) -> str | None:
        if set(arrays) != {"table"}:
            return f"arrays {sorted(arrays)}, not ['table']"
        return cost_to_go_problem(arrays["table"], moves, n, wx, wy, goal_angle)

    found = store.get(
        "cost-to-go",
        (FORMAT, moves, n, wx, wy, goal_angle),
        lambda: {"table": cost_to_go(moves, n, wx, wy, goal_angle)},
        check,
    )
    return found["table"]


def _stored_through_gate(args: tuple, store: TableStore | None) -> list[tuple[int, Crossing]]:
    if store is None:
        return through_gate(*args)
    moves, shapes, *rest = args
    key = (FORMAT, moves, tuple(s.tobytes() for s in shapes), *rest)

    def compute() -> Arrays:
        arrays = {}
        for b, crossing in through_gate(*args):
            arrays[f"to_gate_{b}"] = crossing.to_gate
            arrays[f"ends_{b}"] = np.column_stack(crossing.ends)
        return arrays

    found = store.get("net-crossing", key, compute, lambda arrays: crossing_problem(arrays, args))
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

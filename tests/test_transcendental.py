"""The stack's sines, cosines, ... give the same bits whatever the memory layout of their input.

numpy 1.24 on an AVX-512 x86 CPU (Debian bookworm's, on a PC) computes ``np.sin`` of a column
view with Intel's SVML, unless the fresh output lands where the column's extent as numpy reckons
it (``step * len`` bytes from its first element) runs past its buffer: there the C library's
routine runs, which differs by an ulp on most arguments. The heap decides, so one run's
particles and its replay's parted by an ulp (``tests/mission/test_replay.py``). Here the heap is
arranged so: a block of the output's size is freed right where a particle set's heading column
"ends", and the allocator hands it to the next array of that size.
"""

from __future__ import annotations

import numpy as np
import pytest

import ballbot.transcendental as tm

N = 300  # particles
UNARY = ("sin", "cos", "tan", "arctan", "exp", "log")
BINARY = ("arctan2", "power")


class Arranged:
    """A particle set's heading column, ``(N, 3)[:, 2]``, with a block of ``N`` floats after it.

    The block lies right after the particle set's buffer, where numpy's overlap test still
    counts the column in. Freed (``free_block``), it goes to the next array of ``N`` floats:
    every block allocated since is held, so none other is free to take its place.
    """

    def __init__(self, values: np.ndarray, tries: int = 400) -> None:
        self.held: list[np.ndarray] = []
        self.column: np.ndarray | None = None
        self.block: np.ndarray | None = None
        for _ in range(tries):
            particles, after = np.zeros((N, 3)), np.empty(N)
            self.held += [particles, after]
            column = particles[:, 2]
            end = column.ctypes.data + column.strides[0] * len(column)
            if particles.ctypes.data + particles.nbytes < after.ctypes.data <= end:
                column[:] = values
                self.column, self.block = column, self.held.pop()
                return

    def free_block(self) -> np.ndarray:
        """The column, its block freed."""
        assert self.column is not None, "the allocator never put a block after a particle set"
        self.block = None
        return self.column


def bits(array: np.ndarray) -> bytes:
    return np.ascontiguousarray(array).tobytes()


@pytest.mark.parametrize("name", UNARY)
def test_a_column_gives_the_bits_of_its_copy_wherever_the_output_lands(name):
    values = np.random.default_rng(3).uniform(0.1, 3.0, N)
    expected = bits(getattr(np, name)(values.copy()))
    for _ in range(3):
        arranged = Arranged(values)
        assert bits(getattr(tm, name)(arranged.free_block())) == expected
    for _ in range(5):  # and wherever the heap puts it
        column = np.zeros((N, 3))[:, 2]
        column[:] = values
        assert bits(getattr(tm, name)(column)) == expected


@pytest.mark.parametrize("name", BINARY)
def test_two_columns_give_the_bits_of_their_copies_wherever_the_output_lands(name):
    rng = np.random.default_rng(4)
    x, y = rng.uniform(0.1, 3.0, N), rng.uniform(0.1, 3.0, N)
    expected = bits(getattr(np, name)(x.copy(), y.copy()))
    other = np.zeros((N, 3))
    other[:, 1] = y
    first = np.zeros((N, 3))
    first[:, 1] = x
    for values, call in ((x, lambda c: (c, other[:, 1])), (y, lambda c: (first[:, 1], c))):
        for _ in range(3):
            arranged = Arranged(values)
            assert bits(getattr(tm, name)(*call(arranged.free_block()))) == expected


def test_scalars_and_contiguous_arrays_are_numpys_own():
    assert tm.sin(0.5) == np.sin(0.5) and np.ndim(tm.sin(0.5)) == 0
    assert tm.arctan2(1.0, -2.0) == np.arctan2(1.0, -2.0)
    grid = np.linspace(-3.0, 3.0, 7).reshape(7, 1) * np.ones((1, 5))
    assert bits(tm.cos(grid)) == bits(np.cos(grid)) and tm.cos(grid).shape == (7, 5)
    assert bits(tm.exp(grid.T)) == bits(np.exp(grid.T.copy()))

"""The stack's sines, cosines, ... give the same bits on every machine, whatever the layout.

They are built from IEEE-754's basic operations only (ballbot/transcendental.py), so their bits
are pinned here: ``scripts/armhf_check.sh`` runs these tests on armv7l (numpy 1.24, Debian's
libm), where numpy's and the C library's own routines give other bits than on an x86 PC.
They must also stay within an ulp or two of numpy's (accurate) results, and the bits of a
strided column must be those of its copy wherever numpy's output lands (numpy 1.24's SVML
dispatch on AVX-512 once made them depend on the heap: tests/mission/test_replay.py).
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

import ballbot.products as pr
import ballbot.transcendental as tm

N = 300  # particles
UNARY = ("sin", "cos", "tan", "arctan", "exp", "log")
BINARY = ("arctan2", "hypot", "power")
MAX_ULPS = {"sin": 1, "cos": 1, "tan": 2, "arctan": 1, "exp": 1, "log": 1, "arctan2": 2, "hypot": 1}


def bits(array: np.ndarray) -> bytes:
    return np.ascontiguousarray(array).tobytes()


def digest(array: np.ndarray) -> str:
    return hashlib.sha256(bits(np.asarray(array, dtype=np.float64))).hexdigest()[:16]


def grid(n: int, low: float, high: float) -> np.ndarray:
    """Arguments (n) from basic operations only (the same bits everywhere), odd last bits."""
    k = np.arange(n, dtype=np.float64)
    return low + (high - low) * (k / n) + (k % 7) * 1e-9


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    with np.errstate(invalid="ignore"):
        return np.where(a == b, 0.0, np.abs(a - b) / np.spacing(np.maximum(np.abs(a), np.abs(b))))


ARGUMENTS = {
    "sin": grid(4001, -40.0, 40.0),
    "cos": grid(4001, -40.0, 40.0),
    "tan": grid(4001, -1.5, 1.5),
    "arctan": grid(4001, -30.0, 30.0),
    "exp": grid(4001, -700.0, 700.0),
    "log": grid(4001, 1e-6, 1e4),
}
# sha256 of the float64 results over ARGUMENTS (and binary_arguments): measured the same on
# x86-64 (numpy 2.4) and armv7l under qemu (Debian bookworm, numpy 1.24.2).
PINNED = {
    "sin": "c40578eb0dd0f95c",
    "cos": "6ad61ce2d773ea09",
    "tan": "75070ebb9b15813d",
    "arctan": "8d9a37e5aeb5a6ae",
    "exp": "b7f747165fe106e0",
    "log": "c66e9ba436cfa5d5",
    "arctan2": "de6452c7eab148f3",
    "hypot": "6d4ad9e1b0950dc4",
}


def binary_arguments() -> tuple[np.ndarray, np.ndarray]:
    y = grid(2001, -5.0, 5.0)
    return y, y[::-1] * 0.75 + 0.125


def results(name: str) -> np.ndarray:
    if name in ARGUMENTS:
        return getattr(tm, name)(ARGUMENTS[name])
    return getattr(tm, name)(*binary_arguments())


@pytest.mark.parametrize("name", [*UNARY, "arctan2", "hypot"])
def test_the_bits_are_pinned_on_every_machine(name):
    assert digest(results(name)) == PINNED[name]


# The reference is the C library's scalar routine (glibc's: under an ulp), not numpy's: numpy
# 1.24 on an AVX-512 PC computes float64 sin, cos, tan and exp with SVML, up to 3 ulps off.
C_LIBRARY = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "arctan": math.atan}
C_LIBRARY |= {"exp": math.exp, "log": math.log}


@pytest.mark.parametrize("name", UNARY)
def test_within_an_ulp_or_two_of_the_c_library(name):
    rng = np.random.default_rng(1)
    ranges = {"tan": (-1.5, 1.5), "exp": (-700, 700), "log": (1e-300, 1e300)}
    low, high = ranges.get(name, (-1e3, 1e3))
    x = rng.uniform(low, high, 20000) if name != "log" else np.exp(rng.uniform(-690, 690, 20000))
    x = np.concatenate([x, rng.uniform(-1.0, 1.0, 5000) if name != "log" else x[:10]])
    reference = np.array([C_LIBRARY[name](v) for v in x.tolist()])
    assert ulps(getattr(tm, name)(x), reference).max() <= MAX_ULPS[name]


@pytest.mark.parametrize("name", ["arctan2", "hypot"])
def test_two_argument_functions_within_an_ulp_or_two_of_numpy(name):
    rng = np.random.default_rng(2)
    y, x = rng.uniform(-5, 5, (2, 20000))
    assert ulps(getattr(tm, name)(y, x), getattr(np, name)(y, x)).max() <= MAX_ULPS[name]


@pytest.mark.parametrize("name", UNARY)
def test_a_float_gives_the_bits_of_the_array(name):
    x = ARGUMENTS[name][::37]
    scalars = np.array([getattr(tm, name)(float(v)) for v in x])
    assert all(isinstance(getattr(tm, name)(float(v)), float) for v in x[:3])
    assert bits(scalars) == bits(getattr(tm, name)(x))


@pytest.mark.parametrize("name", BINARY)
def test_two_floats_give_the_bits_of_the_arrays(name):
    y, x = (a[::37] for a in binary_arguments())
    if name == "power":
        y = np.abs(y) + 0.5
    scalars = np.array([getattr(tm, name)(float(a), float(b)) for a, b in zip(y, x, strict=True)])
    assert bits(scalars) == bits(getattr(tm, name)(y, x))


SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e-300, -5e-324, 1e-10, -1e-10, 710.0, -746.0]


@pytest.mark.parametrize("name", ["sin", "cos", "tan", "arctan", "exp", "log"])
def test_special_values_are_numpys(name):
    with np.errstate(all="ignore"):
        expected = getattr(np, name)(np.array(SPECIAL))
    for got in (getattr(tm, name)(np.array(SPECIAL)), [getattr(tm, name)(v) for v in SPECIAL]):
        for g, e in zip(got, expected, strict=True):
            assert (math.isnan(g) and math.isnan(e)) or (
                ulps(g, e) <= 1 and math.copysign(1, g) == math.copysign(1, e)
            )


def test_atan2_of_zeros_and_infinities_is_numpys():
    values = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf]
    for y in values:
        for x in values:
            expected = np.arctan2(y, x)
            for got in (tm.arctan2(y, x), tm.arctan2(np.array([y]), np.array([x]))[0]):
                assert got == expected and math.copysign(1, got) == math.copysign(1, expected)


def test_shapes_and_dtypes():
    assert tm.sin(np.zeros((0, 3))).shape == (0, 3)
    assert tm.cos(np.ones((7, 5))).shape == (7, 5)
    assert tm.sin(np.float32([1.0, 2.0])).dtype == np.float32
    assert tm.exp(np.array(1.0)).ndim == 0
    assert isinstance(tm.sin(0.5), float) and isinstance(tm.sin(np.float64(0.5)), float)
    assert tm.sin(2) == tm.sin(2.0)


class Arranged:
    """A particle set's heading column, ``(N, 3)[:, 2]``, with a block of ``N`` floats after it.

    The block lies right after the particle set's buffer, where numpy's overlap test still
    counts the column in. Freed (``free_block``), it goes to the next array of ``N`` floats.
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


@pytest.mark.parametrize("name", UNARY)
def test_a_column_gives_the_bits_of_its_copy_wherever_the_output_lands(name):
    values = np.random.default_rng(3).uniform(0.1, 3.0, N)
    expected = bits(getattr(tm, name)(values.copy()))
    for _ in range(3):
        assert bits(getattr(tm, name)(Arranged(values).free_block())) == expected
    for _ in range(5):
        column = np.zeros((N, 3))[:, 2]
        column[:] = values
        assert bits(getattr(tm, name)(column)) == expected


def test_products_sum_in_order_and_pin_their_bits():
    a = grid(60, -3.0, 3.0).reshape(20, 3)
    r = grid(9, -1.0, 1.0).reshape(3, 3)
    got = pr.matmul(a, r)
    in_order = (a[:, 0:1] * r[0] + a[:, 1:2] * r[1]) + a[:, 2:3] * r[2]
    assert bits(got) == bits(in_order)
    np.testing.assert_allclose(got, a @ r, rtol=1e-14)
    w, x = grid(300, 0.0, 1.0), grid(300, -2.0, 2.0)
    assert pr.dot_rows(w, x) == float(np.add.accumulate(w * x)[-1])
    np.testing.assert_allclose(pr.matmul(w[None], np.stack([x, w], 1)), [[w @ x, w @ w]])
    np.testing.assert_allclose(pr.norm_rows(a), np.linalg.norm(a, axis=1), rtol=1e-15)
    m = np.array([[2.0, 0.5], [0.5, 1.0]])
    np.testing.assert_allclose(pr.solve_2x2(m, [1.0, 2.0]), np.linalg.solve(m, [1.0, 2.0]))
    np.testing.assert_allclose(pr.inverse_2x2(m), np.linalg.inv(m))
    assert pr.largest_eigenvalue_2x2(m) == pytest.approx(np.linalg.eigvalsh(m).max())
    assert digest(pr.matmul(a, r)) == PINNED_PRODUCT


PINNED_PRODUCT = "d9d1bc14334d9ffd"  # on x86-64 and armv7l alike

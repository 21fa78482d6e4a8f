"""Matrix and dot products summed in one order, the same bits on every machine.

numpy hands ``a @ b``, ``np.dot`` and ``np.linalg.norm`` of a vector to the BLAS it was built
with, and BLAS libraries sum in their own orders: OpenBLAS on an x86 PC (numpy's wheels) runs
kernels with fused multiply-adds and several partial sums, Debian's reference BLAS on the
robot's ARM board sums one product after the other, rounding each. The same ``(N, 3) @ (3, 3)``
then differs in the last bit between a twin run and its replay on the robot
(``ballbot replay`` under ``scripts/armhf_check.sh``). Here each product is one numpy multiply
and the sum runs over the inner index in order, ``((a0 b0 + a1 b1) + a2 b2) + ...``: numpy's
element-wise ``*`` and ``+`` are IEEE-754 operations, rounded once each, never fused, whatever
the machine. A long inner dimension is summed by ``np.add.accumulate`` (strictly in order).

The stack's matrix products go through here (``tests/test_dependency_rules.py`` checks
``ballbot/`` for ``@``, ``np.dot``, ``np.einsum`` and the like).
"""

from __future__ import annotations

from typing import Any

import numpy as np

_LOOP_MAX = 8  # inner dimensions up to this are summed term by term, longer ones accumulated


def _in_order(terms: np.ndarray, axis: int) -> np.ndarray:
    """The sum of ``terms`` along ``axis``, first to last."""
    k = terms.shape[axis]
    if k == 0:
        return np.sum(terms, axis=axis)
    if k > _LOOP_MAX:
        return np.take(np.add.accumulate(terms, axis=axis), -1, axis=axis)
    parts = np.moveaxis(terms, axis, 0)
    total = parts[0].copy()
    for part in parts[1:]:
        total += part
    return total


def matmul(a: Any, b: Any) -> Any:
    """``a @ b`` (numpy's broadcasting rules for 1-d operands), summed in order."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim == 0 or b.ndim == 0:
        raise ValueError("matmul: scalar operands are not matrices")
    if a.shape[-1] != b.shape[-2 if b.ndim > 1 else 0]:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not match")
    if b.ndim == 1:
        return dot_rows(a, b)
    if a.ndim == 1:
        out = _in_order(a[:, None] * b, axis=-2)
        return out
    terms = a[..., :, :, None] * b[..., None, :, :]  # (..., n, k, m)
    return _in_order(terms, axis=-2)


def dot_rows(a: Any, b: Any) -> Any:
    """The dot products of ``a``'s and ``b``'s last axes (broadcast), summed in order.

    ``einsum("...i,...i->...", a, b)``; of two vectors, their dot product (a float).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    out = _in_order(a * b, axis=-1)
    return float(out) if out.ndim == 0 else out


def norm_rows(a: Any, keepdims: bool = False) -> Any:
    """The Euclidean lengths of ``a``'s rows (last axis), summed in order."""
    a = np.asarray(a, dtype=np.float64)
    out = np.sqrt(_in_order(a * a, axis=-1))
    if keepdims:
        return out[..., None]
    return float(out) if out.ndim == 0 else out


def inverse_2x2(m: Any) -> np.ndarray:
    """The inverse of a (2, 2) matrix by its adjugate (LAPACK's pivoting differs by machine)."""
    (a, b), (c, d) = np.asarray(m, dtype=np.float64)
    det = a * d - b * c
    if det == 0.0 or not np.isfinite(det):
        raise np.linalg.LinAlgError("inverse_2x2: singular matrix")
    return np.array([[d / det, -b / det], [-c / det, a / det]])


def solve_2x2(m: Any, b: Any) -> np.ndarray:
    """The solution x of ``m x = b``, ``m`` (2, 2): Cramer's rule (LAPACK's differs by machine)."""
    (a11, a12), (a21, a22) = np.asarray(m, dtype=np.float64)
    b1, b2 = np.asarray(b, dtype=np.float64)
    det = a11 * a22 - a12 * a21
    if det == 0.0 or not np.isfinite(det):
        raise np.linalg.LinAlgError("solve_2x2: singular matrix")
    return np.array([(b1 * a22 - a12 * b2) / det, (a11 * b2 - b1 * a21) / det])


def largest_eigenvalue_2x2(m: Any) -> float:
    """The larger eigenvalue of a symmetric (2, 2) matrix, in closed form."""
    (a, b), (_, c) = np.asarray(m, dtype=np.float64)
    half_gap = 0.5 * (a - c)
    return float(0.5 * (a + c) + np.sqrt(half_gap * half_gap + b * b))

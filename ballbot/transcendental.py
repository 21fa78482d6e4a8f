"""Sines, cosines, exponentials and logarithms whose bits do not depend on where arrays lie.

A replay is identical only if the stack is a function of its inputs' values. numpy 1.24 on an
x86 CPU with AVX-512 (Debian bookworm's 1.24.2 on a PC; measured in ``docs/robot.md``) breaks
that for float64 ``sin``, ``cos``, ``tan``, ``arctan``, ``arctan2``, ``exp``, ``log`` and
``power`` (and float32 ``tan``, ``arctan``, ``arctan2``, ``power``): each call runs one of two
routines, Intel's SVML or the C library's, which differ by an ulp or two on most arguments,
and picks SVML unless the input and the output overlap in memory (``is_mem_overlap`` in
numpy's ``loops_umath_fp.dispatch.c.src``). That test takes a strided input's extent as
``step * len`` bytes from its first element: for a particle set's heading column,
``particles[:, 2]`` of an ``(N, 3)`` array, 16 bytes past the end of its buffer, which is where
the allocator puts the next block. So whenever the fresh output lands right after the
particles, the C library's routine runs instead: the same particles give other bits,
depending on what the heap holds, and a recorded run and its replay part by an ulp.

A C-contiguous input's extent ends at its buffer's end, where no other block begins (the
allocator's header lies between), so these functions hand numpy one: a copy of a strided
view, the array itself when it is contiguous already (no copy). numpy 2 (2.4 measured) gives
the same bits either way, and armhf (the robot) has no SVML: there these are numpy's own
results, bit for bit. The stack computes these functions only through this module
(``tests/test_dependency_rules.py`` checks ``ballbot/`` for direct calls); ``x ** y`` of
arrays is ``power`` too, so it is written with contiguous operands (or with ``power`` here).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _contiguous(x: Any) -> Any:
    """``x`` as numpy takes it, C-contiguous (a scalar stays a scalar: 0-d)."""
    return np.asarray(x, order="C")


def sin(x: Any) -> Any:
    """``np.sin``, the same bits whatever ``x``'s layout (radians)."""
    return np.sin(_contiguous(x))


def cos(x: Any) -> Any:
    """``np.cos``, the same bits whatever ``x``'s layout (radians)."""
    return np.cos(_contiguous(x))


def tan(x: Any) -> Any:
    """``np.tan``, the same bits whatever ``x``'s layout (radians)."""
    return np.tan(_contiguous(x))


def arctan(x: Any) -> Any:
    """``np.arctan``, the same bits whatever ``x``'s layout."""
    return np.arctan(_contiguous(x))


def arctan2(y: Any, x: Any) -> Any:
    """``np.arctan2``, the same bits whatever the layouts of ``y`` and ``x``."""
    return np.arctan2(_contiguous(y), _contiguous(x))


def exp(x: Any) -> Any:
    """``np.exp``, the same bits whatever ``x``'s layout."""
    return np.exp(_contiguous(x))


def log(x: Any) -> Any:
    """``np.log``, the same bits whatever ``x``'s layout."""
    return np.log(_contiguous(x))


def power(x: Any, y: Any) -> Any:
    """``np.power``, the same bits whatever the layouts of ``x`` and ``y``."""
    return np.power(_contiguous(x), _contiguous(y))

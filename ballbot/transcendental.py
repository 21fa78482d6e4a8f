"""Sines, cosines, exponentials and logarithms whose bits do not depend on the machine.

A replay is identical only if the stack is a function of its inputs' values, on every machine
that runs it: a twin run recorded on an x86 PC must replay to the bit on the robot's ARM
board. The C libraries' and numpy's own routines break that. glibc's ``sin``, ``cos``,
``exp``, ``atan``, ``hypot``, ... are accurate to an ulp but not correctly rounded, and x86-64
runs other code for them than ARM does (FMA variants chosen at load, ``__sin_fma``): a twin
run's scalar ``math.cos`` and the robot's differ in the last bit on a few arguments in a
thousand. numpy adds its own SIMD routines (SVML on AVX-512 in numpy 1.24, chosen or not by
where arrays lie in memory; other ones in numpy 2), which differ again.

So the functions here use IEEE-754's basic operations only (``+ - * /``, ``sqrt``, ``floor``,
``frexp``/``ldexp``: correctly rounded or exact on every machine), one at a time (numpy never
fuses ``a * b + c``, nor does CPython), in the order written: the same bits everywhere. They
are fdlibm's algorithms (Sun's freely distributable libm, as musl and FreeBSD carry it):
Cody-Waite reduction by pi/2 with a three-part pi/2 and a correction term, then its minimax
polynomials; errors within an ulp or two of the true value (``tests/test_transcendental.py``
checks against the C library's and pins bits). The sines are accurate for |x| < 2**19 pi
(the reduction's products are exact there); beyond it they stay deterministic, only less
accurate. A float32 array is computed in float64 and rounded back.

Each function takes a scalar (Python or numpy float: a Python ``float`` back, by a pure-Python
path, as fast as it gets for one number) or an array (an array of its shape back; float64
unless float32 came in). The same operations in the same order give both paths the same bits.
The stack computes these functions only through this module (``tests/test_dependency_rules.py``
checks ``ballbot/`` for ``np.sin``, ``math.sin``, ``np.hypot``, ... calls).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# pi/2 in parts of 33, 33 and 53 bits (fdlibm's pio2_1, pio2_2, pio2_3, then pio2_3t): k * part
# is exact for |k| < 2**20 for the first two.
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32  # what is left of pi/2 after the three
_TWO_OVER_PI = 6.36619772367581382433e-01
# fdlibm's __kernel_sin and __kernel_cos on [-pi/4, pi/4].
_S = (
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
)
_C = (
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
)
# fdlibm's e_exp: ln 2 in two parts, and the remez polynomial of r (e^r - 1) / (e^r + 1).
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_P = (
    1.66666666666666019037e-01,
    -2.77777777770155933842e-03,
    6.61375632143793436117e-05,
    -1.65339022054652515390e-06,
    4.13813679705723846039e-08,
)
_EXP_MAX = 7.09782712893383973096e02  # above: overflow
_EXP_MIN = -7.45133219101941108420e02  # below: underflow to 0
# fdlibm's e_log: the polynomial of s = f / (2 + f).
_LG = (
    6.666666666666735130e-01,
    3.999999999940941908e-01,
    2.857142874366239149e-01,
    2.222219843214978396e-01,
    1.818357216161805012e-01,
    1.531383769920937332e-01,
    1.479819860511658591e-01,
)
_SQRT_HALF = 7.07106781186547524401e-01
# fdlibm's s_atan: atan at 0.5, 1, 1.5, inf in two parts, and its polynomial.
_ATAN_HI = (4.63647609000806093515e-01, 7.85398163397448278999e-01,
            9.82793723247329054082e-01, 1.57079632679489655800e00)  # fmt: skip
_ATAN_LO = (2.26987774529616870924e-17, 3.06161699786838301793e-17,
            1.39033110312309984516e-17, 6.12323399573676603587e-17)  # fmt: skip
_AT = (
    3.33333333333329318027e-01,
    -1.99999999998764832476e-01,
    1.42857142725034663711e-01,
    -1.11111104054623557880e-01,
    9.09088713343650656196e-02,
    -7.69187620504482999495e-02,
    6.66107313738753120669e-02,
    -5.83357013379057348645e-02,
    4.97687799461593236017e-02,
    -3.65315727442169155270e-02,
    1.62858201153657823623e-02,
)
_PI = 3.1415926535897931160e00
_PI_LO = 1.2246467991473531772e-16
_TINY = 2.0**-27  # below: sin x = tan x = atan x = x, rounded


# -- kernels: arithmetic only, the same for a float and an array ---------------------------


def _reduce_pio2(x: Any, k: Any) -> tuple[Any, Any]:
    """``x - k pi/2`` as ``r + lo`` (``k`` whole, the nearest to ``x / (pi/2)``)."""
    t = x - k * _PIO2_1  # exact: k pi/2 is near x
    w = k * _PIO2_2  # exact
    r = t - w
    back = r - t  # two-sum: t - w = r + lo exactly, whatever the sizes
    lo = (((t - (r - back)) - (w + back)) - k * _PIO2_3) - k * _PIO2_3T
    hi = r + lo
    return hi, (r - hi) + lo


def _kernel_sin(x: Any, y: Any) -> Any:
    """sin(x + y) on [-pi/4, pi/4], ``y`` a tail below x's last bit (musl's __sin)."""
    z = x * x
    w = z * z
    r = _S[1] + z * (_S[2] + z * _S[3]) + z * w * (_S[4] + z * _S[5])
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * _S[0])


def _kernel_cos(x: Any, y: Any) -> Any:
    """cos(x + y) on [-pi/4, pi/4] (musl's __cos)."""
    z = x * x
    w = z * z
    r = z * (_C[0] + z * (_C[1] + z * _C[2])) + w * w * (_C[3] + z * (_C[4] + z * _C[5]))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


def _expm(r: Any, hi: Any, lo: Any) -> Any:
    """e^r, r = hi - lo in [-ln2/2, ln2/2] (fdlibm's e_exp before scaling)."""
    t = r * r
    c = r - t * (_P[0] + t * (_P[1] + t * (_P[2] + t * (_P[3] + t * _P[4]))))
    return 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)


def _log1pf(f: Any, k: Any) -> Any:
    """log(2^k (1 + f)), sqrt(1/2) - 1 <= f < sqrt(2) - 1 (fdlibm's e_log)."""
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG[1] + w * (_LG[3] + w * _LG[5]))
    t2 = z * (_LG[0] + w * (_LG[2] + w * (_LG[4] + w * _LG[6])))
    hfsq = 0.5 * f * f
    return k * _LN2_HI - ((hfsq - (s * (hfsq + t2 + t1) + k * _LN2_LO)) - f)


def _atan_poly(x: Any) -> Any:
    """X (s1 + s2) of fdlibm's s_atan: atan(x) = x - that, for |x| < 7/16."""
    z = x * x
    w = z * z
    s1 = z * (_AT[0] + w * (_AT[2] + w * (_AT[4] + w * (_AT[6] + w * (_AT[8] + w * _AT[10])))))
    s2 = w * (_AT[1] + w * (_AT[3] + w * (_AT[5] + w * (_AT[7] + w * _AT[9]))))
    return x * (s1 + s2)


# -- scalars ----------------------------------------------------------------------------------


def _quadrant(x: float) -> tuple[int, float, float]:
    if not math.isfinite(x):
        return 0, math.nan, 0.0
    if abs(x) <= 0.7853981633974483:  # pi/4: no reduction
        return 0, x, 0.0
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r, lo = _reduce_pio2(x, float(k))
    return k & 3, r, lo


def _sin1(x: float) -> float:
    if abs(x) < _TINY:
        return x  # sin x = x to the bit (and -0.0 stays -0.0)
    n, r, lo = _quadrant(x)
    s = _kernel_cos(r, lo) if n & 1 else _kernel_sin(r, lo)
    return -s if n & 2 else s


def _cos1(x: float) -> float:
    n, r, lo = _quadrant(x)
    c = _kernel_sin(r, lo) if n & 1 else _kernel_cos(r, lo)
    return -c if (n + 1) & 2 else c


def _tan1(x: float) -> float:
    if abs(x) < _TINY:
        return x
    n, r, lo = _quadrant(x)
    s, c = _kernel_sin(r, lo), _kernel_cos(r, lo)
    return -c / s if n & 1 else s / c


def _exp1(x: float) -> float:
    if not x <= _EXP_MAX:
        return math.inf if x > 0 else x  # +inf, nan
    if x < _EXP_MIN:
        return 0.0
    k = float(math.floor(x * _INV_LN2 + 0.5))
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    return math.ldexp(_expm(hi - lo, hi, lo), int(k))


def _log1(x: float) -> float:
    if not x > 0.0 or x == math.inf:
        return -math.inf if x == 0.0 else (x if x == math.inf else math.nan)
    m, e = math.frexp(x)  # x = m 2^e, 0.5 <= m < 1: exact
    if m < _SQRT_HALF:
        m, e = m * 2.0, e - 1
    return _log1pf(m - 1.0, float(e))


def _atan1(x: float) -> float:
    a = abs(x)
    if a < _TINY:
        return x
    if a < 0.4375:
        return x - _atan_poly(x)
    if a < 0.6875:
        i, t = 0, (2.0 * a - 1.0) / (2.0 + a)
    elif a < 1.1875:
        i, t = 1, (a - 1.0) / (a + 1.0)
    elif a < 2.4375:
        i, t = 2, (a - 1.5) / (1.0 + 1.5 * a)
    else:
        i, t = 3, -1.0 / a
    z = _ATAN_HI[i] - ((_atan_poly(t) - _ATAN_LO[i]) - t)
    return -z if x < 0 else z


def _atan2_1(y: float, x: float) -> float:
    if math.isnan(x) or math.isnan(y):
        return math.nan
    if y == 0.0 or math.isinf(x) or math.isinf(y):
        return math.atan2(y, x)  # exact special cases: 0, +-pi/4 multiples, +-pi/2, +-pi
    if x == 0.0:
        return math.copysign(_ATAN_HI[3], y)
    z = _atan1(abs(y) / abs(x))
    if x < 0.0:
        z = _PI - (z - _PI_LO)
    return math.copysign(z, y)


def _hypot1(x: float, y: float) -> float:
    a, b = abs(x), abs(y)
    if math.isinf(a) or math.isinf(b):
        return math.inf
    m = max(a, b)
    if 1e-150 < m < 1e150 or m == 0.0 or math.isnan(a + b):
        return math.sqrt(a * a + b * b)
    e = math.frexp(m)[1]  # scaled by a power of 2 (exact), so that the squares stay normal
    a, b = math.ldexp(a, -e), math.ldexp(b, -e)
    return math.ldexp(math.sqrt(a * a + b * b), e)


# -- arrays -----------------------------------------------------------------------------------


def _floats(x: Any) -> tuple[np.ndarray, Any]:
    """``x`` as a float64 array, and the dtype the result goes back to."""
    a = np.asarray(x)
    back = np.float32 if a.dtype == np.float32 else np.float64
    return np.asarray(a, dtype=np.float64), back


def _out(result: np.ndarray, back: Any) -> Any:
    result = result.astype(back, copy=False)
    return result[()] if result.ndim == 0 else result


def _quadrants(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    small = np.abs(x) <= 0.7853981633974483
    k = np.where(small, 0.0, np.floor(x * _TWO_OVER_PI + 0.5))
    r, lo = _reduce_pio2(x, k)
    r = np.where(small, x, r)  # inf and nan give nan from the reduction
    lo = np.where(small, 0.0, lo)
    k = np.where(np.isfinite(k), k, 0.0)
    return (k - 4.0 * np.floor(k * 0.25)).astype(np.int8), r, lo


def _sin_array(x: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        n, r, lo = _quadrants(x)
        s = np.where(n & 1, _kernel_cos(r, lo), _kernel_sin(r, lo))
    return np.where(np.abs(x) < _TINY, x, np.where(n & 2, -s, s))


def _cos_array(x: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        n, r, lo = _quadrants(x)
        c = np.where(n & 1, _kernel_sin(r, lo), _kernel_cos(r, lo))
    return np.where((n + 1) & 2, -c, c)


def _tan_array(x: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        n, r, lo = _quadrants(x)
        s, c = _kernel_sin(r, lo), _kernel_cos(r, lo)
        return np.where(np.abs(x) < _TINY, x, np.where(n & 1, -c / s, s / c))


def _exp_array(x: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", over="ignore"):
        k = np.floor(np.clip(x, _EXP_MIN, _EXP_MAX) * _INV_LN2 + 0.5)
        hi = x - k * _LN2_HI
        lo = k * _LN2_LO
        k = np.nan_to_num(k).astype(np.intc)  # ldexp's exponent: a C int on every machine
        y = np.ldexp(_expm(hi - lo, hi, lo), k)
    y = np.where(x > _EXP_MAX, np.inf, y)
    return np.where(x < _EXP_MIN, 0.0, y)


def _log_array(x: np.ndarray) -> np.ndarray:
    m, e = np.frexp(x)
    low = m < _SQRT_HALF
    m = np.where(low, m * 2.0, m)
    e = np.where(low, e - 1, e).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        y = _log1pf(m - 1.0, e)
    y = np.where(x == 0.0, -np.inf, y)
    y = np.where(x == np.inf, np.inf, y)
    return np.where(x < 0.0, np.nan, y)


def _atan_array(x: np.ndarray) -> np.ndarray:
    a = np.abs(x)
    i = np.searchsorted(np.array([0.4375, 0.6875, 1.1875, 2.4375]), a, side="right") - 1
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        t = np.select(
            [i == 0, i == 1, i == 2, i == 3],
            [(2.0 * a - 1.0) / (2.0 + a), (a - 1.0) / (a + 1.0),
             (a - 1.5) / (1.0 + 1.5 * a), -1.0 / a],
            default=x,
        )  # fmt: skip
        j = np.maximum(i, 0)
        p = _atan_poly(t)
        z = np.asarray(_ATAN_HI)[j] - ((p - np.asarray(_ATAN_LO)[j]) - t)
    z = np.where(x < 0.0, -z, z)
    z = np.where(i < 0, x - p, np.where(np.isnan(x), x, z))
    return np.where(a < _TINY, x, z)


def _atan2_array(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    y, x = np.broadcast_arrays(y, x)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = _atan_array(np.abs(y) / np.abs(x))
    z = np.where(x < 0.0, _PI - (z - _PI_LO), z)
    z = np.where(x == 0.0, _ATAN_HI[3], z)
    z = np.copysign(z, y)
    special = (y == 0.0) | np.isinf(x) | np.isinf(y)
    if special.any():  # exact results: 0, +-pi, +-pi/4 multiples, +-pi/2 (numpy's own)
        z = np.where(special, np.arctan2(y, x), z)
    return np.where(np.isnan(x) | np.isnan(y), np.nan, z)


def _hypot_array(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    a, b = np.abs(x), np.abs(y)
    m = np.maximum(a, b)
    e = np.where((m > 1e-150) & (m < 1e150), 0, np.frexp(m)[1])
    a, b = np.ldexp(a, -e), np.ldexp(b, -e)
    with np.errstate(invalid="ignore", over="ignore"):
        h = np.ldexp(np.sqrt(a * a + b * b), e)
    return np.where(np.isinf(x) | np.isinf(y), np.inf, h)


# -- the stack's functions --------------------------------------------------------------------


def _unary(x: Any, scalar: Any, array: Any) -> Any:
    if isinstance(x, float | int):
        return scalar(float(x))
    a, back = _floats(x)
    return _out(array(a), back)


def _binary(y: Any, x: Any, scalar: Any, array: Any) -> Any:
    if isinstance(y, float | int) and isinstance(x, float | int):
        return scalar(float(y), float(x))
    a, back_a = _floats(y)
    b, back_b = _floats(x)
    back = np.float32 if back_a is np.float32 and back_b is np.float32 else np.float64
    return _out(array(a, b), back)


def sin(x: Any) -> Any:
    """The sine of x, the same bits on every machine (radians)."""
    return _unary(x, _sin1, _sin_array)


def cos(x: Any) -> Any:
    """The cosine of x, the same bits on every machine (radians)."""
    return _unary(x, _cos1, _cos_array)


def tan(x: Any) -> Any:
    """The tangent of x, the same bits on every machine (radians)."""
    return _unary(x, _tan1, _tan_array)


def arctan(x: Any) -> Any:
    """The arc tangent of x, in [-pi/2, pi/2], the same bits on every machine."""
    return _unary(x, _atan1, _atan_array)


def arctan2(y: Any, x: Any) -> Any:
    """The angle of the point (x, y), in [-pi, pi], the same bits on every machine."""
    return _binary(y, x, _atan2_1, _atan2_array)


def exp(x: Any) -> Any:
    """The exponential of x, the same bits on every machine."""
    return _unary(x, _exp1, _exp_array)


def log(x: Any) -> Any:
    """The natural logarithm of x, the same bits on every machine (nan below 0, -inf at 0)."""
    return _unary(x, _log1, _log_array)


def hypot(x: Any, y: Any) -> Any:
    """The length sqrt(x^2 + y^2) without overflow, the same bits on every machine."""
    return _binary(x, y, _hypot1, _hypot_array)


def power(x: Any, y: Any) -> Any:
    """x^y for x > 0 as e^(y ln x), the same bits on every machine (an ulp per unit of y ln x)."""
    return exp(np.multiply(y, log(x))) if not isinstance(x, float) else exp(y * log(x))

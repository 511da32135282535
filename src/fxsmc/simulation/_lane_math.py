"""Scalar kernels for the lane loops (8 runs side by side) that LLVM vectorises: no call, no
raise. :func:`sincos` is what the lane engines and the straight-line lane kernels
(:mod:`fxsmc.plants.straight_lanes`) take sin and cos from; :func:`lane_sig` is the robot lanes'
sig^r of the reaching term (eq. 32).

:func:`lane_pow` is x^a = exp(a log x) with no call (libm's pow is a call, and a call keeps LLVM
from vectorising the loop around it), restored from round 3 (commit 49694e1) for the robot lanes
only; the two-link lanes keep libm's pow, their numbers are the paper's reproduction:

* log x = k ln2 + log1p(f), with x = 2^k (1 + f), 1 + f in [sqrt(1/2), sqrt(2)) read from the
  bits of x, and log1p(f) by fdlibm's ``__ieee754_log`` polynomial (Lg1..Lg7);
* y = a log x in two parts (y_hi + y_lo): a (k ln2_hi) and a (log x - k ln2_hi) each with its
  rounding error, by Dekker's product (no fused multiply-add: the lanes are compiled without
  contraction), so that the error of y does not grow with |log x| or a (one ulp of log x is
  already 300 ulps of x^1.2 at x = 1e-300);
* exp(y_hi + y_lo) by fdlibm's ``__ieee754_exp`` (Cody-Waite reduction by ln2, its rational
  form of exp(r) on |r| <= ln2 / 2, y_lo folded into the reduction's low part), scaled by 2^j
  through the exponent bits (in two steps where the result is subnormal).

Within one unit in the last place of libm's pow for the exponents tested and x from the
subnormals to the overflow threshold (tests/test_lanes_robot.py); x = 0 gives 0
(functions._abs_pow's convention), +inf gives +inf for a > 0 and 0 for a < 0, NaN gives NaN;
only x >= 0 is meant (the callers take |x|).
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .._jit import _cached, inlined
from ..functions import _sgn


def lane_kernel(fn):
    """A kernel inlined into the lane loops (once, into the kernel being compiled: ``_jit``'s
    inlining rule), with the numpy error model."""
    # division by zero gives inf/nan instead of raising: a raise is a branch in every lane loop
    return _cached(inlined(fn, error_model="numpy"))


# fdlibm __kernel_sin / __kernel_cos on |r| <= pi/4, and pi/2 in three parts for the reduction
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_2T = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624879595063154e-21


@lane_kernel
def sincos(x):
    """(sin x, cos x) to within an ulp of libm for |x| up to about 1e5 (three-part reduction)."""
    k = math.floor(x * _INV_PIO2 + 0.5)
    r = (x - k * _PIO2_1) - k * _PIO2_2
    r = r - k * _PIO2_2T
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    quadrant = k - 4.0 * math.floor(k * 0.25)  # float arithmetic keeps the selects vectorisable
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    a = c if odd else s
    b = s if odd else c
    return (-a if quadrant >= 2.0 else a), (-b if (quadrant == 1.0) | (quadrant == 2.0) else b)


@intrinsic
def _bits(typingctx, x):
    """The IEEE-754 bits of a float64 as an int64 (a bitcast, no memory)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, i):
    """The float64 of IEEE-754 bits given as an int64."""
    if i != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


# fdlibm e_log.c: log1p(f) = f - (f^2/2 - s (f^2/2 + R(s^2))), s = f / (2 + f)
_LG1, _LG2, _LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
_LG4, _LG5, _LG6 = 2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
# ln 2 in two parts, the high one with its low 32 bits zero (k ln2_hi is exact for |k| < 2^20)
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
# fdlibm e_exp.c: exp(r) = 1 + 2r / (2 - c), c = r - r^2 (P1 + r^2 (P2 + ...))
_P1, _P2, _P3 = 1.66666666666666019037e-01, -2.77777777770155933842e-03, 6.61375632143793436117e-05
_P4, _P5 = -1.65339022054652515390e-06, 4.13813679705723846039e-08
_INV_LN2 = 1.44269504088896338700e00
_EXP_OVERFLOW, _EXP_UNDERFLOW = 7.09782712893383973096e02, -7.45133219101941108420e02
_SQRT_HALF_BITS = 0x3FE6A09E667F3BCD  # the bits of sqrt(1/2): the reduced mantissa starts there
_SMALLEST_NORMAL = 2.2250738585072014e-308
_TWO_54 = 18014398509481984.0
_TWO_M1000 = 9.332636185032189e-302  # 2^-1000
_SPLIT = 134217729.0  # 2^27 + 1, Veltkamp's splitter
_INF = math.inf


@lane_kernel
def _two_product(a, b):
    """(p, e) with p = fl(a b) and p + e = a b exactly (Dekker; |a|, |b| below 2^996)."""
    p = a * b
    c = _SPLIT * a
    ah = c - (c - a)
    al = a - ah
    c = _SPLIT * b
    bh = c - (c - b)
    bl = b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@lane_kernel
def lane_pow(x, a):
    """x^a for x >= 0 (see the module's docstring), vectorisable."""
    subnormal = x < _SMALLEST_NORMAL
    xs = x * _TWO_54 if subnormal else x
    ix = _bits(xs)
    tmp = ix - _SQRT_HALF_BITS
    ki = tmp >> 52
    z = _from_bits(ix - (ki << 52))  # in [sqrt(1/2), sqrt(2))
    k = float(ki) - (54.0 if subnormal else 0.0)
    f = z - 1.0  # exact (Sterbenz)
    s = f / (2.0 + f)
    z2 = s * s
    w = z2 * z2
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z2 * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    hfsq = 0.5 * f * f
    low = f - (hfsq - (s * (hfsq + t2 + t1) + k * _LN2_LO))  # log x - k ln2_hi, to an ulp of itself
    ph, pl = _two_product(a, k * _LN2_HI)
    qh, ql = _two_product(a, low)
    yh = ph + qh
    bb = yh - ph
    yl = ((ph - (yh - bb)) + (qh - bb)) + (pl + ql)  # y = yh + yl (Knuth's two-sum, plus the products' errors)
    j = float(int(yh * _INV_LN2 + (0.5 if yh >= 0.0 else -0.5)))  # nearest, as fdlibm rounds k
    hi = yh - j * _LN2_HI
    lo = j * _LN2_LO - yl
    r = hi - lo
    t = r * r
    c = r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    e = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)  # exp(r) in [0.70, 1.42]
    ji = int(j)
    deep = ji < -1020  # 2^j e subnormal: scale in two steps, one rounding
    out = _from_bits(_bits(e) + ((ji + 1000 if deep else ji) << 52)) * (_TWO_M1000 if deep else 1.0)
    out = 0.0 if yh < _EXP_UNDERFLOW else out
    out = _INF if yh > _EXP_OVERFLOW else out
    if x == 0.0:
        out = 0.0 if a > 0.0 else _INF
    if not x < _INF:  # +inf, NaN
        out = x if (a > 0.0 or x != x) else 0.0
    return out


@lane_kernel
def lane_sig(x, a):
    """sig^a(x) = |x|^a sgn(x) of eq. (1), functions._sig with :func:`lane_pow` (0 at x = 0)."""
    ax = abs(x)
    return _sgn(x) * (0.0 if ax == 0.0 else lane_pow(ax, a))

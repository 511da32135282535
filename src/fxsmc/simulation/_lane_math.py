r"""|x|^a for the batch engine's SIMD lanes: a pow that LLVM vectorises across the lanes.

libm's pow is a call, and a call in a lane loop keeps LLVM from vectorising that loop (the
reaching term -K0 Sig^r(s) of eq. (32), with r = 1.2 of Table 1, is one per joint and lane).
The two-link lanes (:mod:`._lanes`) use it; in the robot lanes (:mod:`._robot_lanes`) the law's
loops do not vectorise for other reasons (square roots inside the surface's branches, rows known
only at run time), and it measured slower there than libm's pow, so they keep functions._sig.
:func:`lane_pow` is exp(a log x) written with no call and no branch that LLVM cannot turn into a
select, like :func:`._lanes.sincos`:

* log x = k ln2 + log1p(f), with x = 2^k (1 + f), 1 + f in [sqrt(1/2), sqrt(2)) read from the
  bits of x, and log1p(f) by fdlibm's ``__ieee754_log`` polynomial (Lg1..Lg7);
* y = a log x in two parts (y_hi + y_lo): a (k ln2_hi) and a (log x - k ln2_hi) each with its
  rounding error, by Dekker's product (no fused multiply-add: the lanes are compiled without
  contraction), so that the error of y does not grow with |log x| or a (one ulp of log x is
  already 300 ulps of x^1.2 at x = 1e-300);
* exp(y_hi + y_lo) by fdlibm's ``__ieee754_exp`` (Cody-Waite reduction by ln2, its rational
  form of exp(r) on |r| <= ln2 / 2, y_lo folded into the reduction's low part), scaled by 2^j
  through the exponent bits (in two steps where the result is subnormal).

Within one unit in the last place of libm's pow for every a tried and x from the subnormals to
the overflow threshold (tests/test_batch.py). x = 0 gives 0 (functions._abs_pow's convention),
+inf gives +inf for a > 0 and 0 for a < 0, NaN gives NaN; only x >= 0 is meant (the callers take
|x|).
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .._jit import _cached
from ..functions import _sgn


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


def _lane(fn):
    # no raise on division by zero: a raise is a branch in every lane loop
    return _cached(njit(_nrt=False, inline="always", error_model="numpy")(fn))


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


@_lane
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


@_lane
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
    out = float("inf") if yh > _EXP_OVERFLOW else out
    if x == 0.0:
        out = 0.0 if a > 0.0 else float("inf")
    if not x < float("inf"):  # +inf, NaN
        out = x if (a > 0.0 or x != x) else 0.0
    return out


@_lane
def lane_sig(x, a):
    """sig^a(x) = |x|^a sgn(x) of eq. (1), functions._sig with :func:`lane_pow` (0 at x = 0)."""
    ax = abs(x)
    return _sgn(x) * (0.0 if ax == 0.0 else lane_pow(ax, a))


__all__ = ["lane_pow", "lane_sig"]

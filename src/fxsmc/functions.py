r"""The paper's nonlinear functions, eqs. (1)-(2), (15)-(20), (26) and (28).

Each function exists twice over one implementation: a scalar kernel compiled with Numba
(``_s_p`` and friends, called from the compiled controllers) and a public NumPy-facing form
(``s_p``) that validates its parameters once and maps the same kernel over an array.

The scalar kernels are inlined into their callers by the package's inlining rule
(:func:`fxsmc._jit.inline_kernel`: into the kernel being compiled, not into each other), so a
law that inlines the surface functions copies each one's IR once, not once per level of nesting
(a first FCFSMC law compile 1.81-1.86 -> 1.53-1.62 s CPU: docs/performance.md, "Compile time
(round 5)").

All kernels are exact at ``x = 0``: they branch on the sign instead of evaluating
``0 ** negative``, so no NaN or inf appears for any finite input.

Symbols
-------
``p, delta``  the exponent and the boundary of the cubic zone of s^p, eq. (15)
``q``         the exponent of s^q, eq. (19)
``delta1``    the linear-zone boundary of the Fixed TSM function, eq. (26)
``delta2``    the boundary of the SFSM function, eq. (28)
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types, vectorize
from numba.core.extending import intrinsic

from ._jit import inline_kernel
from ._validation import ParameterError, check_greater, check_half_open, check_open_interval

# ---------------------------------------------------------------------------------------------
# Scalar kernels (compiled). Parameters are assumed valid: the public wrappers and the
# controller constructors check them once.
# ---------------------------------------------------------------------------------------------


@intrinsic
def _sqrt(typingctx, x):
    """sqrt(x) for a float64 as LLVM's ``llvm.sqrt.f64``, the correctly rounded IEEE square root
    that libm's ``sqrt`` also is (the same bits; nan for x < 0, as with Numba's math.sqrt).
    Numba lowers ``math.sqrt`` and ``np.sqrt`` to a call of libm's ``sqrt``, which LLVM may not
    speculate (it can set errno): a branch with a square root stays a branch, and a loop holding
    one does not vectorise (the robot lanes' law). The intrinsic has no side effect, so the
    branches around it become selects."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.sqrt", [ir.DoubleType()])
        return builder.call(fn, args)

    return types.float64(types.float64), codegen


@inline_kernel
def _sgn(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@inline_kernel
def _pow(ax, a):
    """ax**a for ax > 0, with square-root paths for the half-integer exponents of Table 1
    (p = 0.5 and q = 1.5 give |x|^0.5, |x|^-0.5 and |x|^1.5): a square root costs a quarter
    of a general pow, and these are most of the pows of a control step."""
    if a == 0.5:
        return _sqrt(ax)
    if a == -0.5:
        return 1.0 / _sqrt(ax)
    if a == 1.5:
        return ax * _sqrt(ax)
    return ax**a


@inline_kernel
def _abs_pow(x, a):
    """|x|**a, defined as 0 at x = 0 for every a (the limit for a > 0, and the paper's convention
    for the slopes p|x|^(p-1) etc. that are only evaluated away from 0)."""
    ax = abs(x)
    if ax == 0.0:
        return 0.0
    return _pow(ax, a)


@inline_kernel
def _sig(x, a):
    """sig^a(x) = |x|^a sgn(x), eq. (1)."""
    return _sgn(x) * _abs_pow(x, a)


@njit(cache=True)
def _sp_coefficients(p, delta):
    """l1, l2, l3 of eq. (16)."""
    l1 = (0.5 * p * p - 2.5 * p + 3.0) * delta ** (p - 1.0)
    l2 = (-p * p + 4.0 * p - 3.0) * delta ** (p - 2.0)
    l3 = (0.5 * p * p - 1.5 * p + 1.0) * delta ** (p - 3.0)
    return l1, l2, l3


@inline_kernel
def _s_p_l(x, p, delta, l1, l2, l3):
    """s^p(x) of eq. (15) with precomputed l1, l2, l3 of eq. (16)."""
    ax = abs(x)
    if ax >= delta:
        return _sgn(x) * _pow(ax, p)
    return l1 * x + l2 * x * ax + l3 * x * x * x


@inline_kernel
def _f_p_l(x, p, delta, l1, l2, l3):
    """f^p(x) = s^p'(x) of eq. (17) with precomputed coefficients."""
    ax = abs(x)
    if ax >= delta:
        return p * _pow(ax, p - 1.0)
    return l1 + 2.0 * l2 * ax + 3.0 * l3 * x * x


@inline_kernel
def _g_p_l(x, p, delta, l1, l2, l3):
    """g^p(x) = s^p''(x) of eq. (18) with precomputed coefficients."""
    ax = abs(x)
    if ax >= delta:
        return p * (p - 1.0) * _sgn(x) * ax ** (p - 2.0)
    return 2.0 * l2 * _sgn(x) + 6.0 * l3 * x


@njit(cache=True)
def _s_p(x, p, delta):
    l1, l2, l3 = _sp_coefficients(p, delta)
    return _s_p_l(x, p, delta, l1, l2, l3)


@njit(cache=True)
def _f_p(x, p, delta):
    l1, l2, l3 = _sp_coefficients(p, delta)
    return _f_p_l(x, p, delta, l1, l2, l3)


@njit(cache=True)
def _g_p(x, p, delta):
    l1, l2, l3 = _sp_coefficients(p, delta)
    return _g_p_l(x, p, delta, l1, l2, l3)


@inline_kernel
def _h_q(x, q):
    """h^q(x) = q|x|^(q-1), eq. (20)."""
    return q * _abs_pow(x, q - 1.0)


@inline_kernel
def _fixed_tsm(x, p, delta1):
    """s1^p(x) of eq. (26) (Su et al.): sig^p outside, the chord delta1^(p-1) x inside."""
    ax = abs(x)
    if ax >= delta1:
        return _sgn(x) * _pow(ax, p)
    return delta1 ** (p - 1.0) * x


@inline_kernel
def _fixed_tsm_slope(x, p, delta1):
    """d s1^p/dx: p|x|^(p-1) outside, delta1^(p-1) inside. It jumps by 1/p at |x| = delta1
    (paper-notes item 5); this jump is what makes the Fixed TSMC torque jump."""
    ax = abs(x)
    if ax >= delta1:
        return p * _pow(ax, p - 1.0)
    return delta1 ** (p - 1.0)


@inline_kernel
def _sfsm_coefficients(delta2):
    """A and B of the corrected eq. (28) (paper-notes item 1)."""
    ld = math.log(delta2)
    den = 1.0 - delta2 - delta2 * ld
    return (-1.0 - ld) / den, delta2 ** (-2.0 * delta2) / den


@inline_kernel
def _sfsm(x, delta2):
    """s2(x) of eq. (28), corrected: A sig^(2-d2)(x) + B x d2^|x| inside |x| < d2.

    The printed text lost the factor x before d2^|x|; without it the function is neither zero
    at 0 nor continuous at d2 (paper-notes item 1).
    """
    ax = abs(x)
    if ax >= delta2:
        return _sgn(x) * ax ** (1.0 - delta2)
    a, b = _sfsm_coefficients(delta2)
    return a * _sgn(x) * _abs_pow(x, 2.0 - delta2) + b * x * delta2**ax


@inline_kernel
def _sfsm_slope(x, delta2):
    """d s2/dx of the corrected eq. (28)."""
    ax = abs(x)
    if ax >= delta2:
        return (1.0 - delta2) * ax ** (-delta2)
    a, b = _sfsm_coefficients(delta2)
    return a * (2.0 - delta2) * _abs_pow(x, 1.0 - delta2) + b * delta2**ax * (1.0 + ax * math.log(delta2))


@inline_kernel
def _sfsm_printed(x, delta2):
    """s2(x) of eq. (28) exactly as printed (without the factor x): kept to show the defect."""
    ax = abs(x)
    if ax >= delta2:
        return _sgn(x) * ax ** (1.0 - delta2)
    a, b = _sfsm_coefficients(delta2)
    return a * _sgn(x) * _abs_pow(x, 2.0 - delta2) + b * delta2**ax


# ---------------------------------------------------------------------------------------------
# Array forms: lazily compiled ufuncs over the same kernels.
# ---------------------------------------------------------------------------------------------


@vectorize(cache=True)
def _sig_u(x, a):
    return _sig(x, a)


@vectorize(cache=True)
def _s_p_u(x, p, delta):
    return _s_p(x, p, delta)


@vectorize(cache=True)
def _f_p_u(x, p, delta):
    return _f_p(x, p, delta)


@vectorize(cache=True)
def _g_p_u(x, p, delta):
    return _g_p(x, p, delta)


@vectorize(cache=True)
def _h_q_u(x, q):
    return _h_q(x, q)


@vectorize(cache=True)
def _fixed_tsm_u(x, p, delta1):
    return _fixed_tsm(x, p, delta1)


@vectorize(cache=True)
def _fixed_tsm_slope_u(x, p, delta1):
    return _fixed_tsm_slope(x, p, delta1)


@vectorize(cache=True)
def _sfsm_u(x, delta2):
    return _sfsm(x, delta2)


@vectorize(cache=True)
def _sfsm_slope_u(x, delta2):
    return _sfsm_slope(x, delta2)


@vectorize(cache=True)
def _sfsm_printed_u(x, delta2):
    return _sfsm_printed(x, delta2)


def _out(value):
    """Return a Python float for scalar input, an array otherwise."""
    return float(value) if np.ndim(value) == 0 else value


def _x(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


#: the smallest delta of eq. (15) accepted: l3 = (p^2/2 - 3p/2 + 1) delta^(p-3) of eq. (16)
#: stays below 1e300 for every 0 < p < 1 (at delta = 1e-200 it overflows, and s^p(0) = l3 * 0
#: becomes NaN). The cubic zone |x| < 1e-100 is far below any encoder or solver resolution.
DELTA_MIN = 1e-100


def check_p_delta(p: float, delta: float) -> tuple[float, float]:
    """0 < p < 1 and DELTA_MIN <= delta <= 1 (eqs. 15-16), so that l1, l2, l3 are finite."""
    p = check_open_interval("p", p, 0.0, 1.0, "eq. 15")
    delta = check_half_open("delta", delta, 0.0, 1.0, "eq. 15")
    if delta < DELTA_MIN:
        raise ParameterError(
            f"delta must satisfy {DELTA_MIN:g} <= delta <= 1 (eqs. 15-16): below {DELTA_MIN:g}, "
            f"l3 = (p^2/2 - 3p/2 + 1) delta^(p-3) of eq. (16) overflows, got {delta:g}"
        )
    return p, delta


_check_p_delta = check_p_delta


def sig(x, alpha: float):
    r"""sig^alpha(x) = |x|^alpha sgn(x), eqs. (1)-(2); element-wise on arrays (Sig^alpha)."""
    alpha = check_greater("alpha", alpha, 0.0, "eq. 1")
    return _out(_sig_u(_x(x), alpha))


def sp_coefficients(p: float, delta: float) -> tuple[float, float, float]:
    r"""The constants l1, l2, l3 of eq. (16).

    They make s^p of eq. (15) C^2 at |x| = delta: value delta^p, slope p delta^(p-1) and
    curvature p(p-1) delta^(p-2) on both sides.
    """
    p, delta = _check_p_delta(p, delta)
    return tuple(float(v) for v in _sp_coefficients(p, delta))


def s_p(x, p: float, delta: float):
    r"""The continuous nonlinear function s^p(x) of eq. (15).

    .. math:: s^p(x) = \mathrm{sig}^p(x) \text{ for } |x|\ge\delta, \quad
              l_1 x + l_2 x^2\,\mathrm{sgn}(x) + l_3 x^3 \text{ for } |x|<\delta

    with l1, l2, l3 of eq. (16); requires 0 < p < 1 and 1e-100 <= delta <= 1 (``DELTA_MIN``).
    """
    p, delta = _check_p_delta(p, delta)
    return _out(_s_p_u(_x(x), p, delta))


def f_p(x, p: float, delta: float):
    r"""f^p(x) = d s^p/dx, eq. (17); continuous everywhere, l1 at x = 0."""
    p, delta = _check_p_delta(p, delta)
    return _out(_f_p_u(_x(x), p, delta))


def g_p(x, p: float, delta: float):
    r"""g^p(x) = d^2 s^p/dx^2, eq. (18); continuous except at x = 0 (jump of 4 l2), 0 at x = 0."""
    p, delta = _check_p_delta(p, delta)
    return _out(_g_p_u(_x(x), p, delta))


def s_q(x, q: float):
    r"""s^q(x) = sig^q(x), eq. (19); requires q > 1."""
    q = check_greater("q", q, 1.0, "eq. 19")
    return _out(_sig_u(_x(x), q))


def h_q(x, q: float):
    r"""h^q(x) = d s^q/dx = q|x|^(q-1), eq. (20); requires q > 1."""
    q = check_greater("q", q, 1.0, "eq. 19")
    return _out(_h_q_u(_x(x), q))


def fixed_tsm(x, p: float, delta1: float):
    r"""The Fixed TSM function s1^p(x) of eq. (26) (Su et al.)."""
    p = check_open_interval("p", p, 0.0, 1.0, "eq. 26")
    delta1 = check_half_open("delta1", delta1, 0.0, 1.0, "eq. 26")
    return _out(_fixed_tsm_u(_x(x), p, delta1))


def fixed_tsm_slope(x, p: float, delta1: float):
    r"""d s1^p/dx of eq. (26): p|x|^(p-1) for |x| >= delta1, delta1^(p-1) inside (paper-notes item 12)."""
    p = check_open_interval("p", p, 0.0, 1.0, "eq. 26")
    delta1 = check_half_open("delta1", delta1, 0.0, 1.0, "eq. 26")
    return _out(_fixed_tsm_slope_u(_x(x), p, delta1))


def _check_delta2(delta2: float) -> float:
    return check_open_interval("delta2", delta2, 0.0, math.exp(-1.0), "eq. 28")


def sfsm(x, delta2: float, form: str = "corrected"):
    r"""The SFSM function s2(x) of eq. (28) (Zhang et al.); requires 0 < delta2 < e^-1.

    ``form="corrected"`` (default) restores the factor x lost from the printed text
    (paper-notes item 1): s2 = A sig^(2-d2)(x) + B x d2^|x| for |x| < d2, which is continuous in
    value and slope at |x| = d2. ``form="printed"`` is the text as printed, discontinuous at 0
    and at d2; it exists only to show the defect.
    """
    delta2 = _check_delta2(delta2)
    if form == "corrected":
        return _out(_sfsm_u(_x(x), delta2))
    if form == "printed":
        return _out(_sfsm_printed_u(_x(x), delta2))
    raise ValueError(f"form must be 'corrected' or 'printed' (eq. 28, paper-notes item 1), got {form!r}")


def sfsm_slope(x, delta2: float):
    r"""d s2/dx of the corrected eq. (28); equals (1-d2)|x|^(-d2) for |x| >= d2 and B at 0."""
    delta2 = _check_delta2(delta2)
    return _out(_sfsm_slope_u(_x(x), delta2))


def sfsm_coefficients(delta2: float) -> tuple[float, float]:
    r"""A = (-1 - ln d2)/(1 - d2 - d2 ln d2) and B = d2^(-2 d2)/(1 - d2 - d2 ln d2) of eq. (28)."""
    delta2 = _check_delta2(delta2)
    return tuple(float(v) for v in _sfsm_coefficients(delta2))

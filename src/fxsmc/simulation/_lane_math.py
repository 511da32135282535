"""Scalar kernels for the lane loops (8 runs side by side) that LLVM vectorises: no call, no
raise. :func:`sincos` is what the lane engines and the straight-line lane kernels
(:mod:`fxsmc.plants.straight_lanes`) take sin and cos from."""

from __future__ import annotations

import math

from .._jit import _cached, inlined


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

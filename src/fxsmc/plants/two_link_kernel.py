"""Compiled kernel of the two-link arm of eq. (68), written once.

The arithmetic of eq. (68) is two scalar kernels whose trigonometric values are inputs:
:func:`two_link_scalars` (the entries of M, C q̇ and G) and :func:`two_link_accel` (q̈ by the
closed-form 2 x 2 solve). The generic loop evaluates the trigonometry with ``math`` (the
wrappers :func:`two_link_terms`, :func:`two_link_forward`), the SIMD lanes with their own
vectorisable sine and cosine; the C of ``fxsmc export-c`` is traced from these same functions
(:mod:`fxsmc.export.model_c`), so no second body of the arithmetic exists.
"""

from __future__ import annotations

import math


from .._jit import inline_kernel
from .._layout import Layout

PARAMETERS = Layout("l1", "l2", "m1", "m2", "I1", "I2", "g")
P = PARAMETERS.index


@inline_kernel
def two_link_scalars(l1, l2, m1, m2, I1, I2, grav, c1, s2, c2, c12, w1, w2):
    """(M11, M12, M22, (C q̇)1, (C q̇)2, G1, G2) of eq. (68) at c1 = cos q1, s2 = sin q2,
    c2 = cos q2, c12 = cos(q1 + q2) and q̇ = (w1, w2).

    I1 enters M11 only and I2 enters M22 only (joint-side inertias, docs/paper-notes.md, item 9);
    gravity acts in the plane of the arm, q1 measured from the horizontal. M21 = M12.
    """
    a = m2 * l1 * l2
    b = m2 * l2 * l2
    m11 = (m1 + m2) * l1 * l1 + b + 2.0 * a * c2 + I1
    m12 = b + a * c2
    m22 = b + I2
    # C q̇ with C11 = -2 a s2 q̇2, C12 = -a s2 q̇2, C21 = a s2 q̇1, C22 = 0
    cq1 = -a * s2 * w2 * (2.0 * w1 + w2)
    cq2 = a * s2 * w1 * w1
    g2 = m2 * l2 * grav * c12
    g1 = (m1 + m2) * grav * l1 * c1 + g2
    return m11, m12, m22, cq1, cq2, g1, g2


@inline_kernel
def two_link_accel(l1, l2, m1, m2, I1, I2, grav, c1, s2, c2, c12, w1, w2, f1, f2):
    """(ok, q̈1, q̈2): q̈ = M(q)^-1 (f - C q̇ - G) of eq. (68) by the closed-form inverse of the
    2 x 2 M of :func:`two_link_scalars` (f = τ + τ_d); ok is False (and q̈ = 0) unless
    det M > 0, i.e. M is positive definite (M11 > 0 holds for a physical arm)."""
    m11, m12, m22, cq1, cq2, g1, g2 = two_link_scalars(l1, l2, m1, m2, I1, I2, grav, c1, s2, c2, c12, w1, w2)
    r1 = f1 - cq1 - g1
    r2 = f2 - cq2 - g2
    det = m11 * m22 - m12 * m12
    if not det > 0.0:
        return False, 0.0, 0.0
    return True, (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@inline_kernel
def two_link_terms(par, q, dq, M, cq, g):
    """M(q), C(q, q̇) q̇ and G(q) of eq. (68) into arrays: :func:`two_link_scalars` at q."""
    m11, m12, m22, cq1, cq2, g1, g2 = two_link_scalars(
        par[P.l1], par[P.l2], par[P.m1], par[P.m2], par[P.I1], par[P.I2], par[P.g],
        math.cos(q[0]), math.sin(q[1]), math.cos(q[1]), math.cos(q[0] + q[1]), dq[0], dq[1])
    M[0, 0] = m11
    M[0, 1] = m12
    M[1, 0] = m12
    M[1, 1] = m22
    cq[0] = cq1
    cq[1] = cq2
    g[0] = g1
    g[1] = g2


@inline_kernel
def two_link_forward(par, q, dq, f, ddq):
    """q̈ = M(q)^-1 (f - C q̇ - G) of eq. (68) into ``ddq``: :func:`two_link_accel` at q.

    Scalars only, no intermediate arrays, so the compiler keeps everything in registers (this
    is the integrator's inner loop). Returns False (``ddq`` untouched) if M is not positive
    definite.
    """
    ok, ddq1, ddq2 = two_link_accel(
        par[P.l1], par[P.l2], par[P.m1], par[P.m2], par[P.I1], par[P.I2], par[P.g],
        math.cos(q[0]), math.sin(q[1]), math.cos(q[1]), math.cos(q[0] + q[1]), dq[0], dq[1], f[0], f[1])
    if ok:
        ddq[0] = ddq1
        ddq[1] = ddq2
    return ok

"""Compiled kernel of the two-link arm of eq. (68)."""

from __future__ import annotations

import math


from .._jit import inline_kernel
from .._layout import Layout

PARAMETERS = Layout("l1", "l2", "m1", "m2", "I1", "I2", "g")
P = PARAMETERS.index


@inline_kernel
def two_link_terms(par, q, dq, M, cq, g):
    """M(q), C(q, q̇) q̇ and G(q) of eq. (68).

    I1 enters M11 only and I2 enters M22 only (joint-side inertias, docs/paper-notes.md, item 9); gravity
    acts in the plane of the arm, q1 measured from the horizontal.
    """
    l1, l2, m1, m2 = par[P.l1], par[P.l2], par[P.m1], par[P.m2]
    c2 = math.cos(q[1])
    s2 = math.sin(q[1])
    a = m2 * l1 * l2
    M[0, 0] = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * a * c2 + par[P.I1]
    M[0, 1] = m2 * l2 * l2 + a * c2
    M[1, 0] = M[0, 1]
    M[1, 1] = m2 * l2 * l2 + par[P.I2]
    # C q̇ with C11 = -2 a s2 q̇2, C12 = -a s2 q̇2, C21 = a s2 q̇1, C22 = 0
    cq[0] = -a * s2 * dq[1] * (2.0 * dq[0] + dq[1])
    cq[1] = a * s2 * dq[0] * dq[0]
    grav = par[P.g]
    c12 = math.cos(q[0] + q[1])
    g[0] = (m1 + m2) * grav * l1 * math.cos(q[0]) + m2 * grav * l2 * c12
    g[1] = m2 * l2 * grav * c12


@inline_kernel
def two_link_forward(par, q, dq, f, ddq):
    """q̈ = M(q)^-1 (f - C q̇ - G) of eq. (68) in closed form (f = τ + τ_d).

    The same model as :func:`two_link_terms`, in scalars: no intermediate arrays, so the
    compiler keeps everything in registers (this is the integrator's inner loop).
    Returns False if M is not positive definite.
    """
    l1, l2, m1, m2 = par[P.l1], par[P.l2], par[P.m1], par[P.m2]
    q1, q2, w1, w2 = q[0], q[1], dq[0], dq[1]
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    a = m2 * l1 * l2
    b = m2 * l2 * l2
    m11 = (m1 + m2) * l1 * l1 + b + 2.0 * a * c2 + par[P.I1]
    m12 = b + a * c2
    m22 = b + par[P.I2]
    grav = par[P.g]
    c12 = math.cos(q1 + q2)
    g2 = m2 * l2 * grav * c12
    g1 = (m1 + m2) * grav * l1 * math.cos(q1) + g2
    r1 = f[0] + a * s2 * w2 * (2.0 * w1 + w2) - g1
    r2 = f[1] - a * s2 * w1 * w1 - g2
    det = m11 * m22 - m12 * m12
    if not det > 0.0:
        return False
    ddq[0] = (m22 * r1 - m12 * r2) / det
    ddq[1] = (m11 * r2 - m12 * r1) / det
    return True

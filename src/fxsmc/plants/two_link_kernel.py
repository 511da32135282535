"""Compiled kernel of the two-link arm of eq. (68)."""

from __future__ import annotations

import math


from .._jit import kernel

# layout of the packed parameter vector
L1, L2, M1, M2, I1, I2, GRAV = range(7)


@kernel
def two_link_terms(par, q, dq, M, cq, g):
    """M(q), C(q, q̇) q̇ and G(q) of eq. (68).

    I1 enters M11 only and I2 enters M22 only (joint-side inertias, NOTES.md item 9); gravity
    acts in the plane of the arm, q1 measured from the horizontal.
    """
    l1, l2, m1, m2 = par[L1], par[L2], par[M1], par[M2]
    c2 = math.cos(q[1])
    s2 = math.sin(q[1])
    a = m2 * l1 * l2
    M[0, 0] = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * a * c2 + par[I1]
    M[0, 1] = m2 * l2 * l2 + a * c2
    M[1, 0] = M[0, 1]
    M[1, 1] = m2 * l2 * l2 + par[I2]
    # C q̇ with C11 = -2 a s2 q̇2, C12 = -a s2 q̇2, C21 = a s2 q̇1, C22 = 0
    cq[0] = -a * s2 * dq[1] * (2.0 * dq[0] + dq[1])
    cq[1] = a * s2 * dq[0] * dq[0]
    grav = par[GRAV]
    c12 = math.cos(q[0] + q[1])
    g[0] = (m1 + m2) * grav * l1 * math.cos(q[0]) + m2 * grav * l2 * c12
    g[1] = m2 * l2 * grav * c12

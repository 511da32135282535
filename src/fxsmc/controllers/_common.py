"""Compiled pieces shared by the control laws: the nominal model terms and small vector ops."""

from __future__ import annotations

import math

from numba import njit

from .._jit import inline_kernel

from ..plants._dispatch import plant_terms

# header of every packed controller parameter vector
M0_MODE, M0_SCALAR, HEADER = 0, 1, 2
M0_NOMINAL, M0_SCALAR_MODE = 0.0, 1.0


@njit(cache=True)
def workspace_shape(n):
    """Rows 0..n-1: M0; n: C0 q̇; n+1: G0; n+2..n+5: scratch vectors; n+6..2n+5: scratch matrix."""
    return (2 * n + 6, n)


@inline_kernel
def nominal_terms(par, model_kind, model_par, q, dq, W):
    """Fill W with M0(q), C0(q, q̇) q̇ and G0(q) from the nominal model (eq. 11).

    With the "scalar" M0 option, M0 = 2/(m1 + m2) I of eq. (41) replaces the nominal inertia
    matrix; C0 and G0 always come from the nominal model (NOTES.md item 7).
    """
    n = q.shape[0]
    M0 = W[0:n]
    plant_terms(model_kind, model_par, q, dq, M0, W[n], W[n + 1])
    if par[M0_MODE] == M0_SCALAR_MODE:
        for i in range(n):
            for j in range(n):
                M0[i, j] = par[M0_SCALAR] if i == j else 0.0


@inline_kernel
def matvec_add(A, x, out, scale):
    """out += scale * A x."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * x[j]
        out[i] += scale * acc


@inline_kernel
def norm(x):
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i] * x[i]
    return math.sqrt(acc)


@inline_kernel
def norm_sum(a, b):
    """||a + b||."""
    acc = 0.0
    for i in range(a.shape[0]):
        v = a[i] + b[i]
        acc += v * v
    return math.sqrt(acc)

"""Compiled pieces shared by the control laws: the M0 reading of eq. (41) and small vector ops."""

from __future__ import annotations

from .._jit import inline_kernel
from ..functions import _sqrt


@inline_kernel
def apply_m0_reading(M0, scalar):
    """The M0 reading (docs/paper-notes.md, item 7): ``scalar`` = 0 keeps the nominal model's
    M0(q); ``scalar`` > 0 replaces it by M0 = scalar·I, eq. (41) with scalar = 2/(m1 + m2)."""
    if scalar > 0.0:
        n = M0.shape[0]
        for i in range(n):
            for j in range(n):
                M0[i, j] = scalar if i == j else 0.0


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
    return _sqrt(acc)


@inline_kernel
def norm_sum(a, b):
    """||a + b||."""
    acc = 0.0
    for i in range(a.shape[0]):
        v = a[i] + b[i]
        acc += v * v
    return _sqrt(acc)

"""Small dense linear algebra for the compiled loop: no allocation, any n, closed form at n = 2."""

from __future__ import annotations

import math


from ._jit import inline_kernel, kernel


@inline_kernel
def solve_spd(A, b, out, work):
    """Solve A x = b for symmetric positive definite A into ``out``.

    ``work`` is an n x n scratch array (A is left untouched). n = 2 uses the closed-form
    inverse; larger n an in-place Cholesky factorisation. Returns False if A is not positive
    definite (a diverging or ill-posed model), True otherwise.
    """
    n = b.shape[0]
    if n == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        if not det > 0.0:
            return False
        out[0] = (A[1, 1] * b[0] - A[0, 1] * b[1]) / det
        out[1] = (A[0, 0] * b[1] - A[1, 0] * b[0]) / det
        return True
    for i in range(n):
        for j in range(i + 1):
            acc = A[i, j]
            for k in range(j):
                acc -= work[i, k] * work[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                work[i, i] = math.sqrt(acc)
            else:
                work[i, j] = acc / work[j, j]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= work[i, k] * out[k]
        out[i] = acc / work[i, i]
    for i in range(n - 1, -1, -1):
        acc = out[i]
        for k in range(i + 1, n):
            acc -= work[k, i] * out[k]
        out[i] = acc / work[i, i]
    return True


@kernel
def min_eigenvalue_sym(A, work):
    """Smallest eigenvalue of a symmetric matrix A (closed form at n <= 2, cyclic Jacobi sweeps
    on the scratch ``work`` otherwise)."""
    n = A.shape[0]
    if n == 1:
        return A[0, 0]
    if n == 2:
        half_tr = 0.5 * (A[0, 0] + A[1, 1])
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        return half_tr - math.sqrt(max(half_tr * half_tr - det, 0.0))
    for i in range(n):
        for j in range(n):
            work[i, j] = A[i, j]
    for _sweep in range(50):
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += work[i, j] * work[i, j]
        if off < 1e-30:
            break
        for p in range(n):
            for q in range(p + 1, n):
                if work[p, q] == 0.0:
                    continue
                theta = (work[q, q] - work[p, p]) / (2.0 * work[p, q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp = work[k, p]
                    akq = work[k, q]
                    work[k, p] = c * akp - s * akq
                    work[k, q] = s * akp + c * akq
                for k in range(n):
                    apk = work[p, k]
                    aqk = work[q, k]
                    work[p, k] = c * apk - s * aqk
                    work[q, k] = s * apk + c * aqk
    lo = work[0, 0]
    for i in range(1, n):
        lo = min(lo, work[i, i])
    return lo

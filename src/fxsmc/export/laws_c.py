"""What the laws' C shares, and the registry of emitters.

Each law writes its own C in its module (the class's ``c_law(controller, target)``, next to its
compiled kernel: the same operations in the same order, so that double results agree with the
kernel to rounding). An emitter returns the law's constants and the body of ``law_torque(q, dq,
qd, dqd, ddqd, tau)``, which writes the unsaturated command, from the controller's public fields.
The helpers below write the constants, the nominal terms and, for n != 2, the linear algebra.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..controllers import CONTROLLERS
from ._target import Target

SIGNATURE = ("static void law_torque(const real q[N], const real dq[N], const real qd[N], const real dqd[N],\n"
             "                       const real ddqd[N], real tau[N])")


def diag(c, name: str) -> np.ndarray:
    """A gain given as a scalar or a diagonal, as n per-joint values."""
    return np.broadcast_to(np.asarray(getattr(c, name), dtype=float), (c.model.n,))


#: where a law's derived constants come from, for an error message
DERIVED = {"gamma": "gamma of eq. (35) from [controller] m1, m2", "M0_scalar": "M0 of eq. (41) from [controller] m1, m2",
           **{f"l{i}": f"l{i} of eq. (16) from [controller] p, delta" for i in (1, 2, 3)},
           "chord": "delta1^(p-1) of eq. (26) from [controller] p, delta1"}


def consts(t: Target, scalars: dict, arrays: dict) -> str:
    """The law's constants ``c_NAME``; a value the precision cannot hold is named by its key."""
    lines = [f"static const real c_{k} = {t.lit(v, DERIVED.get(k, f'[controller] {k}'))};" for k, v in scalars.items()]
    lines += [f"static const real c_{k}[N] = {t.array(v, f'[controller] {k}')};" for k, v in arrays.items()]
    return "\n".join(lines)


def nominal(c) -> str:
    """M0(q), C0 q̇, G0(q) from the nominal model; M0 replaced by 2/(m1 + m2) I with the
    "scalar" reading of eq. (41)."""
    text = "    nom_terms(q, dq, M0, cq0, g0);\n"
    if getattr(c, "M0", "nominal") == "scalar":
        text += ("    for (i = 0; i < N; ++i)  /* eq. (41): M0 = 2/(m1 + m2) I */\n"
                 "        for (j = 0; j < N; ++j)\n"
                 "            M0[i][j] = i == j ? c_M0_scalar : R(0.0);\n")
    return text


def m0_constant(c) -> dict:
    return {"M0_scalar": 2.0 / (c.m1 + c.m2)} if getattr(c, "M0", "nominal") == "scalar" else {}


def linalg(t: Target) -> str:
    """The Cholesky solve and the Jacobi eigenvalue of :mod:`fxsmc._linalg` for n != 2, the same
    operations in the same order. Jacobi stops when the off-diagonal sum of squares is below
    1e-30 (as in Python) in double; in float, which cannot reach it, below 1e-14 times the
    diagonal's sum of squares (float's rounding squared), so that it stops after converging
    rather than after its 50 sweeps."""
    stop = "off < R(1e-30)" if t.precision == "double" else "off < R(1e-14) * diag2"
    diag2 = "" if t.precision == "double" else """
        real diag2 = R(0.0);
        for (i = 0; i < N; ++i)
            diag2 += W[i][i] * W[i][i];"""
    return f"""/* A x = b for symmetric positive definite A, by Cholesky A = L L^T; 0 if A is not positive definite */
static int fx_solve_spd(real A[N][N], const real b[N], real x[N])
{{
    real L[N][N];
    int i, j, k;
    for (i = 0; i < N; ++i)
        for (j = 0; j <= i; ++j) {{
            real acc = A[i][j];
            for (k = 0; k < j; ++k)
                acc -= L[i][k] * L[j][k];
            if (i == j) {{
                if (!(acc > R(0.0)))
                    return 0;
                L[i][i] = fx_sqrt(acc);
            }} else
                L[i][j] = acc / L[j][j];
        }}
    for (i = 0; i < N; ++i) {{
        real acc = b[i];
        for (k = 0; k < i; ++k)
            acc -= L[i][k] * x[k];
        x[i] = acc / L[i][i];
    }}
    for (i = N - 1; i >= 0; --i) {{
        real acc = x[i];
        for (k = i + 1; k < N; ++k)
            acc -= L[k][i] * x[k];
        x[i] = acc / L[i][i];
    }}
    return 1;
}}

/* the smallest eigenvalue of a symmetric A by cyclic Jacobi sweeps (at most 50) */
static real fx_min_eigenvalue_sym(real A[N][N])
{{
    real W[N][N], lo;
    int i, j, p, q, k, sweep;
    for (i = 0; i < N; ++i)
        for (j = 0; j < N; ++j)
            W[i][j] = A[i][j];
    for (sweep = 0; sweep < 50; ++sweep) {{
        real off = R(0.0);{diag2}
        for (i = 0; i < N; ++i)
            for (j = i + 1; j < N; ++j)
                off += W[i][j] * W[i][j];
        if ({stop})
            break;
        for (p = 0; p < N; ++p)
            for (q = p + 1; q < N; ++q) {{
                real theta, tn, c, s;
                if (W[p][q] == R(0.0))
                    continue;
                theta = (W[q][q] - W[p][p]) / (R(2.0) * W[p][q]);
                tn = fx_copysign(R(1.0), theta) / (fx_fabs(theta) + fx_sqrt(theta * theta + R(1.0)));
                c = R(1.0) / fx_sqrt(tn * tn + R(1.0));
                s = tn * c;
                for (k = 0; k < N; ++k) {{
                    const real akp = W[k][p], akq = W[k][q];
                    W[k][p] = c * akp - s * akq;
                    W[k][q] = s * akp + c * akq;
                }}
                for (k = 0; k < N; ++k) {{
                    const real apk = W[p][k], aqk = W[q][k];
                    W[p][k] = c * apk - s * aqk;
                    W[q][k] = s * apk + c * aqk;
                }}
            }}
    }}
    lo = W[0][0];
    for (i = 1; i < N; ++i)
        lo = W[i][i] < lo ? W[i][i] : lo;
    return lo;
}}

"""


#: controller class -> its C emitter: every registered law with a ``c_law`` (kept in the law's
#: module, next to its kernel); a law without one has no export
EMITTERS: dict[type, Callable] = {cls: cls.c_law for cls in CONTROLLERS.values() if hasattr(cls, "c_law")}

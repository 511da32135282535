"""A robot's M(q), C(q, q̇) q̇ and G(q) as straight-line C: CRBA and RNEA unrolled over the tree.

The passes of :mod:`fxsmc.plants.rigid_body` are evaluated here, in Python, on values that are
either numbers (the packed model's constants) or names of C temporaries; every operation on
two numbers is done in Python (in double), and only the rest is written out, one
``const real tK = a op b;`` per operation, in the kernels' order of evaluation. The tree (the
parent table), the joint types, axes, placements and inertias disappear into the code.

Only exact identities are folded: x·0 = 0, x·1 = x, x·(-1) = -x, x + 0 = x, 0 - x = -x. They
change no result but the sign of a zero, so double results agree with the compiled kernels to
rounding. A joint axis (0, 0, 1) or a placement rotation with exact zeros and ones, which URDF
arms mostly have, removes most of the arithmetic; a C compiler may not do this itself (x·0 is
not 0 when x is infinite or NaN). Temporaries that no output uses are dropped.
"""

from __future__ import annotations

import re

from ..plants.robot_model import REVOLUTE, block_view
from ._target import Target

_NAME = re.compile(r"\bt\d+\b")


class Code:
    """Straight-line C in one real type (``real``, with the literals of ``t``); values are floats
    (constants) or C expressions (names)."""

    def __init__(self, t: Target, real: str):
        self.t, self.real = t, real
        self.lines: list[tuple[str | None, str]] = []  # (temporary or None for an output, statement)
        self.count = 0

    def _ref(self, a) -> str:
        if isinstance(a, float):
            text = self.t.lit(a)  # the target's precision: float literals for the float law
            return f"({text})" if text.startswith("-") else text
        return a

    def let(self, expr: str) -> str:
        name = f"t{self.count}"
        self.count += 1
        self.lines.append((name, f"    const {self.real} {name} = {expr};"))
        return name

    def out(self, target: str, a) -> None:
        self.lines.append((None, f"    {target} = {self._ref(a)};"))

    def mul(self, a, b):
        if isinstance(a, float) and isinstance(b, float):
            return a * b
        if a == 0.0 or b == 0.0:
            return 0.0
        if a == 1.0:
            return b
        if b == 1.0:
            return a
        if a == -1.0:
            return self.neg(b)
        if b == -1.0:
            return self.neg(a)
        return self.let(f"{self._ref(a)} * {self._ref(b)}")

    def add(self, a, b):
        if isinstance(a, float) and isinstance(b, float):
            return a + b
        if a == 0.0:
            return b
        if b == 0.0:
            return a
        return self.let(f"{self._ref(a)} + {self._ref(b)}")

    def sub(self, a, b):
        if isinstance(a, float) and isinstance(b, float):
            return a - b
        if b == 0.0:
            return a
        if a == 0.0:
            return self.neg(b)
        return self.let(f"{self._ref(a)} - {self._ref(b)}")

    def neg(self, a):
        if isinstance(a, float):
            return -a
        return self.let(f"-{a}")

    def call(self, fn: str, arg: str) -> str:
        return self.let(f"{fn}({arg})")

    def sum(self, *terms):
        """Left to right, as Python and C evaluate a + b + c."""
        acc = terms[0]
        for term in terms[1:]:
            acc = self.add(acc, term)
        return acc

    def text(self) -> str:
        """The statements, temporaries that no output needs dropped."""
        live: set[str] = set()
        kept = []
        for name, line in reversed(self.lines):
            if name is not None and name not in live:
                continue
            expr = line.split("=", 1)[1]
            live.update(_NAME.findall(expr))
            kept.append(line)
        return "\n".join(reversed(kept))

    # --- 3-vectors (spatial.py's helpers) ----------------------------------------------------
    def cross(self, a, b):
        return (self.sub(self.mul(a[1], b[2]), self.mul(a[2], b[1])),
                self.sub(self.mul(a[2], b[0]), self.mul(a[0], b[2])),
                self.sub(self.mul(a[0], b[1]), self.mul(a[1], b[0])))

    def rot(self, R, x):
        """R x, R row-major (9 values)."""
        return tuple(self.sum(self.mul(R[3 * r], x[0]), self.mul(R[3 * r + 1], x[1]), self.mul(R[3 * r + 2], x[2]))
                     for r in range(3))

    def rot_t(self, R, x):
        return tuple(self.sum(self.mul(R[c], x[0]), self.mul(R[3 + c], x[1]), self.mul(R[6 + c], x[2])) for c in range(3))

    def add3(self, a, b):
        return tuple(self.add(x, y) for x, y in zip(a, b))


class Arm:
    """The packed model's constants, per joint."""

    def __init__(self, arm):
        par, n = arm.params(), arm.n
        self.n = n
        f = lambda name, j: [float(v) for v in block_view(par, name, j)]  # noqa: E731
        self.parent = [int(block_view(par, "parent", j)[0]) for j in range(n)]
        self.revolute = [block_view(par, "type", j)[0] == REVOLUTE for j in range(n)]
        self.axis = [f("axis", j) for j in range(n)]
        self.rot = [f("rotation", j) for j in range(n)]
        self.trans = [f("translation", j) for j in range(n)]
        self.mass = [f("mass", j)[0] for j in range(n)]
        self.com = [f("com", j) for j in range(n)]
        self.inertia = [f("inertia", j) for j in range(n)]
        self.armature = [f("armature", j)[0] for j in range(n)]
        self.fv = [f("friction_viscous", j)[0] for j in range(n)]
        self.fc = [f("friction_coulomb", j)[0] for j in range(n)]
        self.eps = float(block_view(par, "friction_smoothing")[0])
        self.gravity = [float(v) for v in block_view(par, "gravity")]


def placements(c: Code, arm: Arm, cos: str, sin: str):
    """^λX_i(q) = (R, p) for every joint, as 12 values (rigid_body._placements)."""
    X = []
    for i in range(arm.n):
        ax, ay, az = arm.axis[i]
        P = arm.rot[i]
        if arm.revolute[i]:
            co, si = c.call(cos, f"q[{i}]"), c.call(sin, f"q[{i}]")
            t = c.sub(1.0, co)
            m = c.mul
            J = (c.add(m(m(t, ax), ax), co), c.sub(m(m(t, ax), ay), m(si, az)), c.add(m(m(t, ax), az), m(si, ay)),
                 c.add(m(m(t, ax), ay), m(si, az)), c.add(m(m(t, ay), ay), co), c.sub(m(m(t, ay), az), m(si, ax)),
                 c.sub(m(m(t, ax), az), m(si, ay)), c.add(m(m(t, ay), az), m(si, ax)), c.add(m(m(t, az), az), co))
            R = [c.sum(m(P[3 * row], J[col]), m(P[3 * row + 1], J[3 + col]), m(P[3 * row + 2], J[6 + col]))
                 for row in range(3) for col in range(3)]
            X.append(R + list(arm.trans[i]))
        else:
            d = (c.mul(ax, f"q[{i}]"), c.mul(ay, f"q[{i}]"), c.mul(az, f"q[{i}]"))
            X.append(list(P) + list(c.add3(arm.trans[i], c.rot(P, d))))
    return X


def motion_to_child(c: Code, X, m):
    """^iX_λ m = (R^T (l + a × p), R^T a)."""
    cr = c.cross(m[3:], X[9:])
    return c.rot_t(X[:9], c.add3(m[:3], cr)) + c.rot_t(X[:9], m[3:])


def force_to_parent(c: Code, X, f):
    """^λX_i^* f = (R f, R n + p × R f)."""
    f0 = c.rot(X[:9], f[:3])
    n0 = c.rot(X[:9], f[3:])
    return f0 + c.add3(n0, c.cross(X[9:], f0))


def inertia_times(c: Code, arm: Arm, i: int, v):
    """I_i (v, ω): f = m (v + ω × c), n = I_c ω + c × f."""
    com = arm.com[i]
    u = c.cross(v[3:], com)
    f = tuple(c.mul(arm.mass[i], c.add(v[k], u[k])) for k in range(3))
    return f + c.add3(c.rot(arm.inertia[i], v[3:]), c.cross(com, f))


def project(c: Code, arm: Arm, i: int, f):
    o = 3 if arm.revolute[i] else 0
    a = arm.axis[i]
    return c.sum(c.mul(a[0], f[o]), c.mul(a[1], f[o + 1]), c.mul(a[2], f[o + 2]))


def rnea_backward(c: Code, arm: Arm, X, F):
    tau = [None] * arm.n
    for i in range(arm.n - 1, -1, -1):
        tau[i] = project(c, arm, i, F[i])
        p = arm.parent[i]
        if p >= 0:
            F[p] = c.add3(F[p], force_to_parent(c, X[i], F[i]))
    return tau


def rnea_bias(c: Code, arm: Arm, X):
    """C(q, q̇) q̇ = RNEA(q, q̇, 0) without gravity (rigid_body._rnea, v_scale 1, a_scale 0, g_scale 0)."""
    V, A, F = [], [], []
    for i in range(arm.n):
        p = arm.parent[i]
        if p < 0:
            v, a = (0.0,) * 6, (0.0,) * 6
        else:
            v, a = motion_to_child(c, X[i], V[p]), motion_to_child(c, X[i], A[p])
        s = tuple(c.mul(arm.axis[i][k], f"dq[{i}]") for k in range(3))
        if arm.revolute[i]:
            cl, ca = c.cross(v[:3], s), c.cross(v[3:], s)
            v = v[:3] + c.add3(v[3:], s)
            a = c.add3(a[:3], cl) + c.add3(a[3:], ca)
        else:
            cl = c.cross(v[3:], s)
            v = c.add3(v[:3], s) + v[3:]
            a = c.add3(a[:3], cl) + a[3:]
        V.append(v)
        A.append(a)
        f = inertia_times(c, arm, i, a)
        h = inertia_times(c, arm, i, v)
        x, y, z = c.cross(v[3:], h[:3]), c.cross(v[3:], h[3:]), c.cross(v[:3], h[:3])
        F.append(c.add3(f[:3], x) + c.add3(c.add3(f[3:], y), z))
    return rnea_backward(c, arm, X, F)


def rnea_gravity(c: Code, arm: Arm, X):
    """G(q) = RNEA(q, 0, 0) with the base accelerating by -g (v_scale 0, a_scale 0, g_scale 1)."""
    A, F = [], []
    base = tuple(-g for g in arm.gravity) + (0.0, 0.0, 0.0)
    for i in range(arm.n):
        p = arm.parent[i]
        a = motion_to_child(c, X[i], base if p < 0 else A[p])
        A.append(a)
        F.append(inertia_times(c, arm, i, a))
    return rnea_backward(c, arm, X, F)


def _add_composite(c: Code, X, ic, cp):
    """I^c_λ += ^λX_i^* I^c_i ^iX_λ for (m, h, I_O) (spatial._add_composite_to_parent)."""
    m, R, p = ic[0], X[:9], X[9:]
    h = c.rot(R, ic[1:4])
    cp = list(cp)
    cp[0] = c.add(cp[0], m)
    for k in range(3):
        cp[1 + k] = c.add(cp[1 + k], c.add(h[k], c.mul(m, p[k])))
    diag = c.add(c.mul(2.0, c.sum(c.mul(h[0], p[0]), c.mul(h[1], p[1]), c.mul(h[2], p[2]))),
                 c.mul(m, c.sum(c.mul(p[0], p[0]), c.mul(p[1], p[1]), c.mul(p[2], p[2]))))
    for r in range(3):
        t0 = c.sum(c.mul(R[3 * r], ic[4]), c.mul(R[3 * r + 1], ic[7]), c.mul(R[3 * r + 2], ic[10]))
        t1 = c.sum(c.mul(R[3 * r], ic[5]), c.mul(R[3 * r + 1], ic[8]), c.mul(R[3 * r + 2], ic[11]))
        t2 = c.sum(c.mul(R[3 * r], ic[6]), c.mul(R[3 * r + 1], ic[9]), c.mul(R[3 * r + 2], ic[12]))
        for k in range(3):
            rir = c.sum(c.mul(t0, R[3 * k]), c.mul(t1, R[3 * k + 1]), c.mul(t2, R[3 * k + 2]))
            extra = c.sub(c.sub(c.sub(diag if r == k else 0.0, c.mul(h[r], p[k])), c.mul(p[r], h[k])),
                          c.mul(c.mul(m, p[r]), p[k]))
            cp[4 + 3 * r + k] = c.add(cp[4 + 3 * r + k], c.add(rir, extra))
    return cp


def crba(c: Code, arm: Arm, X):
    """M(q) by CRBA, armature on the diagonal (rigid_body._crba); M[i][j] for j <= i ancestors,
    None where the joints are on different branches (0)."""
    n = arm.n
    ic = []
    for i in range(n):
        m, com = arm.mass[i], arm.com[i]
        cc = com[0] * com[0] + com[1] * com[1] + com[2] * com[2]
        body = [m, m * com[0], m * com[1], m * com[2]]
        body += [arm.inertia[i][3 * r + k] + m * ((cc if r == k else 0.0) - com[r] * com[k]) for r in range(3) for k in range(3)]
        ic.append(body)
    M = [[0.0] * n for _ in range(n)]
    for i in range(n - 1, -1, -1):
        a, ci = arm.axis[i], ic[i]
        if arm.revolute[i]:
            F = c.cross(a, ci[1:4]) + c.rot(ci[4:13], a)
        else:
            F = tuple(c.mul(ci[0], a[k]) for k in range(3)) + c.cross(ci[1:4], a)
        M[i][i] = c.add(project(c, arm, i, F), arm.armature[i])
        j = i
        while arm.parent[j] >= 0:
            F = force_to_parent(c, X[j], F)
            j = arm.parent[j]
            M[i][j] = M[j][i] = project(c, arm, j, F)
        if arm.parent[i] >= 0:
            ic[arm.parent[i]] = _add_composite(c, X[i], ci, ic[arm.parent[i]])
    return M


def terms_body(arm, t: Target, real: str, cos: str, sin: str, tanh: str) -> str:
    """The body of ``f(q, dq, M, cq, g)``: M by CRBA, cq = C q̇ (+ friction) and G by RNEA."""
    a, c = Arm(arm), Code(t, real)
    X = placements(c, a, cos, sin)
    M = crba(c, a, X)
    cq = rnea_bias(c, a, X)
    for i in range(a.n):
        if a.fv[i] != 0.0 or a.fc[i] != 0.0:  # friction of the true plant, in the bias
            th = c.call(tanh, f"dq[{i}] / {c._ref(a.eps)}") if a.fc[i] != 0.0 else 0.0
            cq[i] = c.add(cq[i], c.add(c.mul(a.fv[i], f"dq[{i}]"), c.mul(a.fc[i], th)))
    g = rnea_gravity(c, a, X)
    for i in range(a.n):
        for j in range(a.n):
            c.out(f"M[{i}][{j}]", M[i][j])
    for i in range(a.n):
        c.out(f"cq[{i}]", cq[i])
    for i in range(a.n):
        c.out(f"g[{i}]", g[i])
    return c.text()


def gravity_body(arm, t: Target, real: str, cos: str, sin: str) -> str:
    """The body of ``f(q, g)``: G by RNEA alone."""
    a, c = Arm(arm), Code(t, real)
    g = rnea_gravity(c, a, placements(c, a, cos, sin))
    for i in range(a.n):
        c.out(f"g[{i}]", g[i])
    return c.text()


__all__ = ["Code", "terms_body", "gravity_body"]

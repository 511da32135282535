"""One robot's dynamics as straight-line code: the passes of :mod:`fxsmc.plants.rigid_body`
(placements, RNEA, CRBA, ABA) unrolled over its tree into an expression graph, with two printers
(C for ``fxsmc export-c``, :mod:`fxsmc.export.straight_c`; Python for Numba,
:mod:`fxsmc.plants.straight_kernels`).

The passes are evaluated here, in Python, on values that are either numbers (the packed model's
constants) or names (inputs such as ``q[0]`` and ``par[31]``, or temporaries ``tK``). Every
operation on two numbers is done in Python (in double); only the rest becomes a node of the
graph, one operation each, in the kernels' order of evaluation. The parent table, the joint
types, axes and placements disappear into the code.

Only exact identities are folded: x·0 = 0, x·1 = x, x·(-1) = -x, x + 0 = x, 0 - x = -x, and
signs are carried instead of computed (a + (-b) = a - b, a - (-b) = a + b, (-a)·b = -(a·b),
(-a)·c = a·(-c), -(-a) = a: IEEE rounding is symmetric in the sign, so these are exact too). They
change no result but the sign of a zero, so double results agree with the generic kernels to
rounding. An operation met twice on the same operands (a·b and b·a included: IEEE products and
sums commute exactly) is one node. A joint axis (0, 0, 1) or a placement rotation with exact zeros
and ones, which URDF arms mostly have, removes most of the arithmetic; a compiler may not do this
itself (x·0 is not 0 when x is infinite or NaN). Nodes that no output uses are dropped by the
printers.

Departures from the generic kernels' operations, each moving results by rounding only: a
placement rotation within 1e-14 of a signed permutation is read as that permutation
(:func:`exact_rotation`: a URDF's quarter turns); a revolute joint about a coordinate axis has
J[k][k] = 1 (not (1 - cos q) + cos q) and its articulated inertia turned by the double angle
(:func:`_turn_block`, which uses cos² + sin² = 1); the ABA divides once per joint (1/D_i, then
products) where the generic kernel divides U_i, u_i and the pivot's quotient by D_i. The
simulator's C takes the joints' cos and sin from glibc's vector library where it links
(:mod:`fxsmc.plants.straight_kernels`, at most 4 ulp). Measured on the uncertain Panda against
the generic kernels over 200 random states, relative to each output's largest entry: ABA
1.4e-15, RNEA 7.3e-15, M 8.6e-16, C q̇ 3.4e-15, G 1.2e-15 (before these: 4.5e-16 and 0 for ABA
and RNEA); Pinocchio is met at 1e-10, as before.

:class:`Arm` reads the model either wholly as constants (the exported C of one robot) or with its
inertial parameters (masses, centres of mass, inertias, armature, friction) as names ``par[k]``
read at run time (the simulator's kernels: a nominal model and its true plant, or a batch over
payloads or mass scales, then run one kernel; only the kinematics and gravity are folded).
"""

from __future__ import annotations

import re

from .robot_model import (
    HEADER_SIZE, J_ARMATURE, J_COM, J_FC, J_FV, J_INERTIA, J_MASS, JOINT_STRIDE, REVOLUTE, H_EPS, block_view,
)

_NAME = re.compile(r"\bt\d+\b")
#: binary operators of the graph; every other operation is a one-argument function
BINARY = ("*", "+", "-", "/")


class Graph:
    """Straight-line code as a list of nodes ``(name, op, args)``: ``op`` one of :data:`BINARY`,
    ``"neg"``, or a function name (``"cos"``, ``"sin"``, ``"tanh"``, ``"friction"``); args are floats
    (constants) or names. Outputs are ``(target, value)`` pairs, ``target`` a tuple
    (array name, indices...) that each printer writes its own way."""

    def __init__(self):
        self.nodes: list[tuple[str, str, tuple]] = []
        self.outputs: list[tuple[tuple, object]] = []
        self.checks: list[object] = []  # values that must be > 0 (ABA's pivots)
        self._seen: dict[tuple, str] = {}  # (op, args) -> node: common subexpressions once
        self._negated: dict[str, object] = {}  # node -x -> x: signs are carried, not computed

    def _node(self, op: str, *args) -> str:
        if op in ("*", "+"):  # exactly commutative in IEEE arithmetic: one order, so that CSE sees a·b = b·a
            args = tuple(sorted(args, key=lambda a: (isinstance(a, str), str(a))))
        known = self._seen.get((op, args))
        if known is not None:  # the same operation on the same values: the same double
            return known
        name = f"t{len(self.nodes)}"
        self.nodes.append((name, op, args))
        self._seen[(op, args)] = name
        if op == "neg":
            self._negated[name] = args[0]
        return name

    def _plain(self, a):
        """(x, True) where ``a`` is the node -x, else (a, False)."""
        inner = self._negated.get(a) if isinstance(a, str) else None
        return (a, False) if inner is None else (inner, True)

    def out(self, target: tuple, a) -> None:
        self.outputs.append((target, a))

    def require_positive(self, a) -> None:
        self.checks.append(a)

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
        (a, na), (b, nb) = self._plain(a), self._plain(b)
        if na != nb and isinstance(a, float):  # (-x)·c = x·(-c)
            return self.mul(-a, b)
        if na != nb and isinstance(b, float):
            return self.mul(a, -b)
        product = self.mul(a, b) if na or nb else self._node("*", a, b)
        return self.neg(product) if na != nb else product

    def add(self, a, b):
        if isinstance(a, float) and isinstance(b, float):
            return a + b
        if a == 0.0:
            return b
        if b == 0.0:
            return a
        (pa, na), (pb, nb) = self._plain(a), self._plain(b)
        if nb:  # a + (-y) = a - y
            return self.sub(a, pb)
        if na:  # (-x) + b = b - x
            return self.sub(b, pa)
        return self._node("+", a, b)

    def sub(self, a, b):
        if isinstance(a, float) and isinstance(b, float):
            return a - b
        if b == 0.0:
            return a
        if a == 0.0:
            return self.neg(b)
        (pa, na), (pb, nb) = self._plain(a), self._plain(b)
        if nb:  # a - (-y) = a + y
            return self.add(a, pb)
        if na:  # (-x) - b = -(x + b)
            return self.neg(self.add(pa, b))
        return self._node("-", a, b)

    def div(self, a, b):
        if isinstance(a, float) and isinstance(b, float):
            return a / b
        if b == 1.0:
            return a
        if a == 0.0 and isinstance(b, float):
            return 0.0
        (pa, na), (pb, nb) = self._plain(a), self._plain(b)
        if na or nb:  # (-x)/y = x/(-y) = -(x/y)
            quotient = self.div(pa, pb)
            return self.neg(quotient) if na != nb else quotient
        return self._node("/", a, b)

    def neg(self, a):
        if isinstance(a, float):
            return -a
        inner, negated = self._plain(a)
        if negated:  # -(-x) = x
            return inner
        return self._node("neg", a)

    def call(self, fn: str, a) -> str:
        return self._node(fn, a)

    def sum(self, *terms):
        """Left to right, as Python and C evaluate a + b + c."""
        acc = terms[0]
        for term in terms[1:]:
            acc = self.add(acc, term)
        return acc

    def live(self) -> list[tuple[str, str, tuple]]:
        """The nodes that an output or a check needs, in order."""
        need = {v for _, v in self.outputs if isinstance(v, str)} | {v for v in self.checks if isinstance(v, str)}
        kept = []
        for node in reversed(self.nodes):
            name, _, args = node
            if name not in need:
                continue
            kept.append(node)
            need.update(a for a in args if isinstance(a, str) and _NAME.fullmatch(a))
        return kept[::-1]

    def size(self) -> int:
        return len(self.live())

    def scheduled(self) -> list[tuple[str, str, tuple]]:
        """The live nodes in an as-late-as-possible order: a node that only outputs or checks use
        has level (its index, 0); any other sits one level before the earliest of its users
        (the least first entry, then the deepest level); nodes are printed by (index, level
        from the end), ties in reverse order of evaluation. The passes compute, say, every
        body's spatial inertia and bias force in the first pass and use them in the second:
        printed in that order the values stay live across the passes and the compiler spills
        them (x86 compilers keep the source's order of independent statements); by levels, the
        operations that a use needs come together just before it, independent ones side by side.
        The same operations and results; measured on the Panda's ABA: about 5 % faster."""
        live = self.live()
        users: dict[str, list[str]] = {name: [] for name, _, _ in live}
        for name, _, args in live:
            for a in args:
                if isinstance(a, str) and a in users:
                    users[a].append(name)
        level: dict[str, tuple[int, int]] = {}  # (anchor index, -depth): smaller is earlier
        for index in range(len(live) - 1, -1, -1):
            name = live[index][0]
            if users[name]:
                anchor, depth = min(level[u] for u in users[name])
                level[name] = (anchor, depth - 1)
            else:
                level[name] = (index, 0)
        order = sorted(range(len(live)), key=lambda k: (*level[live[k][0]], -k))
        return [live[k] for k in order]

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

    def dot3(self, a, b):
        return self.sum(self.mul(a[0], b[0]), self.mul(a[1], b[1]), self.mul(a[2], b[2]))


#: how far a placement's rotation entry may be from 0 or ±1 to be read as exactly that (about 45
#: units in the last place of 1: a rotation by rpy angles of ±π/2 composed in double leaves
#: entries of 6e-17-2.2e-16 where the exact rotation has zeros)
EXACT_ROTATION_TOL = 1e-14


def exact_rotation(R: list[float]) -> list[float]:
    """``R`` with every entry within :data:`EXACT_ROTATION_TOL` of 0, 1 or -1 made exactly that,
    where the result is a signed permutation (one ±1 per row and column: exactly orthonormal);
    else ``R`` unchanged.

    A URDF's quarter turns (the Panda's rpy = ±π/2, double's nearest to π/2) reach the packed model
    as cos(π/2) = 6.1e-17 and its products, not 0, and every such entry is a product and a sum
    per use in every pass. The snapped matrix is the exact rotation by the quarter turns the URDF
    means; it differs from the packed one by at most 1e-14 per entry, so every output moves by at
    most about that much relative to its own scale (measured on the Panda: a few 1e-15, see the
    module's docstring), far inside the 1e-10 of the tests against Pinocchio. The generic kernels
    keep the packed values."""
    snapped = []
    for x in R:
        near = float(round(x))
        snapped.append(near if near in (-1.0, 0.0, 1.0) and abs(x - near) <= EXACT_ROTATION_TOL else x)
    rows = [snapped[3 * r:3 * r + 3] for r in range(3)]
    cols = [snapped[c::3] for c in range(3)]
    signed_permutation = all(sorted(abs(x) for x in line) == [0.0, 0.0, 1.0] for line in rows + cols)
    return snapped if signed_permutation else list(R)


class Arm:
    """The packed model, per joint: constants, or (``inertia_from_par``) the inertial blocks as
    names ``par[k]`` of the packed record."""

    def __init__(self, par, inertia_from_par: bool = False):
        n = int(par[0])
        self.n = n
        f = lambda name, j: [float(v) for v in block_view(par, name, j)]  # noqa: E731
        self.parent = [int(block_view(par, "parent", j)[0]) for j in range(n)]
        self.revolute = [block_view(par, "type", j)[0] == REVOLUTE for j in range(n)]
        self.axis = [f("axis", j) for j in range(n)]
        self.rot = [exact_rotation(f("rotation", j)) for j in range(n)]
        self.trans = [f("translation", j) for j in range(n)]
        self.gravity = [float(v) for v in block_view(par, "gravity")]
        if inertia_from_par:
            name = lambda j, o, k=1: [f"par[{HEADER_SIZE + j * JOINT_STRIDE + o + i}]" for i in range(k)]  # noqa: E731
            self.mass = [name(j, J_MASS)[0] for j in range(n)]
            self.com = [name(j, J_COM, 3) for j in range(n)]
            self.inertia = [name(j, J_INERTIA, 9) for j in range(n)]
            self.armature = [name(j, J_ARMATURE)[0] for j in range(n)]
            self.fv = [name(j, J_FV)[0] for j in range(n)]
            self.fc = [name(j, J_FC)[0] for j in range(n)]
            self.eps = f"par[{H_EPS}]"
        else:
            self.mass = [f("mass", j)[0] for j in range(n)]
            self.com = [f("com", j) for j in range(n)]
            self.inertia = [f("inertia", j) for j in range(n)]
            self.armature = [f("armature", j)[0] for j in range(n)]
            self.fv = [f("friction_viscous", j)[0] for j in range(n)]
            self.fc = [f("friction_coulomb", j)[0] for j in range(n)]
            self.eps = float(block_view(par, "friction_smoothing")[0])


def placements(c: Graph, arm: Arm):
    """^λX_i(q) = (R, p) for every joint, as 12 values (rigid_body._placements)."""
    X = []
    for i in range(arm.n):
        ax, ay, az = arm.axis[i]
        P = arm.rot[i]
        if arm.revolute[i]:
            co, si = c.call("cos", f"q[{i}]"), c.call("sin", f"q[{i}]")
            t = c.sub(1.0, co)
            m = c.mul
            J = [c.add(m(m(t, ax), ax), co), c.sub(m(m(t, ax), ay), m(si, az)), c.add(m(m(t, ax), az), m(si, ay)),
                 c.add(m(m(t, ax), ay), m(si, az)), c.add(m(m(t, ay), ay), co), c.sub(m(m(t, ay), az), m(si, ax)),
                 c.sub(m(m(t, ax), az), m(si, ay)), c.add(m(m(t, ay), az), m(si, ax)), c.add(m(m(t, az), az), co)]
            if sorted(map(abs, (ax, ay, az))) == [0.0, 0.0, 1.0]:
                # about a coordinate axis k: J[k][k] = (1 - cos q) + cos q is 1 within an ulp and
                # exactly 1 in the rotation it stands for; taken as 1, the axis row and column of
                # every product with J are picks (the generic kernel keeps the sum)
                k = [abs(ax), abs(ay), abs(az)].index(1.0)
                J[4 * k] = 1.0
            R = [c.sum(m(P[3 * row], J[col]), m(P[3 * row + 1], J[3 + col]), m(P[3 * row + 2], J[6 + col]))
                 for row in range(3) for col in range(3)]
            X.append(R + list(arm.trans[i]))
        else:
            d = (c.mul(ax, f"q[{i}]"), c.mul(ay, f"q[{i}]"), c.mul(az, f"q[{i}]"))
            X.append(list(P) + list(c.add3(arm.trans[i], c.rot(P, d))))
    return X


def motion_to_child(c: Graph, X, m):
    """^iX_λ m = (R^T (l + a × p), R^T a)."""
    cr = c.cross(m[3:], X[9:])
    return c.rot_t(X[:9], c.add3(m[:3], cr)) + c.rot_t(X[:9], m[3:])


def force_to_parent(c: Graph, X, f):
    """^λX_i^* f = (R f, R n + p × R f)."""
    f0 = c.rot(X[:9], f[:3])
    n0 = c.rot(X[:9], f[3:])
    return f0 + c.add3(n0, c.cross(X[9:], f0))


def inertia_times(c: Graph, arm: Arm, i: int, v):
    """I_i (v, ω): f = m (v + ω × c), n = I_c ω + c × f."""
    com = arm.com[i]
    u = c.cross(v[3:], com)
    f = tuple(c.mul(arm.mass[i], c.add(v[k], u[k])) for k in range(3))
    return f + c.add3(c.rot(arm.inertia[i], v[3:]), c.cross(com, f))


def project(c: Graph, arm: Arm, i: int, f):
    """S_i^T f."""
    o = 3 if arm.revolute[i] else 0
    return c.dot3(arm.axis[i], f[o:o + 3])


def _subspace(c: Graph, arm: Arm, i: int, x):
    """S_i x as a 6-vector (x a value)."""
    s = tuple(c.mul(arm.axis[i][k], x) for k in range(3))
    return (0.0, 0.0, 0.0) + s if arm.revolute[i] else s + (0.0, 0.0, 0.0)


def friction(c: Graph, arm: Arm, i: int):
    """τ_f,i = fv q̇_i + fc tanh(q̇_i / ε); 0 for a plant without friction. With the inertial
    parameters read from ``par`` it is one node ``friction(q̇_i, fv, fc, ε)`` whose printed
    helper skips the tanh when fc is 0 (a nominal model and its true plant share the kernel)."""
    if isinstance(arm.eps, str):
        return c._node("friction", f"dq[{i}]", arm.fv[i], arm.fc[i], arm.eps)
    if arm.fv[i] == 0.0 and arm.fc[i] == 0.0:
        return 0.0
    th = c.call("tanh", c.div(f"dq[{i}]", arm.eps)) if arm.fc[i] != 0.0 else 0.0
    return c.add(c.mul(arm.fv[i], f"dq[{i}]"), c.mul(arm.fc[i], th))


def _velocity_step(c: Graph, arm: Arm, i: int, v):
    """v_i = X v_λ + S q̇_i and the bias acceleration v_i × S q̇_i (taken with v_λ: S × S = 0)."""
    s = tuple(c.mul(arm.axis[i][k], f"dq[{i}]") for k in range(3))
    if arm.revolute[i]:
        bias = c.cross(v[:3], s) + c.cross(v[3:], s)
        return v[:3] + c.add3(v[3:], s), bias
    return c.add3(v[:3], s) + v[3:], c.cross(v[3:], s) + (0.0, 0.0, 0.0)


def _bias_force(c: Graph, arm: Arm, i: int, v):
    """v ×* I v, with v ×* (f, n) = (v_a × f, v_a × n + v_l × f)."""
    h = inertia_times(c, arm, i, v)
    x, y, z = c.cross(v[3:], h[:3]), c.cross(v[3:], h[3:]), c.cross(v[:3], h[:3])
    return x + c.add3(y, z)


def rnea_backward(c: Graph, arm: Arm, X, F):
    tau = [None] * arm.n
    for i in range(arm.n - 1, -1, -1):
        tau[i] = project(c, arm, i, F[i])
        p = arm.parent[i]
        if p >= 0:
            F[p] = c.add3(F[p], force_to_parent(c, X[i], F[i]))
    return tau


def rnea(c: Graph, arm: Arm, X, velocity: bool, acceleration: bool, gravity: bool, ddq: str = "ddq"):
    """τ = RNEA(q, q̇ or 0, q̈ or 0) with or without gravity (rigid_body._rnea): armature on the
    acceleration, friction not; ``ddq`` names the acceleration's array."""
    V, A, F = [], [], []
    base = tuple(-g for g in arm.gravity) + (0.0,) * 3 if gravity else (0.0,) * 6
    for i in range(arm.n):
        p = arm.parent[i]
        v = (0.0,) * 6 if p < 0 else motion_to_child(c, X[i], V[p])
        a = motion_to_child(c, X[i], base if p < 0 else A[p])
        if velocity:
            v, bias = _velocity_step(c, arm, i, v)
            a = tuple(c.add(x, y) for x, y in zip(a, bias))
        if acceleration:
            a = tuple(c.add(x, y) for x, y in zip(a, _subspace(c, arm, i, f"{ddq}[{i}]")))
        V.append(v)
        A.append(a)
        f = inertia_times(c, arm, i, a)
        if velocity:  # f_i = I a_i + v_i ×* I v_i
            h = inertia_times(c, arm, i, v)
            x, y, z = c.cross(v[3:], h[:3]), c.cross(v[3:], h[3:]), c.cross(v[:3], h[:3])
            f = c.add3(f[:3], x) + c.add3(c.add3(f[3:], y), z)
        F.append(f)
    tau = rnea_backward(c, arm, X, F)
    if acceleration:
        tau = [c.add(tau[i], c.mul(arm.armature[i], f"{ddq}[{i}]")) for i in range(arm.n)]
    return tau


def rnea_bias(c: Graph, arm: Arm, X):
    """C(q, q̇) q̇ = RNEA(q, q̇, 0) without gravity."""
    return rnea(c, arm, X, True, False, False)


def rnea_gravity(c: Graph, arm: Arm, X):
    """G(q) = RNEA(q, 0, 0) with the base accelerating by -g."""
    return rnea(c, arm, X, False, False, True)


def _body_composite(c: Graph, arm: Arm, i: int):
    """(m, h = m c, I_O = I_c + m (|c|^2 1 - c c^T)) of joint i's body (parallel axes)."""
    m, com, inertia = arm.mass[i], arm.com[i], arm.inertia[i]
    cc = c.dot3(com, com)
    body = [m] + [c.mul(m, com[k]) for k in range(3)]
    body += [c.add(inertia[3 * r + k], c.mul(m, c.sub(cc if r == k else 0.0, c.mul(com[r], com[k]))))
             for r in range(3) for k in range(3)]
    return body


def _add_composite(c: Graph, X, ic, cp):
    """I^c_λ += ^λX_i^* I^c_i ^iX_λ for (m, h, I_O) (spatial._add_composite_to_parent)."""
    m, R, p = ic[0], X[:9], X[9:]
    h = c.rot(R, ic[1:4])
    cp = list(cp)
    cp[0] = c.add(cp[0], m)
    for k in range(3):
        cp[1 + k] = c.add(cp[1 + k], c.add(h[k], c.mul(m, p[k])))
    diag = c.add(c.mul(2.0, c.dot3(h, p)), c.mul(m, c.dot3(p, p)))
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


def crba(c: Graph, arm: Arm, X):
    """M(q) by CRBA, armature on the diagonal (rigid_body._crba); M[i][j] = 0.0 where the joints
    are on different branches."""
    n = arm.n
    ic = [_body_composite(c, arm, i) for i in range(n)]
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


def _spatial_inertia(c: Graph, arm: Arm, i: int):
    """The 6 x 6 [[m 1, -[h]x], [[h]x, I_O]] of joint i's body, row-major (spatial._body_inertia_matrix)."""
    body = _body_composite(c, arm, i)
    m, (hx, hy, hz), I = body[0], body[1:4], body[4:]
    z = 0.0
    return [m, z, z, z, hz, c.neg(hy),
            z, m, z, c.neg(hz), z, hx,
            z, z, m, hy, c.neg(hx), z,
            z, c.neg(hz), hy, I[0], I[1], I[2],
            hz, z, c.neg(hx), I[3], I[4], I[5],
            c.neg(hy), hx, z, I[6], I[7], I[8]]


def joint_turn(c: Graph, arm: Arm, i: int):
    """(k, cos q_i, ±sin q_i) for a revolute joint about the coordinate axis ±e_k (its rotation
    J(q) is a turn in the plane of the two other axes), else None."""
    axis = arm.axis[i]
    if not arm.revolute[i] or sorted(map(abs, axis)) != [0.0, 0.0, 1.0]:
        return None
    k = [abs(a) for a in axis].index(1.0)
    si = c.call("sin", f"q[{i}]")
    return k, c.call("cos", f"q[{i}]"), si if axis[k] > 0.0 else c.neg(si)


def _turn_block(c: Graph, A, turn, double, symmetric: bool):
    """J A J^T for a 3 x 3 block A (row-major) and J the turn ``turn`` = (k, c, s) about e_k:
    row and column k are rotated as vectors, the plane's 2 x 2 block by the double angle
    (C2, S2) = ``double``: with m, h the half sum and difference of its diagonal and σ, δ of its
    off-diagonal, J2 A2 J2^T = [[m + h C2 - σ S2, h S2 + σ C2 + δ], [h S2 + σ C2 - δ, m - h C2 + σ S2]]
    (c² + s² = 1 used: exact for the rotation, within rounding for the computed c, s). 19
    operations for a symmetric block (upper triangle, mirrored) against 33 by two products with
    the sparse J, 31 against 36 for the general one."""
    k, co, si = turn
    C2, S2 = double
    i, j = (k + 1) % 3, (k + 2) % 3
    at = lambda r, q: A[3 * r + q]  # noqa: E731
    out = [None] * 9
    out[4 * k] = at(k, k)
    # column k: J (A_ik, A_jk); row k: (A_ki, A_kj) J^T
    out[3 * i + k] = c.sub(c.mul(co, at(i, k)), c.mul(si, at(j, k)))
    out[3 * j + k] = c.add(c.mul(si, at(i, k)), c.mul(co, at(j, k)))
    if symmetric:
        out[3 * k + i], out[3 * k + j] = out[3 * i + k], out[3 * j + k]
    else:
        out[3 * k + i] = c.sub(c.mul(co, at(k, i)), c.mul(si, at(k, j)))
        out[3 * k + j] = c.add(c.mul(si, at(k, i)), c.mul(co, at(k, j)))
    a, b, p, d = at(i, i), at(i, j), at(j, i), at(j, j)
    m, h = c.mul(0.5, c.add(a, d)), c.mul(0.5, c.sub(a, d))
    sigma = b if symmetric else c.mul(0.5, c.add(b, p))
    hc, hs, sc, ss = c.mul(h, C2), c.mul(h, S2), c.mul(sigma, C2), c.mul(sigma, S2)
    out[4 * i] = c.sub(c.add(m, hc), ss)
    out[4 * j] = c.add(c.sub(m, hc), ss)
    off = c.add(hs, sc)
    if symmetric:
        out[3 * i + j] = out[3 * j + i] = off
    else:
        delta = c.mul(0.5, c.sub(b, p))
        out[3 * i + j], out[3 * j + i] = c.add(off, delta), c.sub(off, delta)
    return out


def _articulated_to_parent(c: Graph, X, Ia, turn=None, P=None):
    """^iX_λ^T I^a ^iX_λ for a child-frame symmetric 6 x 6 [[A, B], [B^T, C]]
    (spatial._add_articulated_to_parent): rotate each block (R · R^T), then shift by P = [p]x:
    A' = A, B' = B - A P, C' = C + P B - B^T P - P A P. A', C' (and P A P) are symmetric: their
    upper triangles are computed and mirrored. For a joint about a coordinate axis (``turn``,
    :func:`joint_turn`) with R = P J(q), ``P`` the placement's constant rotation, each block is
    turned by J first (:func:`_turn_block`), then rotated by P (a signed permutation for a URDF's
    quarter turns: no arithmetic)."""
    R, (px, py, pz) = X[:9], X[9:]
    if turn is not None:
        co, si = turn[1], turn[2]
        double = (c.sub(c.mul(co, co), c.mul(si, si)), c.mul(2.0, c.mul(co, si)))
        blocks = {(r0, c0): _turn_block(c, [Ia[6 * (r0 + r) + c0 + k] for r in range(3) for k in range(3)], turn, double,
                                        r0 == c0)
                  for r0, c0 in ((0, 0), (0, 3), (3, 3))}
        Ia = [None] * 36
        for (r0, c0), B in blocks.items():
            for r in range(3):
                for k in range(3):
                    Ia[6 * (r0 + r) + c0 + k] = B[3 * r + k]
                    if r0 != c0:
                        Ia[6 * (c0 + k) + r0 + r] = B[3 * r + k]
        R = P

    def block(r0, c0, symmetric):
        T = [c.sum(*(c.mul(R[3 * r + l], Ia[6 * (r0 + l) + c0 + k]) for l in range(3))) for r in range(3) for k in range(3)]
        out = [None] * 9
        for r in range(3):
            for k in range(r if symmetric else 0, 3):
                out[3 * r + k] = c.sum(*(c.mul(T[3 * r + l], R[3 * k + l]) for l in range(3)))
                if symmetric:
                    out[3 * k + r] = out[3 * r + k]
        return out

    def mul3(A, B, symmetric=False):
        out = [None] * 9
        for r in range(3):
            for k in range(r if symmetric else 0, 3):
                out[3 * r + k] = c.sum(*(c.mul(A[3 * r + l], B[3 * l + k]) for l in range(3)))
                if symmetric:
                    out[3 * k + r] = out[3 * r + k]
        return out

    A, B, C = block(0, 0, True), block(0, 3, False), block(3, 3, True)
    P = [0.0, c.neg(pz), py, pz, 0.0, c.neg(px), c.neg(py), px, 0.0]
    AP, PB = mul3(A, P), mul3(P, B)
    PAP = mul3(P, AP, symmetric=True)
    out = [0.0] * 36
    for r in range(3):
        for k in range(3):
            bb = c.sub(B[3 * r + k], AP[3 * r + k])
            out[6 * r + k] = A[3 * r + k]
            out[6 * r + k + 3] = bb
            out[6 * (k + 3) + r] = bb
    for r in range(3):
        for k in range(r, 3):
            btp = c.sum(c.mul(B[r], P[k]), c.mul(B[3 + r], P[3 + k]), c.mul(B[6 + r], P[6 + k]))
            out[6 * (r + 3) + k + 3] = out[6 * (k + 3) + r + 3] = c.sub(c.sub(c.add(C[3 * r + k], PB[3 * r + k]), btp),
                                                                       PAP[3 * r + k])
    return out


def aba(c: Graph, arm: Arm, X):
    """q̈ = M^-1 (f - C q̇ - G - τ_f) by the articulated-body algorithm (rigid_body.robot_forward,
    Featherstone Table 7.1); every pivot D_i goes to :meth:`Graph.require_positive`."""
    n = arm.n
    V, Cb, P, IA = [], [], [], []
    for i in range(n):  # pass 1: velocities, bias accelerations, I^A = I, p^A = v ×* I v
        p = arm.parent[i]
        v = (0.0,) * 6 if p < 0 else motion_to_child(c, X[i], V[p])
        v, bias = _velocity_step(c, arm, i, v)
        V.append(v)
        Cb.append(bias)
        P.append(list(_bias_force(c, arm, i, v)))
        IA.append(_spatial_inertia(c, arm, i))
    U, D, D_inv, u = [None] * n, [None] * n, [None] * n, [None] * n
    for i in range(n - 1, -1, -1):  # pass 2: articulated inertias and bias forces, leaves to root
        col = 3 if arm.revolute[i] else 0
        Ia, a = IA[i], arm.axis[i]
        U[i] = [c.dot3(Ia[6 * r + col: 6 * r + col + 3], a) for r in range(6)]
        D[i] = c.add(c.dot3(a, U[i][col:col + 3]), arm.armature[i])
        c.require_positive(D[i])
        D_inv[i] = c.div(1.0, D[i])  # one division per joint; U/D, u/D and q̈ multiply by it
        u[i] = c.sub(c.sub(f"f[{i}]", friction(c, arm, i)), c.dot3(a, P[i][col:col + 3]))
        p = arm.parent[i]
        if p >= 0:
            Ur = [c.mul(U[i][r], D_inv[i]) for r in range(6)]
            Ia = list(Ia)  # I^a = I^A - U U^T / D, symmetric: the upper triangle, mirrored
            for r in range(6):
                for k in range(r, 6):
                    Ia[6 * r + k] = Ia[6 * k + r] = c.sub(Ia[6 * r + k], c.mul(Ur[r], U[i][k]))
            uD = c.mul(u[i], D_inv[i])
            pa = [c.sum(c.add(P[i][r], c.mul(U[i][r], uD)), *(c.mul(Ia[6 * r + k], Cb[i][k]) for k in range(6)))
                  for r in range(6)]
            P[p] = [c.add(x, y) for x, y in zip(P[p], force_to_parent(c, X[i], pa))]
            IA[p] = [c.add(x, y) for x, y in zip(IA[p], _articulated_to_parent(c, X[i], Ia, joint_turn(c, arm, i),
                                                                                  arm.rot[i]))]
    A, ddq = [], [None] * n
    base = tuple(-g for g in arm.gravity) + (0.0,) * 3
    for i in range(n):  # pass 3: accelerations, root to leaves
        p = arm.parent[i]
        a = motion_to_child(c, X[i], base if p < 0 else A[p])
        a = tuple(c.add(x, y) for x, y in zip(a, Cb[i]))
        ua = c.sum(*(c.mul(U[i][r], a[r]) for r in range(6)))
        ddq[i] = c.mul(c.sub(u[i], ua), D_inv[i])
        A.append(tuple(c.add(x, y) for x, y in zip(a, _subspace(c, arm, i, ddq[i]))))
    return ddq


# --- the kernels' graphs --------------------------------------------------------------------
def terms_graph(arm: Arm) -> Graph:
    """``terms(q, dq) -> M, cq, g``: M by CRBA, cq = C q̇ + τ_f and G by RNEA (rigid_body.robot_terms)."""
    c = Graph()
    X = placements(c, arm)
    M = crba(c, arm, X)
    cq = rnea_bias(c, arm, X)
    cq = [c.add(cq[i], friction(c, arm, i)) for i in range(arm.n)]
    g = rnea_gravity(c, arm, X)
    for i in range(arm.n):
        for j in range(arm.n):
            c.out(("M", i, j), M[i][j])
    for i in range(arm.n):
        c.out(("cq", i), cq[i])
    for i in range(arm.n):
        c.out(("g", i), g[i])
    return c


def gravity_graph(arm: Arm) -> Graph:
    """``gravity(q) -> g``: G by RNEA alone."""
    c = Graph()
    g = rnea_gravity(c, arm, placements(c, arm))
    for i in range(arm.n):
        c.out(("g", i), g[i])
    return c


def inverse_graph(arm: Arm) -> Graph:
    """``inverse(q, dq, ddq) -> tau``: M q̈ + C q̇ + G + τ_f by one RNEA (rigid_body.robot_inverse)."""
    c = Graph()
    tau = rnea(c, arm, placements(c, arm), True, True, True)
    for i in range(arm.n):
        c.out(("tau", i), c.add(tau[i], friction(c, arm, i)))
    return c


def model_terms_graph(arm: Arm) -> Graph:
    """``model_terms(q, dq, a, b) -> ya, yb``: ya = M a + C q̇ + τ_f + G and yb = M b, by two RNEA
    passes over the same placements (one RNEA with acceleration a, one with b and neither velocity
    nor gravity): a law's model terms, eqs. (31)-(32), without forming M."""
    c = Graph()
    X = placements(c, arm)
    ya = rnea(c, arm, X, True, True, True, "a")
    yb = rnea(c, arm, X, False, True, False, "b")
    for i in range(arm.n):
        c.out(("ya", i), c.add(ya[i], friction(c, arm, i)))
    for i in range(arm.n):
        c.out(("yb", i), yb[i])
    return c


def forward_graph(arm: Arm) -> Graph:
    """``forward(q, dq, f) -> ddq``: ABA (rigid_body.robot_forward)."""
    c = Graph()
    ddq = aba(c, arm, placements(c, arm))
    for i in range(arm.n):
        c.out(("ddq", i), ddq[i])
    return c


__all__ = ["Graph", "Arm", "terms_graph", "gravity_graph", "inverse_graph", "model_terms_graph", "forward_graph", "BINARY"]

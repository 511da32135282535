"""A robot from URDF in C: M(q) by CRBA, C(q, q̇) q̇ and G(q) by RNEA, written two ways.

``"straight"`` (the default, :mod:`fxsmc.export.straight_c`): the passes unrolled over the tree
with the model's constants folded in, fastest. ``"tables"`` (here): the packed model of
:mod:`fxsmc.plants.robot_model` (parents, joint types and axes, placements, inertias, armature,
and for the example's true plant the friction), read by block name and written as
``static const`` arrays, with generic loops over them, about a quarter of the code. Both are
transcribed from :mod:`fxsmc.plants.rigid_body` and :mod:`fxsmc.plants.spatial` (Featherstone,
Tables 5.1 and 6.2), the same operations in the same order, so that double results agree with
the compiled Python kernels to rounding. Two passes are specialised, dropping only terms that
are exact zeros in the Python kernel (x + 0 = x): C q̇ is RNEA with q̈ = 0 and no gravity, G is
RNEA with q̇ = q̈ = 0.

Scratch (placements, velocities, accelerations, forces, composite inertias: 43 N reals) lives
on the stack, sized by N at compile time; the tree is walked with loops over the parent table,
never by recursion. The example's true plant adds ``plant_forward``: q̈ from M by Cholesky.
"""

from __future__ import annotations

from ..plants.robot_model import REVOLUTE, block_view
from ._target import Target


def is_robot(model) -> bool:
    try:
        from ..plants.robot import RobotArm
    except ImportError:  # Pinocchio missing: no robot can have been built
        return False
    return isinstance(model, RobotArm)


def _rows(t: Target, par, name: str, n: int) -> str:
    return "{" + ", ".join(t.array(block_view(par, name, j)) for j in range(n)) + "}"


def has_friction(arm) -> bool:
    par, n = arm.params(), arm.n
    return any(block_view(par, b, j)[0] != 0.0 for j in range(n) for b in ("friction_viscous", "friction_coulomb"))


def tables(arm, name: str, target: Target, real: str = "real") -> str:
    """The packed model of ``arm`` as ``static const`` tables ``<name>_parent`` etc."""
    par, n = arm.params(), arm.n
    parents = [int(block_view(par, "parent", j)[0]) for j in range(n)]
    revolute = [1 if block_view(par, "type", j)[0] == REVOLUTE else 0 for j in range(n)]
    gravity = block_view(par, "gravity")
    lines = [
        f"/* {arm.name}: {n} joints {', '.join(arm.joint_names)} */",
        f"static const int {name}_parent[N] = {{{', '.join(map(str, parents))}}};  /* -1: the base */",
        f"static const int {name}_revolute[N] = {{{', '.join(map(str, revolute))}}};  /* 0: prismatic */",
        f"static const {real} {name}_g_base[3] = {target.array(gravity)};",
        f"static const {real} {name}_axis[N][3] = {_rows(target, par, 'axis', n)};",
        "/* placement at q = 0: rotation (row-major, joint to parent frame) and translation */",
        f"static const {real} {name}_rot[N][9] = {_rows(target, par, 'rotation', n)};",
        f"static const {real} {name}_trans[N][3] = {_rows(target, par, 'translation', n)};",
        "/* body of each joint: mass, centre of mass, rotational inertia about it (row-major) */",
        f"static const {real} {name}_mass[N] = {target.array([block_view(par, 'mass', j)[0] for j in range(n)])};",
        f"static const {real} {name}_com[N][3] = {_rows(target, par, 'com', n)};",
        f"static const {real} {name}_inertia[N][9] = {_rows(target, par, 'inertia', n)};",
        f"static const {real} {name}_armature[N] = {target.array([block_view(par, 'armature', j)[0] for j in range(n)])};",
    ]
    if has_friction(arm):
        lines += [
            "/* joint friction fv dq + fc tanh(dq / eps) */",
            f"static const {real} {name}_fv[N] = {target.array([block_view(par, 'friction_viscous', j)[0] for j in range(n)])};",
            f"static const {real} {name}_fc[N] = {target.array([block_view(par, 'friction_coulomb', j)[0] for j in range(n)])};",
            f"static const {real} {name}_eps = {target.lit(block_view(par, 'friction_smoothing')[0])};",
        ]
    return "\n".join(lines)


def _spatial(r: str) -> str:
    """The spatial helpers of :mod:`fxsmc.plants.spatial`; X = (R row-major, p): x_parent = R x + p."""
    return f"""
/* out = ^iX_parent m for a parent-frame motion m = (l, a): (R^T (l + a x p), R^T a) */
static void rb_motion_to_child(const {r} X[12], const {r} m[6], {r} out[6])
{{
    const {r} lx = m[0] + (m[4] * X[11] - m[5] * X[10]);
    const {r} ly = m[1] + (m[5] * X[9] - m[3] * X[11]);
    const {r} lz = m[2] + (m[3] * X[10] - m[4] * X[9]);
    out[0] = X[0] * lx + X[3] * ly + X[6] * lz;
    out[1] = X[1] * lx + X[4] * ly + X[7] * lz;
    out[2] = X[2] * lx + X[5] * ly + X[8] * lz;
    out[3] = X[0] * m[3] + X[3] * m[4] + X[6] * m[5];
    out[4] = X[1] * m[3] + X[4] * m[4] + X[7] * m[5];
    out[5] = X[2] * m[3] + X[5] * m[4] + X[8] * m[5];
}}

/* out = ^parentX_i^* f for a child-frame force f = (f, n): (R f, R n + p x R f) */
static void rb_force_to_parent(const {r} X[12], const {r} f[6], {r} out[6])
{{
    const {r} f0 = X[0] * f[0] + X[1] * f[1] + X[2] * f[2];
    const {r} f1 = X[3] * f[0] + X[4] * f[1] + X[5] * f[2];
    const {r} f2 = X[6] * f[0] + X[7] * f[1] + X[8] * f[2];
    const {r} n0 = X[0] * f[3] + X[1] * f[4] + X[2] * f[5];
    const {r} n1 = X[3] * f[3] + X[4] * f[4] + X[5] * f[5];
    const {r} n2 = X[6] * f[3] + X[7] * f[4] + X[8] * f[5];
    out[0] = f0;
    out[1] = f1;
    out[2] = f2;
    out[3] = n0 + (X[10] * f2 - X[11] * f1);
    out[4] = n1 + (X[11] * f0 - X[9] * f2);
    out[5] = n2 + (X[9] * f1 - X[10] * f0);
}}
"""


def functions(name: str, real: str, cos: str, sin: str, tanh: str | None, with_terms: bool = True,
              with_gravity: bool = True) -> str:
    """``<name>_terms(q, dq, M, cq, g)`` (M by CRBA, C q̇ (+ friction) and G by RNEA, eq. 9)
    and ``<name>_gravity(q, g)``, each if asked; ``tanh`` is None for a model without friction."""
    r, N = real, name
    helpers = f"""
/* ^lambdaX_i(q) for every joint: the placement times the joint's motion (Rodrigues for a
   revolute joint, a translation along the axis for a prismatic one) */
static void {N}_placements(const {r} q[N], {r} X[N][12])
{{
    int i, row, k;
    for (i = 0; i < N; ++i) {{
        const {r} ax = {N}_axis[i][0], ay = {N}_axis[i][1], az = {N}_axis[i][2];
        const {r} *P = {N}_rot[i];
        if ({N}_revolute[i]) {{
            const {r} c = {cos}(q[i]), s = {sin}(q[i]);
            const {r} t = R(1.0) - c;
            const {r} j00 = t * ax * ax + c, j01 = t * ax * ay - s * az, j02 = t * ax * az + s * ay;
            const {r} j10 = t * ax * ay + s * az, j11 = t * ay * ay + c, j12 = t * ay * az - s * ax;
            const {r} j20 = t * ax * az - s * ay, j21 = t * ay * az + s * ax, j22 = t * az * az + c;
            for (row = 0; row < 3; ++row) {{
                const {r} p0 = P[3 * row], p1 = P[3 * row + 1], p2 = P[3 * row + 2];
                X[i][3 * row] = p0 * j00 + p1 * j10 + p2 * j20;
                X[i][3 * row + 1] = p0 * j01 + p1 * j11 + p2 * j21;
                X[i][3 * row + 2] = p0 * j02 + p1 * j12 + p2 * j22;
            }}
            for (k = 0; k < 3; ++k)
                X[i][9 + k] = {N}_trans[i][k];
        }} else {{
            const {r} x = ax * q[i], y = ay * q[i], z = az * q[i];
            for (k = 0; k < 9; ++k)
                X[i][k] = P[k];
            for (k = 0; k < 3; ++k)
                X[i][9 + k] = {N}_trans[i][k] + (P[3 * k] * x + P[3 * k + 1] * y + P[3 * k + 2] * z);
        }}
    }}
}}

/* I_i (v, w) for the body of joint i: f = m (v + w x c), n = I_c w + c x f */
static void {N}_inertia_times(int i, const {r} v[6], {r} out[6])
{{
    const {r} m = {N}_mass[i];
    const {r} *c = {N}_com[i], *I = {N}_inertia[i];
    const {r} fx = m * (v[0] + (v[4] * c[2] - v[5] * c[1]));
    const {r} fy = m * (v[1] + (v[5] * c[0] - v[3] * c[2]));
    const {r} fz = m * (v[2] + (v[3] * c[1] - v[4] * c[0]));
    out[0] = fx;
    out[1] = fy;
    out[2] = fz;
    out[3] = (I[0] * v[3] + I[1] * v[4] + I[2] * v[5]) + (c[1] * fz - c[2] * fy);
    out[4] = (I[3] * v[3] + I[4] * v[4] + I[5] * v[5]) + (c[2] * fx - c[0] * fz);
    out[5] = (I[6] * v[3] + I[7] * v[4] + I[8] * v[5]) + (c[0] * fy - c[1] * fx);
}}

/* the generalised force of joint i: S_i^T f_i */
static {r} {N}_project(int i, const {r} f[6])
{{
    const {r} *a = {N}_axis[i];
    const int o = {N}_revolute[i] ? 3 : 0;
    return a[0] * f[o] + a[1] * f[o + 1] + a[2] * f[o + 2];
}}

/* backward pass of RNEA: tau_i = S_i^T f_i, f_parent += ^parentX_i^* f_i */
static void {N}_rnea_backward({r} X[N][12], {r} f[N][6], {r} tau[N])
{{
    int i, k;
    for (i = N - 1; i >= 0; --i) {{
        tau[i] = {N}_project(i, f[i]);
        if ({N}_parent[i] >= 0) {{
            {r} fp[6];
            rb_force_to_parent(X[i], f[i], fp);
            for (k = 0; k < 6; ++k)
                f[{N}_parent[i]][k] += fp[k];
        }}
    }}
}}

/* G(q) = RNEA(q, 0, 0): the base accelerates by -g (Featherstone Table 5.1) */
static void {N}_rnea_gravity({r} X[N][12], {r} g[N])
{{
    {r} a[N][6], f[N][6];
    int i;
    for (i = 0; i < N; ++i) {{
        if ({N}_parent[i] < 0) {{
            const {r} base[6] = {{-{N}_g_base[0], -{N}_g_base[1], -{N}_g_base[2], R(0.0), R(0.0), R(0.0)}};
            rb_motion_to_child(X[i], base, a[i]);
        }} else
            rb_motion_to_child(X[i], a[{N}_parent[i]], a[i]);
        {N}_inertia_times(i, a[i], f[i]);
    }}
    {N}_rnea_backward(X, f, g);
}}
"""
    gravity = f"""
/* G(q) alone (eq. 9) */
static void {N}_gravity(const {r} q[N], {r} g[N])
{{
    {r} X[N][12];
    {N}_placements(q, X);
    {N}_rnea_gravity(X, g);
}}
"""
    gravity = gravity if with_gravity else ""
    if not with_terms:
        return helpers + gravity
    friction = (f"""    for (i = 0; i < N; ++i)  /* friction of the true plant, in the bias */
        cq[i] += {N}_fv[i] * dq[i] + {N}_fc[i] * {tanh}(dq[i] / {N}_eps);
""" if tanh else "")
    terms = f"""
/* C(q, dq) dq = RNEA(q, dq, 0) without gravity: v_i = X v_parent + S dq_i,
   a_i = X a_parent + v_i x S dq_i, f_i = I a_i + v_i x* I v_i */
static void {N}_rnea_bias({r} X[N][12], const {r} dq[N], {r} cq[N])
{{
    {r} v[N][6], a[N][6], f[N][6], h[6];
    int i, k;
    for (i = 0; i < N; ++i) {{
        const {r} sx = {N}_axis[i][0] * dq[i], sy = {N}_axis[i][1] * dq[i], sz = {N}_axis[i][2] * dq[i];
        {r} *vi = v[i], *ai = a[i];
        if ({N}_parent[i] < 0)
            for (k = 0; k < 6; ++k)
                vi[k] = ai[k] = R(0.0);
        else {{
            rb_motion_to_child(X[i], v[{N}_parent[i]], vi);
            rb_motion_to_child(X[i], a[{N}_parent[i]], ai);
        }}
        if ({N}_revolute[i]) {{
            /* v x (0, S dq) = (v_l x S dq, v_a x S dq), with v_parent's part (S x S = 0) */
            const {r} cl0 = vi[1] * sz - vi[2] * sy, cl1 = vi[2] * sx - vi[0] * sz, cl2 = vi[0] * sy - vi[1] * sx;
            const {r} ca0 = vi[4] * sz - vi[5] * sy, ca1 = vi[5] * sx - vi[3] * sz, ca2 = vi[3] * sy - vi[4] * sx;
            vi[3] += sx;
            vi[4] += sy;
            vi[5] += sz;
            ai[0] += cl0;
            ai[1] += cl1;
            ai[2] += cl2;
            ai[3] += ca0;
            ai[4] += ca1;
            ai[5] += ca2;
        }} else {{
            /* v x (S dq, 0) = (v_a x S dq, 0) */
            const {r} cl0 = vi[4] * sz - vi[5] * sy, cl1 = vi[5] * sx - vi[3] * sz, cl2 = vi[3] * sy - vi[4] * sx;
            vi[0] += sx;
            vi[1] += sy;
            vi[2] += sz;
            ai[0] += cl0;
            ai[1] += cl1;
            ai[2] += cl2;
        }}
        /* f = I a + v x* I v, with v x* (f, n) = (v_a x f, v_a x n + v_l x f) */
        {N}_inertia_times(i, ai, f[i]);
        {N}_inertia_times(i, vi, h);
        f[i][0] += vi[4] * h[2] - vi[5] * h[1];
        f[i][1] += vi[5] * h[0] - vi[3] * h[2];
        f[i][2] += vi[3] * h[1] - vi[4] * h[0];
        f[i][3] = f[i][3] + (vi[4] * h[5] - vi[5] * h[4]) + (vi[1] * h[2] - vi[2] * h[1]);
        f[i][4] = f[i][4] + (vi[5] * h[3] - vi[3] * h[5]) + (vi[2] * h[0] - vi[0] * h[2]);
        f[i][5] = f[i][5] + (vi[3] * h[4] - vi[4] * h[3]) + (vi[0] * h[1] - vi[1] * h[0]);
    }}
    {N}_rnea_backward(X, f, cq);
}}

/* I^c_parent += ^parentX_i^* I^c_i ^iX_parent for composite inertias (m, h, I_O):
   h' = R h + m p, I' = R I R^T + (2 h_r.p + m |p|^2) 1 - h_r p^T - p h_r^T - m p p^T, h_r = R h */
static void {N}_add_composite(const {r} X[12], const {r} c[13], {r} cp[13])
{{
    const {r} m = c[0];
    const {r} h[3] = {{X[0] * c[1] + X[1] * c[2] + X[2] * c[3], X[3] * c[1] + X[4] * c[2] + X[5] * c[3],
                      X[6] * c[1] + X[7] * c[2] + X[8] * c[3]}};
    const {r} *p = X + 9;
    {r} diag;
    int r, k;
    cp[0] += m;
    cp[1] += h[0] + m * p[0];
    cp[2] += h[1] + m * p[1];
    cp[3] += h[2] + m * p[2];
    diag = R(2.0) * (h[0] * p[0] + h[1] * p[1] + h[2] * p[2]) + m * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (r = 0; r < 3; ++r) {{
        const {r} t0 = X[3 * r] * c[4] + X[3 * r + 1] * c[7] + X[3 * r + 2] * c[10];
        const {r} t1 = X[3 * r] * c[5] + X[3 * r + 1] * c[8] + X[3 * r + 2] * c[11];
        const {r} t2 = X[3 * r] * c[6] + X[3 * r + 1] * c[9] + X[3 * r + 2] * c[12];
        for (k = 0; k < 3; ++k) {{
            const {r} rir = t0 * X[3 * k] + t1 * X[3 * k + 1] + t2 * X[3 * k + 2];
            const {r} extra = (r == k ? diag : R(0.0)) - h[r] * p[k] - p[r] * h[k] - m * p[r] * p[k];
            cp[4 + 3 * r + k] += rir + extra;
        }}
    }}
}}

/* M(q) by the composite-rigid-body algorithm (Featherstone Table 6.2), armature on the diagonal */
static void {N}_crba({r} X[N][12], {r} M[N][N])
{{
    {r} ic[N][13];
    int i, j, r, k;
    for (i = 0; i < N; ++i) {{
        const {r} m = {N}_mass[i];
        const {r} *c = {N}_com[i];
        const {r} cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        ic[i][0] = m;
        ic[i][1] = m * c[0];
        ic[i][2] = m * c[1];
        ic[i][3] = m * c[2];
        for (r = 0; r < 3; ++r)
            for (k = 0; k < 3; ++k)  /* parallel axes: I_O = I_c + m (|c|^2 1 - c c^T) */
                ic[i][4 + 3 * r + k] = {N}_inertia[i][3 * r + k] + m * ((r == k ? cc : R(0.0)) - c[r] * c[k]);
    }}
    for (i = N - 1; i >= 0; --i) {{
        const {r} *a = {N}_axis[i], *c = ic[i];
        {r} F[6], Fp[6];
        if ({N}_revolute[i]) {{  /* F = I^c_i S_i */
            F[0] = a[1] * c[3] - a[2] * c[2];
            F[1] = a[2] * c[1] - a[0] * c[3];
            F[2] = a[0] * c[2] - a[1] * c[1];
            F[3] = c[4] * a[0] + c[5] * a[1] + c[6] * a[2];
            F[4] = c[7] * a[0] + c[8] * a[1] + c[9] * a[2];
            F[5] = c[10] * a[0] + c[11] * a[1] + c[12] * a[2];
        }} else {{
            F[0] = c[0] * a[0];
            F[1] = c[0] * a[1];
            F[2] = c[0] * a[2];
            F[3] = c[2] * a[2] - c[3] * a[1];
            F[4] = c[3] * a[0] - c[1] * a[2];
            F[5] = c[1] * a[1] - c[2] * a[0];
        }}
        M[i][i] = {N}_project(i, F) + {N}_armature[i];
        for (j = i; {N}_parent[j] >= 0; ) {{
            rb_force_to_parent(X[j], F, Fp);
            for (k = 0; k < 6; ++k)
                F[k] = Fp[k];
            j = {N}_parent[j];
            M[i][j] = {N}_project(j, F);
            M[j][i] = M[i][j];
        }}
        if ({N}_parent[i] >= 0)
            {N}_add_composite(X[i], ic[i], ic[{N}_parent[i]]);
    }}
}}

/* M(q) by CRBA, the bias cq = C(q, dq) dq{' + friction' if tanh else ''} and G(q) by RNEA (eq. 9) */
static void {N}_terms(const {r} q[N], const {r} dq[N], {r} M[N][N], {r} cq[N], {r} g[N])
{{
    {r} X[N][12];
{"    int i;" + chr(10) if tanh else ""}    {N}_placements(q, X);
    {N}_crba(X, M);
    {N}_rnea_bias(X, dq, cq);
{friction}    {N}_rnea_gravity(X, g);
}}
"""
    return helpers + terms + gravity


#: how a robot's dynamics are written: "straight" (unrolled, constants folded; the default) or
#: "tables" (loops over the packed model's tables: smaller code, slower; see docs/export-c.md)
CODE_STYLES = ("straight", "tables")


def _straight(arm, t: Target, name: str, real: str, cos: str, sin: str, tanh: str, terms: bool, gravity: bool) -> str:
    from .straight_c import gravity_body, terms_body

    text = ""
    if terms:
        text += f"""
/* M(q) by CRBA, the bias cq = C(q, dq) dq{' + friction' if has_friction(arm) else ''} and G(q) by RNEA (eq. 9),
   unrolled over the tree with the model's constants folded in */
static void {name}_terms(const {real} q[N], const {real} dq[N], {real} M[N][N], {real} cq[N], {real} g[N])
{{
{terms_body(arm, t, real, cos, sin, tanh)}
}}
"""
    if gravity:
        text += f"""
/* G(q) alone (eq. 9), by RNEA */
static void {name}_gravity(const {real} q[N], {real} g[N])
{{
{gravity_body(arm, t, real, cos, sin)}
}}
"""
    return text


def law_model(arm, t: Target, full: bool, code: str = "straight") -> str:
    """The nominal model's ``nom_terms`` (if ``full``) and ``nom_gravity`` in the law's precision."""
    assert not has_friction(arm), "a nominal model has no friction (RobotArm.nominal)"
    if code == "straight":
        return f"/* {arm.name}: {arm.n} joints {', '.join(arm.joint_names)} */" + _straight(
            arm, t, "nom", "real", "fx_cos", "fx_sin", "", full, True)
    return (tables(arm, "nom", t) + "\n" + _spatial("real")
            + functions("nom", "real", "fx_cos", "fx_sin", None, with_terms=full))


def plant_model(arm, t: Target, code: str = "straight") -> str:
    """The true plant in double: its terms (friction included) and ``plant_forward(q, dq, f, ddq)``:
    q̈ = M(q)^-1 (f - C q̇ - τ_f - G) by a Cholesky factorisation of M from CRBA (the simulator
    uses ABA: the same q̈ to rounding)."""
    fr = has_friction(arm)
    if code == "straight":
        terms = f"/* {arm.name}: {arm.n} joints {', '.join(arm.joint_names)} */" + _straight(
            arm, Target("double", t.prefix), "plant", "double", "cos", "sin", "tanh", True, False)
    else:
        terms = (tables(arm, "plant", t, real="double") + "\n" + _spatial("double")
                 + functions("plant", "double", "cos", "sin", "tanh" if fr else None, with_gravity=False))
    return terms + """
/* ddq = M(q)^-1 (f - C(q, dq) dq - G(q)), eq. (9), by Cholesky M = L L^T; 0 if M is not
   positive definite */
static int plant_forward(const double q[N], const double dq[N], const double f[N], double ddq[N])
{
    double M[N][N], L[N][N], cq[N], g[N];
    int i, j, k;
    plant_terms(q, dq, M, cq, g);
    for (i = 0; i < N; ++i)
        for (j = 0; j <= i; ++j) {
            double acc = M[i][j];
            for (k = 0; k < j; ++k)
                acc -= L[i][k] * L[j][k];
            if (i == j) {
                if (!(acc > 0.0))
                    return 0;
                L[i][i] = sqrt(acc);
            } else
                L[i][j] = acc / L[j][j];
        }
    for (i = 0; i < N; ++i) {
        double acc = f[i] - cq[i] - g[i];
        for (k = 0; k < i; ++k)
            acc -= L[i][k] * ddq[k];
        ddq[i] = acc / L[i][i];
    }
    for (i = N - 1; i >= 0; --i) {
        double acc = ddq[i];
        for (k = i + 1; k < N; ++k)
            acc -= L[k][i] * ddq[k];
        ddq[i] = acc / L[i][i];
    }
    return 1;
}
"""


__all__ = ["is_robot", "tables", "functions", "law_model", "plant_model", "has_friction", "CODE_STYLES"]

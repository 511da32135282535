r"""Compiled rigid-body dynamics of a fixed-base arm over the packed ``par`` of
:mod:`fxsmc.plants.robot_model`: RNEA, CRBA and ABA (Featherstone, *Rigid Body Dynamics
Algorithms*, 2008, Tables 5.1, 6.2 and 7.1), in the local joint frames, as Pinocchio does.

Spatial vectors are (linear, angular) pairs at the joint-frame origin. Joint i with parent λ(i)
has the placement ^λX_i(q) = (R, p): the fixed placement times the joint's own motion (rotation
about its axis a for a revolute joint, translation along a for a prismatic one); its motion
subspace is S = (0, a) or (a, 0). The equation of motion, eq. (9), is

.. math::  M(q)\ddot q + C(q,\dot q)\dot q + G(q) + \tau_f(\dot q) = \tau,
   \qquad \tau_{f,i} = f_{v,i}\dot q_i + f_{c,i}\tanh(\dot q_i/\varepsilon),

where M includes the armature on its diagonal and τ_f is the friction of the true plant
(zero in a nominal model). :func:`robot_terms` returns τ_f inside the bias ``cq`` so that
``M q̈ + cq + g = τ`` holds for every plant.

One compiled kernel serves every robot: n, the tree and the inertias are all read from ``par``.
The kernels never allocate; their scratch is a 1-D float64 ``work`` of
:func:`robot_workspace_size` entries, laid out per joint as declared in
:data:`fxsmc.plants.spatial.WORK`.

Only the small spatial-vector helpers are inlined at Numba's level; the passes (placements,
RNEA, CRBA, the inertia transforms) are compiled once each and called: measured on the Panda,
that halves the first compile (18 s to 11 s) at the same or better speed per call.
"""

import math

from .._jit import inline_kernel, kernel
from .robot_model import (
    H_EPS, H_GRAVITY, H_N, HEADER_SIZE, J_ARMATURE, J_AXIS, J_COM, J_FC, J_FV, J_INERTIA, J_MASS, J_PARENT, J_ROT,
    J_TRANS, J_TYPE,
    JOINT_STRIDE, REVOLUTE,
)
from .spatial import (
    W_A, W_C, W_D, W_F, W_IA, W_IC, W_ROT, W_TRANS, W_U, W_UU, W_V, WORK, WORK_STRIDE, _add_articulated_to_parent,
    _add_composite_to_parent, _body_inertia_matrix, _body_inertia_times, _cross, _force_to_parent,
    _motion_to_child, _rot, robot_workspace_size,
)


@kernel
def _placements(par, q, work):
    """^λX_i(q) = placement · joint motion, for every joint, into ``work``."""
    n = int(par[H_N])
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_STRIDE
        w = i * WORK_STRIDE
        ax, ay, az = par[b + J_AXIS], par[b + J_AXIS + 1], par[b + J_AXIS + 2]
        r = b + J_ROT
        if par[b + J_TYPE] == REVOLUTE:
            # Rodrigues: R_j = c 1 + s [a]x + (1 - c) a a^T
            c, s = math.cos(q[i]), math.sin(q[i])
            t = 1.0 - c
            j00, j01, j02 = t * ax * ax + c, t * ax * ay - s * az, t * ax * az + s * ay
            j10, j11, j12 = t * ax * ay + s * az, t * ay * ay + c, t * ay * az - s * ax
            j20, j21, j22 = t * ax * az - s * ay, t * ay * az + s * ax, t * az * az + c
            for row in range(3):
                p0, p1, p2 = par[r + 3 * row], par[r + 3 * row + 1], par[r + 3 * row + 2]
                work[w + W_ROT + 3 * row] = p0 * j00 + p1 * j10 + p2 * j20
                work[w + W_ROT + 3 * row + 1] = p0 * j01 + p1 * j11 + p2 * j21
                work[w + W_ROT + 3 * row + 2] = p0 * j02 + p1 * j12 + p2 * j22
            for k in range(3):
                work[w + W_TRANS + k] = par[b + J_TRANS + k]
        else:
            for k in range(9):
                work[w + W_ROT + k] = par[r + k]
            tx, ty, tz = _rot(par, r, ax * q[i], ay * q[i], az * q[i])
            work[w + W_TRANS] = par[b + J_TRANS] + tx
            work[w + W_TRANS + 1] = par[b + J_TRANS + 1] + ty
            work[w + W_TRANS + 2] = par[b + J_TRANS + 2] + tz

@inline_kernel
def _friction(par, b, dqi):
    """τ_f,i = fv q̇ + fc tanh(q̇/ε): viscous plus smoothed Coulomb friction."""
    return par[b + J_FV] * dqi + par[b + J_FC] * math.tanh(dqi / par[H_EPS])

@kernel
def _rnea(par, dq, v_scale, ddq, a_scale, g_scale, tau, work):
    """τ = RNEA(q, v_scale q̇, a_scale q̈) with gravity times g_scale, armature included,
    friction not; placements must be in ``work`` (Featherstone Table 5.1)."""
    n = int(par[H_N])
    gx, gy, gz = -g_scale * par[H_GRAVITY], -g_scale * par[H_GRAVITY + 1], -g_scale * par[H_GRAVITY + 2]
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_STRIDE
        w = i * WORK_STRIDE
        parent = int(par[b + J_PARENT])
        if parent < 0:  # the base moves with -g: gravity as a fictitious acceleration
            vl0, vl1, vl2, va0, va1, va2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            al0, al1, al2, aa0, aa1, aa2 = _motion_to_child(work, w, gx, gy, gz, 0.0, 0.0, 0.0)
        else:
            pw = parent * WORK_STRIDE
            vl0, vl1, vl2, va0, va1, va2 = _motion_to_child(work, w, work[pw + W_V], work[pw + W_V + 1], work[pw + W_V + 2],
                                                            work[pw + W_V + 3], work[pw + W_V + 4], work[pw + W_V + 5])
            al0, al1, al2, aa0, aa1, aa2 = _motion_to_child(work, w, work[pw + W_A], work[pw + W_A + 1], work[pw + W_A + 2],
                                                            work[pw + W_A + 3], work[pw + W_A + 4], work[pw + W_A + 5])
        ax, ay, az = par[b + J_AXIS], par[b + J_AXIS + 1], par[b + J_AXIS + 2]
        qd = v_scale * dq[i]
        qdd = a_scale * ddq[i]
        # v_i = X v_λ + S q̇_i;  a_i = X a_λ + S q̈_i + v_i × S q̇_i
        if par[b + J_TYPE] == REVOLUTE:
            # v × (0, a q̇) = (v_l × a q̇, v_a × a q̇), taken with v_λ's part: S × S = 0
            cl0, cl1, cl2 = _cross(vl0, vl1, vl2, ax * qd, ay * qd, az * qd)
            ca0, ca1, ca2 = _cross(va0, va1, va2, ax * qd, ay * qd, az * qd)
            va0, va1, va2 = va0 + ax * qd, va1 + ay * qd, va2 + az * qd
            al0, al1, al2 = al0 + cl0, al1 + cl1, al2 + cl2
            aa0, aa1, aa2 = aa0 + ax * qdd + ca0, aa1 + ay * qdd + ca1, aa2 + az * qdd + ca2
        else:
            # v × (a q̇, 0) = (v_a × a q̇, 0)
            cl0, cl1, cl2 = _cross(va0, va1, va2, ax * qd, ay * qd, az * qd)
            vl0, vl1, vl2 = vl0 + ax * qd, vl1 + ay * qd, vl2 + az * qd
            al0, al1, al2 = al0 + ax * qdd + cl0, al1 + ay * qdd + cl1, al2 + az * qdd + cl2
        work[w + W_V], work[w + W_V + 1], work[w + W_V + 2] = vl0, vl1, vl2
        work[w + W_V + 3], work[w + W_V + 4], work[w + W_V + 5] = va0, va1, va2
        work[w + W_A], work[w + W_A + 1], work[w + W_A + 2] = al0, al1, al2
        work[w + W_A + 3], work[w + W_A + 4], work[w + W_A + 5] = aa0, aa1, aa2
        # f_i = I a_i + v_i ×* I v_i, with v ×* (f, n) = (v_a × f, v_a × n + v_l × f)
        f0, f1, f2, n0, n1, n2 = _body_inertia_times(par, b, al0, al1, al2, aa0, aa1, aa2)
        h0, h1, h2, k0, k1, k2 = _body_inertia_times(par, b, vl0, vl1, vl2, va0, va1, va2)
        x0, x1, x2 = _cross(va0, va1, va2, h0, h1, h2)
        y0, y1, y2 = _cross(va0, va1, va2, k0, k1, k2)
        z0, z1, z2 = _cross(vl0, vl1, vl2, h0, h1, h2)
        work[w + W_F], work[w + W_F + 1], work[w + W_F + 2] = f0 + x0, f1 + x1, f2 + x2
        work[w + W_F + 3], work[w + W_F + 4], work[w + W_F + 5] = n0 + y0 + z0, n1 + y1 + z1, n2 + y2 + z2
    for i in range(n - 1, -1, -1):
        b = HEADER_SIZE + i * JOINT_STRIDE
        w = i * WORK_STRIDE
        o = w + W_F if par[b + J_TYPE] != REVOLUTE else w + W_F + 3
        tau[i] = par[b + J_AXIS] * work[o] + par[b + J_AXIS + 1] * work[o + 1] + par[b + J_AXIS + 2] * work[o + 2]
        tau[i] += par[b + J_ARMATURE] * a_scale * ddq[i]
        parent = int(par[b + J_PARENT])
        if parent >= 0:
            _add_force_to_parent(work, w, w + W_F, parent * WORK_STRIDE + W_F)

@inline_kernel
def _add_force_to_parent(work, w, src, dst):
    """work[dst:dst+6] += the spatial force work[src:src+6] of joint frame w, moved to its parent."""
    f0, f1, f2, n0, n1, n2 = _force_to_parent(work, w, work[src], work[src + 1], work[src + 2], work[src + 3],
                                              work[src + 4], work[src + 5])
    work[dst] += f0
    work[dst + 1] += f1
    work[dst + 2] += f2
    work[dst + 3] += n0
    work[dst + 4] += n1
    work[dst + 5] += n2


@kernel
def _crba(par, M, work):
    """M(q) by the composite-rigid-body algorithm (Featherstone Table 6.2), armature on the
    diagonal; placements must be in ``work``. Composite inertias are kept as (m, h, I_O):
    mass, first moment and rotational inertia about the joint origin."""
    n = int(par[H_N])
    for i in range(n):  # joints on different branches of a tree do not couple: those entries are 0
        for j in range(n):
            M[i, j] = 0.0
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_STRIDE
        w = i * WORK_STRIDE + W_IC
        m = par[b + J_MASS]
        cx, cy, cz = par[b + J_COM], par[b + J_COM + 1], par[b + J_COM + 2]
        work[w] = m
        work[w + 1], work[w + 2], work[w + 3] = m * cx, m * cy, m * cz
        cc = cx * cx + cy * cy + cz * cz
        c = (cx, cy, cz)
        for r in range(3):
            for k in range(3):  # parallel axes: I_O = I_c + m (|c|^2 1 - c c^T)
                work[w + 4 + 3 * r + k] = par[b + J_INERTIA + 3 * r + k] + m * ((cc if r == k else 0.0) - c[r] * c[k])
    for i in range(n - 1, -1, -1):
        b = HEADER_SIZE + i * JOINT_STRIDE
        wi = i * WORK_STRIDE
        w = wi + W_IC
        ax, ay, az = par[b + J_AXIS], par[b + J_AXIS + 1], par[b + J_AXIS + 2]
        m = work[w]
        hx, hy, hz = work[w + 1], work[w + 2], work[w + 3]
        # F = I^c_i S_i
        if par[b + J_TYPE] == REVOLUTE:
            f0, f1, f2 = _cross(ax, ay, az, hx, hy, hz)
            n0, n1, n2 = _rot(work, w + 4, ax, ay, az)
        else:
            f0, f1, f2 = m * ax, m * ay, m * az
            n0, n1, n2 = _cross(hx, hy, hz, ax, ay, az)
        if par[b + J_TYPE] == REVOLUTE:
            M[i, i] = ax * n0 + ay * n1 + az * n2 + par[b + J_ARMATURE]
        else:
            M[i, i] = ax * f0 + ay * f1 + az * f2 + par[b + J_ARMATURE]
        j = i
        parent = int(par[b + J_PARENT])
        while int(par[HEADER_SIZE + j * JOINT_STRIDE + J_PARENT]) >= 0:
            f0, f1, f2, n0, n1, n2 = _force_to_parent(work, j * WORK_STRIDE, f0, f1, f2, n0, n1, n2)
            j = int(par[HEADER_SIZE + j * JOINT_STRIDE + J_PARENT])
            bj = HEADER_SIZE + j * JOINT_STRIDE
            if par[bj + J_TYPE] == REVOLUTE:
                mij = par[bj + J_AXIS] * n0 + par[bj + J_AXIS + 1] * n1 + par[bj + J_AXIS + 2] * n2
            else:
                mij = par[bj + J_AXIS] * f0 + par[bj + J_AXIS + 1] * f1 + par[bj + J_AXIS + 2] * f2
            M[i, j] = mij
            M[j, i] = mij
        if parent >= 0:
            _add_composite_to_parent(work, wi, parent * WORK_STRIDE + W_IC)

@kernel
def robot_terms(par, q, dq, M, cq, g, work):
    """M(q) by CRBA, the bias cq = C(q, q̇) q̇ + τ_f(q̇) and G(q) by RNEA (eq. 9).

    C q̇ is RNEA(q, q̇, 0) without gravity, which equals RNEA(q, q̇, 0) - G by linearity in
    the base acceleration and avoids the cancellation; τ_f is the friction of the true plant.
    """
    n = int(par[H_N])
    _placements(par, q, work)
    _crba(par, M, work)
    _rnea(par, dq, 1.0, dq, 0.0, 0.0, cq, work)
    for i in range(n):
        cq[i] += _friction(par, HEADER_SIZE + i * JOINT_STRIDE, dq[i])
    _rnea(par, dq, 0.0, dq, 0.0, 1.0, g, work)


@kernel
def robot_mass_matrix(par, q, M, work):
    """M(q) alone, by CRBA (armature included)."""
    _placements(par, q, work)
    _crba(par, M, work)


@kernel
def robot_inverse(par, q, dq, ddq, tau, work):
    """τ = M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_f(q̇) by RNEA (eq. 9)."""
    n = int(par[H_N])
    _placements(par, q, work)
    _rnea(par, dq, 1.0, ddq, 1.0, 1.0, tau, work)
    for i in range(n):
        tau[i] += _friction(par, HEADER_SIZE + i * JOINT_STRIDE, dq[i])


@kernel
def robot_forward(par, q, dq, f, ddq, work):
    """q̈ = M(q)^-1 (f - C(q, q̇) q̇ - G(q) - τ_f(q̇)) by the articulated-body algorithm
    (Featherstone Table 7.1), f = τ + τ_d. Returns False if a pivot D_i is not positive."""
    n = int(par[H_N])
    _placements(par, q, work)
    # pass 1: velocities, bias accelerations c_i, I^A_i = I_i, p^A_i = v_i ×* I_i v_i
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_STRIDE
        w = i * WORK_STRIDE
        parent = int(par[b + J_PARENT])
        if parent < 0:
            vl0, vl1, vl2, va0, va1, va2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        else:
            pw = parent * WORK_STRIDE
            vl0, vl1, vl2, va0, va1, va2 = _motion_to_child(work, w, work[pw + W_V], work[pw + W_V + 1], work[pw + W_V + 2],
                                                            work[pw + W_V + 3], work[pw + W_V + 4], work[pw + W_V + 5])
        ax, ay, az = par[b + J_AXIS] * dq[i], par[b + J_AXIS + 1] * dq[i], par[b + J_AXIS + 2] * dq[i]
        if par[b + J_TYPE] == REVOLUTE:
            cl0, cl1, cl2 = _cross(vl0, vl1, vl2, ax, ay, az)
            ca0, ca1, ca2 = _cross(va0, va1, va2, ax, ay, az)
            va0, va1, va2 = va0 + ax, va1 + ay, va2 + az
        else:
            cl0, cl1, cl2 = _cross(va0, va1, va2, ax, ay, az)
            ca0, ca1, ca2 = 0.0, 0.0, 0.0
            vl0, vl1, vl2 = vl0 + ax, vl1 + ay, vl2 + az
        work[w + W_V], work[w + W_V + 1], work[w + W_V + 2] = vl0, vl1, vl2
        work[w + W_V + 3], work[w + W_V + 4], work[w + W_V + 5] = va0, va1, va2
        work[w + W_C], work[w + W_C + 1], work[w + W_C + 2] = cl0, cl1, cl2
        work[w + W_C + 3], work[w + W_C + 4], work[w + W_C + 5] = ca0, ca1, ca2
        h0, h1, h2, k0, k1, k2 = _body_inertia_times(par, b, vl0, vl1, vl2, va0, va1, va2)
        x0, x1, x2 = _cross(va0, va1, va2, h0, h1, h2)
        y0, y1, y2 = _cross(va0, va1, va2, k0, k1, k2)
        z0, z1, z2 = _cross(vl0, vl1, vl2, h0, h1, h2)
        work[w + W_F], work[w + W_F + 1], work[w + W_F + 2] = x0, x1, x2
        work[w + W_F + 3], work[w + W_F + 4], work[w + W_F + 5] = y0 + z0, y1 + z1, y2 + z2
        _body_inertia_matrix(par, b, work, w + W_IA)
    # pass 2: articulated inertias and bias forces, leaves to root
    for i in range(n - 1, -1, -1):
        b = HEADER_SIZE + i * JOINT_STRIDE
        w = i * WORK_STRIDE
        ia = w + W_IA
        col = 3 if par[b + J_TYPE] == REVOLUTE else 0
        ax, ay, az = par[b + J_AXIS], par[b + J_AXIS + 1], par[b + J_AXIS + 2]
        for r in range(6):  # U = I^A S
            work[w + W_U + r] = work[ia + 6 * r + col] * ax + work[ia + 6 * r + col + 1] * ay + work[ia + 6 * r + col + 2] * az
        D = ax * work[w + W_U + col] + ay * work[w + W_U + col + 1] + az * work[w + W_U + col + 2] + par[b + J_ARMATURE]
        if not D > 0.0:
            return False
        sp = ax * work[w + W_F + col] + ay * work[w + W_F + col + 1] + az * work[w + W_F + col + 2]
        u = f[i] - _friction(par, b, dq[i]) - sp
        work[w + W_D] = D
        work[w + W_UU] = u
        parent = int(par[b + J_PARENT])
        if parent >= 0:
            # I^a = I^A - U U^T / D;  p^a = p^A + I^a c + U u / D
            for r in range(6):
                ur = work[w + W_U + r] / D
                for k in range(6):
                    work[ia + 6 * r + k] -= ur * work[w + W_U + k]
            uD = u / D
            for r in range(6):
                acc = work[w + W_F + r] + work[w + W_U + r] * uD
                for k in range(6):
                    acc += work[ia + 6 * r + k] * work[w + W_C + k]
                work[w + W_A + r] = acc  # p^a, kept in the acceleration slot until pass 3
            pw = parent * WORK_STRIDE
            _add_force_to_parent(work, w, w + W_A, pw + W_F)
            _add_articulated_to_parent(work, w, pw + W_IA)
    # pass 3: accelerations, root to leaves
    gx, gy, gz = -par[H_GRAVITY], -par[H_GRAVITY + 1], -par[H_GRAVITY + 2]
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_STRIDE
        w = i * WORK_STRIDE
        parent = int(par[b + J_PARENT])
        if parent < 0:
            al0, al1, al2, aa0, aa1, aa2 = _motion_to_child(work, w, gx, gy, gz, 0.0, 0.0, 0.0)
        else:
            pw = parent * WORK_STRIDE
            al0, al1, al2, aa0, aa1, aa2 = _motion_to_child(work, w, work[pw + W_A], work[pw + W_A + 1], work[pw + W_A + 2],
                                                            work[pw + W_A + 3], work[pw + W_A + 4], work[pw + W_A + 5])
        al0, al1, al2 = al0 + work[w + W_C], al1 + work[w + W_C + 1], al2 + work[w + W_C + 2]
        aa0, aa1, aa2 = aa0 + work[w + W_C + 3], aa1 + work[w + W_C + 4], aa2 + work[w + W_C + 5]
        U = w + W_U
        ua = (work[U] * al0 + work[U + 1] * al1 + work[U + 2] * al2
              + work[U + 3] * aa0 + work[U + 4] * aa1 + work[U + 5] * aa2)
        qdd = (work[w + W_UU] - ua) / work[w + W_D]
        ddq[i] = qdd
        ax, ay, az = par[b + J_AXIS] * qdd, par[b + J_AXIS + 1] * qdd, par[b + J_AXIS + 2] * qdd
        if par[b + J_TYPE] == REVOLUTE:
            aa0, aa1, aa2 = aa0 + ax, aa1 + ay, aa2 + az
        else:
            al0, al1, al2 = al0 + ax, al1 + ay, al2 + az
        work[w + W_A], work[w + W_A + 1], work[w + W_A + 2] = al0, al1, al2
        work[w + W_A + 3], work[w + W_A + 4], work[w + W_A + 5] = aa0, aa1, aa2
    return True


__all__ = ["robot_terms", "robot_mass_matrix", "robot_inverse", "robot_forward", "robot_workspace_size", "WORK", "WORK_STRIDE"]

"""Spatial algebra for the rigid-body kernels of :mod:`fxsmc.plants.rigid_body`: the per-joint
scratch layout ``WORK``, 3-vector and 3 x 3 helpers, motion and force transforms between a joint
and its parent, and the inertia transforms of CRBA and ABA.

Spatial vectors are (linear, angular) pairs at the joint-frame origin. ``work[w + W_ROT]`` and
``work[w + W_TRANS]`` hold joint i's placement ^λX_i(q) = (R, p), x_parent = R x_i + p.
"""

from __future__ import annotations

from .._jit import inline_kernel, kernel
from .._layout import Block, Blocks
from .robot_model import J_COM, J_INERTIA, J_MASS

#: per-joint scratch of the kernels
WORK = Blocks(
    Block("rotation", 9, "R of ^λX_i(q), row-major"),
    Block("translation", 3, "p of ^λX_i(q)"),
    Block("velocity", 6, "spatial velocity v_i"),
    Block("acceleration", 6, "spatial acceleration a_i"),
    Block("bias_acceleration", 6, "ABA: c_i = v_i × S_i q̇_i"),
    Block("force", 6, "RNEA: f_i; ABA: the articulated bias force p^A_i"),
    Block("articulated_inertia", 36, "ABA: I^A_i, 6 x 6 row-major"),
    Block("U", 6, "ABA: U_i = I^A_i S_i"),
    Block("D", 1, "ABA: D_i = S_i^T U_i + armature"),
    Block("u", 1, "ABA: u_i = τ_i - S_i^T p^A_i"),
    Block("composite_inertia", 13, "CRBA: mass, first moment h, rotational inertia about the joint origin"),
)
WORK_OFFSETS, WORK_STRIDE = WORK.offsets, WORK.size
W_ROT = WORK_OFFSETS["rotation"]
W_TRANS = WORK_OFFSETS["translation"]
W_V = WORK_OFFSETS["velocity"]
W_A = WORK_OFFSETS["acceleration"]
W_C = WORK_OFFSETS["bias_acceleration"]
W_F = WORK_OFFSETS["force"]
W_IA = WORK_OFFSETS["articulated_inertia"]
W_U = WORK_OFFSETS["U"]
W_D = WORK_OFFSETS["D"]
W_UU = WORK_OFFSETS["u"]
W_IC = WORK_OFFSETS["composite_inertia"]



def robot_workspace_size(n: int) -> int:
    """Length of the ``work`` array of the kernels for an n-joint arm."""
    return n * WORK_STRIDE


@inline_kernel
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@inline_kernel
def _rot(R, o, x, y, z):
    """R x for a row-major 3 x 3 at R[o:o+9]."""
    return (R[o] * x + R[o + 1] * y + R[o + 2] * z,
            R[o + 3] * x + R[o + 4] * y + R[o + 5] * z,
            R[o + 6] * x + R[o + 7] * y + R[o + 8] * z)


@inline_kernel
def _rot_t(R, o, x, y, z):
    """R^T x."""
    return (R[o] * x + R[o + 3] * y + R[o + 6] * z,
            R[o + 1] * x + R[o + 4] * y + R[o + 7] * z,
            R[o + 2] * x + R[o + 5] * y + R[o + 8] * z)

@inline_kernel
def _motion_to_child(work, w, lx, ly, lz, ax, ay, az):
    """^iX_λ m for a parent-frame motion m = (l, a): (R^T (l + a × p), R^T a)."""
    px, py, pz = work[w + W_TRANS], work[w + W_TRANS + 1], work[w + W_TRANS + 2]
    cx, cy, cz = _cross(ax, ay, az, px, py, pz)
    l0, l1, l2 = _rot_t(work, w + W_ROT, lx + cx, ly + cy, lz + cz)
    a0, a1, a2 = _rot_t(work, w + W_ROT, ax, ay, az)
    return l0, l1, l2, a0, a1, a2


@inline_kernel
def _force_to_parent(work, w, fx, fy, fz, nx, ny, nz):
    """^λX_i^* f for a child-frame force f = (f, n): (R f, R n + p × R f)."""
    f0, f1, f2 = _rot(work, w + W_ROT, fx, fy, fz)
    n0, n1, n2 = _rot(work, w + W_ROT, nx, ny, nz)
    c0, c1, c2 = _cross(work[w + W_TRANS], work[w + W_TRANS + 1], work[w + W_TRANS + 2], f0, f1, f2)
    return f0, f1, f2, n0 + c0, n1 + c1, n2 + c2


@inline_kernel
def _body_inertia_times(par, b, vx, vy, vz, wx, wy, wz):
    """I_i (v, ω) for the body of joint i: f = m (v + ω × c), n = I_c ω + c × f."""
    m = par[b + J_MASS]
    cx, cy, cz = par[b + J_COM], par[b + J_COM + 1], par[b + J_COM + 2]
    ux, uy, uz = _cross(wx, wy, wz, cx, cy, cz)
    fx, fy, fz = m * (vx + ux), m * (vy + uy), m * (vz + uz)
    ix, iy, iz = _rot(par, b + J_INERTIA, wx, wy, wz)
    kx, ky, kz = _cross(cx, cy, cz, fx, fy, fz)
    return fx, fy, fz, ix + kx, iy + ky, iz + kz

@kernel
def _add_composite_to_parent(work, wi, wp):
    """I^c_λ += ^λX_i^* I^c_i ^iX_λ for (m, h, I_O): h' = R h + m p and
    I' = R I R^T + (2 h_r·p + m|p|^2) 1 - h_r p^T - p h_r^T - m p p^T with h_r = R h."""
    w = wi + W_IC
    m = work[w]
    h0, h1, h2 = _rot(work, wi + W_ROT, work[w + 1], work[w + 2], work[w + 3])
    p0, p1, p2 = work[wi + W_TRANS], work[wi + W_TRANS + 1], work[wi + W_TRANS + 2]
    work[wp] += m
    work[wp + 1] += h0 + m * p0
    work[wp + 2] += h1 + m * p1
    work[wp + 3] += h2 + m * p2
    diag = 2.0 * (h0 * p0 + h1 * p1 + h2 * p2) + m * (p0 * p0 + p1 * p1 + p2 * p2)
    h = (h0, h1, h2)
    p = (p0, p1, p2)
    ro = wi + W_ROT
    for r in range(3):
        # row r of R I: (R I)[r, k] = Σ_l R[r, l] I[l, k]
        t0 = work[ro + 3 * r] * work[w + 4] + work[ro + 3 * r + 1] * work[w + 7] + work[ro + 3 * r + 2] * work[w + 10]
        t1 = work[ro + 3 * r] * work[w + 5] + work[ro + 3 * r + 1] * work[w + 8] + work[ro + 3 * r + 2] * work[w + 11]
        t2 = work[ro + 3 * r] * work[w + 6] + work[ro + 3 * r + 1] * work[w + 9] + work[ro + 3 * r + 2] * work[w + 12]
        for k in range(3):
            rir = t0 * work[ro + 3 * k] + t1 * work[ro + 3 * k + 1] + t2 * work[ro + 3 * k + 2]
            extra = (diag if r == k else 0.0) - h[r] * p[k] - p[r] * h[k] - m * p[r] * p[k]
            work[wp + 4 + 3 * r + k] += rir + extra

@kernel
def _body_inertia_matrix(par, b, work, o):
    """The 6 x 6 spatial inertia [[m 1, -[h]x], [[h]x, I_O]] of joint b's body into work[o:o+36]."""
    m = par[b + J_MASS]
    cx, cy, cz = par[b + J_COM], par[b + J_COM + 1], par[b + J_COM + 2]
    hx, hy, hz = m * cx, m * cy, m * cz
    cc = cx * cx + cy * cy + cz * cz
    c = (cx, cy, cz)
    for r in range(6):
        for k in range(6):
            work[o + 6 * r + k] = 0.0
    for r in range(3):
        work[o + 7 * r] = m
        for k in range(3):
            work[o + 6 * (r + 3) + k + 3] = par[b + J_INERTIA + 3 * r + k] + m * ((cc if r == k else 0.0) - c[r] * c[k])
    # [h]x = [[0, -hz, hy], [hz, 0, -hx], [-hy, hx, 0]] in the lower-left block, its transpose upper-right
    work[o + 6 * 3 + 1], work[o + 6 * 3 + 2] = -hz, hy
    work[o + 6 * 4 + 0], work[o + 6 * 4 + 2] = hz, -hx
    work[o + 6 * 5 + 0], work[o + 6 * 5 + 1] = -hy, hx
    work[o + 0 * 6 + 4], work[o + 0 * 6 + 5] = hz, -hy
    work[o + 1 * 6 + 3], work[o + 1 * 6 + 5] = -hz, hx
    work[o + 2 * 6 + 3], work[o + 2 * 6 + 4] = hy, -hx


@kernel
def _add_articulated_to_parent(work, w, op):
    """I^A_λ += ^iX_λ^T I^a_i ^iX_λ for a 6 x 6 [[A, B], [B^T, C]] in the child frame:
    rotate each block (R · R^T), then shift by P = [p]x: A' = A, B' = B - A P,
    C' = C + P B - B^T P - P A P."""
    ia = w + W_IA
    ro = w + W_ROT
    A = _rot_block(work, ro, ia, 0, 0)
    B = _rot_block(work, ro, ia, 0, 3)
    C = _rot_block(work, ro, ia, 3, 3)
    px, py, pz = work[w + W_TRANS], work[w + W_TRANS + 1], work[w + W_TRANS + 2]
    # rows of P: P[r] = (p x e_k) components
    P = (0.0, -pz, py, pz, 0.0, -px, -py, px, 0.0)
    AP = _mul3(A, P)
    PB = _mul3(P, B)
    PAP = _mul3(P, AP)
    for r in range(3):
        for k in range(3):
            a = A[3 * r + k]
            bb = B[3 * r + k] - AP[3 * r + k]
            # (B^T P)[r, k] = Σ_l B[l, r] P[l, k]
            btp = B[r] * P[k] + B[3 + r] * P[3 + k] + B[6 + r] * P[6 + k]
            cc = C[3 * r + k] + PB[3 * r + k] - btp - PAP[3 * r + k]
            work[op + 6 * r + k] += a
            work[op + 6 * r + k + 3] += bb
            work[op + 6 * (k + 3) + r] += bb
            work[op + 6 * (r + 3) + k + 3] += cc


@inline_kernel
def _rot_block(work, ro, ia, r0, c0):
    """R X R^T for the 3 x 3 block of the 6 x 6 at work[ia] starting at (r0, c0), as a 9-tuple."""
    # T = R X
    t00 = work[ro] * work[ia + 6 * r0 + c0] + work[ro + 1] * work[ia + 6 * (r0 + 1) + c0] + work[ro + 2] * work[ia + 6 * (r0 + 2) + c0]
    t01 = work[ro] * work[ia + 6 * r0 + c0 + 1] + work[ro + 1] * work[ia + 6 * (r0 + 1) + c0 + 1] + work[ro + 2] * work[ia + 6 * (r0 + 2) + c0 + 1]
    t02 = work[ro] * work[ia + 6 * r0 + c0 + 2] + work[ro + 1] * work[ia + 6 * (r0 + 1) + c0 + 2] + work[ro + 2] * work[ia + 6 * (r0 + 2) + c0 + 2]
    t10 = work[ro + 3] * work[ia + 6 * r0 + c0] + work[ro + 4] * work[ia + 6 * (r0 + 1) + c0] + work[ro + 5] * work[ia + 6 * (r0 + 2) + c0]
    t11 = work[ro + 3] * work[ia + 6 * r0 + c0 + 1] + work[ro + 4] * work[ia + 6 * (r0 + 1) + c0 + 1] + work[ro + 5] * work[ia + 6 * (r0 + 2) + c0 + 1]
    t12 = work[ro + 3] * work[ia + 6 * r0 + c0 + 2] + work[ro + 4] * work[ia + 6 * (r0 + 1) + c0 + 2] + work[ro + 5] * work[ia + 6 * (r0 + 2) + c0 + 2]
    t20 = work[ro + 6] * work[ia + 6 * r0 + c0] + work[ro + 7] * work[ia + 6 * (r0 + 1) + c0] + work[ro + 8] * work[ia + 6 * (r0 + 2) + c0]
    t21 = work[ro + 6] * work[ia + 6 * r0 + c0 + 1] + work[ro + 7] * work[ia + 6 * (r0 + 1) + c0 + 1] + work[ro + 8] * work[ia + 6 * (r0 + 2) + c0 + 1]
    t22 = work[ro + 6] * work[ia + 6 * r0 + c0 + 2] + work[ro + 7] * work[ia + 6 * (r0 + 1) + c0 + 2] + work[ro + 8] * work[ia + 6 * (r0 + 2) + c0 + 2]
    # (T R^T)[r, k] = Σ_l T[r, l] R[k, l]
    return (t00 * work[ro] + t01 * work[ro + 1] + t02 * work[ro + 2],
            t00 * work[ro + 3] + t01 * work[ro + 4] + t02 * work[ro + 5],
            t00 * work[ro + 6] + t01 * work[ro + 7] + t02 * work[ro + 8],
            t10 * work[ro] + t11 * work[ro + 1] + t12 * work[ro + 2],
            t10 * work[ro + 3] + t11 * work[ro + 4] + t12 * work[ro + 5],
            t10 * work[ro + 6] + t11 * work[ro + 7] + t12 * work[ro + 8],
            t20 * work[ro] + t21 * work[ro + 1] + t22 * work[ro + 2],
            t20 * work[ro + 3] + t21 * work[ro + 4] + t22 * work[ro + 5],
            t20 * work[ro + 6] + t21 * work[ro + 7] + t22 * work[ro + 8])


@inline_kernel
def _mul3(X, Y):
    """X Y for row-major 3 x 3 tuples."""
    return (X[0] * Y[0] + X[1] * Y[3] + X[2] * Y[6], X[0] * Y[1] + X[1] * Y[4] + X[2] * Y[7], X[0] * Y[2] + X[1] * Y[5] + X[2] * Y[8],
            X[3] * Y[0] + X[4] * Y[3] + X[5] * Y[6], X[3] * Y[1] + X[4] * Y[4] + X[5] * Y[7], X[3] * Y[2] + X[4] * Y[5] + X[5] * Y[8],
            X[6] * Y[0] + X[7] * Y[3] + X[8] * Y[6], X[6] * Y[1] + X[7] * Y[4] + X[8] * Y[7], X[6] * Y[2] + X[7] * Y[5] + X[8] * Y[8])

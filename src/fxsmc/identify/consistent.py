r"""Physically consistent body parameters by the log-Cholesky parametrisation.

A body's parameters θ = [m, h, I_O] (h = m c, I_O the rotational inertia about the frame origin)
are physically consistent exactly when its pseudo-inertia

.. math::  J = \begin{bmatrix} \Sigma & h \\ h^T & m \end{bmatrix},
           \qquad \Sigma = \tfrac12 \operatorname{tr}(I_O)\,\mathbf 1 - I_O

is positive definite (Wensing, Kim & Slotine 2017: mass > 0 and the inertia of a real density,
triangle inequalities included). Writing J = U Uᵀ with

.. math::  U = e^{\alpha}\begin{bmatrix} e^{d_1} & s_{12} & s_{13} & t_1 \\ 0 & e^{d_2} & s_{23} & t_2 \\
           0 & 0 & e^{d_3} & t_3 \\ 0 & 0 & 0 & 1 \end{bmatrix}

(Rucker & Wensing 2022) maps every ξ = (α, d1, d2, d3, s12, s23, s13, t1, t2, t3) ∈ R¹⁰ to a
consistent body and back, so an unconstrained least-squares solver searches consistent bodies only.
"""

from __future__ import annotations

import numpy as np


def pseudo_inertia(theta: np.ndarray) -> np.ndarray:
    """J (4 × 4) of one body's θ in Pinocchio's order [m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]."""
    m, h = theta[0], theta[1:4]
    I = np.array([[theta[4], theta[5], theta[7]], [theta[5], theta[6], theta[8]], [theta[7], theta[8], theta[9]]])
    J = np.empty((4, 4), dtype=np.result_type(theta, float))
    J[:3, :3] = 0.5 * np.trace(I) * np.eye(3) - I
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def theta_of(J: np.ndarray) -> np.ndarray:
    """θ of a pseudo-inertia J (the inverse of :func:`pseudo_inertia`)."""
    S = J[:3, :3]
    I = np.trace(S) * np.eye(3) - S
    return np.array([J[3, 3], J[0, 3], J[1, 3], J[2, 3], I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])


def is_consistent(theta: np.ndarray, tol: float = 0.0) -> bool:
    """Mass > 0 and pseudo-inertia positive definite (smallest eigenvalue above ``tol``)."""
    return bool(theta[0] > 0 and np.linalg.eigvalsh(pseudo_inertia(theta))[0] > tol)


def U_of(xi: np.ndarray) -> np.ndarray:
    a, d1, d2, d3, s12, s23, s13, t1, t2, t3 = xi
    return np.exp(a) * np.array([[np.exp(d1), s12, s13, t1], [0.0, np.exp(d2), s23, t2],
                                 [0.0, 0.0, np.exp(d3), t3], [0.0, 0.0, 0.0, 1.0]])


def theta_from_xi(xi: np.ndarray) -> np.ndarray:
    U = U_of(xi)
    return theta_of(U @ U.T)  # complex-safe: no conjugate


def theta_jacobian(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """θ(ξ) and dθ/dξ (10 × 10), exact by complex-step differentiation (θ is analytic in ξ)."""
    h = 1e-30
    Jac = np.empty((10, 10))
    for k in range(10):
        z = xi.astype(complex)
        z[k] += 1j * h
        Jac[:, k] = theta_from_xi(z).imag / h
    return theta_from_xi(xi), Jac


def xi_from_theta(theta: np.ndarray, floor: float = 1e-9) -> np.ndarray:
    """ξ of a body; a body that is not strictly consistent (a massless link, a point mass) is
    first lifted to the nearest one with eigenvalues of J at least ``floor`` times its scale."""
    J = pseudo_inertia(theta)
    w, V = np.linalg.eigh(J)
    scale = max(abs(w).max(), 1e-6)
    J = (V * np.maximum(w, floor * scale)) @ V.T
    # J = U U^T with U upper triangular: the Cholesky factor of the index-reversed matrix
    P = np.eye(4)[::-1]
    L = np.linalg.cholesky(P @ J @ P)
    U = P @ L @ P
    a = np.log(U[3, 3])
    U = U / U[3, 3]
    return np.array([a, np.log(U[0, 0]), np.log(U[1, 1]), np.log(U[2, 2]), U[0, 1], U[1, 2], U[0, 2],
                     U[0, 3], U[1, 3], U[2, 3]])


def log_distance(xi: np.ndarray, J0_inv_half: np.ndarray) -> np.ndarray:
    """The 10 independent entries of log(J0^-1/2 J J0^-1/2) (off-diagonal ones times √2), whose
    squared norm is the affine-invariant (Riemannian) distance² between J(ξ) and J0 (Lee, Wensing
    & Park 2019). It grows without bound as J approaches a singular body, so a pull toward J0 in
    this distance keeps the solution strictly inside the consistent set."""
    B = J0_inv_half @ U_of(xi)
    w, V = np.linalg.eigh(B @ B.T)
    L = (V * np.log(np.maximum(w, 1e-300))) @ V.T  # w > 0 but for rounding at a near-singular body
    iu = np.triu_indices(4)
    return L[iu] * np.where(iu[0] == iu[1], 1.0, np.sqrt(2.0))


def inverse_sqrt(J: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(J)
    return (V / np.sqrt(w)) @ V.T

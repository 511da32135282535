r"""Identification: weighted least squares on the base parameters, then a physically consistent fit.

1. Base structure (:mod:`.base`) of x = [θ, φ] (all bodies and friction; with ``payload``, the
   payload's 10 parameters on the last body and φ, the URDF's θ subtracted from τ).
2. Excitation: the column-scaled base regressor W_b of the training part must have full rank
   (relative singular values above ``excitation_tolerance``); else the error names the base
   parameters the log leaves unexcited, or (``rank_deficient = "regularize"``) they come from the URDF.
3. Weighted least squares: ordinary least squares gives each joint's residual deviation σ_i,
   then β̂ = argmin ‖G (W_b β - τ)‖ with G = diag(1/σ_i) per row, and cov β̂ = s² (W_bᵀG²W_b)⁻¹
   (s² the weighted residual variance): the standard deviations assume white torque noise.
4. Physically consistent parameters: over ξ (log-Cholesky, :mod:`.consistent`) and φ (f_v, f_c ≥ 0),
   ``scipy.optimize.least_squares`` minimises

   .. math:: \|R(K x(\xi, \varphi) - \hat\beta)\|^2 / s^2
             + \lambda \sum_j d(J_j(\xi_j), J_{0,j})^2 + \lambda \|\varphi\|^2

   with RᵀR = W_bᵀG²W_b (the data term of step 3, exactly, as a χ²), d the affine-invariant
   distance between pseudo-inertias (:func:`.consistent.log_distance`: a barrier at the boundary
   of the consistent set), J_0 the URDF's bodies (a small sphere for a payload) and
   λ = ``regularization``: it decides what the log leaves free and is negligible elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import ParameterError
from .base import BaseParameters, base_parameters, random_states
from .consistent import (inverse_sqrt, is_consistent, log_distance, pseudo_inertia, theta_from_xi, theta_jacobian,
                         xi_from_theta)
from .options import IdentifyOptions
from .preprocess import Samples
from .regressor import BODY_PARAMETERS, friction_regressor, inertial_parameters, inertial_regressor, parameter_names


class ExcitationError(ParameterError):
    """The log does not excite some base parameters; the message names them."""


@dataclass(frozen=True)
class Identification:
    """The result: θ (10 n, every body, payload included), φ (3 n: f_v, f_c, f_0 per joint),
    the base parameters β̂ with their covariance, and the fit's statistics."""

    theta: np.ndarray
    phi: np.ndarray
    theta_urdf: np.ndarray
    base: BaseParameters
    beta: np.ndarray
    beta_cov: np.ndarray
    x: np.ndarray  # the consistent parameters in the base structure's order
    information: np.ndarray  # Kᵀ cov(β̂)⁻¹ K: what the log tells about x (derived standard deviations)
    condition_number: float
    payload: np.ndarray | None  # the payload's 10 parameters on the last body, with options.payload
    unexcited: tuple[str, ...]
    options: IdentifyOptions
    armature: np.ndarray
    stats: dict = field(default_factory=dict)
    #: per base parameter: True where the log leaves it free (a direction of β with no data, whose
    #: variance is unbounded; ``rank_deficient = "regularize"`` only), so that β̂ there is the
    #: pseudo-inverse's arbitrary 0 and cov β̂ says nothing about it
    beta_undetermined: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.phi.size // 3

    @property
    def physically_consistent(self) -> bool:
        bodies = all(is_consistent(self.theta[10 * j : 10 * j + 10]) for j in range(self.n))
        payload = self.payload is None or is_consistent(self.payload)
        return bodies and payload and bool(np.all(self.phi.reshape(-1, 3)[:, :2] >= 0))

    def predict(self, model, samples: Samples) -> np.ndarray:
        """τ (N, n) of the identified model at ``samples`` (``model``: the URDF's structure)."""
        return predict(model, self.theta, self.phi, self.armature, self.options.friction_smoothing, samples)


def predict(model, theta, phi, armature, eps, samples: Samples) -> np.ndarray:
    Y = inertial_regressor(model, samples.q, samples.dq, samples.ddq)
    tau = Y @ theta + friction_regressor(samples.dq, eps) @ phi
    return tau.reshape(samples.q.shape) + armature * samples.ddq


def identify_samples(model, train: Samples, options: IdentifyOptions = IdentifyOptions(), *,
                     lower=None, upper=None, velocity=None, max_evaluations: int = 400) -> Identification:
    """Identify the model of ``model`` (a Pinocchio model: the URDF's structure and θ_0) from
    ``train``; ``lower``, ``upper``, ``velocity`` bound the random states of the structure.

    BLAS runs single-threaded here: the matrices are long and thin (N n × ~60) or small, where
    threads gain little and contend much on a shared machine (measured: a 155 × 91 SVD takes
    4 ms on one thread, 75 ms with OpenBLAS's default threads on two loaded cores)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, "blas"):
        return _identify_samples(model, train, options, lower, upper, velocity, max_evaluations)


def _identify_samples(model, train, options, lower, upper, velocity, max_evaluations) -> Identification:
    from scipy.linalg import block_diag
    from scipy.optimize import least_squares

    n = model.nv
    eps = options.friction_smoothing
    armature = options.armature_for(n)
    theta0 = inertial_parameters(model)
    structure, cols, names = parameter_structure(model, options, lower, upper, velocity)
    p = len(names)
    W_full = np.hstack([inertial_regressor(model, train.q, train.dq, train.ddq), friction_regressor(train.dq, eps)])
    tau = (train.tau - armature * train.ddq).reshape(-1)
    if options.payload:
        tau = tau - W_full[:, : 10 * n] @ theta0
    W = W_full[:, cols][:, structure.independent]  # W_b: W x = W_b K x
    rows, nb = W.shape
    if rows <= nb:
        raise ParameterError(f"the training part has {len(train)} samples x {n} joints = {rows} equations for "
                             f"{nb} base parameters: log more samples (or lower test_fraction)")

    # 2. excitation of the base parameters by this log
    labels = structure.labels()
    colnorm = np.sqrt(np.einsum("ij,ij->j", W, W))
    dead = [labels[k] for k in np.flatnonzero(colnorm == 0)]
    unexcited = _unexcited(W.T @ W, options.excitation_tolerance, labels)
    if unexcited and options.rank_deficient == "error":
        raise ExcitationError(f"the log does not excite {len(unexcited)} of the {nb} base parameters, which cannot be "
                              f"identified from it: {'; '.join(unexcited[:12])}{' ...' if len(unexcited) > 12 else ''}"
                              f"{' (a joint that never moves leaves its friction unseen)' if dead else ''}; "
                              "log a richer motion (fxsmc excite), or set [identify] rank_deficient = \"regularize\" "
                              "to keep their URDF values")

    # 3. weighted least squares on the base parameters
    beta, beta_cov, sigma, s2, A, undetermined = weighted_least_squares(W, tau, n)
    w, V = np.linalg.eigh(A)
    R = np.sqrt(np.maximum(w, 0))[:, None] * V.T  # R^T R = A

    # 4. physically consistent parameters
    nbody = 1 if options.payload else n
    x0 = np.zeros(p)
    if not options.payload:
        x0[: 10 * n] = theta0
    D = _scales(theta0, n, nbody, options.payload)
    KD = structure.K * D[None, :]
    lam = options.regularization

    x_ls = x0 + D * np.linalg.lstsq(R @ KD, R @ (beta - structure.K @ x0), rcond=None)[0]
    fric_lo = np.tile([0.0, 0.0, -np.inf], n)
    start = np.concatenate([xi_from_theta(_body_start(x_ls, x0, j)) for j in range(nbody)]
                           + [np.maximum(x_ls[10 * nbody :], np.where(np.isfinite(fric_lo), 1e-12, -np.inf))])

    def unpack(z):
        parts = [theta_jacobian(z[10 * j : 10 * j + 10]) for j in range(nbody)]
        x = np.concatenate([th for th, _ in parts] + [z[10 * nbody :]])
        dxdz = block_diag(*[Jac for _, Jac in parts], np.eye(p - 10 * nbody))
        return x, dxdz

    # the data term, linear in x, as a chi-square (divided by s2); the pull toward the URDF: the
    # Riemannian distance of each body's pseudo-inertia to the URDF's, and a scaled Euclidean one
    # for friction
    Rs = R / np.sqrt(max(s2, 1e-300))
    M, c = Rs @ structure.K, Rs @ beta
    J0h = [inverse_sqrt(pseudo_inertia(_prior_body(x0, x_ls, j, options.payload))) for j in range(nbody)]
    sl = np.sqrt(lam)
    cache = {}

    def evaluate(z):
        key = z.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = unpack(z)
        return cache[key]

    def residual(z):
        pull = [log_distance(z[10 * j : 10 * j + 10], J0h[j]) for j in range(nbody)]
        return np.concatenate([M @ evaluate(z)[0] - c, sl * np.concatenate(pull), sl * z[10 * nbody :] / D[10 * nbody :]])

    def jacobian(z):
        top = M @ evaluate(z)[1]
        blocks = [_fd(lambda v, j=j: log_distance(v, J0h[j]), z[10 * j : 10 * j + 10]) for j in range(nbody)]
        return np.vstack([top, sl * block_diag(*blocks, np.diag(1.0 / D[10 * nbody :]))])

    lo = np.r_[np.full(10 * nbody, -np.inf), fric_lo]
    sol = least_squares(residual, start, jac=jacobian, bounds=(lo, np.full(lo.size, np.inf)), method="trf",
                        ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=max_evaluations)
    x = unpack(sol.x)[0]
    theta = theta0.copy()
    payload = None
    if options.payload:
        payload = x[:10]
        theta[10 * (n - 1) :] += payload
    else:
        theta = x[: 10 * n].copy()
    phi = x[10 * nbody :].copy()
    ev = np.linalg.eigvalsh(W.T @ W)
    cond = float(np.sqrt(ev[-1] / ev[0])) if ev[0] > 0 else float("inf")
    stats = dict(sigma=sigma.tolist(), weighted_residual_variance=s2, optimizer=dict(status=int(sol.status),
                 evaluations=int(sol.nfev), cost=float(sol.cost)), dead=dead)
    return Identification(theta=theta, phi=phi, theta_urdf=theta0, base=structure, beta=beta, beta_cov=beta_cov, x=x,
                          information=structure.K.T @ (A / max(s2, 1e-300)) @ structure.K,
                          condition_number=cond, payload=payload, unexcited=tuple(unexcited), options=options,
                          armature=armature, stats=stats, beta_undetermined=undetermined)


def parameter_structure(model, options: IdentifyOptions, lower=None, upper=None, velocity=None):
    """The base structure of the identified parameters x, the columns of [Y, Y_f] they take
    (all, or with ``options.payload`` the last body's and the friction), and their names.
    It depends only on the kinematics, so the identified URDF gives the same one."""
    n = model.nv
    names = parameter_names(n)
    lower = np.full(n, -np.pi) if lower is None else np.asarray(lower, float)
    upper = np.full(n, np.pi) if upper is None else np.asarray(upper, float)
    velocity = np.full(n, 2.0) if velocity is None else np.where(np.isfinite(velocity), velocity, 2.0)
    if options.payload:
        cols = np.r_[np.arange(10 * (n - 1), 10 * n), np.arange(10 * n, 13 * n)]
        names = [f"payload_{p}" for p in BODY_PARAMETERS] + names[10 * n :]
    else:
        cols = np.arange(13 * n)
    q, dq, ddq = random_states(lower, upper, velocity, max(40, 8 * n), options.seed)
    W = np.hstack([inertial_regressor(model, q, dq, ddq), friction_regressor(dq, options.friction_smoothing)])[:, cols]
    return base_parameters(W, names), cols, names


def weighted_least_squares(W: np.ndarray, tau: np.ndarray, n: int):
    """β̂, cov β̂, σ per joint, s², WᵀG²W and the undetermined parameters for the stacked W β = τ
    (rows sample-major, n joints): ordinary least squares for each joint's residual deviation σ_i,
    then rows weighted by 1/σ_i. A rank-deficient W is solved by the pseudo-inverse; a parameter
    with a component in its null space is undetermined (its variance is unbounded: the
    pseudo-inverse's 0 there is not a measurement).

    Both fits solve the normal equations of the column-scaled regressor from per-joint Gram
    matrices (one pass over the big matrix; the scaled condition number stays small, so squaring
    it costs no accuracy that matters), and the residuals are computed directly."""
    rows, nb = W.shape
    scale = np.linalg.norm(W, axis=0)
    scale[scale == 0] = 1.0
    Ws = (W / scale).reshape(-1, n, nb)
    ts = tau.reshape(-1, n)
    gram = np.stack([Ws[:, j].T @ Ws[:, j] for j in range(n)])  # per joint: W_jᵀ W_j
    rhs = np.stack([Ws[:, j].T @ ts[:, j] for j in range(n)])  # per joint: W_jᵀ τ_j
    flat = Ws.reshape(rows, nb)
    fitted = lambda y: (flat @ y).reshape(-1, n)  # noqa: E731

    def solve(weights):
        A = np.tensordot(weights, gram, axes=1)
        w, V = np.linalg.eigh(A)
        keep = w > w.max() * 1e-14
        inv = lambda b: (V[:, keep] / w[keep]) @ (V[:, keep].T @ b)  # noqa: E731
        y = inv(weights @ rhs)
        for _ in range(2):  # iterative refinement on the residual: the accuracy of a QR solve
            e = (ts - fitted(y)) * weights
            y = y + inv(flat.T @ e.reshape(-1))
        return y, A, w, V, keep

    dof = max(rows - nb, 1)
    y = solve(np.ones(n))[0]
    e = ts - fitted(y)
    sigma = np.sqrt(np.sum(e**2, axis=0) / (dof / n))
    sigma = np.maximum(sigma, 1e-12 * max(np.sqrt(np.mean(tau**2)), 1e-300))  # a noise-free log
    y, A, w, V, keep = solve(1.0 / sigma**2)
    e = (ts - fitted(y)) / sigma
    s2 = float(np.sum(e**2) / dof)
    beta = y / scale
    cov = ((V[:, keep] / w[keep]) @ V[:, keep].T) * s2 / np.outer(scale, scale)
    undetermined = np.linalg.norm(V[:, ~keep], axis=1) > 1e-8  # unit eigenvectors: a component, not rounding
    return beta, cov, sigma, s2, A * np.outer(scale, scale), undetermined  # W = W_s diag(scale)


def _unexcited(gram: np.ndarray, tol, labels) -> list[str]:
    """Base parameters the log leaves (numerically) unexcited: the columns that a pivoted QR of
    the column-scaled W_b puts after its numerical rank. Any B with BᵀB = W_bᵀW_b has the same
    pivoted R, so B is the Gram matrix's square root (small) rather than W_b (long)."""
    from scipy.linalg import qr

    d = np.sqrt(np.maximum(np.diag(gram), 0))
    d[d == 0] = 1.0
    w, V = np.linalg.eigh(gram / np.outer(d, d))
    B = np.sqrt(np.maximum(w, 0))[:, None] * V.T
    _, Rq, perm = qr(B, pivoting=True)
    r = np.abs(np.diag(Rq))
    rank = int(np.sum(r > tol * r[0])) if r.size and r[0] > 0 else 0
    return [labels[k] for k in sorted(perm[rank:])]


def _scales(theta0, n, nbody, payload) -> np.ndarray:
    """D: a typical size per parameter kind (kg, kg m, kg m^2; friction 1), from the URDF."""
    body = theta0.reshape(n, 10)
    m = max(np.abs(body[:, 0]).mean(), 1e-3)
    h = max(np.abs(body[:, 1:4]).max(), 1e-2 * m)
    inertia = max(np.abs(body[:, 4:]).max(), 1e-3 * m)
    one = np.r_[m, np.full(3, h), np.full(6, inertia)]
    return np.concatenate([np.tile(one, nbody), np.ones(3 * n)])


def _fd(f, v, h=1e-7) -> np.ndarray:
    """Central-difference Jacobian of a small function."""
    cols = []
    for k in range(v.size):
        e = np.zeros_like(v)
        e[k] = h
        cols.append((f(v + e) - f(v - e)) / (2 * h))
    return np.column_stack(cols)


def _prior_body(x0, x_ls, j, payload) -> np.ndarray:
    """The body the pull aims at: the URDF's (lifted to strictly consistent), or for a payload a
    solid sphere of the least-squares mass (at least 10 g) and radius 5 cm at its centre of mass."""
    if not payload:
        return theta_from_xi(xi_from_theta(x0[10 * j : 10 * j + 10]))
    th = x_ls[:10]
    m = max(th[0], 1e-2)
    c = th[1:4] / th[0] if th[0] > 1e-2 else np.zeros(3)
    i = 0.4 * m * 0.05**2
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    I = i * np.eye(3) - m * cx @ cx
    return np.array([m, *(m * c), I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])


def _body_start(x_ls, x0, j) -> np.ndarray:
    """A start for body j: the least-squares estimate if consistent, else the URDF's (or a small
    point-like body for a payload)."""
    th = x_ls[10 * j : 10 * j + 10]
    if is_consistent(th, 1e-12):
        return th
    ref = x0[10 * j : 10 * j + 10]
    if ref[0] > 0:
        return ref
    return np.array([max(th[0], 1e-2), 0, 0, 0, 1e-5, 0, 1e-5, 0, 0, 1e-5])


def body_properties(theta: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, centre of mass, rotational inertia about the centre of mass) of one body's θ."""
    m = float(theta[0])
    c = theta[1:4] / m if m > 0 else np.zeros(3)
    I = np.array([[theta[4], theta[5], theta[7]], [theta[5], theta[6], theta[8]], [theta[7], theta[8], theta[9]]])
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    return m, c, I + m * cx @ cx  # parallel axis: I_c = I_O - m [c]x^T [c]x


def smallest_pseudo_inertia_eigenvalue(theta: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(pseudo_inertia(theta))[0])

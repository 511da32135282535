r"""Base parameters: the independent combinations of θ that the torques determine.

Some columns of the stacked regressor are zero or linear combinations of others for every motion
(a body's mass and its parents' parameters regroup, a joint axis hides the inertia about it).
A QR decomposition with column pivoting of the regressor at random states, W P = Q [R1 R2],
finds them: the first r pivoted columns (r the numerical rank) are independent, the others
satisfy W_d = W_i R1⁻¹ R2, so that

.. math::  W x = W_i (x_i + R_1^{-1} R_2 x_d) = W_b \beta, \qquad \beta = K x,

with K = [I, R1⁻¹ R2] in the pivoted order: each base parameter β_k is one standard parameter
plus the dependent ones it groups (named in :attr:`BaseParameters.groups`). The structure is a
property of the robot, not of the log; whether a log excites every β is checked separately.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: relative pivot size below which a regressor column counts as dependent
RANK_TOLERANCE = 1e-9
#: a column whose norm is below this fraction of the largest is zero (no motion moves it)
ZERO_COLUMN = 1e-10
#: grouping coefficients below this are rounding noise of an exact zero
COEFFICIENT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class BaseParameters:
    """β = K x for the parameters x named ``names``; ``independent`` are the indices of x that
    the base parameters are built on (W_b = W[:, independent])."""

    names: tuple[str, ...]
    independent: np.ndarray
    K: np.ndarray

    @property
    def count(self) -> int:
        return self.independent.size

    def groups(self) -> list[dict[str, float]]:
        """For each β_k, the standard parameters it groups and their coefficients."""
        return [{self.names[j]: float(c) for j, c in enumerate(row) if c != 0.0} for row in self.K]

    def labels(self) -> list[str]:
        """β_k written out: ``Izz2 + 0.0625 m3 + ...``."""
        out = []
        for k, row in enumerate(self.K):
            lead = self.independent[k]
            terms = [self.names[lead]] + [f"{c:+.6g} {self.names[j]}" for j, c in enumerate(row) if c != 0 and j != lead]
            out.append(" ".join(terms))
        return out


def base_parameters(W: np.ndarray, names) -> BaseParameters:
    """The base-parameter structure of a regressor ``W`` sampled at random states."""
    from scipy.linalg import qr, solve_triangular

    scale = np.linalg.norm(W, axis=0)
    zero = scale <= ZERO_COLUMN * scale.max()  # rounding noise of a column that is zero for every motion
    W = np.where(zero[None, :], 0.0, W)
    scale[zero] = 1.0
    Q, R, perm = qr(W / scale, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    r = int(np.sum(d > RANK_TOLERANCE * d[0]))
    indep, dep = perm[:r], perm[r:]
    # in the scaled columns: W_d/s_d = W_i/s_i R1^-1 R2, hence x_i gains s_d/s_i (R1^-1 R2) x_d
    coef = solve_triangular(R[:r, :r], R[:r, r:]) * scale[dep][None, :] / scale[indep][:, None]
    coef[np.abs(coef) < COEFFICIENT_TOLERANCE] = 0.0
    order = np.argsort(indep)
    K = np.zeros((r, W.shape[1]))
    K[np.arange(r), indep] = 1.0
    K[:, dep] = coef
    return BaseParameters(names=tuple(names), independent=indep[order], K=K[order])


def random_states(lower, upper, velocity, count: int, seed: int = 0):
    """``count`` random (q, q̇, q̈) within the position limits (±π where none) and ±velocity."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(lower), lower, -np.pi)
    hi = np.where(np.isfinite(upper), upper, np.pi)
    n = lo.size
    q = rng.uniform(lo, hi, (count, n))
    dq = rng.uniform(-1, 1, (count, n)) * velocity
    ddq = rng.uniform(-1, 1, (count, n)) * 5.0
    return q, dq, ddq

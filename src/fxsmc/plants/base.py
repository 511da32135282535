"""The plant interface: what a manipulator model must provide to be simulated and controlled.

A plant is an immutable description of M(q), C(q, q̇) and G(q) of eq. (9). Models with a
compiled kernel (``kind`` > 0 in ``plants._dispatch``) run inside the compiled simulator;
the NumPy methods here are for analysis, tests and real-time use, and call the same kernel.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ._dispatch import plant_terms


class Plant(ABC):
    """An n-DOF rigid manipulator, M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + τ_d (eq. 9)."""

    #: code of the compiled dynamics kernel in :mod:`fxsmc.plants._dispatch`
    kind: ClassVar[int]
    #: number of joints
    n: int

    @abstractmethod
    def params(self) -> np.ndarray:
        """The model's parameters packed for its compiled kernel."""

    @abstractmethod
    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C(q, q̇) in the model's own factorisation (eq. 68 for the two-link arm)."""

    def terms(self, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M(q), C(q, q̇) q̇ and G(q) in one kernel call."""
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        M = np.empty((self.n, self.n))
        cq = np.empty(self.n)
        g = np.empty(self.n)
        plant_terms(self.kind, self.params(), q, dq, M, cq, g)
        return M, cq, g

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), symmetric positive definite."""
        return self.terms(q, np.zeros(self.n))[0]

    def coriolis(self, q, dq) -> np.ndarray:
        """The Coriolis/centrifugal vector C(q, q̇) q̇."""
        return self.terms(q, dq)[1]

    def gravity(self, q) -> np.ndarray:
        """G(q)."""
        return self.terms(q, np.zeros(self.n))[2]

    def forward_dynamics(self, q, dq, tau, tau_d=None) -> np.ndarray:
        """q̈ = M(q)^-1 (τ + τ_d - C(q, q̇) q̇ - G(q)), eq. (9)."""
        M, cq, g = self.terms(q, dq)
        rhs = np.asarray(tau, dtype=float) - cq - g
        if tau_d is not None:
            rhs = rhs + np.asarray(tau_d, dtype=float)
        return np.linalg.solve(M, rhs)

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ + G(q)."""
        M, cq, g = self.terms(q, dq)
        return M @ np.asarray(ddq, dtype=float) + cq + g

    def inverse_mass_eigenvalue_range(self, samples: int = 64) -> tuple[float, float]:
        """Extreme eigenvalues of M(q)^-1 over a grid of configurations: the m1, m2 of eq. (36)
        (read as eigenvalue bounds, NOTES.md item 6). The two-link M depends on q2 only; other
        models are sampled on a random set of configurations."""
        rng = np.random.default_rng(0)
        lo, hi = np.inf, -np.inf
        for _ in range(samples):
            q = rng.uniform(-np.pi, np.pi, self.n)
            ev = np.linalg.eigvalsh(np.linalg.inv(self.mass_matrix(q)))
            lo, hi = min(lo, ev[0]), max(hi, ev[-1])
        return float(lo), float(hi)

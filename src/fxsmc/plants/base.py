"""The plant interface: what a manipulator model must provide to be simulated and controlled.

A plant is an immutable description of M(q), C(q, q̇) and G(q) of eq. (9). The compiled core
sees it as a :class:`~fxsmc.plants._dispatch.PlantData` (kind code, packed parameters, terms
function); the NumPy methods here are for analysis, tests and real-time use, and call the same
kernels.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ._dispatch import PlantData, evaluate_builtin_terms, evaluate_forward, no_terms


class Plant(ABC):
    """An n-DOF rigid manipulator, M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + τ_d (eq. 9)."""

    #: kind code of the compiled dynamics (``fxsmc._kinds.PLANT_*``)
    kind: ClassVar[int]
    #: number of joints
    n: int

    @abstractmethod
    def params(self) -> np.ndarray:
        """The model's parameters packed for its compiled kernel."""

    def workspace_size(self) -> int:
        """Length of the scratch vector its kernels need (0: none)."""
        return 1

    def compiled(self) -> PlantData:
        """The plant as the compiled loop takes it."""
        return PlantData(self.kind, np.ascontiguousarray(self.params(), dtype=float), *no_terms())

    def terms_function(self):
        """``f(q, dq, M, cq, g, work)`` filling M, C q̇ and G in place: the allocation-free call
        behind :meth:`terms` (the real-time controller calls it every period)."""
        kind, par = self.kind, np.ascontiguousarray(self.params(), dtype=float)
        return lambda q, dq, M, cq, g, work: evaluate_builtin_terms(kind, par, q, dq, M, cq, g, work)

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C(q, q̇) in the model's own factorisation (eq. 68 for the two-link arm)."""
        raise NotImplementedError(f"{type(self).__name__} provides C(q, q̇) q̇ only (see coriolis)")

    def _vectors(self, *arrays):
        out = []
        for a in arrays:
            v = np.ascontiguousarray(a, dtype=float)
            if v.shape != (self.n,):
                raise ValueError(f"expected {self.n} joint values, got shape {v.shape}")
            out.append(v)
        return out

    def terms(self, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M(q), C(q, q̇) q̇ and G(q) in one kernel call."""
        q, dq = self._vectors(q, dq)
        M = np.empty((self.n, self.n))
        cq = np.empty(self.n)
        g = np.empty(self.n)
        self.terms_function()(q, dq, M, cq, g, np.zeros(max(self.workspace_size(), 1)))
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
        """q̈ = M(q)^-1 (τ + τ_d - C(q, q̇) q̇ - G(q)), eq. (9), by the kernel the loop runs."""
        q, dq, f = self._vectors(q, dq, tau)
        if tau_d is not None:
            f = f + self._vectors(tau_d)[0]
        ddq = np.empty(self.n)
        if not evaluate_forward(self.compiled(), q, dq, f.copy(), ddq, np.zeros(max(self.workspace_size(), 1))):
            raise np.linalg.LinAlgError("M(q) is not positive definite")
        return ddq

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ + G(q)."""
        M, cq, g = self.terms(q, dq)
        return M @ np.asarray(ddq, dtype=float) + cq + g

    def inverse_mass_eigenvalue_range(self, samples: int = 64) -> tuple[float, float]:
        """Extreme eigenvalues of M(q)^-1 over random configurations: the m1, m2 of eq. (36),
        read as eigenvalue bounds (docs/paper-notes.md, item 6)."""
        rng = np.random.default_rng(0)
        lo, hi = np.inf, -np.inf
        for _ in range(samples):
            q = rng.uniform(-np.pi, np.pi, self.n)
            ev = np.linalg.eigvalsh(np.linalg.inv(self.mass_matrix(q)))
            lo, hi = min(lo, ev[0]), max(hi, ev[-1])
        return float(lo), float(hi)

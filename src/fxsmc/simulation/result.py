"""The one result type of a simulation: sampled signals plus the metrics of every step."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .._io import atomic_write
from ..metrics import Metrics


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A closed-loop run. Arrays have one row per kept sample and one column per joint
    (``tau_parts`` has shape (3, samples, n)). ``metrics`` were taken on every sample of the
    run, not only on the kept ones."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_d: np.ndarray
    dq_d: np.ndarray
    s: np.ndarray
    tau: np.ndarray
    tau_parts: np.ndarray
    metrics: Metrics
    status: str = "ok"
    message: str = ""
    info: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.q.shape[1]

    @property
    def e(self) -> np.ndarray:
        """Position error e = q - q_d (eq. 10)."""
        return self.q - self.q_d

    @property
    def de(self) -> np.ndarray:
        """Velocity error ė = q̇ - q̇_d (eq. 10)."""
        return self.dq - self.dq_d

    @property
    def tau0(self) -> np.ndarray:
        return self.tau_parts[0]

    @property
    def tau1(self) -> np.ndarray:
        return self.tau_parts[1]

    @property
    def tau2(self) -> np.ndarray:
        return self.tau_parts[2]

    def decimate(self, every: int) -> "SimulationResult":
        """Every ``every``-th kept sample (metrics unchanged)."""
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        sl = slice(None, None, every)
        return dataclasses.replace(
            self, t=self.t[sl], q=self.q[sl], dq=self.dq[sl], q_d=self.q_d[sl], dq_d=self.dq_d[sl],
            s=self.s[sl], tau=self.tau[sl], tau_parts=self.tau_parts[:, sl],
        )

    def columns(self) -> tuple[list[str], np.ndarray]:
        """Header and data of ``trajectory.csv``: t, q_i, dq_i, qd_i, e_i, tau_i."""
        n = self.n
        names = ["t"]
        for prefix in ("q", "dq", "qd", "e", "tau"):
            names += [f"{prefix}{i + 1}" for i in range(n)]
        data = np.column_stack([self.t, self.q, self.dq, self.q_d, self.e, self.tau])
        return names, data

    def to_csv(self, path) -> None:
        names, data = self.columns()
        atomic_write(path, lambda fh: np.savetxt(fh, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g"))


class SimulationDiverged(RuntimeError):
    """A run stopped because its state left the admissible region; ``result`` keeps what it computed."""

    def __init__(self, message: str, result: SimulationResult):
        super().__init__(message)
        self.result = result

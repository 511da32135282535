"""The controller interface shared by FCFSMC and its baselines.

A controller is an immutable set of gains plus the nominal model it compensates with. Its
law runs as a compiled kernel (dispatched by ``kind``), so the same code computes the torque
inside the compiled simulator and in :meth:`Controller.compute` / :meth:`Controller.realtime`
for a real control loop.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._validation import ParameterError, check_choice, check_ordered
from ..plants import Plant, TwoLinkArm
from ._common import M0_NOMINAL, M0_SCALAR_MODE, workspace_shape

FCFSMC_KIND, FIXED_TSMC_KIND, SFSMC_KIND, NFTSMC_KIND, PD_GRAVITY_KIND, OPEN_LOOP_KIND = 1, 2, 3, 4, 5, 6

M0_OPTIONS = ("nominal", "scalar")


@dataclass(frozen=True)
class ControlOutput:
    """One evaluation of a law: the torque τ, its three parts, and the sliding variable s.

    The parts are the paper's decomposition of each law: τ0, τ1, τ2 of eq. (30) for FCFSMC and
    Fixed TSMC; -η, τ0, τ1 of eq. (71) for SFSMC; model, continuous and switching terms of
    eq. (72) for NFTSMC; G0, PD and 0 for PD + gravity.
    """

    tau: np.ndarray
    parts: np.ndarray  # shape (3, n)
    s: np.ndarray


class Controller(ABC):
    """Base of every control law. Subclasses are frozen dataclasses validated when built."""

    kind: ClassVar[int]
    #: the short name used in scenario files and the CLI
    name: ClassVar[str]
    model: Plant

    @property
    def n(self) -> int:
        return self.model.n

    @property
    @abstractmethod
    def is_continuous(self) -> bool:
        """Whether τ is a continuous function of the state (required by the adaptive integrator)."""

    @abstractmethod
    def _pack_law(self) -> list[float]:
        """The law's own parameters, after the common header."""

    def pack(self) -> np.ndarray:
        """All parameters as one float vector for the compiled kernel."""
        return np.asarray(self._m0_header() + list(self._pack_law()), dtype=float)

    def _m0_header(self) -> list[float]:
        """[M0 mode, scalar M0 of eq. (41)]. Laws with an ``M0`` option and bounds m1, m2 read
        them; the others (PD + gravity, open loop) always use the nominal model."""
        if getattr(self, "M0", "nominal") == "scalar":
            return [M0_SCALAR_MODE, 2.0 / (self.m1 + self.m2)]
        return [M0_NOMINAL, 0.0]

    def compute(self, t: float, q, dq, q_d, dq_d, ddq_d) -> ControlOutput:
        """Evaluate the law once (allocates; see :meth:`realtime` for a loop)."""
        rt = self.realtime()
        tau = rt(t, q, dq, q_d, dq_d, ddq_d)
        return ControlOutput(tau.copy(), rt.parts.copy(), rt.s.copy())

    def realtime(self) -> "RealtimeController":
        """A callable with preallocated buffers for use in a real control loop."""
        return RealtimeController(self)

    def _gain(self, name: str, eq: str) -> np.ndarray:
        from .._validation import positive_diagonal

        return positive_diagonal(name, getattr(self, name), self.n, eq)


class RealtimeController:
    """Evaluates a controller's compiled law without allocating: ``tau = rt(t, q, dq, qd, dqd, ddqd)``.

    The returned array and ``parts``/``s`` are overwritten by the next call.
    """

    def __init__(self, controller: Controller):
        from ._dispatch import controller_torque

        self._fn = controller_torque
        self.kind = controller.kind
        self.par = controller.pack()
        self.model_kind = controller.model.kind
        self.model_par = controller.model.params()
        n = controller.n
        self.n = n
        self.tau = np.zeros(n)
        self.parts = np.zeros((3, n))
        self.s = np.zeros(n)
        self._W = np.zeros(workspace_shape(n))
        self._buf = np.zeros((5, n))

    def __call__(self, t, q, dq, q_d, dq_d, ddq_d) -> np.ndarray:
        b = self._buf
        b[0], b[1], b[2], b[3], b[4] = q, dq, q_d, dq_d, ddq_d
        self._fn(self.kind, self.par, self.model_kind, self.model_par, float(t), b[0], b[1], b[2], b[3], b[4],
                 self.tau, self.parts, self.s, self._W)
        return self.tau


def check_bounds(m1: float, m2: float) -> float:
    """0 < m1 < m2 (eq. 36); returns γ = (m2 - m1)/(m2 + m1) of eq. (35)."""
    check_ordered("m1", m1, "m2", m2, "eq. 36")
    return (m2 - m1) / (m2 + m1)


def check_M0(value: str) -> str:
    return check_choice("M0", value, M0_OPTIONS, "eq. 41, NOTES.md item 7")


def default_model() -> TwoLinkArm:
    return TwoLinkArm.paper_nominal()


__all__ = ["Controller", "ControlOutput", "RealtimeController", "ParameterError"]

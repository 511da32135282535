"""The controller interface shared by FCFSMC, its baselines and a user's own law.

A controller is an immutable set of gains plus the nominal model it compensates with. Its law
is a compiled kernel of the signature in :mod:`fxsmc.plugins`, called through a function
pointer, so the same code computes the torque inside the compiled simulator and in
:meth:`Controller.compute` / :meth:`Controller.realtime` for a real control loop.

A law declares its packed data once: ``parameters`` (a :class:`~fxsmc._layout.Layout` of
scalars) and ``gain_rows`` (a :class:`~fxsmc._layout.Rows` of per-joint gains). Its kernel reads
``par[P.name]`` and ``gains[G.name, i]`` with ``P = parameters.index``, ``G = gain_rows.index``;
``parameter_values()`` and ``gain_values()`` give the values by name, and the packing checks
them against the declaration.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .._jit import inline_kernel
from .._layout import Layout, Rows
from .._validation import ParameterError, check_choice, check_ordered, positive_diagonal
from ..plants import Plant, TwoLinkArm
from ..plugins import IN, LAW_INPUT, LAW_OUTPUT, OUT, CompiledFunction, law_functions, law_scratch_shape

M0_OPTIONS = ("nominal", "scalar")


class LawData(NamedTuple):
    """A law as the compiled loop takes it."""

    par: np.ndarray  # float64[:], the law's ``parameters`` layout
    gains: np.ndarray  # float64[rows, n], the law's ``gain_rows``
    state: np.ndarray  # float64[state_size] (at least one slot), reset at the start of a run
    fn: CompiledFunction  # the kernel (a placeholder where ``split``)
    # the kernel in two parts around the model terms, where ``split`` (fxsmc.plugins.LawFunctions)
    begin: CompiledFunction
    finish: CompiledFunction
    split: bool


@inline_kernel
def with_state(law, state):
    """``law`` with its own state array (a batch run's)."""
    return LawData(law.par, law.gains, state, law.fn, law.begin, law.finish, law.split)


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


INF = float("inf")


class Range(NamedTuple):
    """The admissible range of a parameter that a law validates, low <(=) value <(=) high, and
    where the paper states it; declared once in the law's ``ranges``, read by the tuner
    (``fxsmc.tune.space``) and held to the law's validation by ``tests/test_controllers.py``."""

    low: float
    high: float
    low_open: bool
    high_open: bool
    where: str

    def text(self, name: str) -> str:
        lo = "" if self.low == -INF else f"{self.low:g} {'<' if self.low_open else '<='} "
        hi = "" if self.high == INF else f" {'<' if self.high_open else '<='} {self.high:g}"
        return f"{lo}{name}{hi} ({self.where})"

    def contains(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below


class SearchRange(NamedTuple):
    """The default search range of a tuned gain, [low, high] (a log scale if ``log``): declared in
    the law's ``search``, next to its ``ranges``, read by ``fxsmc tune``; each lies inside the
    admissible range (``tests/test_controllers.py``)."""

    low: float
    high: float
    log: bool = False


def positive(where: str) -> Range:
    return Range(0.0, INF, True, True, where)


def above_one(where: str) -> Range:
    return Range(1.0, INF, True, True, where)


class Controller(ABC):
    """Base of every control law. Subclasses are frozen dataclasses validated when built.

    A subclass sets ``name`` (its scenario/CLI name), ``kernel`` (a compiled law, see
    :mod:`fxsmc.plugins`), ``parameters`` and ``gain_rows``, and implements
    ``parameter_values`` / ``gain_values``. A law with memory sets ``state_size``.
    """

    #: the short name used in scenario files and the CLI
    name: ClassVar[str]
    #: the compiled law (a Numba dispatcher of the signature ``fxsmc.plugins.LAW_SIGNATURE``)
    kernel: ClassVar[Any]
    parameters: ClassVar[Layout] = Layout()
    gain_rows: ClassVar[Rows] = Rows()
    #: (begin, finish): the kernel split at its model terms (fxsmc.plugins.LawFunctions), or None
    split_kernels: ClassVar[Any] = None
    #: slots of persistent state the law keeps across control instants
    state_size: ClassVar[int] = 0
    #: the admissible ranges of the law's scalar parameters and gains, as it validates them
    ranges: ClassVar[dict[str, Range]] = {}
    #: the gains ``fxsmc tune`` searches by default, and over which ranges (empty: not tunable)
    search: ClassVar[dict[str, SearchRange]] = {}
    model: Plant

    @property
    def n(self) -> int:
        return self.model.n

    @property
    @abstractmethod
    def is_continuous(self) -> bool:
        """Whether τ is a continuous function of the state (required by the adaptive integrator)."""

    def parameter_values(self) -> dict[str, float]:
        """The law's scalar parameters by name (the keys of ``parameters``)."""
        return {}

    def gain_values(self) -> dict[str, np.ndarray]:
        """The law's per-joint gains by name (the rows of ``gain_rows``), each of length n."""
        return {}

    def uses_split(self) -> bool:
        """Whether the loop runs the split kernels (``split_kernels``) for this instance."""
        return self.split_kernels is not None

    def initial_state(self) -> np.ndarray:
        """The law's state at the start of a run (zeros by default)."""
        return np.zeros(self.state_size)

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """(par, gains): the parameters and gains packed by their declarations."""
        return self.parameters.pack(self.parameter_values()), self.gain_rows.pack(self.gain_values(), n=self.n)

    def compiled(self) -> LawData:
        """The law as the compiled loop takes it (a fresh state)."""
        par, gains = self.pack()
        state = np.zeros(max(self.state_size, 1))
        state[: self.state_size] = self.initial_state()
        # split only for a model with model terms (a robot): the parts compile only where they run
        use = self.uses_split() and self.model.compiled().has_model_terms
        kernel, split = type(self).kernel, self.split_kernels if use else None
        return LawData(par, gains, state, *(law_functions(kernel) if split is None else law_functions(kernel, *split)))

    def compute(self, t: float, q, dq, q_d, dq_d, ddq_d) -> ControlOutput:
        """Evaluate the law once from a fresh state (allocates; see :meth:`realtime` for a loop)."""
        rt = self.realtime()
        tau = rt(t, q, dq, q_d, dq_d, ddq_d)
        return ControlOutput(tau.copy(), rt.parts.copy(), rt.s.copy())

    def realtime(self) -> "RealtimeController":
        """A callable with preallocated buffers for use in a real control loop."""
        return RealtimeController(self)

    def _gain(self, name: str, eq: str) -> np.ndarray:
        return positive_diagonal(name, getattr(self, name), self.n, eq)

    def _m0_scalar(self) -> float:
        """The scalar of eq. (41) for the "scalar" M0 reading, 0 for the nominal M0(q)."""
        return 2.0 / (self.m1 + self.m2) if getattr(self, "M0", "nominal") == "scalar" else 0.0


class LawFailed(RuntimeError):
    """The law could not compute a torque (e.g. a singular nominal inertia matrix)."""


class RealtimeController:
    """Evaluates a controller's compiled law without allocating: ``tau = rt(t, q, dq, qd, dqd, ddqd)``.

    The returned array and ``parts``/``s`` are overwritten by the next call. A law with state
    keeps it between calls; :meth:`reset` starts it again.
    """

    def __init__(self, controller: Controller):
        self.controller = controller
        self.n = n = controller.n
        self._terms = controller.model.terms_function()
        self._law = controller.compiled()
        self._work = np.zeros(max(controller.model.workspace_size(), 1))
        self._x = np.zeros((LAW_INPUT.size, n))
        self._M0 = np.zeros((n, n))
        self._out = np.zeros((LAW_OUTPUT.size, n))
        self._W = np.zeros(law_scratch_shape(n))
        self._kernel = type(controller).kernel
        self.tau = self._out[OUT.tau]
        self.parts = self._out[OUT.part0 : OUT.part2 + 1]
        self.s = self._out[OUT.s]

    def reset(self) -> None:
        self._law.state[:] = 0.0
        self._law.state[: self.controller.state_size] = self.controller.initial_state()

    def __call__(self, t, q, dq, q_d, dq_d, ddq_d) -> np.ndarray:
        x = self._x
        x[IN.q], x[IN.dq], x[IN.q_d], x[IN.dq_d], x[IN.ddq_d] = q, dq, q_d, dq_d, ddq_d
        self._terms(x[IN.q], x[IN.dq], self._M0, x[IN.cq0], x[IN.g0], self._work)
        law = self._law
        if self._kernel(law.par, law.gains, law.state, float(t), x, self._M0, self._out, self._W) != 0:
            raise LawFailed(f"{self.controller.name}: the law could not be evaluated at t = {float(t):g} s")
        return self.tau


def check_bounds(m1: float, m2: float) -> float:
    """0 < m1 < m2 (eq. 36); returns γ = (m2 - m1)/(m2 + m1) of eq. (35)."""
    check_ordered("m1", m1, "m2", m2, "eq. 36")
    return (m2 - m1) / (m2 + m1)


def check_M0(value: str) -> str:
    return check_choice("M0", value, M0_OPTIONS, "eq. 41, docs/paper-notes.md item 7")


def default_model() -> TwoLinkArm:
    return TwoLinkArm.paper_nominal()


__all__ = ["Controller", "ControlOutput", "RealtimeController", "LawData", "LawFailed", "ParameterError"]

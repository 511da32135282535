"""A user's own manipulator model as a plant of the compiled loop (see :mod:`fxsmc.plugins`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .._kinds import PLANT_USER
from .._validation import ParameterError
from ..plugins import as_plant_terms
from ._dispatch import PlantData
from .base import Plant


@dataclass(frozen=True, eq=False)
class UserPlant(Plant):
    """A plant whose M(q), C(q, q̇) q̇ and G(q) come from a user's compiled function.

    Parameters
    ----------
    terms_kernel : a function compiled with :func:`fxsmc.plugins.plant_kernel`,
        ``terms(par, q, dq, M, cq, g, work)``, filling M, C q̇ and G of eq. (9).
    n : number of joints.
    parameters : the float vector passed as ``par``.
    work_size : length of the scratch vector ``work``.
    """

    terms_kernel: Any
    n: int
    parameters: np.ndarray = field(default_factory=lambda: np.zeros(1))
    work_size: int = 1

    kind: ClassVar[int] = PLANT_USER

    def __post_init__(self):
        if not (isinstance(self.n, int) and self.n >= 1):
            raise ParameterError(f"n must be an integer >= 1, got {self.n!r}")
        par = np.ascontiguousarray(self.parameters, dtype=float).ravel()
        object.__setattr__(self, "parameters", par if par.size else np.zeros(1))
        object.__setattr__(self, "_compiled", as_plant_terms(self.terms_kernel))

    def params(self) -> np.ndarray:
        return self.parameters

    def workspace_size(self) -> int:
        return max(int(self.work_size), 1)

    def terms_function(self):
        par, fn = self.parameters, self.terms_kernel
        return lambda q, dq, M, cq, g, work: fn(par, q, dq, M, cq, g, work)

    def compiled(self) -> PlantData:
        return PlantData(self.kind, self.parameters, *self._compiled)  # plugins.PlantFunctions

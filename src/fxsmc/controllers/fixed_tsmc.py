r"""Fixed TSMC of Su et al., eq. (70), on the Fixed TSM surface (27).

Same structure as FCFSMC (it shares the compiled kernel) with s1^p of eq. (26) in place of
s^p, its slope δ1^(p-1) / p|x|^(p-1) in F^p (NOTES.md item 12), and no b1‖q‖ term in u as
printed. The slope of s1^p jumps by 1/p at |e| = δ1 (NOTES.md item 5), which is what makes
this law's torque jump when an error crosses δ1.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .._validation import check_half_open
from ..plants import Plant
from .base import FIXED_TSMC_KIND, Controller, check_bounds, default_model
from .fcfsmc import FIXED_TSM_SURFACE, _validate_common


@dataclass(frozen=True)
class FixedTSMC(Controller):
    """Fixed TSMC, eq. (70). Defaults: Table 1, δ1 = 0.01, s0 = 5e-3 (the boundary layer is
    printed in eq. 70). ``include_b1=True`` adds the b1‖q‖ term of eq. (34) that eq. (70) lacks."""

    p: float = 0.5
    q: float = 1.5
    delta1: float = 0.01
    r: float = 1.2
    k: float = 1.0
    K0: float | tuple = 2.0
    K1: float | tuple = 2.0
    K2: float | tuple = 2.0
    b0: float = 12.0
    b1: float = 2.2
    b2: float = 2.8
    m1: float = 0.09
    m2: float = 0.2
    s0: float = 5e-3
    M0: str = "nominal"
    include_b1: bool = False
    model: Plant = field(default_factory=default_model)

    kind = FIXED_TSMC_KIND
    name = "fixed-tsmc"

    def __post_init__(self):
        _validate_common(self, "eq. 26")
        check_half_open("delta1", self.delta1, 0.0, 1.0, "eq. 26")

    @property
    def gamma(self) -> float:
        return check_bounds(self.m1, self.m2)

    @property
    def is_continuous(self) -> bool:
        # τ is continuous in the state even though its slope jumps at |e| = δ1
        return self.s0 > 0

    def _pack_law(self) -> list[float]:
        b1 = self.b1 if self.include_b1 else 0.0
        return [FIXED_TSM_SURFACE, self.p, self.q, self.delta1, self.r, self.k, self.b0, b1, self.b2, self.gamma,
                self.s0, 0.0, 0.0, 0.0, *self._gain("K0", "eq. 70"), *self._gain("K1", "eq. 27"), *self._gain("K2", "eq. 27")]


__all__ = ["FixedTSMC"]

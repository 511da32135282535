r"""Fixed TSMC of Su et al., eq. (70), on the Fixed TSM surface (27).

Same structure as FCFSMC (it shares the compiled kernel and the gains) with s1^p of eq. (26)
in place of s^p, its slope δ1^(p-1) / p|x|^(p-1) in F^p (NOTES.md item 12), and no b1‖q‖ term
in u as printed. The slope of s1^p jumps by 1/p at |e| = δ1 (NOTES.md item 5), which is what
makes this law's torque jump when an error crosses δ1.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._validation import check_half_open
from .base import FIXED_TSMC_KIND
from .fcfsmc import FIXED_TSM_SURFACE, FixedTimeSMC


@dataclass(frozen=True)
class FixedTSMC(FixedTimeSMC):
    """Fixed TSMC, eq. (70). Defaults: Table 1, δ1 = 0.01, s0 = 5e-3 (the boundary layer is
    printed in eq. 70). ``include_b1=True`` adds the b1‖q‖ term of eq. (34) that eq. (70) lacks."""

    delta1: float = 0.01
    include_b1: bool = False

    kind = FIXED_TSMC_KIND
    name = "fixed-tsmc"

    def __post_init__(self):
        self._validate("eq. 26")
        check_half_open("delta1", self.delta1, 0.0, 1.0, "eq. 26")

    def _pack_law(self) -> list[float]:
        b1 = self.b1 if self.include_b1 else 0.0
        return self._pack(FIXED_TSM_SURFACE, self.delta1, b1, (0.0, 0.0, 0.0), "eq. 70")


__all__ = ["FixedTSMC"]

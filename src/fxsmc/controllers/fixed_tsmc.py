r"""Fixed TSMC of Su et al., eq. (70), on the Fixed TSM surface (27).

Same structure as FCFSMC (it shares the compiled kernel and the gains) with s1^p of eq. (26)
in place of s^p, its slope δ1^(p-1) / p|x|^(p-1) in F^p (docs/paper-notes.md, item 12), and no
b1‖q‖ term in u as printed. The slope of s1^p jumps by 1/p at |e| = δ1 (item 5), which is what
makes this law's torque jump when an error crosses δ1.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._validation import check_half_open
from ..paper import TABLE1
from .base import Range, SearchRange
from .fcfsmc import FIXED_TSM_SURFACE, FixedTimeSMC


@dataclass(frozen=True)
class FixedTSMC(FixedTimeSMC):
    """Fixed TSMC, eq. (70). Defaults: Table 1, δ1 = 0.01, s0 = 5e-3 (the boundary layer is
    printed in eq. 70).

    Parameters
    ----------
    delta1 : linear-zone boundary of s1^p, 0 < delta1 <= 1 (eq. 26).
    include_b1 : add the b1‖q‖ term of eq. (34) that eq. (70) lacks.
    The other parameters are those of :class:`~fxsmc.controllers.fcfsmc.FixedTimeSMC`.
    """

    delta1: float = TABLE1["delta"]
    include_b1: bool = False

    name = "fixed-tsmc"
    ranges = {**FixedTimeSMC.ranges, "delta1": Range(0.0, 1.0, True, False, "eq. 26")}
    search = {**FixedTimeSMC.search, "delta1": SearchRange(0.01, 1.0, True)}

    def __post_init__(self):
        self._validate("eq. 26")
        check_half_open("delta1", self.delta1, 0.0, 1.0, "eq. 26")

    def parameter_values(self) -> dict[str, float]:
        b1 = self.b1 if self.include_b1 else 0.0
        return self._values(FIXED_TSM_SURFACE, self.delta1, b1, (0.0, 0.0, 0.0))

    def c_surface(self) -> tuple[dict, str, str]:
        """For the C of the law: s1^p (eq. 26) and its slope in the surface (27); b1 only with
        ``include_b1``."""
        surface = ("        const real sp = fx_fixed_tsm(e, c_p, c_delta1, c_chord);  /* eq. (26) */\n"
                   "        const real fp = fx_fixed_tsm_slope(e, c_p, c_delta1, c_chord);\n")
        b1 = self.b1 if self.include_b1 else 0.0
        return dict(delta1=self.delta1, chord=self.delta1 ** (self.p - 1.0), b1=b1), surface, "eq. (27)"


__all__ = ["FixedTSMC"]

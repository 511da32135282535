"""The search space: which gains of each law are tuned, over which ranges.

Only the law's own gains are tuned. The bounds b0, b1, b2 (eqs. 37-40) and m1, m2 (eq. 36)
describe the plant: the stability proof (Theorem 2) holds only if they bound the true
uncertainty and M^-1, so tuning them would buy speed or smoothness by breaking the
assumptions the law rests on. They are refused.

The admissible ranges are the laws' own (``Controller.ranges``, what each law validates, with its
equation), and so are the default search ranges (``Controller.search``, declared in the law's
module next to them, so a new law is tunable with no edit here); they lie inside them: exponents
0 < p < 1 (eq. 15), q > 1 (eq. 19), r > 1 (eq. 32); positive gains K0, K1, K2, k (eqs. 25, 32, 34) on a log scale over two and a half decades around Table 1's
values; the boundary layer s0 of eq. (67) from 1e-3 to 2 on a log scale (Table 1's 5e-3 is near the
bottom; a sampled loop needs s0 of the order of T·λ_max(M^-1)·u, docs/tuning.md).
"""

from __future__ import annotations

import math

from ..controllers import CONTROLLERS
from ..controllers.base import Range, SearchRange

#: one tuned gain: a float in [low, high], sampled on a log scale if ``log`` (declared by each law)
Dim = SearchRange

#: the paper's admissible range of a gain: the law's own declaration (``Controller.ranges``)
Domain = Range

#: per law: gain -> the default search range, the law's own ``search`` (each inside its ``ranges``);
#: a law without one is not tunable
SEARCH: dict[str, dict[str, Dim]] = {name: dict(cls.search) for name, cls in CONTROLLERS.items() if cls.search}
#: per law: gain -> (the paper's admissible range, from the law, and the default search range)
SPACES: dict[str, dict[str, tuple[Domain, Dim]]] = {
    law: {name: (CONTROLLERS[law].ranges[name], dim) for name, dim in dims.items()} for law, dims in SEARCH.items()
}
PLANT_BOUNDS = {
    "b0": "eqs. 37-40", "b1": "eqs. 37-40", "b2": "eqs. 37-40", "m1": "eq. 36", "m2": "eq. 36",
}


def tunable(law: str) -> dict[str, tuple[Domain, Dim]]:
    if law not in SPACES:
        raise ValueError(f"no tunable gains known for law {law!r}; tunable laws: {', '.join(SPACES)}")
    return SPACES[law]


def default_space(law: str) -> dict[str, Dim]:
    return {name: dim for name, (_, dim) in tunable(law).items()}


def parse_space(law: str, raw: dict, error=ValueError) -> dict[str, Dim]:
    """Validate ``{gain: [low, high]}`` or ``[low, high, "log"]``; an empty mapping gives the
    law's default space."""
    gains = tunable(law)
    if not raw:
        return default_space(law)
    space = {}
    for name, value in raw.items():
        where = f"[tune] space.{name}"
        if name in PLANT_BOUNDS:
            raise error(f"{where}: {name} is a bound of the plant ({PLANT_BOUNDS[name]}), not a gain of the law; "
                        "the stability proof needs it to bound the true plant, so it is not tuned. "
                        f"Tunable gains of {law}: {', '.join(gains)}")
        if name not in gains:
            raise error(f"{where}: unknown gain {name!r} for {law}; tunable gains: {', '.join(gains)}")
        ok_shape = isinstance(value, list) and len(value) in (2, 3)
        numbers = ok_shape and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                   for v in value[:2])
        if not numbers or (len(value) == 3 and value[2] != "log"):
            raise error(f'{where} must be [low, high] or [low, high, "log"], got {value!r}')
        low, high, log = float(value[0]), float(value[1]), len(value) == 3
        if not low < high:
            raise error(f"{where} is {'empty' if low == high else 'inverted'}: low {low:g} must be < high {high:g}")
        domain = gains[name][0]
        if not (domain.contains(low) and domain.contains(high)):
            raise error(f"{where} = [{low:g}, {high:g}] leaves the admissible range {domain.text(name)}")
        if log and low <= 0:
            raise error(f"{where}: a log range needs low > 0, got {low:g}")
        space[name] = Dim(low, high, log)
    return space


def restrict(law: str, raw: dict, error=ValueError) -> dict[str, Dim]:
    """The part of a user's space (written for another law) that ``law`` has; the law's default
    space if the user gave none. Used to tune several laws on equal terms."""
    if not raw:
        return default_space(law)
    shared = {k: v for k, v in raw.items() if k in tunable(law)}
    if not shared:
        raise error(f"[tune] space names no gain of {law} ({', '.join(tunable(law))}); "
                    "leave space out to compare laws on their default spaces")
    return parse_space(law, shared, error)

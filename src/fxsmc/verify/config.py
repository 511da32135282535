"""The ``[verify]`` table of a scenario file: declared for the scenario reader, parsed and
validated from the raw TOML mapping.

:data:`TABLE` declares its keys in the scenario schema (:data:`fxsmc.scenario.COMMAND_TABLES`):
the reader checks their kinds and, through :func:`parse`, their ranges when any command reads
the scenario (``fxsmc simulate`` of a file with a bad [verify] key names it too). Only the
``--yes`` guard of very large sweeps is left to ``fxsmc verify``. An error names the key and the
constraint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._validation import ParameterError
from ..scenario import INTEGER, RANGE, RANGES, STRING, Key, Table

NUMBER = (int, float)
SAMPLERS = ("sobol", "uniform")
#: starts above this need an explicit ``--yes`` (a typo of three zeros costs hours)
LARGE_STARTS = 1_000_000


def _check_table(table: dict, ctx) -> None:
    """The reader's check of [verify] (fxsmc.scenario.build): everything :func:`parse` checks but
    the ``--yes`` guard, an option of the command."""
    parse(table, ctx.n, yes=True)


#: the [verify] table in the scenario schema: its keys' kinds, then :func:`parse`'s ranges
TABLE = Table(keys={"starts": Key(INTEGER), "seed": Key(INTEGER), "q0": Key(RANGES, per_joint=True),
                    "dq0": Key(RANGES, per_joint=True), "sampler": Key(STRING, choices=SAMPLERS),
                    "mass_scale": Key(RANGE), "payload_mass": Key(RANGE), "disturbance_scale": Key(RANGE),
                    "chunk": Key(INTEGER)},
              check=_check_table)
KEYS = tuple(TABLE.keys)


class VerifyError(ParameterError):
    """Bad input to ``fxsmc verify``; the message names the key or option."""


@dataclass(frozen=True)
class VerifyConfig:
    """The sampled box: ``q0``/``dq0`` hold one (low, high) per joint, the optional factors one
    (low, high) each (None: not varied)."""

    starts: int
    seed: int
    q0: tuple
    dq0: tuple
    sampler: str = "sobol"
    mass_scale: tuple | None = None
    payload_mass: tuple | None = None
    disturbance_scale: tuple | None = None
    chunk: int | None = None

    @property
    def dimensions(self) -> list[tuple[str, float, float]]:
        """(column name, low, high) of every sampled coordinate, in sampling order."""
        dims = [(f"q0_{i + 1}", lo, hi) for i, (lo, hi) in enumerate(self.q0)]
        dims += [(f"dq0_{i + 1}", lo, hi) for i, (lo, hi) in enumerate(self.dq0)]
        for name in ("mass_scale", "payload_mass", "disturbance_scale"):
            rng = getattr(self, name)
            if rng is not None:
                dims.append((name, rng[0], rng[1]))
        return dims

    def to_dict(self) -> dict:
        return dict(starts=self.starts, seed=self.seed, q0=[list(r) for r in self.q0], dq0=[list(r) for r in self.dq0],
                    sampler=self.sampler, mass_scale=_list(self.mass_scale), payload_mass=_list(self.payload_mass),
                    disturbance_scale=_list(self.disturbance_scale), chunk=self.chunk)


def _list(value):
    return None if value is None else list(value)


def parse(table, n: int, *, yes: bool = False) -> VerifyConfig:
    """Validate a ``[verify]`` mapping for an n-joint plant."""
    if not isinstance(table, dict):
        raise VerifyError("the scenario needs a [verify] table (starts, seed, q0, dq0, sampler, ...)")
    unknown = sorted(set(table) - set(KEYS))
    if unknown:
        raise VerifyError(f"[verify] unknown key(s) {unknown}; valid keys: {', '.join(KEYS)}")
    starts = _integer(table, "starts", None)
    if starts <= 0:
        raise VerifyError(f"[verify] starts must be >= 1, got {starts}")
    if starts > LARGE_STARTS and not yes:
        raise VerifyError(f"[verify] starts = {starts} is above {LARGE_STARTS}; pass --yes to run that many")
    seed = _integer(table, "seed", 0)
    if seed < 0:
        raise VerifyError(f"[verify] seed must be >= 0, got {seed}")
    sampler = table.get("sampler", "sobol")
    if sampler not in SAMPLERS:
        raise VerifyError(f"[verify] sampler must be one of {', '.join(map(repr, SAMPLERS))}, got {sampler!r}")
    if "q0" not in table:
        raise VerifyError(f"[verify] q0 is required: {n} ranges [low, high], one per joint (rad)")
    q0 = _ranges(table, "q0", n)
    dq0 = _ranges(table, "dq0", n) if "dq0" in table else tuple((0.0, 0.0) for _ in range(n))
    mass = _range(table, "mass_scale", table.get("mass_scale"), minimum=0.0, strict=True)
    payload = _range(table, "payload_mass", table.get("payload_mass"), minimum=0.0)
    dist = _range(table, "disturbance_scale", table.get("disturbance_scale"), minimum=0.0)
    chunk = _integer(table, "chunk", None) if "chunk" in table else None
    if chunk is not None and chunk < 1:
        raise VerifyError(f"[verify] chunk must be >= 1 runs, got {chunk}")
    return VerifyConfig(starts, seed, q0, dq0, sampler, mass, payload, dist, chunk)


def _integer(table, key, default):
    if key not in table:
        if default is None:
            raise VerifyError(f"[verify] {key} is required (an integer)")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise VerifyError(f"[verify] {key} must be an integer, got {type(value).__name__} {value!r}")
    return value


def _ranges(table, key, n):
    value = table[key]
    if not isinstance(value, list) or len(value) != n:
        got = len(value) if isinstance(value, list) else type(value).__name__
        raise VerifyError(f"[verify] {key} must be a list of {n} ranges [low, high], one per joint, got {got}")
    return tuple(_range(table, f"{key}[{i}]", r) for i, r in enumerate(value))


def _range(table, key, value, minimum=None, strict=False):
    if value is None:
        return None
    ok = (isinstance(value, list) and len(value) == 2
          and all(isinstance(v, NUMBER) and not isinstance(v, bool) and math.isfinite(v) for v in value))
    if not ok:
        raise VerifyError(f"[verify] {key} must be a range [low, high] of two finite numbers, got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if lo > hi:
        raise VerifyError(f"[verify] {key} = {value!r}: low must be <= high")
    if minimum is not None and (lo <= minimum if strict else lo < minimum):
        raise VerifyError(f"[verify] {key} = {value!r}: values must be {'>' if strict else '>='} {minimum:g}")
    return (lo, hi)

"""The ``[tune]`` table of a scenario file: declared for the scenario reader, parsed and
validated strictly.

:data:`TABLE` declares its keys in the scenario schema (:data:`fxsmc.scenario.COMMAND_TABLES`):
the reader checks their kinds and, through :func:`parse_tune`, their ranges and the gain space
of the scenario's law when any command reads the scenario. Every key is checked against its type
and range; a bad value names the key, the constraint and the valid choices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import ParameterError
from ..scenario import BOOL, GAIN, INTEGER, RANGES, STRING, STRINGS, TABLE as TABLE_KIND, Key, Table
from .objectives import OBJECTIVES
from .space import SPACES, Dim, parse_space
from .starts import vertices as box_vertices

SAMPLERS = ("tpe", "nsga2")


def _check_table(data: dict, ctx) -> None:
    """The reader's check of [tune] (fxsmc.scenario.build), for the scenario's law and torque
    limit. A law that cannot be tuned leaves ``space`` to ``fxsmc tune --controllers``."""
    law = ctx.controller.name
    if law not in SPACES:
        data, law = {k: v for k, v in data.items() if k != "space"}, next(iter(SPACES))
    parse_tune(data, law, ctx.n, ctx.simulation.get("torque_limit"))


#: the [tune] table in the scenario schema: its keys' kinds, then :func:`parse_tune`'s ranges
TABLE = Table(keys={"trials": Key(INTEGER), "seed": Key(INTEGER), "objectives": Key(STRINGS),
                    "torque_limit": Key(GAIN), "starts": Key(INTEGER), "q0": Key(RANGES, per_joint=True),
                    "dq0": Key(RANGES, per_joint=True), "relative": Key(BOOL), "vertices": Key(BOOL),
                    "space": Key(TABLE_KIND), "sampler": Key(STRING, choices=SAMPLERS)},
              check=_check_table)
KEYS = tuple(TABLE.keys)


class TuneError(ParameterError):
    """A ``[tune]`` table, a command-line option or a study is not usable; the message says why."""


@dataclass(frozen=True)
class TuneConfig:
    """A validated ``[tune]`` table.

    ``q0``/``dq0`` are (n, 2) arrays of [low, high] per joint: offsets from the reference's start
    (q_d(0), q̇_d(0)) when ``relative``, absolute states otherwise. ``torque_limit`` (n,) is the
    user-defined range |τ_i| <= limit_i, a hard constraint.
    """

    trials: int
    seed: int
    objectives: tuple[str, ...]
    torque_limit: np.ndarray
    starts: int
    q0: np.ndarray
    dq0: np.ndarray
    relative: bool
    vertices: bool
    space: dict[str, Dim]
    sampler: str

    def fingerprint(self) -> dict:
        """Everything that defines the study except its length (``trials`` grows on resume)."""
        return dict(seed=self.seed, objectives=list(self.objectives), torque_limit=self.torque_limit.tolist(),
                    starts=self.starts, q0=self.q0.tolist(), dq0=self.dq0.tolist(), relative=self.relative,
                    vertices=self.vertices,
                    space={k: [d.low, d.high, d.log] for k, d in sorted(self.space.items())}, sampler=self.sampler)


def _int(data: dict, key: str, default: int, minimum: int) -> int:
    value = data.get(key, default)
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise TuneError(f"[tune] {key} must be an integer >= {minimum}, got {value!r}")
    return value


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _ranges(data: dict, key: str, n: int, default: list) -> np.ndarray:
    """Per-joint [low, high] start ranges; low == high is a fixed value, low > high an error."""
    value = data.get(key, default)
    if not isinstance(value, list) or len(value) != n:
        raise TuneError(f"[tune] {key} must be a list of {n} ranges [low, high], one per joint, got {value!r}")
    for i, r in enumerate(value):
        if not isinstance(r, list) or len(r) != 2 or not all(_number(v) for v in r):
            raise TuneError(f"[tune] {key}[{i}] must be a range [low, high] of two finite numbers, got {r!r}")
        if r[0] > r[1]:
            raise TuneError(f"[tune] {key}[{i}] is inverted: low {r[0]} > high {r[1]}")
    return np.array(value, dtype=float)


def _torque_limit(data: dict, n: int, scenario_limit) -> np.ndarray:
    value = data.get("torque_limit", scenario_limit)
    if value is None:
        raise TuneError("[tune] torque_limit is required (the user-defined range |tau_i| <= limit_i, one per joint), "
                        "or set [simulation] torque_limit")
    values = [value] * n if _number(value) else value
    if not isinstance(values, list) or not all(_number(v) for v in values):
        raise TuneError(f"[tune] torque_limit must be a number or a list of {n} numbers, got {value!r}")
    if len(values) != n:
        raise TuneError(f"[tune] torque_limit must have {n} entries, one per joint, got {len(values)}: {value!r}")
    if not all(v > 0 for v in values):
        raise TuneError(f"[tune] torque_limit must be > 0 on every joint, got {value!r}")
    return np.array(values, dtype=float)


def parse_tune(data: dict, law: str, n: int, scenario_limit=None) -> TuneConfig:
    """Validate a raw ``[tune]`` mapping for a law with ``n`` joints."""
    if not isinstance(data, dict):
        raise TuneError(f"[tune] must be a table, got {type(data).__name__}")
    for key in data:
        if key not in KEYS:
            raise TuneError(f"[tune] unknown key {key!r}; valid keys: {', '.join(KEYS)}")
    objectives = data.get("objectives", ["settling_time", "chattering"])
    if not isinstance(objectives, list) or not objectives or not all(isinstance(o, str) for o in objectives):
        raise TuneError(f"[tune] objectives must be a non-empty list of names; valid: {', '.join(OBJECTIVES)}")
    for name in objectives:
        if name not in OBJECTIVES:
            raise TuneError(f"[tune] unknown objective {name!r}; valid: {', '.join(OBJECTIVES)}")
    if len(set(objectives)) != len(objectives):
        raise TuneError(f"[tune] objectives must not repeat a name, got {objectives!r}")
    relative = data.get("relative", True)
    if not isinstance(relative, bool):
        raise TuneError(f"[tune] relative must be true or false, got {relative!r}")
    starts = _int(data, "starts", 16, 1)
    q0, dq0 = _ranges(data, "q0", n, [[-0.5, 0.5]] * n), _ranges(data, "dq0", n, [[0.0, 0.0]] * n)
    corners = len(box_vertices(np.concatenate([q0[:, 0], dq0[:, 0]]), np.concatenate([q0[:, 1], dq0[:, 1]])))
    use_vertices = data.get("vertices", corners <= starts)
    if not isinstance(use_vertices, bool):
        raise TuneError(f"[tune] vertices must be true or false, got {use_vertices!r}")
    if use_vertices and corners > starts:
        raise TuneError(f"[tune] vertices = true needs starts >= {corners} (the box's vertices), got starts = {starts}")
    sampler = data.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise TuneError(f"[tune] sampler must be one of {', '.join(SAMPLERS)}, got {sampler!r}")
    space = data.get("space", {})
    if not isinstance(space, dict):
        raise TuneError(f"[tune] space must be a table {{gain = [low, high]}}, got {space!r}")
    return TuneConfig(
        trials=_int(data, "trials", 100, 1), seed=_int(data, "seed", 0, 0), objectives=tuple(objectives),
        torque_limit=_torque_limit(data, n, scenario_limit), starts=starts, q0=q0, dq0=dq0, relative=relative,
        vertices=use_vertices, space=parse_space(law, space, TuneError), sampler=sampler,
    )

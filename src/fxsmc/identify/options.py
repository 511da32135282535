"""The options of an identification, and the ``[identify]`` table of a TOML file that sets them."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .._validation import ParameterError
from .preprocess import FilterOptions

RANK_DEFICIENT = ("error", "regularize")


@dataclass(frozen=True)
class IdentifyOptions:
    """How a log is turned into parameters (docs/identify.md).

    cutoff_hz, filter_order, trim : the zero-phase Butterworth low-pass (Hz, order, s cut at each end;
        None: 2 / cutoff_hz) applied to q, q̇, τ before differentiation.
    test_fraction : the last fraction of the log held out for the test (by time).
    friction_smoothing : ε of τ_f = f_v q̇ + f_c tanh(q̇/ε) + f_0 (rad/s).
    armature : known rotor inertia per joint (or one value), kg m², subtracted as armature·q̈.
    payload : identify only a payload on the last body (the rest from the URDF).
    regularization : weight λ of the pull toward the URDF's bodies (Riemannian distance of the
        pseudo-inertias) against the data's chi-square: it decides the directions the log does not
        excite and is negligible in those it does.
    rank_deficient : "error" (default: refuse a log that leaves base parameters unexcited, naming
        them) or "regularize" (take those from the URDF).
    excitation_tolerance : a base parameter is unexcited when the column-scaled regressor's
        singular value along it is below this fraction of the largest.
    seed : of the random states that give the base-parameter structure.
    """

    cutoff_hz: float = 10.0
    filter_order: int = 4
    trim: float | None = None
    test_fraction: float = 0.3
    friction_smoothing: float = 1e-2
    armature: float | tuple = 0.0
    payload: bool = False
    regularization: float = 1.0
    rank_deficient: str = "error"
    excitation_tolerance: float = 1e-7
    seed: int = 0

    def __post_init__(self):
        _positive("cutoff_hz", self.cutoff_hz, "Hz, the low-pass of q, dq, tau")
        if not (isinstance(self.filter_order, int) and 1 <= self.filter_order <= 10):
            raise ParameterError(f"[identify] filter_order must be an integer in 1..10, got {self.filter_order!r}")
        if self.trim is not None and not (_real(self.trim) and self.trim >= 0):
            raise ParameterError(f"[identify] trim must be a number of seconds >= 0, got {self.trim!r}")
        if not (_real(self.test_fraction) and 0 < self.test_fraction < 1):
            raise ParameterError(f"[identify] test_fraction must satisfy 0 < test_fraction < 1, got {self.test_fraction!r}")
        _positive("friction_smoothing", self.friction_smoothing, "rad/s, eps of f_c tanh(dq/eps)")
        arm = np.atleast_1d(np.asarray(self.armature, dtype=float)) if not isinstance(self.armature, str) else None
        if arm is None or arm.ndim != 1 or not np.all(np.isfinite(arm)) or np.any(arm < 0):
            raise ParameterError(f"[identify] armature must be a number >= 0 or a list of them (kg m^2), got {self.armature!r}")
        if not isinstance(self.payload, bool):
            raise ParameterError(f"[identify] payload must be true or false, got {self.payload!r}")
        if not (_real(self.regularization) and self.regularization >= 0):
            raise ParameterError(f"[identify] regularization must be a number >= 0, got {self.regularization!r}")
        if self.rank_deficient not in RANK_DEFICIENT:
            raise ParameterError(f"[identify] rank_deficient must be one of {', '.join(map(repr, RANK_DEFICIENT))}, "
                                 f"got {self.rank_deficient!r}")
        if not (_real(self.excitation_tolerance) and 0 < self.excitation_tolerance < 1):
            raise ParameterError(f"[identify] excitation_tolerance must satisfy 0 < value < 1, got {self.excitation_tolerance!r}")

    @property
    def filter(self) -> FilterOptions:
        return FilterOptions(cutoff_hz=float(self.cutoff_hz), order=self.filter_order, trim=self.trim)

    def armature_for(self, n: int) -> np.ndarray:
        arm = np.atleast_1d(np.asarray(self.armature, dtype=float))
        if arm.size not in (1, n):
            raise ParameterError(f"[identify] armature must be one value or {n}, one per joint, got {arm.size}")
        return np.broadcast_to(arm, (n,)).copy()


def options_from_toml(path: str | Path | None, **overrides) -> IdentifyOptions:
    """Options from the ``[identify]`` table of ``path`` (None: defaults), then ``overrides``."""
    values = {}
    if path is not None:
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ParameterError(f"--config: file not found: {path}") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ParameterError(f"--config {path}: cannot read it ({exc})") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"--config {path}: not valid TOML: {exc}") from None
        table = data.get("identify", {})
        if not isinstance(table, dict):
            raise ParameterError(f"--config {path}: [identify] must be a table")
        known = {f.name for f in fields(IdentifyOptions)}
        for key, value in table.items():
            if key not in known:
                raise ParameterError(f"[identify] unknown key {key!r} in {path}; valid keys: {', '.join(sorted(known))}")
            values[key] = tuple(value) if isinstance(value, list) else value
    values.update({k: v for k, v in overrides.items() if v is not None})
    return IdentifyOptions(**values)


def _real(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _positive(name: str, value, what: str) -> None:
    if not (_real(value) and value > 0):
        raise ParameterError(f"[identify] {name} must be a number > 0 ({what}), got {value!r}")

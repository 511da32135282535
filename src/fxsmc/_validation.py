"""Parameter checks against the paper's stated ranges.

Every message names the parameter, the constraint and the equation that imposes it, so that
``FCFSMC(p=1.2)`` fails with ``p must satisfy 0 < p < 1 (eq. 15), got 1.2``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


class ParameterError(ValueError):
    """A parameter lies outside the range the paper allows for it."""


def _fmt(x: float) -> str:
    return f"{x:g}"


def check_open_interval(name: str, value: float, lo: float, hi: float, eq: str) -> float:
    """Require ``lo < value < hi``."""
    value = check_finite(name, value, eq)
    if not lo < value < hi:
        raise ParameterError(f"{name} must satisfy {_fmt(lo)} < {name} < {_fmt(hi)} ({eq}), got {_fmt(value)}")
    return value


def check_half_open(name: str, value: float, lo: float, hi: float, eq: str) -> float:
    """Require ``lo < value <= hi``."""
    value = check_finite(name, value, eq)
    if not lo < value <= hi:
        raise ParameterError(f"{name} must satisfy {_fmt(lo)} < {name} <= {_fmt(hi)} ({eq}), got {_fmt(value)}")
    return value


def check_greater(name: str, value: float, lo: float, eq: str) -> float:
    """Require ``value > lo``."""
    value = check_finite(name, value, eq)
    if not value > lo:
        raise ParameterError(f"{name} must satisfy {name} > {_fmt(lo)} ({eq}), got {_fmt(value)}")
    return value


def check_nonnegative(name: str, value: float, eq: str) -> float:
    """Require ``value >= 0``."""
    value = check_finite(name, value, eq)
    if not value >= 0.0:
        raise ParameterError(f"{name} must satisfy {name} >= 0 ({eq}), got {_fmt(value)}")
    return value


def check_finite(name: str, value: float, eq: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number ({eq}), got {value!r}") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite ({eq}), got {value}")
    return value


def check_ordered(lo_name: str, lo: float, hi_name: str, hi: float, eq: str) -> None:
    """Require ``0 < lo < hi``."""
    check_greater(lo_name, lo, 0.0, eq)
    if not lo < hi:
        raise ParameterError(
            f"{lo_name} and {hi_name} must satisfy 0 < {lo_name} < {hi_name} ({eq}), got {lo_name}={_fmt(lo)}, {hi_name}={_fmt(hi)}"
        )


def positive_diagonal(name: str, value: float | Sequence[float] | np.ndarray, n: int | None, eq: str) -> np.ndarray:
    """A gain given as a scalar (times I) or as a diagonal, returned as a float array of length n.

    With ``n=None`` a scalar is returned as a length-1 array to be broadcast later.
    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):  # a string, a ragged list, None
        raise ParameterError(f"{name} must be a number or a list of numbers, one per joint ({eq}), got {value!r}") from None
    if arr.ndim == 2:
        if arr.shape[0] != arr.shape[1] or not np.allclose(arr, np.diag(np.diag(arr))):
            raise ParameterError(f"{name} must be a scalar, a diagonal or a diagonal matrix ({eq}), got shape {arr.shape}")
        arr = np.diag(arr).copy()
    if arr.ndim != 1:
        raise ParameterError(f"{name} must be a scalar or a diagonal ({eq}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise ParameterError(f"{name} must be positive definite: every diagonal entry > 0 ({eq}), got {arr.tolist()}")
    if n is not None:
        if arr.size == 1:
            arr = np.full(n, arr[0])
        elif arr.size != n:
            raise ParameterError(f"{name} must have {n} diagonal entries, one per joint ({eq}), got {arr.size}")
    return arr


def check_choice(name: str, value: str, choices: Sequence[str], eq: str) -> str:
    if value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise ParameterError(f"{name} must be one of {listed} ({eq}), got {value!r}")
    return value

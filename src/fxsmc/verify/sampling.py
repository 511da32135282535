"""The sampled starts: a scrambled Sobol sequence (scipy.stats.qmc) or uniform draws over the
box of a :class:`~fxsmc.verify.config.VerifyConfig`, reproducible from its seed."""

from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import qmc

from .config import VerifyConfig


def unit_samples(cfg: VerifyConfig) -> np.ndarray:
    """(starts, d) points in [0, 1)^d, d = len(cfg.dimensions)."""
    d = len(cfg.dimensions)
    if cfg.sampler == "sobol":
        with warnings.catch_warnings():
            # Sobol's balance properties need 2^m points; any count is still a valid low-discrepancy prefix
            warnings.simplefilter("ignore", UserWarning)
            return qmc.Sobol(d, scramble=True, seed=cfg.seed).random(cfg.starts)
    return np.random.default_rng(cfg.seed).random((cfg.starts, d))


def sample(cfg: VerifyConfig) -> dict[str, np.ndarray]:
    """Every sampled column by name (``q0_1``, ..., ``dq0_n``, and the varied factors)."""
    u = unit_samples(cfg)
    return {name: lo + u[:, j] * (hi - lo) for j, (name, lo, hi) in enumerate(cfg.dimensions)}


def starts_of(columns: dict[str, np.ndarray], n: int) -> tuple[np.ndarray, np.ndarray]:
    """(q0s, dq0s), each (runs, n), from sampled columns."""
    q0 = np.stack([columns[f"q0_{i + 1}"] for i in range(n)], axis=1)
    dq0 = np.stack([columns[f"dq0_{i + 1}"] for i in range(n)], axis=1)
    return q0, dq0

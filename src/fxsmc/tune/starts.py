"""The robustness set of initial states: the box's vertices and a scrambled Sobol sequence.

The box is the [tune] ranges of (q0, dq0). The robustness set every trial runs on holds its
4^n vertices when they fit in ``starts`` (``vertices = true``, the default then): the torque at
the start grows with |e(0)| and |ė(0)| (eqs. 25, 32, 34), so the worst peak over the box sits at
or near a vertex, and a constraint checked there holds inside. The rest of the set is the
first points of the Sobol sequence. The held-out set is the next ``starts`` Sobol points:
fresh starts, never seen by the search.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import qmc


def sample_starts(config, reference) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """((q0s, dq0s) of the robustness set, (q0s, dq0s) of the held-out set), each (starts, n)."""
    n = config.q0.shape[0]
    lows = np.concatenate([config.q0[:, 0], config.dq0[:, 0]])
    highs = np.concatenate([config.q0[:, 1], config.dq0[:, 1]])
    corners = vertices(lows, highs) if config.vertices else np.empty((0, 2 * n))
    inner = config.starts - len(corners)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Sobol's balance warning for a count not a power of two
        u = qmc.Sobol(d=2 * n, scramble=True, seed=config.seed).random(inner + config.starts)
    x = np.vstack([corners, lows + u * (highs - lows)])
    if config.relative:
        q_d, dq_d, _ = reference.evaluate(0.0)
        x = x + np.concatenate([q_d, dq_d])[None, :]
    sets = x[: config.starts], x[config.starts :]
    return tuple((np.ascontiguousarray(s[:, :n]), np.ascontiguousarray(s[:, n:])) for s in sets)


def vertices(lows: np.ndarray, highs: np.ndarray) -> np.ndarray:
    """The distinct vertices of the box [lows, highs] (a fixed coordinate gives one value)."""
    axes = [np.unique([lo, hi]) for lo, hi in zip(lows, highs)]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T

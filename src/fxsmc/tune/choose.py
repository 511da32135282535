"""The chosen point of a Pareto front.

The knee: each objective normalised to [0, 1] over the front (0 at its best value there, 1 at
its worst), the point nearest (Euclidean) the utopia point (0, ..., 0). With ``prefer``, the
point best in that objective (ties broken by the distance to utopia).
"""

from __future__ import annotations

import numpy as np


def knee_distances(points: np.ndarray) -> np.ndarray:
    """Distance of each (normalised) point to the utopia point."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return np.linalg.norm((points - lo) / span, axis=1)


def choose(points: np.ndarray, names, prefer: str | None = None) -> int:
    """Index of the chosen row of ``points`` (the front, one column per objective in ``names``)."""
    distance = knee_distances(points)
    if prefer is None:
        return int(np.argmin(distance))
    column = points[:, list(names).index(prefer)]
    best = np.flatnonzero(column == column.min())
    return int(best[np.argmin(distance[best])])

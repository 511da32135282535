"""Worst-case search: maximise the settling time over the start box with SciPy's
differential evolution, one batch per generation (``vectorized=True``)."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import differential_evolution

from .batch_rows import run_chunk
from .config import VerifyConfig


def worst_case(scenario_data: dict, cfg: VerifyConfig, t_final: float, *, maxiter: int = 20, popsize: int = 8,
               threads: int | None = None, extra: dict | None = None) -> dict:
    """The start (within the [verify] box) with the largest settling time found.

    A run that does not settle within the horizon scores the horizon (its settling time is at
    least that) and is reported as such.
    """
    dims = cfg.dimensions
    names = [d[0] for d in dims]
    bounds = [(lo, hi) for _, lo, hi in dims]
    free = [j for j, (lo, hi) in enumerate(bounds) if hi > lo]  # DE needs lo < hi; fixed coordinates stay fixed
    best = dict(value=-np.inf)
    evaluations = 0

    def columns_of(x):  # x: (len(free), S)
        S = x.shape[1]
        cols = {name: np.full(S, lo) for name, lo, _ in dims}
        for k, j in enumerate(free):
            cols[names[j]] = np.ascontiguousarray(x[k])
        return cols

    def objective(x):
        nonlocal evaluations
        x = np.atleast_2d(x.T).T if x.ndim == 1 else x
        cols = columns_of(x)
        rows, _ = run_chunk(scenario_data, cols, 0, threads, extra)
        st = np.where(np.isfinite(rows["settling_time"]), rows["settling_time"], t_final)
        evaluations += st.size
        j = int(np.argmax(st))
        if st[j] > best["value"]:
            best.update(value=float(st[j]), columns={k: float(v[j]) for k, v in cols.items()},
                        settled=bool(np.isfinite(rows["settling_time"][j])), status=str(rows["status"][j]))
        return -st

    start = time.perf_counter()
    n = len(cfg.q0)
    if not free:  # every coordinate fixed: the box is one point, which is the worst case (and the best)
        objective(np.empty((0, 1)))
        generations, method = 0, "the single point of a box with every coordinate fixed (no search needed)"
    else:
        res = differential_evolution(objective, [bounds[j] for j in free], vectorized=True, updating="deferred",
                                     maxiter=maxiter, popsize=popsize, seed=cfg.seed, polish=False, tol=0.0)
        generations, method = int(res.nit), "scipy.optimize.differential_evolution"
    c = best["columns"]
    return dict(method=method, maxiter=maxiter, popsize=popsize,
                evaluations=evaluations, generations=generations, wall_time_s=time.perf_counter() - start,
                q0=[c[f"q0_{i + 1}"] for i in range(n)], dq0=[c[f"dq0_{i + 1}"] for i in range(n)],
                factors={k: v for k, v in c.items() if not k.startswith(("q0_", "dq0_"))},
                settling_time=best["value"] if best["settled"] else None, settled=best["settled"],
                status=best["status"], horizon_s=t_final)

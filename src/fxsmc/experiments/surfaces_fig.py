"""Fig. 4: error convergence on the three sliding surfaces from e(0) = 5 (p = 0.5, q = 1.5,
δ1 = 0.01, δ2 = 0.3, K1 = K2 = 2), integrating ė = -K1 φ(e) - K2 sig^q(e) on s = 0."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from ..plotting import plt
from ..surfaces import SURFACES, sliding_dynamics
from ._common import dump, save

LEVELS = (1.0, 1e-2, 1e-4, 1e-6)


def run(out: Path, t_final: float = 3.0, progress=None) -> dict:
    t_eval = np.linspace(0.0, t_final, 3001)
    curves, times = {}, {}
    for name in SURFACES:
        sol = solve_ivp(lambda t, e: [sliding_dynamics(name, e[0])], (0.0, t_final), [5.0], method="LSODA",
                        t_eval=t_eval, rtol=1e-10, atol=1e-14)
        e = sol.y[0]
        curves[name] = e
        times[name] = {f"{lv:g}": _first_below(sol.t, e, lv) for lv in LEVELS}
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for name, e in curves.items():
        axes[0].plot(t_eval, e, label=name)
        axes[1].semilogy(t_eval, np.maximum(np.abs(e), 1e-16), label=name)
    axes[0].set_ylabel("e")
    axes[1].set_ylabel("|e|")
    for ax in axes:
        ax.set_xlabel("t (s)")
    axes[0].legend()
    fig.suptitle("Fig. 4: convergence on the FCFSM, Fixed TSM and SFSM surfaces, e(0) = 5")
    fig.tight_layout()
    files = [save(fig, out, "fig04_surfaces.png")]
    files.append(dump(out, "surfaces.json", {"time_to_reach": times, "e0": 5.0}))
    if progress:
        progress(1.0)
    return dict(files=files, time_to_reach=times)


def _first_below(t, e, level):
    idx = np.nonzero(np.abs(e) < level)[0]
    return float(t[idx[0]]) if idx.size else None

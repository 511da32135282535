"""Figs. 7-8: FCFSMC against Fixed TSMC with p = 0.2; the times and sizes of the Fixed TSMC
torque jumps (Section 4.1: two of over 100 Nm at t1 = 0.6407 s and t2 = 0.7736 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plotting
from ._common import dump, paper_run, run_all, save

JUMP_THRESHOLD = 10.0  # Nm per 1e-5 s step: a "saltation"; continuous torque changes < 1 Nm per step


def torque_jumps(result, threshold: float = JUMP_THRESHOLD) -> list[dict]:
    """Per-step torque changes above ``threshold`` (the result must keep every step)."""
    d = np.diff(result.tau, axis=0)
    jumps = []
    for k, j in zip(*np.nonzero(np.abs(d) > threshold)):
        jumps.append(dict(joint=int(j) + 1, t=float(result.t[k + 1]), size=float(d[k, j])))
    return jumps


def run(out: Path, t_final: float = 2.0, M0: str = "nominal", progress=None) -> dict:
    names = ("fcfsmc", "fixed-tsmc")
    runs = dict(zip(names, run_all(lambda name: paper_run(name, 0.2, M0=M0, t_final=t_final, keep_every=1), names)))
    if progress:
        progress(0.8)
    jumps = {name: torque_jumps(r) for name, r in runs.items()}
    numbers = {
        "jumps_over_10Nm": jumps,
        "max_step_change": {name: r.metrics.max_torque_jump for name, r in runs.items()},
        "max_step_change_time": {name: r.metrics.max_torque_jump_time for name, r in runs.items()},
        "settling_time": {name: r.metrics.settling_time for name, r in runs.items()},
        "paper": {"jump_times": [0.6407, 0.7736], "jump_sizes": {"q1": 409.45, "q2": 556.4}},
    }
    show = {name: r.decimate(20) for name, r in runs.items()}
    files = [save(plotting.tracking_figure(show, "Fig. 7: FCFSMC and Fixed TSMC, p = 0.2", error_ylim=0.05), out, "fig07_tracking_p02.png"),
             save(plotting.torque_figure(show, "Fig. 8: control torque, p = 0.2"), out, "fig08_torque_p02.png"),
             dump(out, "fixed_tsmc.json", numbers)]
    if progress:
        progress(1.0)
    return dict(files=files, numbers=numbers)

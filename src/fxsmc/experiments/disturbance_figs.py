"""Figs. 10-11: the four SMC laws under the Section 4.2 disturbance."""

from __future__ import annotations

from pathlib import Path

from .. import plotting
from ._common import dump, paper_run, run_all, save


def run(out: Path, t_final: float = 4.0, M0: str = "nominal", frequency: str = "200pi", progress=None) -> dict:
    names = ("fcfsmc", "fixed-tsmc", "sfsmc", "nftsmc")
    runs = dict(zip(names, run_all(lambda name: paper_run(name, 0.5 if name in ("fcfsmc", "fixed-tsmc") else None,
                                                          disturbance=True, M0=M0, t_final=t_final, frequency=frequency,
                                                          keep_every=10), names, progress)))
    files = [save(plotting.tracking_figure(runs, "Fig. 10: tracking under the Section 4.2 disturbance", error_ylim=0.2), out, "fig10_tracking_disturbance.png"),
             save(plotting.torque_figure(runs, "Fig. 11: control torque under the disturbance"), out, "fig11_torque_disturbance.png")]
    numbers = {name: r.metrics.to_dict() for name, r in runs.items()}
    files.append(dump(out, "disturbance.json", numbers))
    return dict(files=files, metrics=numbers)

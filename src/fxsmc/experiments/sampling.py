"""What the move from continuous time to a real loop costs: the Section 5 scenario over control
periods (continuous, 1, 2, 5, 10 ms) and encoder resolutions (ideal, 17, 14, 12 bit), FCFSMC
against Fixed TSMC.

"Continuous" evaluates the law at every 0.1 ms integration step with the true velocity; the
sampled rows difference the (quantised) positions at the control period. Measured over
10 s <= t <= 20 s, after convergence: the largest |e_i|, and the chattering as the mean
|Δτ| per control period summed over joints (Nm); the total variation is over the whole run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import write_text
from ..plotting import plt
from ..simulation import Sensor
from ._common import dump, run_all, save
from .experiment import LoopSettings, run_loop

PERIODS = {"continuous": None, "1 ms": 1e-3, "2 ms": 2e-3, "5 ms": 5e-3, "10 ms": 10e-3}
ENCODERS = {"ideal": None, "17 bit": 17, "14 bit": 14, "12 bit": 12}
LAWS = ("fcfsmc", "fixed-tsmc")


def measure(result) -> dict:
    """Errors and chattering after convergence; ``run_loop`` keeps one sample per control period."""
    late = result.t >= 10.0
    per_period = np.abs(np.diff(result.tau[late], axis=0)).sum(axis=1)
    return dict(max_abs_error=np.abs(result.e[late]).max(axis=0).tolist(),
                chattering=float(per_period.mean()), total_variation=result.metrics.total_variation,
                max_torque_jump=result.metrics.max_torque_jump, status=result.status)


def run(out: Path, settings: LoopSettings | None = None, M0: str = "nominal", progress=None) -> dict:
    settings = LoopSettings(M0=M0) if settings is None else settings
    cases = [(pname, period, ename, bits, law) for pname, period in PERIODS.items() for ename, bits in ENCODERS.items()
             for law in LAWS]

    def one(case):
        pname, period, ename, bits, law = case
        if period is None:  # the law at every integration step, with the true velocity
            result = run_loop(law, settings, control_period=settings.dt, sensor=Sensor(encoder_bits=bits))
        else:
            result = run_loop(law, settings, control_period=period, sensor=Sensor(encoder_bits=bits, velocity="difference"))
        return dict(control_period=pname, encoder=ename, controller=law, **measure(result))

    rows = run_all(one, cases, progress)
    files = [dump(out, "sampling.json", rows)]
    write_text(out / "sampling.md", _markdown(rows))
    files.append("sampling.md")
    files.append(save(_figure(rows), out, "sampling.png"))
    return dict(files=files, rows=rows)


def _markdown(rows) -> str:
    lines = ["# Sampling study (Section 5 scenario, t = 10-20 s)", "",
             "| period | encoder | controller | max abs e1 (rad) | max abs e2 (rad) | chattering (Nm/period) | TV |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['control_period']} | {r['encoder']} | {r['controller']} | {r['max_abs_error'][0]:.2e} | "
                     f"{r['max_abs_error'][1]:.2e} | {r['chattering']:.3g} | {r['total_variation']:.4g} |")
    return "\n".join(lines) + "\n"


def _figure(rows):
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    periods = list(PERIODS)
    for law, style in zip(LAWS, ("-", "--")):
        for ename in ENCODERS:
            sel = [r for r in rows if r["controller"] == law and r["encoder"] == ename]
            err = [max(r["max_abs_error"]) for r in sel]
            chat = [max(r["chattering"], 1e-12) for r in sel]
            axes[0].semilogy(periods, err, style, marker="o", label=f"{law}, {ename}")
            axes[1].semilogy(periods, chat, style, marker="o", label=f"{law}, {ename}")
    axes[0].set_title("largest |e| after convergence (rad)")
    axes[1].set_title("chattering: mean |Δτ| per control period (Nm)")
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle("Control period and encoder resolution: FCFSMC (solid) against Fixed TSMC (dashed)")
    fig.tight_layout()
    return fig

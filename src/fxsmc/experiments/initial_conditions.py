"""Table 2 and Fig. 9: FCFSMC and Fixed TSMC (p = 0.2) from the initial states I2-I8; the four
percentages of Section 4.1 (70.53 %, 45.07 %; spreads 9.37 % / 23.37 % and 0.73 % / 31.6 %)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plotting import plt
from ..references import paper_reference
from ._common import dump, paper_run, run_all, save

from ..paper import TABLE2
PAPER_PERCENT = {"max_abs_tau1_ratio": 70.53, "max_abs_tau2_ratio": 45.07, "spread_tau1": {"fcfsmc": 9.37, "fixed-tsmc": 23.37},
                 "spread_tau2": {"fcfsmc": 0.73, "fixed-tsmc": 31.6}}


def run(out: Path, t_final: float = 2.0, M0: str = "nominal", progress=None) -> dict:
    names = [f"I{i}" for i in range(2, 9)]
    qd0 = paper_reference().evaluate(0.0)[0]
    cases = [(ic, name) for ic in names for name in ("fcfsmc", "fixed-tsmc")]
    metrics = run_all(lambda case: paper_run(case[1], 0.2, M0=M0, t_final=t_final, q0=TABLE2[case[0]], keep_every=10**6).metrics,
                      cases, progress)
    table = {}
    for (ic, name), m in zip(cases, metrics):
        q0 = TABLE2[ic]
        row = table.setdefault(ic, {"q0": list(q0), "initial_error_table2": list(qd0 - np.array(q0))})  # Table 2 prints q_d(0) - q(0) (paper-notes item 4)
        row[name] = {"max_tau1": m.torque_max[0], "min_tau2": m.torque_min[1], "max_abs": [max(abs(a), abs(b)) for a, b in zip(m.torque_min, m.torque_max)],
                     "settling_time": m.settling_time}

    def col(name, key, j=None):
        return np.array([table[ic][name][key] if j is None else table[ic][name][key][j] for ic in names])

    def spread(v):
        v = np.abs(v)
        return float(100 * (v.max() - v.min()) / v.max())

    percent = {
        "max_abs_tau1_ratio": float(100 * col("fcfsmc", "max_abs", 0).max() / col("fixed-tsmc", "max_abs", 0).max()),
        "max_abs_tau2_ratio": float(100 * col("fcfsmc", "max_abs", 1).max() / col("fixed-tsmc", "max_abs", 1).max()),
        "spread_tau1": {n: spread(col(n, "max_tau1")) for n in ("fcfsmc", "fixed-tsmc")},
        "spread_tau2": {n: spread(col(n, "min_tau2")) for n in ("fcfsmc", "fixed-tsmc")},
    }
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    xs = np.arange(len(names))
    for off, name in ((-0.2, "fcfsmc"), (0.2, "fixed-tsmc")):
        axes[0].bar(xs + off, col(name, "max_tau1"), width=0.4, label=name)
        axes[1].bar(xs + off, col(name, "min_tau2"), width=0.4, label=name)
    for ax, title in zip(axes, ("max τ1 (Nm)", "min τ2 (Nm)")):
        ax.set_xticks(xs, names)
        ax.set_title(title)
    axes[0].legend()
    fig.suptitle("Fig. 9: torque extremes from the initial states I2-I8, p = 0.2")
    fig.tight_layout()
    files = [save(fig, out, "fig09_initial_conditions.png"),
             dump(out, "initial_conditions.json", {"table": table, "percentages": percent, "paper": PAPER_PERCENT})]
    return dict(files=files, table=table, percentages=percent)

"""Table 3: settling time, torque range, TV (73), MAE and energy (74) of the eight runs."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from .._io import write_text
from ._common import deviation, dump, paper_run, run_all

#: Table 3 as printed: (disturbance, p, controller, T(q1), T(q2), [τ1 range], [τ2 range], TV, MAE, E)
PAPER_TABLE3 = [
    ("N", 0.2, "fcfsmc", 0.754, 0.615, (-39.2, 369.0), (-303.8, 33.0), 1572.4, 0.0663, 3.59e8),
    ("N", 0.2, "fixed-tsmc", 0.832, 0.686, (-59.9, 499.6), (-674.1, 50.8), 2631.5, 0.0712, 3.86e8),
    ("N", 0.5, "fcfsmc", 1.056, 0.908, (-22.6, 25.8), (-26.7, 2.3), 164.9, 0.0722, 8.30e7),
    ("N", 0.5, "fixed-tsmc", 1.186, 1.043, (-19.2, 24.5), (-32.0, -0.1), 206.8, 0.0777, 7.58e7),
    ("Y", 0.5, "fcfsmc", 1.057, 0.902, (-22.9, 25.4), (-27.2, 3.7), 1.16e3, 0.0718, 8.33e7),
    ("Y", 0.5, "fixed-tsmc", 1.194, 1.038, (-19.6, 23.7), (-32.3, 1.3), 1.30e3, 0.0772, 7.59e7),
    ("Y", None, "sfsmc", 2.541, 2.390, (-108.9, 61.1), (-66.1, 29.3), 2.31e7, 0.0694, 3.47e8),
    ("Y", None, "nftsmc", 2.094, 1.835, (-49.9, 35.0), (-42.0, 14.7), 1.51e7, 0.1000, 3.35e8),
]

#: the horizon that fits the paper's MAE and energy best (docs/reproduction.md, measured)
DEFAULT_HORIZON = 4.0


def paper_rows() -> list[dict]:
    rows = []
    for d, p, c, t1, t2, r1, r2, tv, mae, e in PAPER_TABLE3:
        rows.append(dict(disturbance=d, p=p, controller=c, settling_time=[t1, t2], torque_range=[list(r1), list(r2)],
                         total_variation=tv, mae=mae, energy=e))
    return rows


def run(out: Path, *, t_final: float = DEFAULT_HORIZON, M0: str = "nominal", frequency: str = "200pi",
        energy: str = "sum", progress=None) -> dict:
    """Reproduce all eight rows; write table3.json, table3.csv and table3.md into ``out``."""
    rows = []
    paper = paper_rows()
    results = run_all(lambda ref: paper_run(ref["controller"], ref["p"], disturbance=ref["disturbance"] == "Y", M0=M0,
                                            t_final=t_final, frequency=frequency, keep_every=100_000), paper, progress)
    for ref, r in zip(paper, results):
        m = r.metrics
        row = dict(
            disturbance=ref["disturbance"], p=ref["p"], controller=ref["controller"],
            settling_time=m.settling_time,
            torque_range=[[lo, hi] for lo, hi in zip(m.torque_min, m.torque_max)],
            total_variation=m.total_variation, mae=m.mae,
            energy=m.energy_sum if energy == "sum" else m.energy_integral,
            energy_sum=m.energy_sum, energy_integral=m.energy_integral,
            max_torque_jump=m.max_torque_jump, max_torque_jump_time=m.max_torque_jump_time,
            paper={k: ref[k] for k in ("settling_time", "torque_range", "total_variation", "mae", "energy")},
        )
        row["deviation"] = dict(
            settling_time=[deviation(a, b) if a is not None else None for a, b in zip(m.settling_time, ref["settling_time"])],
            total_variation=deviation(row["total_variation"], ref["total_variation"]),
            mae=deviation(row["mae"], ref["mae"]),
            energy=deviation(row["energy"], ref["energy"]),
        )
        rows.append(row)
    settings = dict(t_final=t_final, M0=M0, disturbance_frequency=frequency, energy=energy, dt=1e-5, integrator="rk4")
    dump(out, "table3.json", rows)
    write_text(out / "table3.csv", _csv(rows))
    write_text(out / "table3.md", _markdown(rows, settings))
    return dict(rows=rows, settings=settings, files=["table3.json", "table3.csv", "table3.md"])


def _fmt(x, digits=4):
    if x is None:
        return "never"
    return f"{x:.{digits}g}"


def _pct(x):
    return "" if x is None else f"{100 * x:+.1f}%"


def _csv(rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["disturbance", "p", "controller", "T_q1", "T_q1_paper", "T_q2", "T_q2_paper", "tau1_min", "tau1_max",
                "tau1_paper", "tau2_min", "tau2_max", "tau2_paper", "TV", "TV_paper", "MAE", "MAE_paper", "E", "E_paper"])
    for r in rows:
        pp = r["paper"]
        w.writerow([r["disturbance"], r["p"] if r["p"] is not None else "", r["controller"],
                    r["settling_time"][0], pp["settling_time"][0], r["settling_time"][1], pp["settling_time"][1],
                    *r["torque_range"][0], " ".join(map(str, pp["torque_range"][0])),
                    *r["torque_range"][1], " ".join(map(str, pp["torque_range"][1])),
                    r["total_variation"], pp["total_variation"], r["mae"], pp["mae"], r["energy"], pp["energy"]])
    return buf.getvalue()


def _markdown(rows, settings) -> str:
    lines = [
        "# Table 3, reproduced beside the paper",
        "",
        f"Settings: horizon {settings['t_final']} s, dt = 1e-5 s, RK4, M0 = {settings['M0']}, disturbance "
        f"frequency {settings['disturbance_frequency']}, energy = {'Σ τᵀτ over steps' if settings['energy'] == 'sum' else '∫ τᵀτ dt'}.",
        "Each cell: reproduced / paper (deviation).",
        "",
        "| dist. | p | controller | T q1 (s) | T q2 (s) | τ1 range (Nm) | τ2 range (Nm) | TV | MAE | E |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        pp, dv = r["paper"], r["deviation"]
        st = [f"{_fmt(r['settling_time'][j])} / {pp['settling_time'][j]} ({_pct(dv['settling_time'][j])})" for j in range(2)]
        tr = [f"[{r['torque_range'][j][0]:.1f}, {r['torque_range'][j][1]:.1f}] / [{pp['torque_range'][j][0]}, {pp['torque_range'][j][1]}]" for j in range(2)]
        lines.append(
            f"| {r['disturbance']} | {r['p'] if r['p'] is not None else '-'} | {r['controller']} | {st[0]} | {st[1]} | "
            f"{tr[0]} | {tr[1]} | {_fmt(r['total_variation'])} / {_fmt(pp['total_variation'])} ({_pct(dv['total_variation'])}) | "
            f"{r['mae']:.4f} / {pp['mae']} ({_pct(dv['mae'])}) | {_fmt(r['energy'], 3)} / {_fmt(pp['energy'], 3)} ({_pct(dv['energy'])}) |"
        )
    return "\n".join(lines) + "\n"

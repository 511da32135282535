"""What a sweep reports: verify.json's summary, runs.csv, and the three figures. Nothing here
simulates; it reads the rows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import plotting
from .._io import save_figure, write_json, write_text
from ..bounds import settling_time_bound
from ..controllers import FCFSMC
from ..plotting import plt
from .sweep import format_rows


def theorem2_bound(controller, n: int) -> dict:
    """Theorem 2's T_r, T_s, T_max (eqs. 44-46) for the scenario's gains, or why it does not apply."""
    if not isinstance(controller, FCFSMC):
        return dict(T_r=None, T_s=None, T_max=None, applies=False,
                    note=f"Theorem 2 (eqs. 44-46) bounds FCFSMC only; this scenario's law is {controller.name}")
    c = controller
    b = settling_time_bound(n, k=c.k, K0=c.K0, K1=c.K1, K2=c.K2, r=c.r, p=c.p, q=c.q, m1=c.m1, m2=c.m2)
    return dict(T_r=b.T_r, T_s=b.T_s, T_max=b.T_max, applies=True,
                note="eqs. 44-46 with the scenario's gains; the proof assumes the unsmoothed law (33) and "
                     "bounds eq. (36)'s m1, m2 on M^-1 of the true plant")


def _num(v):
    return None if v is None or not math.isfinite(v) else float(v)


def summary(rows: dict[str, np.ndarray], n: int, bound: dict, t_final: float) -> dict:
    """verify.json's public keys from the rows (the later joint of each run)."""
    starts = len(rows["run"])
    status = rows["status"]
    st = rows["settling_time"]
    settled = np.isfinite(st)
    ok = status != "diverged"
    summ = dict(starts=starts, settled_fraction=float(settled.mean()))
    if settled.any():
        s = st[settled]
        summ["settling_time"] = dict(max=float(s.max()), p50=float(np.percentile(s, 50)),
                                     p99=float(np.percentile(s, 99)))
        w = int(np.flatnonzero(settled)[np.argmax(s)])
        summ["worst"] = dict(run=int(rows["run"][w]), q0=[float(rows[f"q0_{i + 1}"][w]) for i in range(n)],
                             dq0=[float(rows[f"dq0_{i + 1}"][w]) for i in range(n)], settling_time=float(st[w]))
    else:
        summ["settling_time"] = dict(max=None, p50=None, p99=None)
        summ["worst"] = dict(run=None, q0=None, dq0=None, settling_time=None)
    summ["bound"] = bound
    pk = rows["peak_torque"][ok & np.isfinite(rows["peak_torque"])]
    summ["peak_torque"] = dict(max=_num(pk.max()) if pk.size else None,
                               p99=_num(np.percentile(pk, 99)) if pk.size else None,
                               over="runs that did not diverge")
    counts = {k: int(np.sum(status == k)) for k in ("ok", "not-settled", "diverged", "failed")}
    summ["status_counts"] = counts
    summ["not_settled_runs"] = [int(r) for r in rows["run"][~settled]]
    summ["horizon_s"] = t_final
    if bound["applies"]:
        summ["above_T_max"] = int(np.sum(st[settled] > bound["T_max"]))
    return summ


def write_outputs(folder: Path, rows: dict[str, np.ndarray], summ: dict) -> list[str]:
    """runs.csv, verify.json and the figures into ``folder`` (the output set's temporary folder)."""
    public = {k: v for k, v in rows.items()}
    write_text(folder / "runs.csv", ",".join(public) + "\n" + format_rows(public))
    write_json(folder / "verify.json", summ)
    files = ["verify.json", "runs.csv"]
    for name, fig in (("settling_histogram.png", histogram(rows, summ)),
                      ("settling_vs_error.png", versus_error(rows, "settling_time", "settling time (s), later joint", summ)),
                      ("peak_torque_vs_error.png", versus_error(rows, "peak_torque", "peak |τ| (Nm)", None, log=True))):
        save_figure(fig, folder / name)
        plotting.close(fig)
        files.append(name)
    return files


def histogram(rows, summ):
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    st = rows["settling_time"]
    s = st[np.isfinite(st)]
    if s.size:
        ax.hist(s, bins=60, color="C0")
    b = summ["bound"]
    if b["applies"]:
        ax.axvline(b["T_max"], color="C3", ls="--", label=f"T_max = {b['T_max']:.3g} s (Theorem 2)")
        ax.legend()
    missing = summ["starts"] - s.size
    ax.set_xlabel("settling time (s), later joint")
    ax.set_ylabel("runs")
    ax.set_title(f"{summ['starts']} starts, {missing} not settled or diverged")
    fig.tight_layout()
    return fig


def versus_error(rows, key, label, summ, log=False):
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    x, y = rows["initial_error_norm"], rows[key]
    good = np.isfinite(y)
    ax.scatter(x[good], y[good], s=3, alpha=0.5)
    bad = ~good | (rows["status"] == "diverged")
    if bad.any():
        ax.scatter(x[bad], np.full(bad.sum(), np.nanmax(y[good]) if good.any() else 1.0), s=8, marker="x", color="C3",
                   label="not settled / diverged")
        ax.legend()
    if summ is not None and summ["bound"]["applies"]:
        ax.axhline(summ["bound"]["T_max"], color="C3", ls="--", label="T_max")
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("‖e(0)‖ (rad)")
    ax.set_ylabel(label)
    fig.tight_layout()
    return fig

"""Figures from results. Nothing here simulates: compute, then measure, then plot.

Every axis carries its unit; a figure with several runs has one legend above the panels, where
it hides no data; the per-joint grids of a robot (beyond three joints) put four panels a row
and show the error on a symmetric log scale, since it spans decades from e(0) to the settling
threshold; torque limits and T_max, when given, are drawn as dashed lines.

Layout is fixed margins in inches (:func:`_margins`), never ``tight_layout``: its bounding-box
pass over every tick label cost 1.1 s a figure for the 7-joint grids (benchmarks/bench_report.py
times the figures).
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .simulation import SimulationResult  # noqa: E402

STYLES = {"fcfsmc": "-", "fixed-tsmc": "--", "sfsmc": "-.", "nftsmc": ":", "pd-gravity": (0, (3, 1, 1, 1))}
LABELS = {"fcfsmc": "FCFSMC", "fixed-tsmc": "Fixed TSMC", "sfsmc": "SFSMC", "nftsmc": "NFTSMC", "pd-gravity": "PD + gravity"}
#: linear range of the symmetric log scale of the error grids (rad): below Table 3's threshold 1e-4
ERROR_LINTHRESH = 1e-5


def _runs(results) -> Mapping[str, SimulationResult]:
    return results if isinstance(results, Mapping) else {results.info.get("controller", "run"): results}


def _margins(fig, axes, title: str, legend: bool, left: float = 0.8, bottom: float = 0.55, wspace: float = 0.42,
             hspace: float = 0.42) -> None:
    """Fixed margins (inches): room for the y labels, the x labels, the title and a legend row."""
    w, h = fig.get_size_inches()
    top = 0.15 + (0.35 if title else 0.0) + (0.3 if legend else 0.0)
    fig.subplots_adjust(left=left / w, right=1 - 0.2 / w, bottom=bottom / h, top=1 - top / h, wspace=wspace, hspace=hspace)
    if title:
        fig.suptitle(title, y=1 - 0.08 / h, va="top")
    if legend:
        entries = {}
        for ax in axes:  # every labelled line of every panel, once (a limit or T_max may be on some only)
            for handle, label in zip(*ax.get_legend_handles_labels()):
                entries.setdefault(label, handle)
        fig.legend(list(entries.values()), list(entries), loc="upper center",
                   bbox_to_anchor=(0.5, 1 - (0.1 + (0.35 if title else 0)) / h), ncol=len(entries), frameon=False,
                   fontsize=8)


def _grid(n: int, height: float = 2.4):
    """One panel per joint in rows of at most four: readable for a 7-joint arm."""
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.9 * cols, height * rows + 0.9), sharex=True, squeeze=False)
    for k in range(n, rows * cols):
        axes.flat[k].set_visible(False)
    for k in range(n):
        if k + cols >= n:  # the lowest panel of its column: its time axis is the one read
            axes.flat[k].xaxis.set_tick_params(labelbottom=True)
            axes.flat[k].set_xlabel("t (s)")
    return fig, axes.flat


def _limit_lines(ax, limit) -> None:
    if limit is not None and np.isfinite(limit) and limit > 0:
        for sign in (1, -1):
            ax.axhline(sign * limit, color="C3", ls="--", lw=0.8, label="torque limit" if sign > 0 else None)


def _t_max_line(ax, T_max) -> None:
    if T_max is not None and np.isfinite(T_max):
        ax.axvline(T_max, color="C3", ls="--", lw=0.8, label=f"T_max = {T_max:.3g} s")


def tracking_figure(results, title: str = "", error_ylim: float | None = None, T_max: float | None = None):
    """Positions against the reference (top) and errors e = q - q_d (bottom), one column per joint;
    beyond three joints, the errors alone in a grid of panels (symmetric log scale). ``T_max``
    (Theorem 2, eq. 46) is drawn as a vertical line on the errors."""
    runs = _runs(results)
    n = next(iter(runs.values())).n
    if n > 3:
        return _panel_grid(runs, n, "e", "e{i} (rad)", title, log=True, ylim=error_ylim, T_max=T_max)
    fig, axes = plt.subplots(2, n, figsize=(5.2 * n, 6), sharex=True, squeeze=False)
    for name, r in runs.items():
        style = STYLES.get(name, "-")
        for i in range(n):
            axes[0, i].plot(r.t, r.q[:, i], linestyle=style, label=LABELS.get(name, name))
            axes[1, i].plot(r.t, r.e[:, i], linestyle=style, label=LABELS.get(name, name))
    first = next(iter(runs.values()))
    for i in range(n):
        axes[0, i].plot(first.t, first.q_d[:, i], "k", lw=0.8, alpha=0.6, label="reference q_d")
        axes[0, i].set_ylabel(f"q{i + 1} (rad)")
        axes[1, i].set_ylabel(f"e{i + 1} (rad)")
        axes[1, i].set_xlabel("t (s)")
        if error_ylim is not None:
            axes[1, i].set_ylim(-error_ylim, error_ylim)
        axes[1, i].axhline(0.0, color="k", lw=0.5)
        _t_max_line(axes[1, i], T_max)
    _margins(fig, list(axes.flat), title, legend=True, left=0.75, hspace=0.12)
    return fig


def _panel_grid(runs, n: int, signal: str, label: str, title: str, log: bool = False, ylim=None, limits=None,
                T_max=None):
    """One panel per joint of ``signal`` (a SimulationResult attribute) for every run."""
    fig, axes = _grid(n)
    for name, r in runs.items():
        values = getattr(r, signal)
        for i in range(n):
            axes[i].plot(r.t, values[:, i], linestyle=STYLES.get(name, "-"), lw=0.9, label=LABELS.get(name, name))
    for i in range(n):
        axes[i].set_ylabel(label.format(i=i + 1), fontsize=9)
        axes[i].tick_params(labelsize=8)
        if log:
            axes[i].set_yscale("symlog", linthresh=ERROR_LINTHRESH)
            axes[i].axhline(0.0, color="k", lw=0.5)
        if ylim is not None:
            axes[i].set_ylim(-ylim, ylim)
        _limit_lines(axes[i], None if limits is None else limits[i])
        _t_max_line(axes[i], T_max)
    _margins(fig, axes, title, legend=True, left=0.85, wspace=0.5, hspace=0.3)
    return fig


def torque_figure(results, title: str = "", limits=None):
    """Applied torque per joint (a grid of panels beyond three joints); ``limits`` (N m, one per
    joint: the saturation or the URDF's effort limits) are drawn as dashed lines at ±limit."""
    runs = _runs(results)
    n = next(iter(runs.values())).n
    limits = None if limits is None else np.broadcast_to(np.asarray(limits, dtype=float), (n,))
    if n > 3:
        return _panel_grid(runs, n, "tau", "τ{i} (N m)", title, limits=limits)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 3.6), squeeze=False)
    for name, r in runs.items():
        for i in range(n):
            axes[0, i].plot(r.t, r.tau[:, i], linestyle=STYLES.get(name, "-"), lw=0.9, label=LABELS.get(name, name))
    for i in range(n):
        axes[0, i].set_ylabel(f"τ{i + 1} (N m)")
        axes[0, i].set_xlabel("t (s)")
        _limit_lines(axes[0, i], None if limits is None else limits[i])
    _margins(fig, axes[0], title, legend=True, left=0.75)
    return fig


def close(fig) -> None:
    plt.close(fig)

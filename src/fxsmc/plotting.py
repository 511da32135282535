"""Figures from results. Nothing here simulates: compute, then measure, then plot."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .simulation import SimulationResult  # noqa: E402

STYLES = {"fcfsmc": "-", "fixed-tsmc": "--", "sfsmc": "-.", "nftsmc": ":", "pd-gravity": (0, (3, 1, 1, 1))}
LABELS = {"fcfsmc": "FCFSMC", "fixed-tsmc": "Fixed TSMC", "sfsmc": "SFSMC", "nftsmc": "NFTSMC", "pd-gravity": "PD + gravity"}


def _runs(results) -> Mapping[str, SimulationResult]:
    return results if isinstance(results, Mapping) else {results.info.get("controller", "run"): results}


def _grid(n: int, height: float = 2.4):
    """One panel per joint in rows of at most four: readable for a 7-joint arm."""
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, height * rows + 0.6), sharex=True, squeeze=False)
    for k in range(n, rows * cols):
        axes.flat[k].set_visible(False)
    return fig, axes.flat


def tracking_figure(results, title: str = "", error_ylim: float | None = None):
    """Positions against the reference (top) and errors e = q - q_d (bottom), one column per joint;
    beyond three joints, the errors alone in a grid of panels (symmetric log scale)."""
    runs = _runs(results)
    n = next(iter(runs.values())).n
    if n > 3:
        return _error_grid(runs, n, title, error_ylim)
    fig, axes = plt.subplots(2, n, figsize=(5.5 * n, 6), sharex=True, squeeze=False)
    for name, r in runs.items():
        style = STYLES.get(name, "-")
        for i in range(n):
            axes[0, i].plot(r.t, r.q[:, i], linestyle=style, label=LABELS.get(name, name))
            axes[1, i].plot(r.t, r.e[:, i], linestyle=style, label=LABELS.get(name, name))
    first = next(iter(runs.values()))
    for i in range(n):
        axes[0, i].plot(first.t, first.q_d[:, i], "k", lw=0.8, alpha=0.6, label="reference")
        axes[0, i].set_ylabel(f"q{i + 1} (rad)")
        axes[1, i].set_ylabel(f"e{i + 1} (rad)")
        axes[1, i].set_xlabel("t (s)")
        if error_ylim is not None:
            axes[1, i].set_ylim(-error_ylim, error_ylim)
        axes[1, i].axhline(0.0, color="k", lw=0.5)
    axes[0, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _panel_grid(runs, n: int, signal: str, label: str, title: str, log_error: bool = False, ylim=None):
    """One panel per joint of ``signal`` (a SimulationResult attribute) for every run."""
    fig, axes = _grid(n)
    for name, r in runs.items():
        values = getattr(r, signal)
        for i in range(n):
            axes[i].plot(r.t, values[:, i], linestyle=STYLES.get(name, "-"), lw=0.9, label=LABELS.get(name, name))
    for i in range(n):
        axes[i].set_title(label.format(i=i + 1), fontsize=9)
        if log_error:
            axes[i].set_yscale("symlog", linthresh=1e-4)
            axes[i].axhline(0.0, color="k", lw=0.5)
        if ylim is not None:
            axes[i].set_ylim(-ylim, ylim)
    for ax in axes[max(n - 4, 0):n]:
        ax.set_xlabel("t (s)")
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _error_grid(runs, n: int, title: str, error_ylim: float | None):
    return _panel_grid(runs, n, "e", "e{i} (rad)", title, log_error=True, ylim=error_ylim)


def torque_figure(results, title: str = ""):
    """Applied torque per joint (a grid of panels beyond three joints)."""
    runs = _runs(results)
    n = next(iter(runs.values())).n
    if n > 3:
        return _panel_grid(runs, n, "tau", "τ{i} (N m)", title)
    fig, axes = plt.subplots(1, n, figsize=(5.5 * n, 3.6), squeeze=False)
    for name, r in runs.items():
        for i in range(n):
            axes[0, i].plot(r.t, r.tau[:, i], linestyle=STYLES.get(name, "-"), lw=0.9, label=LABELS.get(name, name))
    for i in range(n):
        axes[0, i].set_ylabel(f"τ{i + 1} (Nm)")
        axes[0, i].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def close(fig) -> None:
    plt.close(fig)

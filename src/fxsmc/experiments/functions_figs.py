"""Figs. 1, 2, 3 and 5: s^p and its derivatives, s^p for different p, s^q, and the three
functions s^p, s1^p, s2 compared near the origin."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import functions as F
from ..plotting import plt
from ._common import dump, save


def run(out: Path, progress=None) -> dict:
    files = []
    x = np.linspace(-0.05, 0.05, 2001)
    delta = 0.01
    # Fig. 1: s^p, f^p, g^p with p = 0.5, delta = 0.01
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for ax, fn, label in zip(axes, (F.s_p, F.f_p, F.g_p), ("s^p(x)", "s^p'(x) = f^p(x)", "s^p''(x) = g^p(x)")):
        ax.plot(x, fn(x, 0.5, delta))
        ax.axvline(delta, color="k", lw=0.4, ls=":")
        ax.axvline(-delta, color="k", lw=0.4, ls=":")
        ax.set_title(label)
        ax.set_xlabel("x")
    fig.suptitle("Fig. 1: s^p and its derivatives, p = 0.5, δ = 0.01")
    fig.tight_layout()
    files.append(save(fig, out, "fig01_sp_derivatives.png"))
    # Fig. 2: different p
    ps = (0.2, 0.4, 0.5, 0.6, 0.8)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for p in ps:
        for ax, fn in zip(axes, (F.s_p, F.f_p, F.g_p)):
            ax.plot(x, fn(x, p, delta), label=f"p = {p}")
    for ax, label in zip(axes, ("s^p", "f^p", "g^p")):
        ax.set_title(label)
        ax.set_xlabel("x")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 2: s^p and its derivatives for different p (δ = 0.01)")
    fig.tight_layout()
    files.append(save(fig, out, "fig02_sp_different_p.png"))
    # Fig. 3: s^q and h^q, q = 1.5
    xq = np.linspace(-2, 2, 801)
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    ax.plot(xq, F.s_q(xq, 1.5), label="s^q(x)")
    ax.plot(xq, F.h_q(xq, 1.5), label="s^q'(x) = h^q(x)")
    ax.set_xlabel("x")
    ax.legend()
    ax.set_title("Fig. 3: s^q and its slope, q = 1.5")
    fig.tight_layout()
    files.append(save(fig, out, "fig03_sq.png"))
    # Fig. 5: the three functions and their slopes near 0
    xs = np.linspace(-0.02, 0.02, 2001)
    curves = {"s^p (FCFSM)": (F.s_p(xs, 0.5, 0.01), F.f_p(xs, 0.5, 0.01)),
              "s1^p (Fixed TSM)": (F.fixed_tsm(xs, 0.5, 0.01), F.fixed_tsm_slope(xs, 0.5, 0.01)),
              "s2 (SFSM)": (F.sfsm(xs, 0.3), F.sfsm_slope(xs, 0.3))}
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for label, (v, d) in curves.items():
        axes[0].plot(xs, v, label=label)
        axes[1].plot(xs, d, label=label)
    axes[0].set_title("value")
    axes[1].set_title("first derivative")
    for ax in axes:
        ax.set_xlabel("x")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 5: s^p, s1^p, s2 (p = 0.5, δ = δ1 = 0.01, δ2 = 0.3)")
    fig.tight_layout()
    files.append(save(fig, out, "fig05_functions_compared.png"))
    numbers = {
        "l_coefficients_p0.5_delta0.01": F.sp_coefficients(0.5, 0.01),
        "slope_at_zero": {"s^p": F.f_p(0.0, 0.5, 0.01), "s1^p": F.fixed_tsm_slope(0.0, 0.5, 0.01), "s2": F.sfsm_slope(0.0, 0.3)},
        "slope_ratio_sp_over_s1p_at_zero": F.f_p(0.0, 0.5, 0.01) / F.fixed_tsm_slope(0.0, 0.5, 0.01),
        "value_at_0.005": {"s^p": F.s_p(0.005, 0.5, 0.01), "s1^p": F.fixed_tsm(0.005, 0.5, 0.01), "s2": F.sfsm(0.005, 0.3)},
        "fixed_tsm_slope_jump_at_delta1": [F.fixed_tsm_slope(0.01 - 1e-12, 0.5, 0.01), F.fixed_tsm_slope(0.01, 0.5, 0.01)],
        "slope_at_zero_for_p": {str(p): F.f_p(0.0, p, delta) for p in ps},
    }
    files.append(dump(out, "functions.json", numbers))
    if progress:
        progress(1.0)
    return dict(files=files, numbers=numbers)

"""The files of a tuning run: tune.json, pareto.png, best.toml, compare_tuned.md.

Figures and tables only read evaluations; nothing here simulates.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from .objectives import UNKNOWN

LABELS = {"settling_time": "settling time, worst start (s)", "chattering": "chattering, mean |Δτ| per period (N m)",
          "total_variation": "total variation (eq. 73)", "peak_torque": "peak |τ|, worst start (N m)",
          "energy": "energy ∫τᵀτ dt (eq. 74)", "mae": "MAE (rad)"}


def best_toml(data: dict, law: str, params: dict) -> dict:
    """The scenario with the chosen gains in [controller] (and without [tune], which
    ``fxsmc simulate`` does not read)."""
    out = copy.deepcopy({k: v for k, v in data.items() if k != "tune"})
    table = out.setdefault("controller", {})
    if table.get("type", "fcfsmc") != law:
        from .problem import law_parameters

        table = {"type": law, **law_parameters(table, law)}
        table = {k: (list(v) if isinstance(v, tuple) else v) for k, v in table.items()}
        out["controller"] = table
    table.update({k: float(v) for k, v in params.items()})
    return out


def write_toml(path: Path, data: dict) -> None:
    import tomli_w

    path.write_text("# written by fxsmc tune: the scenario with the chosen gains\n" + tomli_w.dumps(data))


def pareto_figure(trials, front, chosen, own, names):
    """The objective plane (first two objectives; one objective: against the trial number)."""
    from .. import plotting  # noqa: F401  (sets the non-interactive backend)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    x_name = names[0]
    y_name = names[1] if len(names) > 1 else None

    def xy(objs, number):
        return (objs[x_name], objs[y_name]) if y_name else (number, objs[x_name])

    bad = [xy(t.user_attrs["objectives"], t.number) for t in trials if not t.user_attrs.get("feasible")]
    bad = [p for p in bad if max(p) < UNKNOWN]
    good = [xy(t.user_attrs["objectives"], t.number) for t in trials if t.user_attrs.get("feasible")]
    if bad:
        ax.scatter(*zip(*bad), marker="x", s=14, color="0.65", label=f"infeasible ({len(bad)} shown)")
    if good:
        ax.scatter(*zip(*good), s=14, color="tab:blue", label=f"feasible ({len(good)})")
    if front:
        pts = sorted(xy(t.user_attrs["objectives"], t.number) for t in front)
        ax.plot(*zip(*pts), "o-", ms=5, color="tab:red", label=f"Pareto front ({len(front)})")
    if chosen is not None:
        ax.scatter(*xy(chosen.user_attrs["objectives"], chosen.number), marker="*", s=220, color="gold",
                   edgecolor="k", zorder=5, label="chosen")
    if own is not None and max(own.objectives.values()) < UNKNOWN:
        p = xy(own.objectives, -1)
        ax.scatter(*p, marker="D", s=60, color="k", zorder=5,
                   label="scenario's gains" + ("" if own.feasible else " (infeasible)"))
    ax.set_xlabel(LABELS[x_name] if y_name else "trial")
    ax.set_ylabel(LABELS[y_name] if y_name else LABELS[x_name])
    plotted = np.array(good + bad, dtype=float).reshape(-1, 2)
    for col, set_scale in ((0, ax.set_xscale), (1, ax.set_yscale)):
        values = plotted[:, col][plotted[:, col] > 0]
        if (col == 1 or y_name) and values.size and values.max() / values.min() > 100:
            set_scale("log")
    if len(names) > 2:
        ax.set_title(f"first two of {len(names)} objectives", fontsize=9)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:  # every trial diverged or failed: say so on the figure, not as a Matplotlib warning
        ax.text(0.5, 0.5, "no trial has finite objectives (see tune.json)", ha="center", va="center",
                transform=ax.transAxes)
    fig.tight_layout()
    return fig


def comparison_table(rows: list[dict], names) -> str:
    """Markdown: each tuned law on the same held-out starts, at its knee and at its front's best
    point in each objective (a knee depends on the front's shape; the ends do not)."""
    out = []
    picks = [("the chosen point (knee)", lambda r: r.get("chosen") and dict(r["chosen"], held_out=r["held_out"]))]
    picks += [(f"the front's best point in {k}", lambda r, k=k: (r.get("best") or {}).get(k)) for k in names]
    for title, pick in picks:
        head = ["law", "feasible on held-out", *names, "peak \\|τ\\| (N m)", "gains"]
        out += [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in rows:
            point = pick(r)
            if not point:
                out.append(f"| {r['law']} | no feasible trial |" + " |" * (len(head) - 2))
                continue
            ho = point["held_out"]
            gains = ", ".join(f"{k}={v:.4g}" for k, v in sorted(point["params"].items()))
            vals = " | ".join(_fmt(ho["objectives"][k]) for k in names)
            out.append(f"| {r['law']} | {'yes' if ho['feasible'] else 'no'} | {vals} | {_fmt(ho['peak_torque'])} | {gains} |")
        out.append("")
    return "\n".join(out)


def _fmt(v) -> str:
    return "n/a" if v is None or v >= UNKNOWN else f"{v:.4g}"

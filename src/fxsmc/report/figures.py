"""Figures embedded in the page as data URLs (the PNGs stay beside it as files)."""

from __future__ import annotations

import base64
from pathlib import Path

from .page import attr, esc

#: captions of the figures the commands write (a figure not listed is captioned by its name)
CAPTIONS = {
    "tracking_error.png": "Tracking error e = q − q_d per joint (eq. 10)",
    "tracking.png": "Tracking error of every law",
    "torque.png": "Applied torque τ per joint",
    "settling_histogram.png": "Distribution of the settling time over the sampled starts, against Theorem 2's T_max",
    "settling_vs_error.png": "Settling time against the initial error ‖e(0)‖",
    "peak_torque_vs_error.png": "Peak torque against the initial error ‖e(0)‖",
    "pareto.png": "Objective plane: trials, the Pareto front and the chosen point",
    "residuals.png": "Identification residuals",
}


def figure(path: Path) -> str:
    """One ``<figure>`` with the PNG inline and a link to the file."""
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    caption = CAPTIONS.get(path.name, path.stem.replace("_", " "))
    return (f'<figure><img alt="{attr(caption)}" src="data:image/png;base64,{data}">'
            f'<figcaption>{esc(caption)} · <a href="{attr(path.name)}">{esc(path.name)}</a></figcaption></figure>')


def figures(paths: list[Path]) -> str:
    """The PNGs ``paths``, those with a caption first (in the order of :data:`CAPTIONS`), then by name."""
    order = {name: k for k, name in enumerate(CAPTIONS)}
    paths = sorted(paths, key=lambda p: (order.get(p.name, len(order)), p.name))
    return "\n".join(figure(p) for p in paths)

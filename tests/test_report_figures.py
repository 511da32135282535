"""The figures of plotting.py as a reader sees them: a unit on every axis, one legend that covers
no panel, the 7-joint grid in rows of four on a symmetric log scale, limits and T_max as lines,
and no tight-layout pass."""

from __future__ import annotations

import numpy as np
import pytest

from fxsmc import plotting
from fxsmc.simulation import SimulationResult


def result(n: int, samples: int = 400, seed: int = 0) -> SimulationResult:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, samples)
    e0 = rng.uniform(-0.5, 0.5, n)
    q_d = np.sin(t[:, None] + np.arange(n))
    q = q_d + e0 * np.exp(-5 * t[:, None])  # errors from 0.5 down to 1e-5 rad: five decades
    tau = 10 * np.cos(3 * t[:, None] + np.arange(n))
    z = np.zeros_like(q)
    return SimulationResult(t=t, q=q, dq=z, q_d=q_d, dq_d=z, s=z, tau=tau, tau_parts=np.stack([tau, z, z]),
                            metrics=None, info={"controller": "fcfsmc"})


def visible(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def overlaps(a, b) -> bool:
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


@pytest.mark.parametrize("n", [2, 7])
@pytest.mark.parametrize("make", [plotting.tracking_figure, plotting.torque_figure])
def test_units_on_every_axis_and_a_legend_that_hides_nothing(make, n):
    runs = {"fcfsmc": result(n), "nftsmc": result(n, seed=1)}
    fig = make(runs, "title")
    try:
        axes = visible(fig)
        assert len(axes) == (2 * n if make is plotting.tracking_figure and n <= 3 else n)
        for ax in axes:
            assert "(rad)" in ax.get_ylabel() or "(N m)" in ax.get_ylabel(), ax.get_ylabel()
        columns = {}
        for ax in axes:  # the lowest panel of each column is labelled with time and its ticks
            box = ax.get_position()
            if box.x0 not in columns or box.y0 < columns[box.x0].get_position().y0:
                columns[box.x0] = ax
        for ax in columns.values():
            assert ax.get_xlabel() == "t (s)"
            assert any(label.get_visible() for label in ax.get_xticklabels())
        assert fig.get_layout_engine() is None  # fixed margins, no tight-bbox pass
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        (legend,) = fig.legends
        box = legend.get_window_extent(renderer)
        assert not any(overlaps(box, ax.get_window_extent(renderer)) for ax in axes)
        assert {"FCFSMC", "NFTSMC"} <= {t.get_text() for t in legend.get_texts()}
        for ax in axes:  # nothing drawn outside the figure: every label fits
            outer = ax.get_tightbbox(renderer)
            assert outer.x0 >= -1 and outer.x1 <= fig.bbox.x1 + 1
    finally:
        plotting.close(fig)


def test_seven_joints_in_rows_of_four_on_a_log_scale():
    fig = plotting.tracking_figure(result(7))
    try:
        axes = visible(fig)
        assert len({round(ax.get_position().y0, 3) for ax in axes}) == 2
        assert len({round(ax.get_position().x0, 3) for ax in axes}) == 4
        assert all(ax.get_yscale() == "symlog" for ax in axes)
    finally:
        plotting.close(fig)


@pytest.mark.parametrize("n", [2, 7])
def test_limits_and_T_max_are_lines(n):
    limits = np.arange(1, n + 1) * 5.0
    fig = plotting.torque_figure(result(n), limits=limits)
    try:
        for i, ax in enumerate(visible(fig)):
            levels = sorted(line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() == "--")
            assert levels == [-limits[i], limits[i]]
    finally:
        plotting.close(fig)
    fig = plotting.tracking_figure(result(n), T_max=1.5)
    try:
        lines = [line for ax in visible(fig) for line in ax.get_lines() if line.get_label().startswith("T_max")]
        assert lines and all(line.get_xdata()[0] == 1.5 for line in lines)
        assert any(t.get_text() == "T_max = 1.5 s" for t in fig.legends[0].get_texts())
    finally:
        plotting.close(fig)

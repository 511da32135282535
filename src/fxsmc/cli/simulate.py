"""``fxsmc simulate``: one scenario, its metrics, trajectory and figures."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import EXIT_RUN, app, fail, guarded, progress_bar, say


@app.command()
@guarded
def simulate(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    out: Path = typer.Option(..., "--out", help="output folder (replaced whole by the new set)"),
) -> None:
    """Run one scenario; write metrics.json, trajectory.csv and figures into OUT."""
    from .._io import check_output_folder, output_set
    from ..report import write_report
    from ..scenario import load
    from ..simulation import SimulationDiverged

    check_output_folder(out)
    sc = load(scenario)
    for warning in sc.warnings:
        say(warning, "yellow", "warning: ")
    bar, update = progress_bar(f"simulating {sc.controller.name}")
    diverged = None
    with bar:
        try:
            result = sc.run(progress=update)
        except SimulationDiverged as exc:
            diverged, result = exc, exc.result
    with output_set(out) as tmp:
        write_run(result, tmp)
        write_report(tmp, scenario=scenario, results={sc.controller.name: result})
    if diverged is not None:
        raise fail(f"{diverged}; partial results written to {out}", EXIT_RUN)
    bad = nonfinite(result)
    if bad:
        raise fail(f"the run produced non-finite values ({', '.join(bad)}; written as null in metrics.json); "
                   f"results written to {out}", EXIT_RUN)
    m = result.metrics
    settle = ", ".join("never" if t is None or t != t else f"{t:.4g}" for t in m.settling_time)
    say(f"settling time [{settle}] s, total variation {m.total_variation:.4g}, MAE {m.mae:.4g}; wrote {out}")


def write_run(result, out: Path) -> None:
    """metrics.json, trajectory.csv, tracking_error.png and torque.png of one run into ``out``."""
    from .. import plotting
    from .._io import save_figure, write_json

    data = result.metrics.to_dict()
    data.update(status=result.status, message=result.message, info=result.info)
    write_json(out / "metrics.json", data)
    result.to_csv(out / "trajectory.csv")
    for name, make in (("tracking_error.png", plotting.tracking_figure), ("torque.png", plotting.torque_figure)):
        fig = make(result)
        save_figure(fig, out / name)
        plotting.close(fig)


def nonfinite(result) -> list[str]:
    """Names of the metrics and stored signals that hold NaN or inf."""
    import numpy as np

    bad = list(result.metrics.to_dict()["nonfinite"])
    for name in ("q", "dq", "q_d", "tau"):
        if not np.all(np.isfinite(getattr(result, name))):
            bad.append(f"trajectory {name}")
    return bad

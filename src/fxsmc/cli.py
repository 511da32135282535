"""The ``fxsmc`` command line."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from . import plotting
from ._io import save_figure, write_json
from .experiments import EXPERIMENTS
from .scenario import ScenarioError, load
from .simulation import SimulationDiverged

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Fixed-time sliding mode control of uncertain manipulators.")
console = Console(stderr=True)


def progress_bar(description: str):
    """A Rich progress bar and a callback taking the completed fraction."""
    bar = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                   TimeElapsedColumn(), console=console, transient=True)
    task = bar.add_task(description, total=1.0)
    return bar, (lambda fraction: bar.update(task, completed=fraction))


@app.command()
def simulate(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    out: Path = typer.Option(..., "--out", help="output folder"),
) -> None:
    """Run one scenario; write metrics.json, trajectory.csv and figures into OUT."""
    try:
        sc = load(scenario)
    except (ScenarioError, ValueError) as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    bar, update = progress_bar(f"simulating {sc.controller.name}")
    diverged = None
    with bar:
        try:
            result = sc.run(progress=update)
        except SimulationDiverged as exc:
            diverged, result = exc, exc.result
    _write_run(result, out)
    if diverged is not None:
        console.print(f"[red]error:[/red] {diverged} — partial results written to {out}")
        raise typer.Exit(1)
    m = result.metrics
    console.print(f"settling time {m.settling_time} s, total variation {m.total_variation:.4g}, MAE {m.mae:.4g}; wrote {out}")


def _write_run(result, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    data = result.metrics.to_dict()
    data.update(status=result.status, message=result.message, info=result.info)
    write_json(out / "metrics.json", data)
    result.to_csv(out / "trajectory.csv")
    for name, fig in (("tracking_error.png", plotting.tracking_figure(result)), ("torque.png", plotting.torque_figure(result))):
        save_figure(fig, out / name)
        plotting.close(fig)


@app.command()
def reproduce(
    names: list[str] = typer.Argument(None, help="experiments to run (default: all): " + ", ".join(EXPERIMENTS)),
    out: Path = typer.Option(Path("out"), "--out", help="output folder"),
    m0: str = typer.Option("nominal", "--m0", help="M0 reading for the Section 4 laws: nominal or scalar (NOTES.md item 7)"),
) -> None:
    """Reproduce the paper's tables and figures: PNG figures and the JSON numbers behind them."""
    import time

    selected = names or list(EXPERIMENTS)
    unknown = [n for n in selected if n not in EXPERIMENTS]
    if unknown:
        console.print(f"[red]error:[/red] unknown experiment(s) {unknown}; valid: {', '.join(EXPERIMENTS)}")
        raise typer.Exit(2)
    if m0 not in ("nominal", "scalar"):
        console.print(f"[red]error:[/red] --m0 must be 'nominal' or 'scalar', got {m0!r}")
        raise typer.Exit(2)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    bar = Progress(TextColumn("{task.description:<20}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                   TimeElapsedColumn(), console=console)
    with bar:
        for name in selected:
            module, what = EXPERIMENTS[name]
            task = bar.add_task(name, total=1.0)
            kwargs = {} if name in ("functions", "surfaces") else {"M0": m0}
            result = module.run(out, progress=lambda f, task=task: bar.update(task, completed=f), **kwargs)
            bar.update(task, completed=1.0)
            console.print(f"{name}: {what} -> {', '.join(result['files'])}")
    if "table3" in selected:
        console.print((out / "table3.md").read_text())
    console.print(f"done in {time.perf_counter() - start:.1f} s; outputs in {out}")


@app.command()
def bound(
    n: int = typer.Option(2, help="number of joints"),
    k: float = 1.0, K0: float = 2.0, K1: float = 2.0, K2: float = 2.0, r: float = 1.2, p: float = 0.5, q: float = 1.5,
    m1: float = 0.09, m2: float = 0.2,
) -> None:
    """Print Theorem 2's settling-time bound (eqs. 44-46); defaults are Table 1."""
    from .bounds import settling_time_bound

    try:
        b = settling_time_bound(n, k=k, K0=K0, K1=K1, K2=K2, r=r, p=p, q=q, m1=m1, m2=m2)
    except ValueError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    typer.echo(f"T_r = {b.T_r:.6g} s, T_s = {b.T_s:.6g} s, T_max = {b.T_max:.6g} s")


@app.command("export-c")
def export_c_command(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    out: Path = typer.Option(..., "--out", help="output folder"),
    precision: str = typer.Option("double", "--precision", help="double or float"),
    prefix: str = typer.Option("fxsmc", "--prefix", help="C prefix of the public names: PREFIX_control, PREFIX_N"),
) -> None:
    """Write the scenario's law as C99 (PREFIX_law.h, PREFIX_law.c) and example_loop.c into OUT."""
    from .export import export_c

    try:
        files = export_c(scenario, out, precision=precision, prefix=prefix)
    except ValueError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    console.print(f"wrote {', '.join(f.name for f in files)} into {out}")


@app.command("tune")
def tune_command(
    scenario: Path = typer.Argument(..., help="scenario TOML file with a \\[tune] table"),
    out: Path = typer.Option(..., "--out", help="output folder: tune.json, pareto.png, best.toml (and study.db)"),
    storage: str = typer.Option(None, "--storage", help="Optuna RDB storage URL (default sqlite:///OUT/study.db)"),
    resume: bool = typer.Option(False, "--resume", help="continue the study in the storage (same scenario only)"),
    prefer: str = typer.Option(None, "--prefer", help="choose the front's best point in this objective, not the knee"),
    controllers: str = typer.Option(None, "--controllers", help="comma list: one study per law, same budget, compared"),
    trials: int = typer.Option(None, "--trials", help="trials to run now (default: \\[tune] trials; 0 with --resume: rewrite the outputs)"),
) -> None:
    """Tune the law's gains for a torque range over a set of starts (Optuna); see docs/tuning.md."""
    from .tune import TuneError, tune

    laws = [c.strip() for c in controllers.split(",") if c.strip()] if controllers else None
    bar = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} trials"),
                   TextColumn("Pareto {task.fields[front]}"), TimeElapsedColumn(), console=console, transient=True)
    tasks = {}

    def update(law, done, total, front):
        if law not in tasks:
            tasks[law] = bar.add_task(f"tuning {law}", total=total, front=0)
        bar.update(tasks[law], completed=done, front=front)

    try:
        with bar:
            report = tune(scenario, out, storage=storage, resume=resume, prefer=prefer, controllers=laws,
                          trials=trials, progress=update)
    except (TuneError, ValueError, OSError) as exc:
        console.print(f"error: {exc}", markup=False)
        raise typer.Exit(2) from None
    if report["chosen"] is None:
        console.print(f"no feasible trial in {report['trials']} (see tune.json); wrote {out}", markup=False)
        raise typer.Exit(1)
    ho = report["held_out"]
    console.print(f"{report['trials']} trials, {report['feasible']} feasible, Pareto front {len(report['pareto'])}; "
                  f"chosen {report['chosen']['params']}: {report['chosen']['objectives']}; held-out feasible "
                  f"{ho['feasible']}; wrote {out}", markup=False)


def main() -> None:  # pragma: no cover
    app()

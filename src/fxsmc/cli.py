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


@app.command()
def verify(
    scenario: Path = typer.Argument(..., help="scenario TOML file with a [verify] table"),
    out: Path = typer.Option(..., "--out", help="output folder (verify.json, runs.csv, figures)"),
    search: bool = typer.Option(False, "--search", help="also search the start box for the worst settling time"),
    backend: str = typer.Option("local", "--backend", help="local (threads) or dask"),
    scheduler: str = typer.Option(None, "--scheduler", help="dask scheduler address (default: a local cluster)"),
    resume: bool = typer.Option(False, "--resume", help="continue an interrupted sweep into OUT"),
    yes: bool = typer.Option(False, "--yes", help="allow more than a million starts"),
    chunk: int = typer.Option(None, "--chunk", help="runs per chunk (default: [verify] chunk, or 500)"),
    threads: int = typer.Option(None, "--threads", help="threads of the local backend"),
) -> None:
    """Check a law over the sampled starts of the scenario's [verify] table against Theorem 2."""
    from .verify import VerifyError
    from .verify import verify as run_verify
    from .verify.progress import chunk_bar

    try:
        with chunk_bar(console) as update:
            s = run_verify(scenario, out, search=search, backend=backend, scheduler=scheduler, resume=resume, yes=yes,
                           chunk=chunk, threads=threads, progress=update)
    except (VerifyError, ValueError) as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    st, b = s["settling_time"], s["bound"]
    console.print(f"{s['starts']} starts: settled {100 * s['settled_fraction']:.2f} %, settling time max {st['max']} s, "
                  f"p99 {st['p99']} s; T_max {b['T_max']} s; {s['throughput_traj_steps_per_s']:.3g} "
                  f"trajectory-steps/s; wrote {out}")


def main() -> None:  # pragma: no cover
    app()

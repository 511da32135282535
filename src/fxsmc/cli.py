"""The ``fxsmc`` command line.

No input gives a traceback: errors in the input (a scenario key, an option, ``--out``) print one
message naming it and exit 2; a run that diverges or produces non-finite numbers writes its
partial results and exits 1; an unexpected internal error prints one line and exits 1 (set
``FXSMC_DEBUG=1`` for the traceback). Messages are printed as plain text, never as Rich
markup, so a value such as ``"[/red]"`` prints as written.
"""

from __future__ import annotations

import functools
import os
import time
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.text import Text

from ._io import OutputError, check_output_folder, output_set, save_figure, write_json
from ._validation import ParameterError
from .experiments import EXPERIMENTS
from .scenario import load
from .simulation import SimulationDiverged, SimulationResult

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Fixed-time sliding mode control of uncertain manipulators.")
console = Console(stderr=True, markup=False, emoji=False, highlight=False, soft_wrap=True)
M0_CHOICES = ("nominal", "scalar")


def say(message: str, style: str | None = None, prefix: str = "") -> None:
    """Print a message literally (no markup, no emoji codes, no wrapping inside it)."""
    console.print(Text(prefix, style=style or "") + Text(message))


def fail(message: str, code: int = 2) -> typer.Exit:
    say(message, "bold red", "error: ")
    return typer.Exit(code)


def guarded(command):
    """Turn an unexpected exception into one line and exit code 1 (input errors are handled
    inside each command and exit 2)."""
    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except KeyboardInterrupt:
            raise fail("interrupted; the output folder was left as it was", 130) from None
        except Exception as exc:
            if os.environ.get("FXSMC_DEBUG"):
                raise
            raise fail(f"internal error {type(exc).__name__}: {exc} (a bug in fxsmc: please report it with the "
                       "input that caused it; FXSMC_DEBUG=1 shows the traceback)", 1) from None
    return wrapper


def progress_bar(description: str):
    """A Rich progress bar and a callback taking the completed fraction."""
    bar = Progress(TextColumn("{task.description}", markup=False), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                   TimeElapsedColumn(), console=console, transient=True)
    task = bar.add_task(description, total=1.0)
    return bar, (lambda fraction: bar.update(task, completed=fraction))


@app.command()
@guarded
def simulate(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    out: Path = typer.Option(..., "--out", help="output folder (replaced whole by the new set)"),
) -> None:
    """Run one scenario; write metrics.json, trajectory.csv and figures into OUT."""
    try:
        check_output_folder(out)
        sc = load(scenario)
    except ParameterError as exc:
        raise fail(str(exc)) from None
    bar, update = progress_bar(f"simulating {sc.controller.name}")
    diverged = None
    with bar:
        try:
            result = sc.run(progress=update)
        except SimulationDiverged as exc:
            diverged, result = exc, exc.result
    try:
        with output_set(out) as tmp:
            _write_run(result, tmp)
    except OutputError as exc:
        raise fail(str(exc)) from None
    if diverged is not None:
        raise fail(f"{diverged}; partial results written to {out}", 1)
    bad = _nonfinite(result)
    if bad:
        raise fail(f"the run produced non-finite values ({', '.join(bad)}; written as null in metrics.json); "
                   f"results written to {out}", 1)
    m = result.metrics
    say(f"settling time {m.settling_time} s, total variation {m.total_variation:.4g}, MAE {m.mae:.4g}; wrote {out}")


def _write_run(result: SimulationResult, out: Path) -> None:
    data = result.metrics.to_dict()
    data.update(status=result.status, message=result.message, info=result.info)
    write_json(out / "metrics.json", data)
    result.to_csv(out / "trajectory.csv")
    from . import plotting  # Matplotlib only once there is something to plot

    for name, make in (("tracking_error.png", plotting.tracking_figure), ("torque.png", plotting.torque_figure)):
        fig = make(result)
        save_figure(fig, out / name)
        plotting.close(fig)


def _nonfinite(result: SimulationResult) -> list[str]:
    """Names of the metrics and stored signals that hold NaN or inf."""
    bad = list(result.metrics.to_dict()["nonfinite"])
    for name in ("q", "dq", "q_d", "tau"):
        if not np.all(np.isfinite(getattr(result, name))):
            bad.append(f"trajectory {name}")
    return bad


@app.command()
@guarded
def reproduce(
    names: list[str] = typer.Argument(None, help="experiments to run (default: all): " + ", ".join(EXPERIMENTS)),
    out: Path = typer.Option(Path("out"), "--out", help="output folder (files of other experiments are kept)"),
    m0: str = typer.Option("nominal", "--m0", help="M0 of the Section 4 laws: nominal (M0(q) of the nominal model) "
                                                   "or scalar (eq. 41)"),
) -> None:
    """Reproduce the paper's tables and figures: PNG figures and the JSON numbers behind them."""
    selected = names or list(EXPERIMENTS)
    unknown = [n for n in selected if n not in EXPERIMENTS]
    if unknown:
        raise fail(f"unknown experiment(s) {', '.join(map(repr, unknown))}; valid: {', '.join(EXPERIMENTS)}")
    if m0 not in M0_CHOICES:
        raise fail(f"--m0 must be one of {', '.join(map(repr, M0_CHOICES))}, got {m0!r}")
    try:
        check_output_folder(out)
    except OutputError as exc:
        raise fail(str(exc)) from None
    start = time.perf_counter()
    bar = Progress(TextColumn("{task.description:<20}", markup=False), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                   TimeElapsedColumn(), console=console)
    try:
        with output_set(out, keep_others=True) as tmp:
            with bar:
                for name in selected:
                    module, what = EXPERIMENTS[name]
                    task = bar.add_task(name, total=1.0)
                    kwargs = {} if name in ("functions", "surfaces") else {"M0": m0}
                    result = module.run(tmp, progress=lambda f, task=task: bar.update(task, completed=f), **kwargs)
                    bar.update(task, completed=1.0)
                    say(f"{name}: {what} -> {', '.join(result['files'])}")
            table3 = (tmp / "table3.md").read_text() if "table3" in selected else None
    except OutputError as exc:
        raise fail(str(exc)) from None
    if table3 is not None:
        say(table3)
    say(f"done in {time.perf_counter() - start:.1f} s; outputs in {out}")


@app.command()
@guarded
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
        raise fail(str(exc)) from None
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


def main() -> None:  # pragma: no cover
    app()

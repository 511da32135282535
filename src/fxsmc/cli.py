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
    for warning in sc.warnings:
        say(warning, "yellow", "warning: ")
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


@app.command()
@guarded
def compare(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    controllers: str = typer.Option(",".join(("fcfsmc", "fixed-tsmc", "sfsmc", "nftsmc", "pd-gravity")),
                                    help="comma-separated laws; shared gains from [controller], "
                                         "per-law ones from [controllers.NAME]"),
    out: Path = typer.Option(..., "--out", help="output folder (replaced whole by the new set)"),
) -> None:
    """Run every law on the scenario's robot, reference and start; write compare.json/.csv/.md and figures."""
    from . import compare as cmp

    names = [c.strip() for c in controllers.split(",") if c.strip()]
    try:
        check_output_folder(out)
        sc = load(scenario)
        scenarios = cmp.law_scenarios(sc, names)
    except ParameterError as exc:
        raise fail(str(exc)) from None
    for warning in sc.warnings:
        say(warning, "yellow", "warning: ")
    bar, update = progress_bar(f"comparing {len(names)} laws")
    with bar:
        results = cmp.run_all(scenarios, progress=update)
    meta = dict(scenario=str(scenario), title=f"{scenario.stem}: {sc.plant.n} joints, {len(names)} laws",
                simulation={k: v for k, v in sc.simulation.items()}, engine=sc.engine)
    try:
        with output_set(out) as tmp:
            cmp.write(results, tmp, meta)
    except OutputError as exc:
        raise fail(str(exc)) from None
    typer.echo(cmp.to_markdown(cmp.summary(results)))
    failed = [n for n, r in results.items() if r.status != "ok"]
    if failed:
        raise fail(f"{', '.join(failed)} did not finish (see status in compare.json); results written to {out}", 1)
    say(f"wrote {out}")


@app.command()
@guarded
def bounds(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    samples: int = typer.Option(2000, help="random states for the fit (as many again are held out)"),
    margin: float = typer.Option(0.1, help="relative margin on gamma and b0, b1, b2"),
    seed: int = typer.Option(0, help="seed of the random states"),
    m0: str = typer.Option(None, "--m0", help="M0 reading (default: the scenario controller's)"),
) -> None:
    """Estimate b0, b1, b2, m1, m2 (eqs. 36-42) from the scenario's true and nominal models."""
    from .model_bounds import estimate_bounds

    try:
        sc = load(scenario)
        c = sc.controller
        reading = m0 or getattr(c, "M0", "nominal")
        sim = sc.simulation
        period = sim.get("control_period", sim.get("dt", 1e-5))
        b = estimate_bounds(sc.plant, c.model, sc.reference, sc.disturbance, M0=reading, t0=sim.get("t0", 0.0),
                            t_final=sim.get("t_final", 5.0), samples=samples, margin=margin, seed=seed,
                            control_period=period, s0=getattr(c, "s0", None), k=getattr(c, "k", 1.0))
    except ParameterError as exc:
        raise fail(str(exc)) from None
    lo, hi = b.inverse_mass_eigenvalues
    rows = [
        ("eigenvalues of M^-1 (eq. 36)", f"[{lo:.4g}, {hi:.4g}] on the true plant"),
        ("max ||I - M0 M^-1|| (eq. 42)", f"{b.E_norm_max:.4g} ({b.M0} M0)"),
        ("gamma (eq. 35), needs >= eq. 42", f"{b.gamma:.4g} from m1 = {b.m1:.4g}, m2 = {b.m2:.4g}"),
        ("b0 + b1||q|| + b2||dq||^2 >= ||r|| (eq. 38)", f"b0 = {b.b0:.4g}, b1 = {b.b1:.4g}, b2 = {b.b2:.4g}"),
        ("held-out check", f"{b.held_out['gamma_violations']} + {b.held_out['b_violations']} violations "
                           f"on {b.held_out['states']} states"),
    ]
    if b.discrete_gain is not None:
        rows.append(("u/s0 λmax(M^-1) T_c (want < 2)", f"{b.discrete_gain:.3g}"))
    for name, value in rows:
        say(f"{name:<46} {value}")
    for warning in b.warnings:
        say(warning, "yellow", "warning: ")
    typer.echo("\n" + b.controller_block(c.name))


@app.command("export-c")
@guarded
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
        raise fail(str(exc)) from None
    say(f"wrote {', '.join(f.name for f in files)} into {out}")


@app.command()
@guarded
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
        raise fail(str(exc)) from None
    st, b = s["settling_time"], s["bound"]
    say(f"{s['starts']} starts: settled {100 * s['settled_fraction']:.2f} %, settling time max {st['max']} s, "
                  f"p99 {st['p99']} s; T_max {b['T_max']} s; {s['throughput_traj_steps_per_s']:.3g} "
                  f"trajectory-steps/s; wrote {out}")


@app.command("tune")
@guarded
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
        raise fail(str(exc)) from None
    if report["chosen"] is None:
        raise fail(f"no feasible trial in {report['trials']} (see tune.json); wrote {out}", 1)
    ho = report["held_out"]
    say(f"{report['trials']} trials, {report['feasible']} feasible, Pareto front {len(report['pareto'])}; "
                  f"chosen {report['chosen']['params']}: {report['chosen']['objectives']}; held-out feasible "
                  f"{ho['feasible']}; wrote {out}")


def main() -> None:  # pragma: no cover
    app()

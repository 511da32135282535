"""``fxsmc tune``: gains for a torque range over a set of starts (Optuna)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import EXIT_RUN, app, console, fail, guarded, say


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
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..tune import tune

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
    except OSError as exc:  # the output folder or the study's storage file
        raise fail(f"--out {out}: {exc}") from None
    if report["chosen"] is None:
        raise fail(f"no feasible trial in {report['trials']} (see tune.json); wrote {out}", EXIT_RUN)
    ho = report["held_out"]
    say(f"{report['trials']} trials, {report['feasible']} feasible, Pareto front {len(report['pareto'])}; "
        f"chosen {report['chosen']['params']}: {report['chosen']['objectives']}; held-out feasible "
        f"{ho['feasible']}; wrote {out}")

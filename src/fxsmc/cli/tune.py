"""``fxsmc tune``: gains for a torque range over a set of starts (Optuna)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import EXIT_RUN, app, console, fail, guarded, say


@app.command("tune")
@guarded
def tune_command(
    scenario: Path = typer.Argument(..., help="scenario TOML file with a \\[tune] table"),
    out: Path = typer.Option(None, "--out", help="output folder: tune.json, pareto.png, best.toml (and the study); "
                             "required unless --join"),
    storage: str = typer.Option(None, "--storage", help="Optuna storage: a database URL (sqlite:///..., "
                                "postgresql://user@host/db) or a file PATH.journal (default OUT/study.db, or "
                                "OUT/study.journal with --workers > 1)"),
    resume: bool = typer.Option(False, "--resume", help="continue the study in the storage (same scenario only)"),
    prefer: str = typer.Option(None, "--prefer", help="choose the front's best point in this objective, not the knee"),
    controllers: str = typer.Option(None, "--controllers", help="comma list: one study per law, same budget, compared"),
    trials: int = typer.Option(None, "--trials", help="trials to run now (default: \\[tune] trials; 0 with --resume: rewrite the outputs)"),
    workers: int = typer.Option(1, "--workers", help="worker processes on this machine sharing the study"),
    join: str = typer.Option(None, "--join", help="run trials of the existing study STUDY in --storage (from any "
                             "machine) until it holds its target; writes no outputs"),
    heartbeat: int = typer.Option(10, "--heartbeat", help="seconds between a running trial's heartbeats (database "
                                  "storages): a dead process's trial is failed and retried after 3"),
) -> None:
    """Tune the law's gains for a torque range over a set of starts (Optuna); see docs/tuning.md."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..tune import TuneError, tune

    laws = [c.strip() for c in controllers.split(",") if c.strip()] if controllers else None
    if join is not None:
        _join(scenario, join, storage, out, trials, heartbeat, laws, workers, resume)
        return
    if out is None:
        raise TuneError("--out is required (the output folder), unless --join names a study to work on")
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
                          trials=trials, progress=update, workers=workers, heartbeat=heartbeat)
    except OSError as exc:  # the output folder or the study's storage file
        raise fail(f"--out {out}: {exc}") from None
    if report["chosen"] is None:
        raise fail(f"no feasible trial in {report['trials']} (see tune.json); wrote {out}", EXIT_RUN)
    ho = report["held_out"]
    say(f"{report['trials']} trials, {report['feasible']} feasible, Pareto front {len(report['pareto'])}; "
        f"chosen {report['chosen']['params']}: {report['chosen']['objectives']}; held-out feasible "
        f"{ho['feasible']}; wrote {out}")


def _join(scenario, study, storage, out, trials, heartbeat, laws, workers, resume) -> None:
    from ..tune import TuneError
    from ..tune.workers import join

    if storage is None:
        raise TuneError(f"--join {study} needs --storage: the URL (or journal file) of the study to join")
    for name, given in (("--out", out is not None), ("--workers", workers != 1), ("--resume", resume)):
        if given:
            raise TuneError(f"--join runs trials of an existing study and writes no outputs: drop {name}")
    done = join(scenario, study, storage, trials=trials, heartbeat=heartbeat, controllers=laws)
    say(f"joined {done['study']} in {storage}: {done['added']} trials added while this process worked, "
        f"{done['complete']} complete of the target {done['target']}")

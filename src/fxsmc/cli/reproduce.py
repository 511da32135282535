"""``fxsmc reproduce``: the paper's tables and figures."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from ..experiments import EXPERIMENTS
from ._app import app, console, fail, guarded, say

M0_CHOICES = ("nominal", "scalar")


@app.command()
@guarded
def reproduce(
    names: list[str] = typer.Argument(None, help="experiments to run (default: all): " + ", ".join(EXPERIMENTS)),
    out: Path = typer.Option(Path("out"), "--out", help="output folder (files of other experiments are kept)"),
    m0: str = typer.Option("nominal", "--m0", help="M0 of the Section 4 laws: nominal (M0(q) of the nominal model) "
                                                   "or scalar (eq. 41)"),
) -> None:
    """Reproduce the paper's tables and figures: PNG figures and the JSON numbers behind them."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .._io import check_output_folder, output_set
    from ..experiments import _warmup
    from ..report import write_report

    selected = names or list(EXPERIMENTS)
    unknown = [n for n in selected if n not in EXPERIMENTS]
    if unknown:
        raise fail(f"unknown experiment(s) {', '.join(map(repr, unknown))}; valid: {', '.join(EXPERIMENTS)}")
    if m0 not in M0_CHOICES:
        raise fail(f"--m0 must be one of {', '.join(map(repr, M0_CHOICES))}, got {m0!r}")
    check_output_folder(out)
    start = time.perf_counter()
    bar = Progress(TextColumn("{task.description:<20}", markup=False), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                   TimeElapsedColumn(), console=console)
    # with an empty compiled cache, the later experiments' kernels compile in a second process
    # meanwhile (experiments._warmup); the results do not depend on it
    warmup = _warmup.start(selected, m0)
    try:
        with output_set(out, keep_others=True) as tmp:
            with bar:
                for name in selected:
                    module, what = EXPERIMENTS[name]
                    task = bar.add_task(name, total=1.0)
                    kwargs = {} if name in ("functions", "surfaces") else {"M0": m0}
                    if warmup:
                        warmup.before(name)
                    result = module.run(tmp, progress=lambda f, task=task: bar.update(task, completed=f), **kwargs)
                    bar.update(task, completed=1.0)
                    say(f"{name}: {what} -> {', '.join(result['files'])}")
            table3 = (tmp / "table3.md").read_text() if "table3" in selected else None
            write_report(tmp, carried=out)
    finally:
        if warmup:
            warmup.stop()
    if table3 is not None:
        say(table3)
    say(f"done in {time.perf_counter() - start:.1f} s; outputs in {out}")

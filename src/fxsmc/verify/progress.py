"""A Rich progress bar over a sweep's chunks, with runs per second."""

from __future__ import annotations

import contextlib

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn


@contextlib.contextmanager
def chunk_bar(console: Console | None = None):
    """Yield a callback ``(chunks_done, chunks, runs_done, seconds)`` for :func:`run_sweep`."""
    bar = Progress(TextColumn("verify"), BarColumn(), MofNCompleteColumn(), TextColumn("chunks"),
                   TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                   console=console or Console(stderr=True), transient=True)
    task = bar.add_task("verify", total=None, rate="")

    def update(done, total, runs, seconds):
        rate = f"{runs / seconds:,.0f} runs/s" if seconds > 0 else ""
        bar.update(task, completed=done, total=total, rate=rate)

    with bar:
        yield update

"""``fxsmc report``: (re)build report.html and replay.html of an existing output set."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import app, guarded, say


@app.command()
@guarded
def report(folder: Path = typer.Argument(..., help="an fxsmc output set (a folder written by simulate, compare, "
                                                    "verify, tune, reproduce or identify)")) -> None:
    """Write report.html (and replay.html where the set has a trajectory) into FOLDER; its other files are kept."""
    from ..report import rebuild

    files = rebuild(folder)
    say(f"wrote {', '.join(files)} into {folder}")

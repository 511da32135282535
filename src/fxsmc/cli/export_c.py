"""``fxsmc export-c``: the scenario's law as C99."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import app, guarded, say


@app.command("export-c")
@guarded
def export_c_command(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    out: Path = typer.Option(..., "--out", help="output folder"),
    precision: str = typer.Option("double", "--precision", help="double or float"),
    prefix: str = typer.Option("fxsmc", "--prefix", help="C prefix of the public names: PREFIX_control, PREFIX_N"),
) -> None:
    """Write the scenario's law as C99 (PREFIX_law.h, PREFIX_law.c) and example_loop.c into OUT."""
    from ..export import export_c

    files = export_c(scenario, out, precision=precision, prefix=prefix)
    say(f"wrote {', '.join(f.name for f in files)} into {out}")

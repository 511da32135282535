"""``fxsmc compare``: every law on one scenario."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import EXIT_RUN, app, fail, guarded, progress_bar, say

@app.command()
@guarded
def compare(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    controllers: str = typer.Option(None, show_default="the five laws of Table 3",
                                    help="comma-separated laws; shared gains from \\[controller], "
                                         "per-law ones from \\[controllers.NAME]"),
    out: Path = typer.Option(..., "--out", help="output folder (replaced whole by the new set)"),
) -> None:
    """Run every law on the scenario's robot, reference and start; write compare.json/.csv/.md and figures."""
    from .. import compare as cmp
    from .._io import check_output_folder, output_set
    from ..report import write_report
    from ..scenario import load

    names = cmp.parse_controllers(controllers)
    check_output_folder(out)
    sc = load(scenario)
    scenarios = cmp.law_scenarios(sc, names)
    for warning in sc.warnings:
        say(warning, "yellow", "warning: ")
    bar, update = progress_bar(f"comparing {len(names)} laws")
    with bar:
        results = cmp.run_all(scenarios, progress=update)
    meta = dict(scenario=str(scenario), title=f"{scenario.stem}: {sc.plant.n} joints, {len(names)} laws",
                simulation={k: v for k, v in sc.simulation.items()}, engine=sc.engine)
    with output_set(out) as tmp:
        cmp.write(results, tmp, meta)
        write_report(tmp, scenario=scenario, results=results)
    typer.echo(cmp.to_markdown(cmp.summary(results)))
    failed = [n for n, r in results.items() if r.status != "ok"]
    if failed:
        raise fail(f"{', '.join(failed)} did not finish (see status in compare.json); results written to {out}", EXIT_RUN)
    say(f"wrote {out}")

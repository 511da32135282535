"""``fxsmc excite``: an exciting trajectory for identification (a finite Fourier series per joint)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import app, guarded, say


@app.command()
@guarded
def excite(
    robot: str = typer.Option(None, "--robot", help="an example-robot-data robot (panda, ur5, ...)"),
    urdf: Path = typer.Option(None, "--urdf", help="the robot's URDF file"),
    out: Path = typer.Option(..., "--out", help="output folder (replaced whole by the new set)"),
    period: float = typer.Option(10.0, help="period T_f of the Fourier series (s)"),
    harmonics: int = typer.Option(5, help="harmonics L per joint"),
    periods: int = typer.Option(2, help="periods written to excite.csv"),
    acceleration: float = typer.Option(5.0, help="stated acceleration limit (rad/s^2) on every joint"),
    margin: float = typer.Option(0.1, help="rad kept inside the URDF's position limits"),
    velocity_margin: float = typer.Option(0.2, help="fraction kept below the URDF's velocity limits"),
    iterations: int = typer.Option(40, help="iterations of the optimisation of the condition number"),
    seed: int = typer.Option(0, help="seed of the random start"),
) -> None:
    """Write an exciting trajectory: excite.csv (t, q1..qn, a table reference for fxsmc simulate) and excite.json into OUT."""
    from .._io import check_output_folder
    from ..identify.excite import ExciteOptions, excite as optimise, write_excitation
    from .identify import robot_arm

    check_output_folder(out)
    options = ExciteOptions(period=period, harmonics=harmonics, periods=periods, acceleration=acceleration,
                            margin=margin, velocity_margin=velocity_margin, iterations=iterations, seed=seed)
    arm = robot_arm(robot, urdf)
    result = optimise(arm, options)
    write_excitation(result, out)
    say(f"condition number of the base regressor: {result.condition_before:.4g} (start) -> "
        f"{result.condition_after:.4g} (optimised)")
    say(f"wrote {out}/excite.csv ({periods} x {period:g} s at {options.rate:g} Hz), excite.json")

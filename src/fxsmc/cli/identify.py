"""``fxsmc identify``: a robot's inertial and friction parameters from its own log."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import app, guarded, say


def robot_arm(robot: str | None, urdf: Path | None):
    """The RobotArm of ``--robot NAME`` or ``--urdf FILE`` (exactly one)."""
    from .._validation import ParameterError

    if (robot is None) == (urdf is None):
        raise ParameterError("give exactly one of --robot NAME (an example-robot-data robot) or --urdf FILE")
    try:
        from ..plants.robot import RobotArm
    except ImportError as exc:
        raise ParameterError(f"--robot/--urdf need the robots extra: pip install 'fxsmc[robots]' ({exc})") from None
    if robot is not None:
        return RobotArm.example(robot)
    return RobotArm.from_urdf(urdf)


@app.command()
@guarded
def identify(
    log: Path = typer.Argument(..., help="CSV log: t, q1..qn, \\[dq1..dqn,] tau1..taun (other columns ignored)"),
    robot: str = typer.Option(None, "--robot", help="an example-robot-data robot (panda, ur5, ...)"),
    urdf: Path = typer.Option(None, "--urdf", help="the robot's URDF file"),
    out: Path = typer.Option(..., "--out", help="output folder (replaced whole by the new set)"),
    payload: bool = typer.Option(False, "--payload", help="identify only a payload on the last body"),
    config: Path = typer.Option(None, "--config", help="TOML file with an \\[identify] table of options"),
) -> None:
    """Identify inertials and friction from LOG; write identified.urdf, identify.json, residuals.png into OUT."""
    from .._io import check_output_folder
    from ..identify.options import options_from_toml
    from ..identify.outputs import write_outputs
    from ..identify.run import identify as run

    check_output_folder(out)
    options = options_from_toml(config, payload=True if payload else None)
    arm = robot_arm(robot, urdf)
    result = run(log, arm, options)
    write_outputs(result, out)
    ident = result.identification
    rms_u, rms_i = result.rms["urdf"]["test"], result.rms["identified"]["test"]
    say(f"{result.samples} samples ({len(result.train)} fit, {len(result.test)} held out), "
        f"{ident.base.count} base parameters, condition number {ident.condition_number:.4g}")
    say("held-out RMS torque error per joint (N m): URDF " + ", ".join(f"{v:.3g}" for v in rms_u))
    say("                                     identified " + ", ".join(f"{v:.3g}" for v in rms_i))
    if ident.payload is not None:
        from ..identify.solve import body_properties

        m, c, _ = body_properties(ident.payload)
        say(f"payload: {m:.4g} kg at [{', '.join(f'{v:.4g}' for v in c)}] m")
    if not ident.physically_consistent:
        say("the identified parameters are not physically consistent", "yellow", "warning: ")
    say(f"wrote {out}/identified.urdf, identify.json, residuals.png")

"""``fxsmc bounds``: b0, b1, b2, m1, m2 from the scenario's models."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import app, guarded, say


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
    from ..model_bounds import estimate_bounds
    from ..scenario import load

    sc = load(scenario)
    c = sc.controller
    reading = m0 or getattr(c, "M0", "nominal")
    sim = sc.simulation
    period = sim.get("control_period", sim.get("dt", 1e-5))
    b = estimate_bounds(sc.plant, c.model, sc.reference, sc.disturbance, M0=reading, t0=sim.get("t0", 0.0),
                        t_final=sim.get("t_final", 5.0), samples=samples, margin=margin, seed=seed,
                        control_period=period, s0=getattr(c, "s0", None), k=getattr(c, "k", 1.0))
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

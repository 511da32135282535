"""``fxsmc bounds``: b0, b1, b2, m1, m2 from the scenario's models."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import app, guarded, say

#: held-out states are as many again; each state is a few model evaluations in Python (~0.1 ms),
#: so beyond this the command runs for hours and its arrays fill the memory
MAX_SAMPLES = 1_000_000
MIN_SAMPLES = 50  # fewer leave b0, b1, b2 (eq. 38) fitted to a handful of states
M0_READINGS = ("nominal", "scalar")


def check_options(samples: int, margin: float, seed: int, m0: str | None) -> None:
    """The options of ``fxsmc bounds``, each named with its constraint (before any work)."""
    import math

    from .._validation import ParameterError

    if not MIN_SAMPLES <= samples <= MAX_SAMPLES:
        raise ParameterError(f"--samples must be an integer in [{MIN_SAMPLES}, {MAX_SAMPLES:,}] (as many again are "
                             f"held out; each is a model evaluation), got {samples}")
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ParameterError(f"--margin must be a finite number >= 0 (the relative margin on gamma, eq. 35, and on "
                             f"b0, b1, b2, eq. 38; a negative one gives bounds below the sampled residuals), got {margin}")
    if not 0 <= seed < 2**63:
        raise ParameterError(f"--seed must be an integer in [0, 2^63), got {seed}")
    if m0 is not None and m0 not in M0_READINGS:
        raise ParameterError(f"--m0 must be one of {', '.join(map(repr, M0_READINGS))} (eq. 41), got {m0!r}")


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

    check_options(samples, margin, seed, m0)
    sc = load(scenario)
    c = sc.controller
    reading = m0 or getattr(c, "M0", "nominal")
    sim = sc.simulation  # every run argument, defaults filled in by the scenario reader
    period = sim["dt"] if sim["control_period"] is None else sim["control_period"]
    from ..identify.data_bounds import data_bounds, identification_of, load_summary

    identified = identification_of(sc)  # [plant] nominal from fxsmc identify: bounds from its data
    from_data = identified is not None and reading == "nominal"
    if from_data:
        b = data_bounds(sc.plant, c.model, load_summary(identified), sc.reference, t0=sim["t0"],
                        t_final=sim["t_final"], margin=margin, seed=seed)
        say(f"bounds from the identification {identified} (held-out residuals, parameter covariance), "
            "not from the scenario's true plant")
    else:
        b = estimate_bounds(sc.plant, c.model, sc.reference, sc.disturbance, M0=reading, t0=sim["t0"],
                            t_final=sim["t_final"], samples=samples, margin=margin, seed=seed,
                            control_period=period, s0=getattr(c, "s0", None), k=getattr(c, "k", 1.0))
    lo, hi = b.inverse_mass_eigenvalues
    rows = [
        ("eigenvalues of M^-1 (eq. 36)", f"[{lo:.4g}, {hi:.4g}] on the {'identified model' if from_data else 'true plant'}"),
        ("max ||I - M0 M^-1|| (eq. 42)", f"{b.E_norm_max:.4g} ({b.M0} M0)"),
        ("gamma (eq. 35), needs >= eq. 42", f"{b.gamma:.4g} from m1 = {b.m1:.4g}, m2 = {b.m2:.4g}"),
        ("b0 + b1||q|| + b2||dq||^2 >= ||r|| (eq. 38)", f"b0 = {b.b0:.4g}, b1 = {b.b1:.4g}, b2 = {b.b2:.4g}"),
    ]
    if from_data:
        rows.append(("b0 = (1 + margin)(residual + sampled r)", f"residual {b.held_out['residual_bound']:.4g} (held out), "
                                                                f"r {b.held_out['parametric_r_max']:.4g} "
                                                                f"({b.held_out['draws']} parameter draws)"))
    else:
        rows.append(("held-out check", f"{b.held_out['gamma_violations']} + {b.held_out['b_violations']} violations "
                                       f"on {b.held_out['states']} states"))
    if b.discrete_gain is not None:
        rows.append(("u/s0 λmax(M^-1) T_c (want < 2)", f"{b.discrete_gain:.3g}"))
    for name, value in rows:
        say(f"{name:<46} {value}")
    for warning in b.warnings:
        say(warning, "yellow", "warning: ")
    typer.echo("\n" + b.controller_block(c.name))

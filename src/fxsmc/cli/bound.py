"""``fxsmc bound``: Theorem 2's settling-time bound."""

from __future__ import annotations

import typer

from ._app import app, guarded


@app.command()
@guarded
def bound(
    n: int = typer.Option(2, help="number of joints"),
    k: float = 1.0, K0: float = 2.0, K1: float = 2.0, K2: float = 2.0, r: float = 1.2, p: float = 0.5, q: float = 1.5,
    m1: float = 0.09, m2: float = 0.2,
) -> None:
    """Print Theorem 2's settling-time bound (eqs. 44-46); defaults are Table 1."""
    from ..bounds import settling_time_bound

    b = settling_time_bound(n, k=k, K0=K0, K1=K1, K2=K2, r=r, p=p, q=q, m1=m1, m2=m2)
    typer.echo(f"T_r = {b.T_r:.6g} s, T_s = {b.T_s:.6g} s, T_max = {b.T_max:.6g} s")

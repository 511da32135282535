"""``fxsmc verify``: a law over sampled starts against Theorem 2."""

from __future__ import annotations

from pathlib import Path

import typer

from ._app import app, console, guarded, say


@app.command()
@guarded
def verify(
    scenario: Path = typer.Argument(..., help="scenario TOML file with a \\[verify] table"),
    out: Path = typer.Option(..., "--out", help="output folder (verify.json, runs.csv, figures)"),
    search: bool = typer.Option(False, "--search", help="also search the start box for the worst settling time"),
    backend: str = typer.Option("local", "--backend", help="local (threads) or dask"),
    scheduler: str = typer.Option(None, "--scheduler", help="dask scheduler address (default: a local cluster)"),
    resume: bool = typer.Option(False, "--resume", help="continue an interrupted sweep into OUT"),
    yes: bool = typer.Option(False, "--yes", help="allow more than a million starts"),
    chunk: int = typer.Option(None, "--chunk", help="runs per chunk (default: \\[verify] chunk, or 500)"),
    threads: int = typer.Option(None, "--threads", help="threads of the local backend"),
) -> None:
    """Check a law over the sampled starts of the scenario's [verify] table against Theorem 2."""
    from ..verify import verify as run_verify
    from ..verify.progress import chunk_bar

    with chunk_bar(console) as update:
        s = run_verify(scenario, out, search=search, backend=backend, scheduler=scheduler, resume=resume, yes=yes,
                       chunk=chunk, threads=threads, progress=update)
    st, b = s["settling_time"], s["bound"]
    rate = s.get("throughput_traj_steps_per_s")
    done = f"{out} already holds this finished sweep: nothing to resume" if s.get("resumed_finished") else f"wrote {out}"
    say(f"{s['starts']} starts: settled {100 * s['settled_fraction']:.2f} %, settling time max {_seconds(st['max'])}, "
        f"p99 {_seconds(st['p99'])}; T_max {_seconds(b['T_max'])}; {'n/a' if rate is None else f'{rate:.3g}'} "
        f"trajectory-steps/s; {done}")


def _seconds(value) -> str:
    """A time to 4 significant digits; 'none' where no start settled or Theorem 2 does not apply."""
    return "none" if value is None else f"{value:.4g} s"

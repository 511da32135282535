"""Small output sets of every command, written through the CLI, for the report tests.

Each scenario is an example cut short (fewer seconds, a coarser step, fewer starts or trials).
:func:`sets` writes them once per test session under one folder, whichever test file asks first.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import _toml
from typer.testing import CliRunner

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def scenario(tmp: Path, example: str, **changes) -> Path:
    """``examples/EXAMPLE`` with the tables of ``changes`` updated, written to ``tmp``."""
    data = tomllib.loads((EXAMPLES / example).read_text())
    for table, values in changes.items():
        data.setdefault(table, {}).update(values)
    path = tmp / example
    path.write_text(_toml.dumps(data))
    return path


def run(*args) -> None:
    from fxsmc.cli import app

    res = CliRunner().invoke(app, [str(a) for a in args])
    assert res.exit_code == 0, (args, res.output, res.exception)


def simulate_two_link(tmp: Path) -> Path:
    path = scenario(tmp, "fcfsmc_paper.toml", simulation=dict(t_final=2.0, dt=1e-4), output=dict(every=10))
    run("simulate", path, "--out", tmp / "simulate")
    return tmp / "simulate"


def simulate_panda(tmp: Path) -> Path:
    path = scenario(tmp, "panda_fcfsmc.toml", simulation=dict(t_final=1.0, dt=2e-4), output=dict(every=10))
    run("simulate", path, "--out", tmp / "panda")
    return tmp / "panda"


def compare_panda(tmp: Path) -> Path:
    path = scenario(tmp, "panda_fcfsmc.toml", simulation=dict(t_final=0.6, dt=2e-4), output=dict(every=10))
    run("compare", path, "--controllers", "fcfsmc,nftsmc,pd-gravity", "--out", tmp / "compare")
    return tmp / "compare"


def verify_two_link(tmp: Path) -> Path:
    path = scenario(tmp, "verify_paper.toml", simulation=dict(t_final=2.0, dt=2e-4), verify=dict(starts=64))
    run("verify", path, "--out", tmp / "verify")
    return tmp / "verify"


def tune_cobot(tmp: Path) -> Path:
    path = scenario(tmp, "tune_experiment.toml", simulation=dict(t_final=2.0), tune=dict(trials=8, starts=4))
    run("tune", path, "--out", tmp / "tune")
    return tmp / "tune"


def reproduce_functions(tmp: Path) -> Path:
    run("reproduce", "functions", "surfaces", "--out", tmp / "reproduce")
    return tmp / "reproduce"


#: kind -> the function writing its set
WRITERS = {"simulate": simulate_two_link, "panda": simulate_panda, "compare": compare_panda, "verify": verify_two_link,
           "tune": tune_cobot, "reproduce": reproduce_functions}
_done: dict[str, Path] = {}


def sets(root: Path, *kinds: str) -> dict[str, Path]:
    """The output sets of ``kinds`` (default: all), written under ``root`` on first use."""
    root.mkdir(parents=True, exist_ok=True)
    for kind in kinds or WRITERS:
        if kind not in _done:
            _done[kind] = WRITERS[kind](root)
    return {k: _done[k] for k in (kinds or WRITERS)}

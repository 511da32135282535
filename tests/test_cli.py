"""The command line's shared behaviour: exit codes by kind of error, and a start-up that imports
nothing heavy."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
import typer
from typer.testing import CliRunner

import fxsmc.bounds
from fxsmc.cli import EXIT_INPUT, EXIT_INTERNAL, app

runner = CliRunner()


def test_input_error_exits_2_with_the_message():
    res = runner.invoke(app, ["bound", "--p", "1.5"])
    assert res.exit_code == EXIT_INPUT == 2
    assert "p must satisfy 0 < p < 1" in res.output and "internal error" not in res.output


@pytest.mark.parametrize("error", [ValueError("bad arithmetic"), ZeroDivisionError("division by zero"), KeyError("k")])
def test_a_bug_is_an_internal_error_not_a_bad_input(monkeypatch, error):
    # a ValueError raised by fxsmc's own code is a bug, not the user's input: exit 3, not 2
    def broken(*args, **kwargs):
        raise error

    monkeypatch.setattr(fxsmc.bounds, "settling_time_bound", broken)
    res = runner.invoke(app, ["bound"])
    assert res.exit_code == EXIT_INTERNAL == 3
    assert f"internal error {type(error).__name__}" in res.output and "Traceback" not in res.output


def test_start_up_imports_no_numerical_library():
    # `fxsmc --help` must not pay for NumPy, Numba, SciPy or Matplotlib: every command imports
    # them when it runs
    code = ("import sys, fxsmc.cli; heavy = [m for m in ('numpy', 'numba', 'scipy', 'matplotlib') if m in sys.modules];"
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_every_command_is_registered():
    res = runner.invoke(app, ["--help"])
    assert res.exit_code == 0
    for name in ("simulate", "reproduce", "bound", "bounds", "compare", "export-c", "verify", "tune"):
        assert name in res.output


def test_public_names_resolve_lazily():
    import fxsmc

    for name in fxsmc.__all__:
        assert getattr(fxsmc, name) is not None
    assert set(fxsmc.__all__) <= set(dir(fxsmc))
    with pytest.raises(AttributeError):
        fxsmc.not_a_name  # noqa: B018


def _bracketed(text: str) -> set[str]:
    return set(re.findall(r"\[[A-Za-z][\w.]*\]", text.replace("\\[", "[")))


@pytest.mark.parametrize("command", sorted(c.name for c in typer.main.get_command(app).commands.values()))
def test_help_keeps_the_table_names(command):
    # Rich reads "[verify]" in a help text as a markup tag and drops it: every help text that names
    # a scenario table must escape it, or `--help` tells the user nothing about where a default comes from
    group = typer.main.get_command(app)
    cmd = group.commands[command]
    wanted = set()
    for param in cmd.params:
        wanted |= _bracketed(getattr(param, "help", None) or "")
    wanted |= _bracketed(cmd.help or "")
    res = runner.invoke(app, [command, "--help"], terminal_width=200)
    assert res.exit_code == 0
    shown = " ".join(res.output.split())
    for name in wanted:
        assert name in shown, f"`fxsmc {command} --help` lost {name}"

"""The ``fxsmc`` application object and what every command shares: printing, the error guard,
progress bars.

Kept free of NumPy, Numba and Matplotlib: every command imports what it needs when it runs, so
``fxsmc --help`` and light commands start in a fraction of a second.
"""

from __future__ import annotations

import functools
import os
import sys

import typer
from rich.console import Console
from rich.text import Text

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Fixed-time sliding mode control of uncertain manipulators.")
console = Console(stderr=True, markup=False, emoji=False, highlight=False, soft_wrap=True)

#: exit codes: a bad input (a scenario key, an option, --out), a run that diverged or produced
#: non-finite numbers (partial results written), a bug in fxsmc
EXIT_INPUT, EXIT_RUN, EXIT_INTERNAL = 2, 1, 3


def say(message: str, style: str | None = None, prefix: str = "") -> None:
    """Print a message literally (no markup, no emoji codes, no wrapping inside it)."""
    console.print(Text(prefix, style=style or "") + Text(message))


def fail(message: str, code: int = EXIT_INPUT) -> typer.Exit:
    say(message, "bold red", "error: ")
    return typer.Exit(code)


def guarded(command):
    """Print every error as one line: a :class:`fxsmc.ParameterError` (any bad input) exits 2 with its
    message; anything else is a bug in fxsmc, reported as an internal error with exit code 3
    (``FXSMC_DEBUG=1`` shows the traceback)."""
    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        placed_before = len(_placed())
        try:
            return command(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except KeyboardInterrupt:
            placed = _placed()[placed_before:]
            if placed:  # the interrupt came after the new set was moved into place (fxsmc._io.output_set)
                raise fail(f"interrupted after the new output set was moved into place: "
                           f"{', '.join(map(str, placed))} holds the new results", 130) from None
            raise fail("interrupted; the output folder was left as it was", 130) from None
        except Exception as exc:
            from .._validation import ParameterError  # imported here: the guard costs nothing at start-up

            if isinstance(exc, ParameterError):
                raise fail(str(exc)) from None
            if os.environ.get("FXSMC_DEBUG"):
                raise
            raise fail(f"internal error {type(exc).__name__}: {exc} (a bug in fxsmc: please report it with the "
                       "input that caused it; FXSMC_DEBUG=1 shows the traceback)", EXIT_INTERNAL) from None
    return wrapper


def _placed() -> list:
    """The output folders replaced so far in this process (empty until fxsmc._io is loaded)."""
    return list(getattr(sys.modules.get("fxsmc._io"), "PLACED", ()))


def progress_bar(description: str):
    """A Rich progress bar and a callback taking the completed fraction."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn("{task.description}", markup=False), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                   TimeElapsedColumn(), console=console, transient=True)
    task = bar.add_task(description, total=1.0)
    return bar, (lambda fraction: bar.update(task, completed=fraction))

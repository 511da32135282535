"""The ``fxsmc`` command line: one module per command, each registering itself on :data:`app`.

No input gives a traceback: errors in the input (a scenario key, an option, ``--out``) print one
message naming it and exit 2; a run that diverges or produces non-finite numbers writes its
partial results and exits 1; an unexpected internal error prints one line and exits 3 (set
``FXSMC_DEBUG=1`` for the traceback). Messages are printed as plain text, never as Rich
markup, so a value such as ``"[/red]"`` prints as written.

A new command is a new module here and one line below.
"""

from __future__ import annotations

try:
    from . import (bound, bounds, compare, excite, export_c, identify, report, reproduce, simulate,  # noqa: F401  (they register)
                   tune, verify)
    from ._app import EXIT_INPUT, EXIT_INTERNAL, EXIT_RUN, app, console, fail, guarded, say
except KeyboardInterrupt:  # Ctrl-C while the command line starts (before any guard): no traceback
    import sys

    sys.stderr.write("error: interrupted while starting; nothing was written\n")
    raise SystemExit(130) from None

__all__ = ["app", "console", "say", "fail", "guarded", "EXIT_INPUT", "EXIT_RUN", "EXIT_INTERNAL", "main"]


def main() -> None:  # pragma: no cover
    app()

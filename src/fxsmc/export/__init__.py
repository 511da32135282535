"""Export a scenario's control law as dependency-free C (``fxsmc export-c``)."""

from ._target import ExportError
from .command import export_c, render

__all__ = ["ExportError", "export_c", "render"]

"""The C target of an export: the real type, its literals and its math functions.

``--precision double`` writes ``double`` and ``sqrt``; ``--precision float`` writes ``float``,
literals with the ``f`` suffix and ``sqrtf``. Constants are computed in Python in double and
written as the shortest decimal that reads back as the same double (``repr``); a float
literal is then rounded once, by the compiler.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .._validation import ParameterError

PRECISIONS = ("double", "float")
MATH_FUNCTIONS = ("sqrt", "pow", "fabs", "exp", "log", "sin", "cos", "copysign")
_BINARY = ("pow", "copysign")

#: C99 keywords
_RESERVED = set("""auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union unsigned
void volatile while _Bool _Complex _Imaginary""".split())
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
#: C99 5.2.4.1 guarantees 31 significant characters in an external identifier: PREFIX_control
MAX_PREFIX = 31 - len("_control")


class ExportError(ParameterError):
    """The scenario cannot be exported as asked; the message names the option or key."""


def check_prefix(prefix: str) -> str:
    """A prefix must be a C identifier that is not a keyword and not reserved (no leading '_'),
    at most :data:`MAX_PREFIX` characters (so that two prefixes give two distinct external names
    on any C99 linker), and in lower case: the macros are its capitals, so ``Arm`` and ``arm`` would both write ``ARM_N`` and
    the header guard ``ARM_LAW_H`` (two laws in one program would not compile)."""
    if not isinstance(prefix, str) or not _IDENTIFIER.match(prefix) or prefix in _RESERVED:
        raise ExportError(f"--prefix must be a C identifier (a letter, then letters, digits or '_'; "
                          f"not a C keyword), got {prefix!r}")
    if len(prefix) > MAX_PREFIX:
        raise ExportError(f"--prefix must have at most {MAX_PREFIX} characters (PREFIX_control is an external C name, "
                          f"and C99 guarantees 31 significant characters), got {len(prefix)}: {prefix[:40]!r}...")
    if prefix != prefix.lower():
        raise ExportError(f"--prefix must be lower case: the macros are its capitals, so {prefix!r} and "
                          f"{prefix.lower()!r} would both write {prefix.upper()}_N and the header guard "
                          f"{prefix.upper()}_LAW_H; got {prefix!r}")
    return prefix


#: the smallest and largest magnitude of a normal C float (FLT_MIN, FLT_MAX)
FLOAT_NORMAL = (float(np.finfo(np.float32).tiny), float(np.finfo(np.float32).max))


@dataclass(frozen=True)
class Target:
    """Precision and naming of one export."""

    precision: str = "double"
    prefix: str = "fxsmc"

    def __post_init__(self):
        if self.precision not in PRECISIONS:
            raise ExportError(f"--precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        check_prefix(self.prefix)

    @property
    def real(self) -> str:
        return self.precision

    @property
    def macro(self) -> str:
        """Prefix of the public macros: the prefix in capitals (fxsmc -> FXSMC_N)."""
        return self.prefix.upper()

    def lit(self, x: float, name: str = "") -> str:
        """A C literal of the real type for the Python float ``x`` (finite; in float precision,
        0 or of a magnitude in float's normal range). ``name`` says where the value comes from."""
        x = float(x)
        what = name or "a constant of the exported C"
        if not math.isfinite(x):
            raise ExportError(f"cannot write the non-finite constant {x} as C ({what})")
        if self.precision == "float" and x != 0.0 and not FLOAT_NORMAL[0] <= abs(x) <= FLOAT_NORMAL[1]:
            # gcc refuses an overflowing literal and rounds a tiny one to 0 or to a few bits
            raise ExportError(f"{what} = {x:g} does not fit --precision float (0, or a magnitude from "
                              f"{FLOAT_NORMAL[0]:.3g} to {FLOAT_NORMAL[1]:.3g}); export with --precision double")
        text = repr(x)  # shortest string that round-trips the double
        if "e" not in text and "." not in text:
            text += ".0"
        return text + ("f" if self.precision == "float" else "")

    def array(self, values, name: str = "") -> str:
        return "{" + ", ".join(self.lit(v, f"{name}[{i}]" if name else "") for i, v in enumerate(values)) + "}"

    def math_wrappers(self) -> str:
        """``fx_sqrt`` etc.: one name for each math function in either precision (inlined away)."""
        suffix = "f" if self.precision == "float" else ""
        lines = []
        for name in MATH_FUNCTIONS:
            args = "real x, real y" if name in _BINARY else "real x"
            call = "x, y" if name in _BINARY else "x"
            lines.append(f"static inline real fx_{name}({args}) {{ return {name}{suffix}({call}); }}")
        return "\n".join(lines)

    def literal_macro(self) -> str:
        """``R(0.5)``: a literal of the real type inside the fixed C text."""
        return "#define R(x) x##f" if self.precision == "float" else "#define R(x) x"

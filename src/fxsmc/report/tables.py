"""Tables from the JSON files of an output set.

A number read from a JSON file is written as a cell that names where it came from:
``<td class="num" data-src="metrics.json" data-path="settling_time/1">0.8874</td>``. The page
shows four significant digits; the browser tests read every such cell back and check it against
the file, so a table can never drift from the data beside it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from .page import attr, esc

#: units of the keys the output sets use (header text); a key not listed has no unit
UNITS = {
    "settling_time": "s", "torque_min": "N m", "torque_max": "N m", "torque_limit": "N m", "max_torque_jump": "N m",
    "max_torque_jump_time": "s", "total_variation": "N m", "total_variation_per_joint": "N m", "mae": "rad",
    "mae_per_joint": "rad", "energy_sum": "N² m²", "energy_integral": "N² m² s", "chattering": "N m / period",
    "T_max": "s", "T_r": "s", "T_s": "s", "max": "s", "p50": "s", "p99": "s", "peak_torque": "N m",
    "horizon_s": "s", "wall_time_s": "s", "dt": "s", "control_period": "s", "t_final": "s", "t0": "s",
    "saturated_fraction": "fraction", "settled_fraction": "fraction", "initial_error_norm": "rad",
}


def fmt(value, digits: int = 4) -> str:
    """A number to ``digits`` significant digits; None (JSON's stand-in for a non-finite or a
    missing value) as an em dash."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def lookup(data, path: str):
    """The value at ``path`` (keys and list indices joined by '/') in parsed JSON ``data``."""
    for part in path.split("/") if path else ():
        data = data[int(part)] if isinstance(data, list) else data[part]
    return data


@dataclass(frozen=True)
class Cell:
    """A table cell: a value and, for a number from a JSON file, its file and path."""

    value: object
    src: str = ""
    path: str = ""
    cls: str = ""

    def html(self) -> str:
        classes = " ".join(c for c in (("num" if _is_number(self.value) else ""), self.cls) if c)
        extra = f' data-src="{attr(self.src)}" data-path="{attr(self.path)}"' if self.src and _is_number(self.value) else ""
        extra += f' class="{classes}"' if classes else ""
        return f"<td{extra}>{esc(fmt(self.value))}</td>"


def cell(data, src: str, path: str, cls: str = "") -> Cell:
    """The cell of the number at ``path`` in ``data`` (read from ``src``); a missing key reads as None."""
    try:
        value = lookup(data, path)
    except (KeyError, IndexError, TypeError, ValueError):
        value = None
    return Cell(value, src, path, cls)


def header(key: str, label: str | None = None) -> str:
    """A column header with the key's unit."""
    unit = UNITS.get(key)
    text = (label or key.replace("_", " ")) + (f" ({unit})" if unit else "")
    return text


def table(headers: Sequence[str], rows: Iterable[Sequence], row_classes: Sequence[str] | None = None,
          cls: str = "") -> str:
    """An HTML table; each row entry is a :class:`Cell` or a plain value."""
    out = [f'<table class="{attr(cls)}">' if cls else "<table>", "<thead><tr>"]
    out += [f"<th>{esc(h)}</th>" for h in headers]
    out.append("</tr></thead><tbody>")
    for k, row in enumerate(rows):
        rc = row_classes[k] if row_classes and k < len(row_classes) and row_classes[k] else ""
        out.append(f'<tr class="{attr(rc)}">' if rc else "<tr>")
        out += [(c if isinstance(c, Cell) else Cell(c)).html() for c in row]
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def key_values(data: Mapping, src: str, keys: Iterable[str], prefix: str = "", labels: Mapping | None = None) -> str:
    """A two-column table of the scalar ``keys`` of ``data`` (under ``prefix`` in the file)."""
    rows = []
    for key in keys:
        if key not in data or isinstance(data[key], (dict, list)):
            continue
        rows.append([header(key, (labels or {}).get(key)), cell(data, src, key) if not prefix else
                     Cell(data[key], src, f"{prefix}/{key}")])
    return table(["quantity", "value"], rows) if rows else ""


def generic(data, src: str, path: str = "", depth: int = 0, max_rows: int = 60) -> str:
    """Any parsed JSON as nested tables: a mapping of scalars as key/value rows, a list of
    mappings as one row each, a list of numbers as one row; deeper levels as sub-headings."""
    if isinstance(data, Mapping):
        scalars = [k for k, v in data.items() if not isinstance(v, (dict, list))]
        nested = [k for k, v in data.items() if isinstance(v, (dict, list))]
        parts = []
        if scalars:
            parts.append(table(["key", "value"], [[header(k), Cell(data[k], src, _join(path, k))] for k in scalars]))
        for k in nested:
            inner = generic(data[k], src, _join(path, k), depth + 1, max_rows)
            if inner:
                parts.append(f"<h3>{esc(header(k) if depth == 0 else _join(path, k).replace('/', ' / '))}</h3>{inner}")
        return "\n".join(parts)
    if isinstance(data, list):
        if not data:
            return '<p class="muted">(empty)</p>'
        if all(not isinstance(v, (dict, list)) for v in data):
            return table([str(i + 1) for i in range(len(data))], [[Cell(v, src, _join(path, str(i))) for i, v in enumerate(data)]])
        if all(isinstance(v, Mapping) for v in data):
            cols = []
            for row in data:
                cols += [k for k, v in row.items() if k not in cols and not isinstance(v, (dict, list))]
            rows = [[Cell(row.get(c), src, _join(path, f"{i}/{c}")) for c in cols] for i, row in enumerate(data[:max_rows])]
            more = f'<p class="muted">{len(data) - max_rows} more rows in {esc(src)}</p>' if len(data) > max_rows else ""
            return table([header(c) for c in cols], rows) + more
        return "\n".join(generic(v, src, _join(path, str(i)), depth + 1, max_rows) for i, v in enumerate(data[:max_rows]))
    return ""


def _join(path: str, key: str) -> str:
    return f"{path}/{key}" if path else str(key)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)

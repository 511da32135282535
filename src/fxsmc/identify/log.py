"""Reading a joint log (CSV) into arrays, with every input check naming the column or row.

The layout: a header line, then one row per sample, with the columns ``t``, ``q1..qn``,
``tau1..taun`` and optionally ``dq1..dqn`` (estimated from ``q`` when absent). Other columns are
ignored, so fxsmc's own ``trajectory.csv`` (``t, q, dq, qd, e, tau``) is a log.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validation import ParameterError


class LogError(ParameterError):
    """A log file is unusable; the message names the file and the column or row."""


#: a position excursion above this many radians on a revolute joint (about 4 turns) means the
#: column is in degrees, not radians
DEGREE_SPAN = 8 * math.pi


@dataclass(frozen=True)
class JointLog:
    """A log as read: ``t`` (N,), ``q`` and ``tau`` (N, n), ``dq`` (N, n) or None; ``source``
    names it in messages."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray | None
    tau: np.ndarray
    source: str = "log"

    @property
    def n(self) -> int:
        return self.q.shape[1]


def read_log(path: str | Path, n: int | None = None) -> JointLog:
    """Read ``path``; ``n`` (the robot's joint count) checks the columns against the robot."""
    path = Path(path)
    if not path.is_file():
        raise LogError(f"log file not found: {path}")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    except UnicodeDecodeError as exc:
        raise LogError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    if not rows:
        raise LogError(f"{path}: empty; a log needs a header t, q1..qn, [dq1..dqn,] tau1..taun and rows")
    header = [h.strip() for h in rows[0]]
    if all(_is_number(h) for h in header):
        raise LogError(f"{path}: the first line must be a header naming the columns t, q1..qn, [dq1..dqn,] tau1..taun")
    columns = _columns(path, header, n)
    data = _numbers(path, rows[1:], header, columns)
    return _checked(path, data, columns)


def _columns(path: Path, header: list[str], n: int | None) -> dict[str, list[int]]:
    index = {}
    for j, name in enumerate(header):
        if name in index:
            raise LogError(f"{path}: column {name!r} appears twice (columns {index[name] + 1} and {j + 1})")
        index[name] = j
    if "t" not in index:
        raise LogError(f"{path}: no column 't' (time in s); the header is {', '.join(header)}")
    counts = {}
    for prefix in ("q", "dq", "tau"):
        numbers = sorted(int(m.group(1)) for h in header if (m := re.fullmatch(prefix + r"(\d+)", h)))
        if numbers and numbers != list(range(1, len(numbers) + 1)):
            missing = sorted(set(range(1, max(numbers) + 1)) - set(numbers))
            raise LogError(f"{path}: columns {prefix}1..{prefix}{max(numbers)} must all be present; missing "
                           f"{', '.join(f'{prefix}{k}' for k in missing)}")
        counts[prefix] = len(numbers)
    if counts["q"] == 0:
        close = [h for h in header if h.lower().startswith(("q", "pos", "joint"))]
        hint = f" (found {', '.join(close)}: rename them q1..qn)" if close else ""
        raise LogError(f"{path}: no position columns q1..qn{hint}")
    if counts["tau"] == 0:
        close = [h for h in header if h.lower().startswith(("tau", "torque", "effort", "u"))]
        hint = f" (found {', '.join(close)}: rename them tau1..taun)" if close else ""
        raise LogError(f"{path}: no torque columns tau1..taun{hint}")
    nq = counts["q"]
    if counts["tau"] != nq:
        prefix = "tau" if counts["tau"] < nq else "q"
        missing = ", ".join(f"{prefix}{k}" for k in range(min(nq, counts["tau"]) + 1, max(nq, counts["tau"]) + 1))
        raise LogError(f"{path}: {nq} position columns q1..q{nq} but {counts['tau']} torque columns "
                       f"tau1..tau{counts['tau']}: missing {missing}")
    if counts["dq"] not in (0, nq):
        raise LogError(f"{path}: {nq} position columns but {counts['dq']} velocity columns dq1..dq{counts['dq']} "
                       "(give all of them or none)")
    if n is not None and nq != n:
        raise LogError(f"{path}: the log has {nq} joints (q1..q{nq}) but the robot has {n}")
    cols = {"t": [index["t"]], "q": [index[f"q{k}"] for k in range(1, nq + 1)],
            "tau": [index[f"tau{k}"] for k in range(1, nq + 1)]}
    if counts["dq"]:
        cols["dq"] = [index[f"dq{k}"] for k in range(1, nq + 1)]
    return cols


def _numbers(path: Path, rows: list[list[str]], header: list[str], columns: dict[str, list[int]]) -> np.ndarray:
    used = [j for js in columns.values() for j in js]
    out = np.empty((len(rows), len(used)))
    for i, row in enumerate(rows):
        line = i + 2
        if len(row) < len(header):
            raise LogError(f"{path}: row {line} has {len(row)} values, the header {len(header)}")
        for k, j in enumerate(used):
            try:
                out[i, k] = float(row[j])
            except ValueError:
                raise LogError(f"{path}: row {line}, column {header[j]!r}: {row[j]!r} is not a number") from None
            if not math.isfinite(out[i, k]):
                raise LogError(f"{path}: row {line}, column {header[j]!r} is {row[j].strip()} (not finite): "
                               "remove the row or fill the gap")
    return out


def _checked(path: Path, data: np.ndarray, columns: dict[str, list[int]]) -> JointLog:
    n = len(columns["q"])
    t = data[:, 0]
    q = data[:, 1 : 1 + n]
    tau = data[:, 1 + n : 1 + 2 * n]
    dq = data[:, 1 + 2 * n : 1 + 3 * n] if "dq" in columns else None
    if t.size < 10:
        raise LogError(f"{path}: {t.size} rows; a log needs many more samples than parameters")
    step = np.diff(t)
    if np.any(step <= 0):
        i = int(np.argmax(step <= 0))
        raise LogError(f"{path}: column 't' must increase: row {i + 3} has t = {t[i + 1]:g} after t = {t[i]:g} "
                       f"(row {i + 2})")
    return JointLog(t=t, q=q, dq=dq, tau=tau, source=str(path))


def check_radians(log: JointLog, revolute: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    """Refuse positions that look like degrees on revolute joints: an excursion wider than
    :data:`DEGREE_SPAN` (no arm's joint turns that far in radians), or values outside the URDF's
    position limits (by more than 0.5 rad) that fall inside them once read as degrees."""
    span = log.q.max(axis=0) - log.q.min(axis=0)
    for j in np.flatnonzero(revolute):
        qmin, qmax = log.q[:, j].min(), log.q[:, j].max()
        beyond = np.isfinite(lower[j]) and (qmin < lower[j] - 0.5 or qmax > upper[j] + 0.5)
        as_rad = np.deg2rad([qmin, qmax])
        if span[j] > DEGREE_SPAN or (beyond and lower[j] - 0.5 <= as_rad[0] and as_rad[1] <= upper[j] + 0.5):
            raise LogError(f"{log.source}: column q{j + 1} ranges over [{qmin:.4g}, {qmax:.4g}], outside the joint's "
                           f"limits [{lower[j]:.4g}, {upper[j]:.4g}] rad but inside them read as degrees: "
                           "positions look like degrees; give radians" if beyond else
                           f"{log.source}: column q{j + 1} spans {span[j]:.4g} over the log, more than "
                           f"{DEGREE_SPAN:.4g} rad (4 turns): positions look like degrees; give radians")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True

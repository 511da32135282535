"""A sweep in chunks, on threads here or as dask tasks, journalled chunk by chunk.

Each finished chunk's rows are appended to a journal beside the output folder (one write, then
flush and fsync), so an interrupted sweep resumes with ``--resume`` and loses at most the chunks in
flight. The journal starts with a fingerprint of the scenario, the [verify] table and the chunk
size: a journal of another sweep is never continued. Runs are independent and bitwise the same
whatever the thread count or chunking, so the rows do not depend on the backend.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .batch_rows import run_chunk
from .config import VerifyError

TEXT_COLUMNS = ("status", "message")
#: seconds to wait for a dask scheduler named with --scheduler
SCHEDULER_TIMEOUT = 5.0


def fingerprint(scenario_data: dict, verify: dict, chunk: int, extra: dict | None) -> str:
    blob = json.dumps([scenario_data, verify, chunk, extra or {}], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def journal_path(out: Path) -> Path:
    return out.parent / f".{out.name}.verify-journal.csv"


def _cell(v) -> str:
    if isinstance(v, (str, np.str_)):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))  # shortest repr: parses back to the same float


def format_rows(rows: dict[str, np.ndarray]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(rows)
    for r in range(len(rows["run"])):
        w.writerow([_cell(rows[c][r]) for c in names])
    return buf.getvalue()


def parse_rows(header: list[str], lines: list[list[str]]) -> dict[str, np.ndarray]:
    cols = list(zip(*lines)) if lines else [() for _ in header]
    out = {}
    for name, values in zip(header, cols):
        if name == "run":
            out[name] = np.array(values, dtype=np.int64)
        elif name in TEXT_COLUMNS:
            out[name] = np.array(values, dtype=object).astype(str) if values else np.array([], dtype=str)
        else:
            out[name] = np.array(values, dtype=float)
    return out


class Journal:
    """The append-only record of finished chunks."""

    def __init__(self, path: Path, stamp: str):
        self.path, self.stamp = path, stamp
        self.header: list[str] | None = None

    def load(self, chunk: int, starts: int) -> dict[int, list[list[str]]]:
        """Complete chunks already recorded (chunk index -> rows); raises on another sweep's journal."""
        text = self.path.read_text()
        lines = text.split("\n")
        if not lines or lines[0] != f"# fxsmc verify journal {self.stamp}":
            raise VerifyError(f"--resume: {self.path} belongs to a sweep with other settings; run without --resume "
                              "to start over")
        body = lines[1:] if text.endswith("\n") else lines[1:-1]  # a torn last line is dropped
        body = [ln for ln in body if ln]
        if not body:
            return {}
        rows = list(csv.reader(body))
        self.header = rows[0]
        chunks: dict[int, list[list[str]]] = {}
        for row in rows[1:]:
            if len(row) == len(self.header):
                chunks.setdefault(int(row[0]) // chunk, []).append(row)
        expected = lambda c: min(chunk, starts - c * chunk)  # noqa: E731
        return {c: rs for c, rs in chunks.items() if len(rs) == expected(c)}

    def start(self, kept: dict[int, list[list[str]]]) -> None:
        """Begin a fresh journal holding only the complete chunks ``kept``."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "w") as fh:
            fh.write(f"# fxsmc verify journal {self.stamp}\n")
            if self.header is not None:
                fh.write(",".join(self.header) + "\n")
                for c in sorted(kept):
                    csv.writer(fh, lineterminator="\n").writerows(kept[c])

    def append(self, rows: dict[str, np.ndarray]) -> None:
        text = format_rows(rows)
        if self.header is None:
            self.header = list(rows)
            text = ",".join(self.header) + "\n" + text
        with open(self.path, "a") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def run_sweep(scenario_data: dict, columns: dict[str, np.ndarray], *, chunk: int, journal: Journal, resume: bool,
              backend: str = "local", scheduler: str | None = None, workers: int = 2, threads: int | None = None,
              extra: dict | None = None,
              progress: Callable[[int, int, int, float], None] | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """Run every chunk not yet in the journal; return all rows (sorted by run) and counts.

    ``progress(chunks_done, chunks, runs_done, seconds)`` is called after each chunk.
    """
    starts = len(next(iter(columns.values())))
    n_chunks = -(-starts // chunk)
    kept = journal.load(chunk, starts) if resume and journal.path.exists() else {}
    journal.start(kept)
    todo = [c for c in range(n_chunks) if c not in kept]
    steps, busy = 0, 0.0
    done_runs = sum(len(v) for v in kept.values())
    t_start = time.perf_counter()

    def piece(c):
        a, b = c * chunk, min((c + 1) * chunk, starts)
        return {k: v[a:b] for k, v in columns.items()}, a

    def finished(rows, stats):
        nonlocal steps, busy, done_runs
        journal.append(rows)
        steps += stats["steps"]
        busy += stats["wall_time_s"]
        done_runs += len(rows["run"])
        if progress:
            progress(n_chunks - len(todo) + finished.count, n_chunks, done_runs, time.perf_counter() - t_start)

    finished.count = 0
    if progress:
        progress(n_chunks - len(todo), n_chunks, done_runs, 0.0)
    if backend == "local":
        for c in todo:
            cols, first = piece(c)
            rows, stats = run_chunk(scenario_data, cols, first, threads, extra)
            finished.count += 1
            finished(rows, stats)
    elif backend == "dask":
        client, cluster = _dask_client(scheduler, workers)
        try:
            from dask.distributed import as_completed

            futures = [client.submit(run_chunk, scenario_data, *piece(c), 1, extra, pure=False) for c in todo]
            for fut in as_completed(futures):
                rows, stats = fut.result()
                finished.count += 1
                finished(rows, stats)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        raise VerifyError(f"--backend must be 'local' or 'dask', got {backend!r}")
    wall = time.perf_counter() - t_start
    header, lines = _read_all(journal.path)
    rows = parse_rows(header, sorted(lines, key=lambda r: int(r[0])))
    if len(rows["run"]) != starts:
        raise VerifyError(f"internal: the journal holds {len(rows['run'])} of {starts} runs")
    return rows, dict(steps=steps, compute_s=busy, wall_time_s=wall, chunks=n_chunks, resumed_chunks=len(kept),
                      backend=backend)


def _read_all(path: Path) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(path.read_text().split("\n")[1:]))
    rows = [r for r in rows if r]
    return rows[0], rows[1:]


def _dask_client(scheduler: str | None, workers: int):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise VerifyError("--backend dask needs dask.distributed: pip install 'fxsmc[dask]'") from None
    if scheduler:
        try:
            return Client(scheduler, timeout=SCHEDULER_TIMEOUT), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise VerifyError(f"--scheduler {scheduler}: no dask scheduler answered within {SCHEDULER_TIMEOUT:g} s "
                              f"({type(exc).__name__})") from None
    # worker threads in this process: the compiled batch releases the GIL (nogil), and every worker
    # shares the one compilation
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=False, dashboard_address=None)
    return Client(cluster), cluster

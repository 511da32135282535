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
        """Complete chunks already recorded (chunk index -> rows). Raises, before any run, on
        another sweep's journal and on a damaged row (naming its line); only a torn last line
        (a kill during a write, which ends every chunk with a newline) is dropped."""
        text = self.path.read_text()
        lines = text.split("\n")
        if not lines or lines[0] != f"# fxsmc verify journal {self.stamp}":
            raise VerifyError(f"--resume: {self.path} belongs to a sweep with other settings; run without --resume "
                              "to start over")
        body = lines[1:] if text.endswith("\n") else lines[1:-1]  # a torn last line is dropped
        reader = csv.reader(body)
        self.header = header = next((r for r in reader if r), None)
        if header is None:
            return {}
        chunks: dict[int, list[list[str]]] = {}
        seen: set[str] = set()
        for row in reader:
            if row:
                self._check(row, reader.line_num + 1, starts, seen)  # +1: the stamp line
                chunks.setdefault(int(row[0]) // chunk, []).append(row)
        expected = lambda c: min(chunk, starts - c * chunk)  # noqa: E731
        return {c: rs for c, rs in chunks.items() if len(rs) == expected(c)}

    def _check(self, row: list[str], line_no: int, starts: int, seen: set[str]) -> None:
        def bad(what):
            return VerifyError(f"--resume: {self.path} line {line_no} is damaged ({what}); the journal cannot be "
                               "continued: run without --resume to start the sweep over")

        if len(row) != len(self.header):
            raise bad(f"{len(row)} fields where the header has {len(self.header)}")
        for name, cell in zip(self.header, row):
            if name in TEXT_COLUMNS:
                continue
            try:
                value = int(cell) if name == "run" else float(cell)
            except ValueError:
                raise bad(f"column {name} = {cell!r} is not a number") from None
            if name == "run" and not 0 <= value < starts:
                raise bad(f"run {value} is outside 0..{starts - 1}")
        if row[0] in seen:
            raise bad(f"run {row[0]} is recorded twice")
        seen.add(row[0])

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
        header = self.header is None
        if header:
            text = ",".join(rows) + "\n" + text
        try:
            with open(self.path, "a") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:  # a full disk: the chunks before this one are whole (each ends with its newline)
            raise VerifyError(f"--out: the journal {self.path} could not be written ({exc.strerror or exc}); free "
                              "space and run again with --resume") from None
        if header:
            self.header = list(rows)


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
    client = cluster = None
    if backend == "dask":  # connected and checked before the journal is touched: a refused cluster changes nothing
        from .cluster import connect

        client, cluster = connect(scheduler, workers)
    elif backend != "local":
        raise VerifyError(f"--backend must be 'local' or 'dask', got {backend!r}")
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
        from .cluster import checked_chunk, lost, worker_stamp

        try:
            from dask.distributed import KilledWorker, as_completed

            stamp = worker_stamp()
            futures = [client.submit(checked_chunk, stamp, scenario_data, *piece(c), 1, extra, pure=False)
                       for c in todo]
            for fut in as_completed(futures):
                try:
                    rows, stats = fut.result()
                except VerifyError:
                    raise
                except KilledWorker as exc:  # Dask gave up on a chunk after allowed-failures worker deaths
                    raise VerifyError(f"--scheduler {scheduler or '(local cluster)'}: a chunk was lost with every "
                                      f"worker that ran it ({exc}); the finished chunks are kept in {journal.path}: "
                                      "check the workers' memory and logs, then run again with --resume") from None
                except Exception as exc:
                    from distributed.comm.core import CommClosedError

                    gone = isinstance(exc, (CommClosedError, OSError))  # the scheduler's connection, not the chunk
                    if client.status in ("running", "connecting") and not gone and not _cancelled(exc):
                        raise  # a chunk's own error: not the scheduler's
                    raise lost(scheduler, finished.count, len(todo), journal.path) from None
                finished.count += 1
                finished(rows, stats)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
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


def _cancelled(exc: BaseException) -> bool:
    """A future cancelled by the client (the scheduler went away), not a chunk that raised."""
    import asyncio
    import concurrent.futures

    return isinstance(exc, (asyncio.CancelledError, concurrent.futures.CancelledError)) or "Cancelled" in type(exc).__name__

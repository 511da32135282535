"""``fxsmc verify``: read the scenario and its [verify] table, sample, sweep, search, write the
output set whole."""

from __future__ import annotations

import json
from pathlib import Path

from .._io import OutputError, output_set
from ..report import write_report
from ..scenario import ScenarioError, build, read_document
from .config import VerifyError, parse
from .report import summary, theorem2_bound, write_outputs
from .batch_rows import run_chunk
from .sampling import sample
from .outdir import owned, preflight
from .sweep import Journal, fingerprint, journal_path, run_sweep

#: default runs per chunk: large enough to keep both cores busy, small enough to resume cheaply
DEFAULT_CHUNK = 500


def read_scenario(path: Path) -> tuple[dict, dict]:
    """(scenario mapping without [verify], the [verify] table); its file names are absolute
    (fxsmc.scenario.read_document), so the workers build it from any folder."""
    try:
        data = read_document(path)
    except ScenarioError as exc:
        raise VerifyError(str(exc)) from None
    verify = data.pop("verify", None)
    return data, verify


def verify(scenario: Path, out: Path, *, search: bool = False, backend: str = "local", scheduler: str | None = None,
           resume: bool = False, yes: bool = False, chunk: int | None = None, threads: int | None = None,
           workers: int = 2, search_maxiter: int = 20, search_popsize: int = 8, extra: dict | None = None,
           progress=None) -> dict:
    """Run the sweep of ``scenario``'s [verify] table and write verify.json, runs.csv and figures
    into ``out``. Returns the summary. ``extra`` overrides [simulation] settings."""
    if backend not in ("local", "dask"):
        raise VerifyError(f"--backend must be 'local' or 'dask', got {backend!r}")
    if scheduler and backend != "dask":
        raise VerifyError("--scheduler needs --backend dask")
    if threads is not None and threads < 1:
        raise VerifyError(f"--threads must be >= 1, got {threads}")
    if chunk is not None and chunk < 1:
        raise VerifyError(f"--chunk must be >= 1 runs, got {chunk}")
    data, table = read_scenario(scenario)
    try:  # with its [verify] table: the reader checks the table's keys like every other table's
        sc = build(data if table is None else {**data, "verify": table})
    except ScenarioError as exc:
        raise VerifyError(str(exc)) from None
    n = sc.plant.n
    cfg = parse(table, n, yes=yes)
    out = preflight(Path(out))  # someone else's files, a parent or a set that cannot be written: now, not after the sweep
    size = chunk if chunk is not None else (cfg.chunk or min(DEFAULT_CHUNK, cfg.starts))
    columns = sample(cfg)
    sim = dict(sc.simulation, **(extra or {}))  # the validated run arguments, every default filled in
    t_final = float(sim["t_final"]) - float(sim["t0"])
    stamp = fingerprint(data, table, size, extra)
    with owned(out, "verify"):  # one journal owner per --out
        journal = Journal(journal_path(out), stamp)
        if resume and journal.path.exists():
            journal.load(size, cfg.starts)  # a journal of another sweep, or a damaged row: refused before any run
        elif resume and (done := finished_sweep(out, stamp)) is not None:
            return done
        # compile (or load) the kernels before the clock starts: throughput is the sweep's, not Numba's
        run_chunk(data, {k: v[:1] for k, v in columns.items()}, 0, threads,
                  dict(extra or {}, t_final=float(sim["t0"]) + 3 * float(sim["dt"])))
        rows, counts = run_sweep(data, columns, chunk=size, journal=journal, resume=resume, backend=backend,
                                 scheduler=scheduler, workers=workers, threads=threads, extra=extra,
                                 progress=progress)
        return _finish(scenario, sc, cfg, out, journal, rows, counts, size, sim, t_final, stamp, backend, data,
                       search, search_maxiter, search_popsize, threads, extra)


def finished_sweep(out: Path, stamp: str) -> dict | None:
    """``--resume`` without a journal: the summary of ``out``'s finished sweep if it is this very
    sweep (nothing left to run), None if ``out`` holds none; another sweep's set is refused, never
    replaced without a word."""
    path = out / "verify.json"
    if not path.is_file():
        return None
    try:
        old = json.loads(path.read_text())
        theirs = old["run"]["fingerprint"]
    except (OSError, ValueError, KeyError, TypeError):
        theirs = None
    if theirs != stamp:
        raise VerifyError(f"--resume: --out {out} holds a finished sweep of another scenario or settings "
                          f"(fingerprint {theirs} != {stamp}) and no journal to continue; run without --resume to "
                          "replace it, or choose another --out")
    old["resumed_finished"] = True
    return old


def _finish(scenario, sc, cfg, out, journal, rows, counts, size, sim, t_final, stamp, backend, data, search,
            search_maxiter, search_popsize, threads, extra) -> dict:
    """The summary, the optional search, and the output set; the journal goes only once the set is in place."""
    n = sc.plant.n
    summ = summary(rows, n, theorem2_bound(sc.controller, n), t_final)
    summ["throughput_traj_steps_per_s"] = counts["steps"] / counts["wall_time_s"] if counts["wall_time_s"] > 0 else None
    summ["wall_time_s"] = counts["wall_time_s"]
    summ["run"] = dict(backend=backend, chunks=counts["chunks"], chunk=size, resumed_chunks=counts["resumed_chunks"],
                       trajectory_steps=counts["steps"], controller=sc.controller.name,
                       integrator=sim["integrator"], dt=sim["dt"], verify=cfg.to_dict(),
                       fingerprint=stamp)
    if search:
        from .search import worst_case

        found = worst_case(data, cfg, t_final, maxiter=search_maxiter, popsize=search_popsize, threads=threads,
                           extra=extra)
        sampled = summ["worst"]["settling_time"]
        T_max = summ["bound"]["T_max"]
        found["vs_sampled_worst"] = (found["settling_time"] - sampled
                                     if found["settling_time"] is not None and sampled is not None else None)
        found["vs_T_max"] = (found["settling_time"] / T_max if found["settling_time"] is not None and T_max else None)
        summ["search"] = found
    try:
        with output_set(out) as tmp:
            summ["files"] = write_outputs(tmp, rows, summ)
            summ["files"] += write_report(tmp, scenario=scenario)
    except OutputError as exc:  # the writer names --out and why; the sweep itself is not lost
        raise OutputError(f"{exc}; the sweep is kept in {journal.path}: run again with --resume") from None
    except OSError as exc:
        raise VerifyError(f"--out {out}: the output set could not be written ({exc.strerror or exc}); the sweep is "
                          f"kept in {journal.path}: free or fix --out and run again with --resume") from None
    journal.path.unlink(missing_ok=True)
    return summ


__all__ = ["verify", "read_scenario", "VerifyError"]

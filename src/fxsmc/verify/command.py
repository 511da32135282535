"""``fxsmc verify``: read the scenario and its [verify] table, sample, sweep, search, write the
output set whole."""

from __future__ import annotations

from pathlib import Path


from .._io import output_set
from ..report import write_report
from ..scenario import ScenarioError, build, read_document
from .config import VerifyError, parse
from .report import summary, theorem2_bound, write_outputs
from .batch_rows import run_chunk
from .sampling import sample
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
    data, table = read_scenario(scenario)
    try:
        sc = build(data)
    except ScenarioError as exc:
        raise VerifyError(str(exc)) from None
    n = sc.plant.n
    cfg = parse(table, n, yes=yes)
    if out.exists() and not out.is_dir():
        raise VerifyError(f"--out {out} exists and is not a folder")
    size = chunk or cfg.chunk or min(DEFAULT_CHUNK, cfg.starts)
    if size < 1:
        raise VerifyError(f"--chunk must be >= 1, got {size}")
    columns = sample(cfg)
    sim = dict(sc.simulation, **(extra or {}))
    t_final = float(sim.get("t_final", 5.0)) - float(sim.get("t0", 0.0))
    # compile (or load) the kernels before the clock starts: throughput is the sweep's, not Numba's
    t0 = float(sim.get("t0", 0.0))
    run_chunk(data, {k: v[:1] for k, v in columns.items()}, 0, threads,
              dict(extra or {}, t_final=t0 + 3 * float(sim.get("dt", 1e-5))))
    journal = Journal(journal_path(out), fingerprint(data, table, size, extra))
    rows, counts = run_sweep(data, columns, chunk=size, journal=journal, resume=resume, backend=backend,
                             scheduler=scheduler, workers=workers, threads=threads, extra=extra, progress=progress)
    summ = summary(rows, n, theorem2_bound(sc.controller, n), t_final)
    summ["throughput_traj_steps_per_s"] = counts["steps"] / counts["wall_time_s"] if counts["wall_time_s"] > 0 else None
    summ["wall_time_s"] = counts["wall_time_s"]
    summ["run"] = dict(backend=backend, chunks=counts["chunks"], chunk=size, resumed_chunks=counts["resumed_chunks"],
                       trajectory_steps=counts["steps"], controller=sc.controller.name,
                       integrator=sim.get("integrator", "rk4"), dt=sim.get("dt", 1e-5), verify=cfg.to_dict())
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
    with output_set(out) as tmp:
        summ["files"] = write_outputs(tmp, rows, summ)
        summ["files"] += write_report(tmp, scenario=scenario)
    journal.path.unlink(missing_ok=True)
    return summ


__all__ = ["verify", "read_scenario", "VerifyError"]

"""Time `fxsmc tune` on the Section 5 stand-in (examples/tune_experiment.toml: 64 starts, 10 s
each at the 5 ms loop, RK4 at 0.1 ms, 17-bit encoder): a whole study (default 300 trials, into
a fresh SQLite study), and one trial's batch against 64 sequential `simulate` calls of the same
scenario, gains and starts. Both measured in this run.

    python benchmarks/bench_tune.py                # about 5-10 minutes on 2 cores
    python benchmarks/bench_tune.py --trials 30    # a quick look

With ``--scaling``: trials per second of one study run by 1 worker process and by 2 (``fxsmc
tune --workers``; each worker runs its batches on one thread, sharing an Optuna journal file),
both measured in this run, from the workers' start to the last trial (process start-up and the
compiled cache's load included), with the load average of the machine:

    python benchmarks/bench_tune.py --scaling --trials 40
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numba
import numpy as np

from fxsmc.simulation import simulate
from fxsmc.tune import plan, tune

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "tune_experiment.toml"


def batch_against_sequential(p, repeat: int = 3) -> tuple[float, float, bool]:
    """Best-of-``repeat`` seconds of one trial's batch and of the same runs one `simulate` at a
    time; and whether their objectives agree."""
    problem = p.problems[p.laws[0]]
    params = problem.own_params(p.spaces[p.laws[0]])
    problem.evaluate(params, p.starts)  # compile
    batch = min(_time(lambda: problem.evaluate(params, p.starts)) for _ in range(repeat))
    controller = problem.controller(params)
    q0s, dq0s = p.starts

    def sequential():
        return [simulate(problem.plant, controller, problem.reference, problem.disturbance, q0=q0, dq0=dq0,
                         sensor=problem.sensor, keep_every=10**9, **problem.run) for q0, dq0 in zip(q0s, dq0s)]

    sequential()
    seq = min(_time(sequential) for _ in range(repeat))
    runs = sequential()
    ev = problem.evaluate(params, p.starts)
    worst = max(max(np.inf if v is None else v for v in r.metrics.settling_time) for r in runs)
    agree = bool(np.isclose(worst, ev.objectives["settling_time"], rtol=0, atol=1e-12))
    return batch, seq, agree


def _time(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def workers_rate(workers: int, trials: int, folder: Path) -> tuple[float, int, float, float, float]:
    """(trials per second, trials, seconds, CPU seconds of the workers, trials in flight on
    average) of ``trials`` trials of a fresh study run by ``workers`` worker processes (the code
    path of ``fxsmc tune --workers``). Trials in flight: the trials' summed durations over the
    span from the first start to the last end (the study's timestamps); 2 means the workers never
    waited for each other."""
    import resource

    from fxsmc.tune import study as st
    from fxsmc.tune.command import study_name
    from fxsmc.tune.workers import TARGET, run_workers

    out = folder / f"w{workers}"
    out.mkdir()
    p = plan(SCENARIO, out, storage=str(out / "study.journal"), trials=trials)
    law = p.laws[0]
    db = st.open_storage(p.storage_url)
    digest = st.scenario_hash(p.data, law, p.config.fingerprint())
    study = st.open_study(db, study_name(law), digest, len(p.config.objectives), p.config.sampler, p.config.seed)
    study.set_user_attr(TARGET, trials)
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    run_workers(p, law, study, db, out, workers, trials, 10, None)
    wall = time.perf_counter() - t
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)
    done = st.count(study)
    trials = st.completed(study)
    busy = sum((t.datetime_complete - t.datetime_start).total_seconds() for t in trials)
    span = (max(t.datetime_complete for t in trials) - min(t.datetime_start for t in trials)).total_seconds()
    return done / wall, done, wall, cpu, busy / span


def scaling(trials: int) -> None:
    import os

    with tempfile.TemporaryDirectory() as tmp:
        p = plan(SCENARIO, Path(tmp) / "warm", trials=1)  # the kernels compiled (and cached) before timing
        p.problems[p.laws[0]].evaluate(p.problems[p.laws[0]].own_params(p.spaces[p.laws[0]]), p.starts)
        print(f"{SCENARIO.name}: {trials} trials, {os.cpu_count()} cores, load average before "
              f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")
        rates = {}
        for workers in (1, 2):
            rate, done, wall, cpu, flight = workers_rate(workers, trials, Path(tmp))
            rates[workers] = rate
            print(f"{workers} worker(s): {done} trials in {wall:.1f} s, {rate:.3f} trials/s; the workers got "
                  f"{cpu / wall:.2f} cores ({cpu / done:.2f} CPU s a trial), {flight:.2f} trials in flight on "
                  f"average; load average {os.getloadavg()[0]:.2f}")
    print(f"2 workers / 1 worker: {rates[2] / rates[1]:.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--scaling", action="store_true", help="trials/s with 2 worker processes against 1")
    args = parser.parse_args()
    warnings.simplefilter("ignore", FutureWarning)
    if args.scaling:
        scaling(args.trials)
        return
    with tempfile.TemporaryDirectory() as tmp:
        p = plan(SCENARIO, Path(tmp) / "out", trials=args.trials)
        runs, steps = p.config.starts, round(p.problems[p.laws[0]].run["t_final"] / p.problems[p.laws[0]].run["dt"])
        print(f"{SCENARIO.name}: {runs} starts x {steps} RK4 steps, {numba.get_num_threads()} threads")
        batch, seq, agree = batch_against_sequential(p)
        print(f"one trial: batch {batch:.3f} s, {runs} sequential simulate {seq:.3f} s, ratio {seq / batch:.2f}x "
              f"(objectives agree: {agree})")
        t = time.perf_counter()
        report = tune(SCENARIO, Path(tmp) / "out", trials=args.trials)
        total = time.perf_counter() - t
    rate = report["trials_this_run_per_s"]
    print(f"study: {args.trials} trials in {args.trials / rate:.1f} s ({rate:.2f} trials/s, "
          f"{args.trials / rate / args.trials:.3f} s per trial with the sampler and the storage); "
          f"with the held-out checks and outputs {total:.1f} s; {report['feasible']} feasible, "
          f"Pareto front {len(report['pareto'])}")


if __name__ == "__main__":
    main()

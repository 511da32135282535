"""Time `fxsmc tune` on the Section 5 stand-in (examples/tune_experiment.toml: 64 starts, 10 s
each at the 5 ms loop, RK4 at 0.1 ms, 17-bit encoder): a whole study (default 300 trials, into
a fresh SQLite study), and one trial's batch against 64 sequential `simulate` calls of the same
scenario, gains and starts. Both measured in this run.

    python benchmarks/bench_tune.py                # about 5-10 minutes on 2 cores
    python benchmarks/bench_tune.py --trials 30    # a quick look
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=300)
    args = parser.parse_args()
    warnings.simplefilter("ignore", FutureWarning)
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

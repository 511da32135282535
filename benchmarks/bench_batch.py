"""Throughput of the batch engine: 1000 starts x 2 s of the paper's arm under FCFSMC, RK4 at
dt = 1e-4 (2e7 trajectory-steps), in trajectory-steps per second, against the same closed loop
in plain C (gcc -O2, serial; and with OpenMP on 2 threads), all measured in this run; then
adaptive DOPRI5 with per-start step control over the same starts, and the dask backend of
``fxsmc verify`` (local cluster, 2 workers) against its threaded backend on one sweep; then the
Panda batch of issue #19 (examples/panda_fcfsmc.toml, 1000 starts x 1 s at dt = 1e-4, RK4): the
robot lanes against the generic loop (on 200 of the starts; trajectory-steps per second compare).

    python benchmarks/bench_batch.py              # about 4 minutes on 2 cores
    python benchmarks/bench_batch.py --no-dask    # without the dask comparison
    python benchmarks/bench_batch.py --panda      # the Panda rows only
    python benchmarks/bench_batch.py --cold       # and the first Panda lane batch with an empty compiled cache
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fxsmc import FCFSMC, TwoLinkArm, paper_reference, simulate_batch

HERE = Path(__file__).resolve().parent
RUNS, T_FINAL, DT = 1000, 2.0, 1e-4
STEPS = RUNS * int(round(T_FINAL / DT))


def starts():
    rng = np.random.default_rng(0)
    return rng.uniform(-3, 3, (RUNS, 2)), rng.uniform(-5, 5, (RUNS, 2))


def best_of(fn, repeat=2):
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def c_batch(tmp: str, openmp: bool):
    lib = Path(tmp) / f"libbatch{'_omp' if openmp else ''}.so"
    flags = ["-fopenmp"] if openmp else ["-Wno-unknown-pragmas"]
    subprocess.check_call(["gcc", "-O2", *flags, "-shared", "-fPIC", str(HERE / "fcfsmc_loop.c"), "-o", str(lib), "-lm"])
    c = ctypes.CDLL(str(lib))
    c.run_batch.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                            ctypes.c_double, ctypes.c_double, ctypes.c_void_p]
    if openmp:
        ctypes.CDLL("libgomp.so.1").omp_set_num_threads(2)

    def run(q0s, dq0s):
        out = np.zeros((len(q0s), 9))
        c.run_batch(len(q0s), np.ascontiguousarray(q0s).ctypes.data, np.ascontiguousarray(dq0s).ctypes.data,
                    T_FINAL, DT, 0.5, 1.5, out.ctypes.data)
        return out

    return run


def main(dask: bool = True) -> None:
    import os

    print(f"load average before the run: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (other work skews the 2-thread rows)")
    q0s, dq0s = starts()
    arm, law, ref = TwoLinkArm.paper_true(), FCFSMC(), paper_reference()
    run = dict(t_final=T_FINAL, dt=DT, integrator="rk4")
    for fast in (False, True):  # compile
        simulate_batch(arm, law, ref, q0s=q0s[:2], dq0s=dq0s[:2], fast=fast, **dict(run, t_final=0.01))
    rows = []
    ours, lanes = {}, {}
    for threads in (1, 2):
        wall, b = best_of(lambda: simulate_batch(arm, law, ref, q0s=q0s, dq0s=dq0s, threads=threads, fast=False, **run))
        ours[threads] = (wall, b)
        rows.append((f"fxsmc simulate_batch generic, {threads} thread{'s' * (threads > 1)}", wall))
    for threads in (1, 2):
        wall, b = best_of(lambda: simulate_batch(arm, law, ref, q0s=q0s, dq0s=dq0s, threads=threads, **run))
        assert b.info["path"] == "lanes"
        lanes[threads] = (wall, b)
        rows.append((f"fxsmc simulate_batch lanes (SIMD), {threads} thread{'s' * (threads > 1)}", wall))
    with tempfile.TemporaryDirectory() as tmp:
        for openmp in (False, True):
            fn = c_batch(tmp, openmp)
            wall, out = best_of(lambda: fn(q0s, dq0s))
            rows.append(("C -O2, OpenMP 2 threads" if openmp else "C -O2, serial", wall))
    # same closed loop: the settling times of C and of the batch agree to a step
    b = ours[1][1]
    agree = np.nanmax(np.abs(out[:, :2] - b.settling_time)) if np.isfinite(out[:, :2]).any() else float("nan")
    base = dict(rows)["C -O2, serial"]
    print(f"{RUNS} starts x {T_FINAL:g} s, RK4 dt = {DT:g}: {STEPS:.3g} trajectory-steps")
    print(f"{'':44s} {'wall (s)':>9s} {'traj-steps/s':>13s} {'vs C serial':>12s}")
    for name, wall in rows:
        print(f"{name:44s} {wall:9.3f} {STEPS / wall:13.3g} {base / wall:11.2f}x")
    print(f"2 threads / 1 thread: generic {ours[1][0] / ours[2][0]:.2f}x, lanes {lanes[1][0] / lanes[2][0]:.2f}x; "
          f"lanes / generic on 1 thread {ours[1][0] / lanes[1][0]:.2f}x; "
          f"largest settling-time difference C vs fxsmc: {agree:.2g} s")
    g, f = ours[1][1], lanes[1][1]
    same = np.array_equal(g.settling_time, f.settling_time, equal_nan=True)
    worst = max(float(np.max(np.abs(getattr(f, k) - getattr(g, k)) / np.abs(getattr(g, k))))
                for k in ("total_variation", "mae", "energy_sum", "torque_max"))
    print(f"lanes vs generic: settling times identical {same}; largest relative difference of TV, MAE, energy, "
          f"max torque {worst:.2g}")

    simulate_batch(arm, law, ref, q0s=q0s[:2], dq0s=dq0s[:2], t_final=0.01, dt=DT, integrator="dopri5")  # compile
    # the metrics grid costs a law evaluation per sample on top of the 7 stages of each step
    for grid in (1e-4, 1e-3):
        for threads in (1, 2):
            wall, b = best_of(lambda: simulate_batch(arm, law, ref, q0s=q0s, dq0s=dq0s, threads=threads,
                                                     t_final=T_FINAL, dt=grid, integrator="dopri5", rtol=1e-6,
                                                     atol=1e-8), repeat=1)
            acc = b.info["accepted_steps"]
            st = np.max(b.settling_time, axis=1)
            print(f"DOPRI5 rtol 1e-6, per-start step control, metrics grid {grid:g} s, {threads} thread(s): "
                  f"{wall:.3f} s; accepted steps per start median {np.median(acc):.0f}, max {acc.max()}; "
                  f"{np.sum(b.status == 'ok')} ok; settling time vs RK4 max |diff| "
                  f"{np.nanmax(np.abs(st - np.max(ours[1][1].settling_time, axis=1))):.2g} s")
    if dask:
        dask_overhead(q0s, dq0s)


def dask_overhead(q0s, dq0s):
    """One sweep of `fxsmc verify`'s runner, threaded backend against a local dask cluster (2 workers)."""
    from fxsmc.verify.sweep import Journal, run_sweep

    data = {"controller": {"type": "fcfsmc"}, "simulation": {"t_final": T_FINAL, "dt": DT, "integrator": "rk4"}}
    cols = {"q0_1": q0s[:, 0], "q0_2": q0s[:, 1], "dq0_1": dq0s[:, 0], "dq0_2": dq0s[:, 1]}
    with tempfile.TemporaryDirectory() as tmp:
        walls = {}
        for backend in ("local", "dask"):
            j = Journal(Path(tmp) / f"{backend}.csv", "bench")
            t = time.perf_counter()
            rows, _ = run_sweep(data, cols, chunk=100, journal=j, resume=False, backend=backend)
            walls[backend] = time.perf_counter() - t
            walls[backend + "_rows"] = rows
    same = all(np.array_equal(walls["local_rows"][k], walls["dask_rows"][k], equal_nan=True) if walls["local_rows"][k].dtype.kind == "f"
               else np.array_equal(walls["local_rows"][k], walls["dask_rows"][k]) for k in walls["local_rows"])
    print(f"verify sweep, 10 chunks of 100: threaded {walls['local']:.2f} s, dask local cluster (2 workers, threads) "
          f"{walls['dask']:.2f} s ({walls['dask'] / walls['local']:.2f}x, cluster start included); rows identical: {same}")


PANDA_RUNS, PANDA_T, PANDA_GENERIC_RUNS = 1000, 1.0, 200


def panda_starts(runs):
    rng = np.random.default_rng(0)
    q0 = np.array([0.2, -0.45, 0.1, -2.0, -0.2, 2.15, 0.7])
    return q0 + rng.uniform(-0.3, 0.3, (runs, 7)), rng.uniform(-0.5, 0.5, (runs, 7))


def panda() -> None:
    """Issue #19's "Panda batch" row: the robot lanes (simulation._robot_lanes) against the generic
    loop, both measured here; the generic loop on the first PANDA_GENERIC_RUNS starts."""
    import os

    from fxsmc.scenario import load

    print(f"\nload average before the Panda rows: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    sc = load(HERE.parent / "examples" / "panda_fcfsmc.toml")
    robot, law, ref = sc.plant, sc.controller, sc.reference
    q0s, dq0s = panda_starts(PANDA_RUNS)
    run = dict(t_final=PANDA_T, dt=1e-4, integrator="rk4", settling_threshold=1e-3)
    for fast in (False, True):  # compile
        simulate_batch(robot, law, ref, q0s=q0s[:2], dq0s=dq0s[:2], fast=fast, **dict(run, t_final=0.01))
    rows = []
    for threads in (1, 2):
        m = PANDA_GENERIC_RUNS
        wall, b = best_of(lambda: simulate_batch(robot, law, ref, q0s=q0s[:m], dq0s=dq0s[:m], threads=threads, fast=False,
                                                 **run), repeat=1)
        rows.append((f"generic, {threads} thread(s), {m} starts", wall, b))
    for threads in (1, 2):
        wall, b = best_of(lambda: simulate_batch(robot, law, ref, q0s=q0s, dq0s=dq0s, threads=threads, **run), repeat=1)
        assert b.info["path"] == "lanes"
        rows.append((f"lanes (SIMD), {threads} thread(s), {PANDA_RUNS} starts", wall, b))
    print(f"Panda FCFSMC, RK4 dt = 1e-4, {PANDA_T:g} s per start (goal: {PANDA_RUNS} starts on 2 threads <= 3 s, >= 3e6 "
          f"trajectory-steps/s)")
    print(f"{'':40s} {'wall (s)':>9s} {'traj-steps/s':>13s} {'vs generic':>11s}")
    base = {1: rows[0][2].info["throughput_traj_steps_per_s"], 2: rows[1][2].info["throughput_traj_steps_per_s"]}
    for name, wall, b in rows:
        rate = b.info["throughput_traj_steps_per_s"]
        threads = b.info["threads"]
        print(f"{name:40s} {wall:9.3f} {rate:13.3g} {rate / base[threads]:10.2f}x")
    g, f = rows[0][2], rows[2][2]
    m = PANDA_GENERIC_RUNS
    same = np.array_equal(g.settling_time, f.settling_time[:m], equal_nan=True)
    worst = max(float(np.nanmax(np.abs(getattr(f, k)[:m] - getattr(g, k)) / np.abs(getattr(g, k))))
                for k in ("mae", "energy_sum", "torque_max"))
    print(f"lanes vs generic on the {m} common starts: settling times identical {same}; largest relative difference "
          f"of MAE, energy, max torque {worst:.2g}; statuses equal {list(g.status) == list(f.status[:m])}")


_COLD = """
import time, numpy as np
from fxsmc import simulate_batch
from fxsmc.scenario import load
sc = load({toml!r})
t = time.perf_counter()
b = simulate_batch(sc.plant, sc.controller, sc.reference, q0s=np.repeat([sc.simulation['q0']], 8, 0), t_final=0.01,
                   dt=1e-4, fast={fast})
print(b.info['path'], time.perf_counter() - t)
"""


def cold() -> None:
    """Seconds of the first Panda batch in a fresh process with an empty compiled cache (lane
    kernels, lane engine and everything they import), lanes and generic."""
    import os
    import subprocess

    toml = str(HERE.parent / "examples" / "panda_fcfsmc.toml")
    for fast in (True, False):
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            out = subprocess.check_output([sys.executable, "-c", _COLD.format(toml=toml, fast=fast)], env=env).decode()
            path, seconds = out.split()[-2:]
            print(f"first Panda batch, empty NUMBA_CACHE_DIR, {path} path: {float(seconds):.1f} s "
                  f"(load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    if "--panda" not in sys.argv:
        main(dask="--no-dask" not in sys.argv)
    panda()
    if "--cold" in sys.argv:
        cold()

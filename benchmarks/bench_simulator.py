"""Time one 5 s FCFSMC run at dt = 1e-5 (Table 1, M0 nominal, no disturbance), against
(a) the same closed loop in plain C (gcc -O2), and (b) a plain NumPy per-step loop; plus the
first-run compile time and the adaptive integrator. All baselines are measured in this run.

    python benchmarks/bench_simulator.py            # about 1-2 minutes on 2 cores
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
T_FINAL, DT = 5.0, 1e-5


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def compile_time() -> tuple[float, float]:
    """Seconds for import + first run in a fresh process with an empty Numba cache, and again with it warm."""
    code = ("import time; t=time.perf_counter(); from fxsmc import *; "
            "simulate(TwoLinkArm(), FCFSMC(), q0=[1.0,1.5], t_final=0.01, dt=1e-5); print(time.perf_counter()-t)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.check_output([sys.executable, "-c", code], env=env).decode().split()[-1])
        warm = float(subprocess.check_output([sys.executable, "-c", code], env=env).decode().split()[-1])
    return cold, warm


def c_library(tmp: str):
    lib = Path(tmp) / "libfcfsmc.so"
    subprocess.check_call(["gcc", "-O2", "-shared", "-fPIC", str(HERE / "fcfsmc_loop.c"), "-o", str(lib), "-lm"])
    c = ctypes.CDLL(str(lib))
    c.run.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_void_p]

    def run(rk4: bool, p: float, q: float):
        out = np.zeros(9)
        c.run(T_FINAL, DT, int(rk4), p, q, out.ctypes.data)
        return out

    return run


def numpy_loop(t_final: float, rk4: bool) -> np.ndarray:
    """The same loop written per step with NumPy arrays, as a first implementation would be."""
    tr = np.array([1.0, 0.8, 0.5, 1.5, 5.0, 5.0, 9.81])
    nom = np.array([1.0, 0.8, 0.6, 1.8, 6.0, 6.0, 9.81])
    p, qq, delta, r, k, K0, K1, K2, b0, b1, b2, m1, m2, s0 = 0.5, 1.5, 0.01, 1.2, 1, 2, 2, 2, 12, 2.2, 2.8, 0.09, 0.2, 5e-3
    gamma = (m2 - m1) / (m2 + m1)
    l1 = (0.5 * p * p - 2.5 * p + 3) * delta ** (p - 1)
    l2 = (-p * p + 4 * p - 3) * delta ** (p - 2)
    l3 = (0.5 * p * p - 1.5 * p + 1) * delta ** (p - 3)

    def terms(a, q, dq):
        c2, s2, kk = np.cos(q[1]), np.sin(q[1]), a[3] * a[0] * a[1]
        M = np.array([[(a[2] + a[3]) * a[0] ** 2 + a[3] * a[1] ** 2 + 2 * kk * c2 + a[4], a[3] * a[1] ** 2 + kk * c2],
                      [a[3] * a[1] ** 2 + kk * c2, a[3] * a[1] ** 2 + a[5]]])
        h = np.array([-kk * s2 * dq[1] * (2 * dq[0] + dq[1]), kk * s2 * dq[0] ** 2])
        c12 = np.cos(q[0] + q[1])
        G = np.array([(a[2] + a[3]) * a[6] * a[0] * np.cos(q[0]) + a[3] * a[6] * a[1] * c12, a[3] * a[1] * a[6] * c12])
        return M, h, G

    def accel(q, dq, tau):
        M, h, G = terms(tr, q, dq)
        return np.linalg.solve(M, tau - h - G)

    q, dq = np.array([1.0, 1.5]), np.zeros(2)
    steps = int(round(t_final / DT))
    for n in range(steps):
        t = n * DT
        x1, x4 = np.exp(-t), np.exp(-4 * t)
        qd = np.array([1.25 - 1.4 * x1 + 0.35 * x4, 1.25 + x1 - 0.25 * x4])
        dqd = np.array([1.4 * x1 - 1.4 * x4, -x1 + x4])
        ddqd = np.array([-1.4 * x1 + 5.6 * x4, x1 - 4 * x4])
        e, de = q - qd, dq - dqd
        ae = np.abs(e)
        sp = np.where(ae >= delta, np.sign(e) * ae**p, l1 * e + l2 * e * ae + l3 * e**3)
        fp = np.where(ae >= delta, p * np.maximum(ae, delta) ** (p - 1), l1 + 2 * l2 * ae + 3 * l3 * e**2)
        s = de + K1 * sp + K2 * np.sign(e) * ae**qq
        M0, h0, G0 = terms(nom, q, dq)
        tau0 = M0 @ ddqd + h0 + G0
        tau1 = -K0 * np.sign(s) * np.abs(s) ** r - M0 @ ((K1 * fp + K2 * qq * ae ** (qq - 1)) * de)
        u = (k + b0 + b1 * np.linalg.norm(q) + b2 * dq @ dq + gamma * np.linalg.norm(tau0 + tau1)) / (1 - gamma)
        tau = tau0 + tau1 - s / (np.linalg.norm(s) + s0) * u
        if rk4:
            a1 = accel(q, dq, tau)
            a2 = accel(q + DT / 2 * dq, dq + DT / 2 * a1, tau)
            a3 = accel(q + DT / 2 * (dq + DT / 2 * a1), dq + DT / 2 * a2, tau)
            a4 = accel(q + DT * (dq + DT / 2 * a2), dq + DT * a3, tau)
            q = q + DT / 6 * (dq + 2 * (dq + DT / 2 * a1) + 2 * (dq + DT / 2 * a2) + (dq + DT * a3))
            dq = dq + DT / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        else:
            dq = dq + DT * accel(q, dq, tau)
            q = q + DT * dq
    return q


def main() -> None:
    from fxsmc import FCFSMC, TwoLinkArm, simulate

    print(f"one {T_FINAL:g} s FCFSMC run at dt = {DT:g} ({round(T_FINAL / DT):,} steps), best of 3\n")
    cold, warm = compile_time()
    print(f"first run in a fresh process, empty Numba cache (import + compile + 0.01 s run): {cold:6.2f} s")
    print(f"same, cache warm:                                                            {warm:6.2f} s\n")

    arm = TwoLinkArm.paper_true()
    rows = []
    # Table 1's p = 0.5, q = 1.5 take fxsmc's square-root paths for |x|^0.5, |x|^-0.5, |x|^1.5
    # (functions._pow); p = 0.6, q = 1.4 go through pow everywhere, like the C loop always does
    with tempfile.TemporaryDirectory() as tmp:
        c_run = c_library(tmp)
        for p, q in ((0.5, 1.5), (0.6, 1.4)):
            for integrator in ("rk4", "euler"):
                def fx(integ=integrator, p=p, q=q):
                    return simulate(arm, FCFSMC(p=p, q=q), q0=[1.0, 1.5], t_final=T_FINAL, dt=DT, integrator=integ,
                                    keep_every=100_000)
                fx()  # compile
                t_fx, res = best_of(fx)
                t_c, c_out = best_of(lambda: c_run(integrator == "rk4", p, q))
                t_np = None
                if p == 0.5:
                    short = 0.05
                    t_np, _ = best_of(lambda: numpy_loop(short, integrator == "rk4"), repeat=1)
                    t_np *= T_FINAL / short
                agree = np.allclose(res.metrics.settling_time, c_out[:2], atol=2e-5)
                rows.append((f"p={p}, q={q}", integrator, t_fx, t_c, t_np, agree))
    print(f"{'gains':<14} {'integrator':<10} {'fxsmc':>9} {'C -O2':>9} {'NumPy':>10} {'fxsmc/C':>8} {'NumPy/fxsmc':>12}  same settling times as C")
    for gains, integ, t_fx, t_c, t_np, agree in rows:
        np_cols = f"{t_np:9.1f}s {t_np / t_fx:12.0f}" if t_np else f"{'-':>10} {'-':>12}"
        print(f"{gains:<14} {integ:<10} {t_fx:8.3f}s {t_c:8.3f}s {np_cols.split()[0]:>10} {t_fx / t_c:8.2f} {np_cols.split()[1]:>12}  {agree}")
    print("(NumPy timed on a 0.05 s horizon and scaled linearly to 5 s)\n")

    grid = 1e-4
    def adaptive():
        return simulate(arm, FCFSMC(), q0=[1.0, 1.5], t_final=T_FINAL, dt=grid, integrator="dopri5", rtol=1e-8,
                        atol=1e-10, keep_every=100_000)
    adaptive()
    t_ad, res_ad = best_of(adaptive)
    ref = simulate(arm, FCFSMC(), q0=[1.0, 1.5], t_final=2.0, dt=1e-6, integrator="rk4", keep_every=1_000_000)
    diff = max(abs(a - b) for a, b in zip(res_ad.metrics.settling_time, ref.metrics.settling_time))
    print(f"dopri5 rtol 1e-8, metrics grid {grid:g} s: {t_ad * 1e3:.1f} ms, {res_ad.info['accepted_steps']} steps "
          f"({res_ad.info['rhs_evaluations']} evaluations); settling {res_ad.metrics.settling_time} vs rk4 dt=1e-6 "
          f"{ref.metrics.settling_time}: max difference {diff:.2e} s (target 1e-3 s, 20 ms)")
    print(f"ratio dopri5 / rk4 dt=1e-5: {t_ad / rows[0][2]:.3f}")


if __name__ == "__main__":
    main()

"""ns per call of the exported law (``fxsmc export-c``, gcc -O2) for the two-link FCFSMC of
Table 1 (M0 nominal, s0 = 5e-3), in double and in float, against the Python real-time object
(``FCFSMC().realtime()``) and a direct NumPy transcription of eqs. (30)-(35), (67); all measured
in this run, best of 5.

    python benchmarks/bench_export.py            # about 20 s on 2 cores

The C harness calls the law through its public function (compiled separately, not inlined) over
1024 states spread around the paper's scenario, so branches and the square-root paths are
exercised as in a loop; the Python baselines take the same kind of states.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

from fxsmc import FCFSMC  # noqa: E402
from fxsmc.export import render  # noqa: E402
from fxsmc.scenario import load  # noqa: E402

SCENARIO = ROOT / "examples" / "fcfsmc_paper.toml"
N_STATES, REPEATS, BEST_OF = 1024, 2000, 5

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "PFX_law.h"

#define M NSTATES
typedef PFXU_REAL real;
static real q[M][2], dq[M][2], qd[M][2], dqd[M][2], ddqd[M][2];

static double uniform(unsigned long *s, double lo, double hi)
{
    *s = *s * 6364136223846793005UL + 1442695040888963407UL;
    return lo + (hi - lo) * (double)(*s >> 11) / 9007199254740992.0;
}

int main(void)
{
    unsigned long seed = 12345;
    double best = 1e30, check = 0.0;
    int i, j, r, b;
    for (i = 0; i < M; ++i)
        for (j = 0; j < 2; ++j) {
            qd[i][j] = (real)uniform(&seed, 0.2, 2.0);
            q[i][j] = (real)(qd[i][j] + uniform(&seed, -0.5, 0.5) * (i % 4 == 0 ? 0.01 : 1.0));
            dq[i][j] = (real)uniform(&seed, -2.0, 2.0);
            dqd[i][j] = (real)uniform(&seed, -1.5, 1.5);
            ddqd[i][j] = (real)uniform(&seed, -3.0, 3.0);
        }
    for (b = 0; b < BEST; ++b) {
        struct timespec t0, t1;
        double ns;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (r = 0; r < REPEATS; ++r)
            for (i = 0; i < M; ++i) {
                real tau[2];
                PFX_control((real)0.0, q[i], dq[i], qd[i], dqd[i], ddqd[i], tau);
                check += tau[0] + tau[1];
            }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / ((double)REPEATS * M);
        if (ns < best)
            best = ns;
    }
    printf("%.3f %.17g\n", best, check);
    return 0;
}
"""


def c_ns_per_call(scenario, precision: str, folder: Path) -> float:
    prefix = f"bench_{precision}"
    for name, text in render(scenario, precision, prefix).items():
        (folder / name).write_text(text)
    harness = (HARNESS.replace("PFXU", prefix.upper()).replace("PFX", prefix).replace("NSTATES", str(N_STATES))
               .replace("REPEATS", str(REPEATS)).replace("BEST", str(BEST_OF)))
    (folder / f"{prefix}_main.c").write_text(harness)
    exe = folder / prefix
    cc = shutil.which("gcc") or shutil.which("cc")
    subprocess.check_call([cc, "-std=c99", "-O2", str(folder / f"{prefix}_main.c"), str(folder / f"{prefix}_law.c"),
                           "-o", str(exe), "-lm"])
    return float(subprocess.check_output([str(exe)]).decode().split()[0])


def numpy_fcfsmc(c: FCFSMC):
    """Eqs. (30)-(35) with (67), written directly in NumPy (M0 nominal, two-link eq. 68)."""
    m = c.model
    l1, l2, m1, m2, I1, I2, g = m.l1, m.l2, m.m1, m.m2, m.I1, m.I2, m.g
    K0, K1, K2 = (np.broadcast_to(np.asarray(k, float), (2,)) for k in (c.K0, c.K1, c.K2))
    p, q_, r, delta, s0 = c.p, c.q, c.r, c.delta, c.s0
    L1 = (0.5 * p * p - 2.5 * p + 3.0) * delta ** (p - 1.0)
    L2 = (-p * p + 4.0 * p - 3.0) * delta ** (p - 2.0)
    L3 = (0.5 * p * p - 1.5 * p + 1.0) * delta ** (p - 3.0)
    gamma = (c.m2 - c.m1) / (c.m2 + c.m1)
    a = m2 * l1 * l2

    def law(t, q, dq, qd, dqd, ddqd):
        e, de = q - qd, dq - dqd
        ae = np.abs(e)
        outer = ae >= delta
        with np.errstate(divide="ignore", invalid="ignore"):
            sp = np.where(outer, np.sign(e) * ae**p, L1 * e + L2 * e * ae + L3 * e**3)
            fp = np.where(outer, p * ae ** (p - 1.0), L1 + 2.0 * L2 * ae + 3.0 * L3 * e * e)
        s = de + K1 * sp + K2 * np.sign(e) * ae**q_
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        M0 = np.array([[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * a * c2 + I1, m2 * l2**2 + a * c2],
                       [m2 * l2**2 + a * c2, m2 * l2**2 + I2]])
        cq = np.array([-a * s2 * dq[1] * (2 * dq[0] + dq[1]), a * s2 * dq[0] ** 2])
        c12 = np.cos(q[0] + q[1])
        G = np.array([(m1 + m2) * g * l1 * np.cos(q[0]) + m2 * g * l2 * c12, m2 * l2 * g * c12])
        tau0 = M0 @ ddqd + cq + G
        tau1 = -K0 * np.sign(s) * np.abs(s) ** r - M0 @ ((K1 * fp + K2 * q_ * ae ** (q_ - 1.0)) * de)
        u = (c.k + c.b0 + c.b1 * np.linalg.norm(q) + c.b2 * dq @ dq + gamma * np.linalg.norm(tau0 + tau1)) / (1 - gamma)
        return tau0 + tau1 - s / (np.linalg.norm(s) + s0) * u

    return law


def python_ns_per_call(fn, states) -> float:
    best = np.inf
    for _ in range(BEST_OF):
        start = time.perf_counter()
        for row in states:
            fn(0.0, *row)
        best = min(best, (time.perf_counter() - start) / len(states) * 1e9)
    return best


def main() -> None:
    scenario = load(SCENARIO)
    c = scenario.controller
    rng = np.random.default_rng(0)
    qd = rng.uniform(0.2, 2.0, (N_STATES, 2))
    states = [(qd[i] + rng.uniform(-0.5, 0.5, 2), rng.uniform(-2, 2, 2), qd[i], rng.uniform(-1.5, 1.5, 2),
               rng.uniform(-3, 3, 2)) for i in range(N_STATES)]
    rt = c.realtime()
    law = numpy_fcfsmc(c)
    worst = max(np.max(np.abs(law(0.0, *row) - rt(0.0, *row)) / np.max(np.abs(rt(0.0, *row)))) for row in states)
    rt(0.0, *states[0])  # compiled already; warm the call path
    with tempfile.TemporaryDirectory() as tmp:
        c_double = c_ns_per_call(scenario, "double", Path(tmp))
        c_float = c_ns_per_call(scenario, "float", Path(tmp))
    py_rt = python_ns_per_call(rt, states)
    py_np = python_ns_per_call(law, states)
    print(f"two-link FCFSMC (Table 1, M0 nominal, s0 = 5e-3), ns per call, best of {BEST_OF}:")
    print(f"  C double (gcc -O2)           {c_double:10.1f} ns")
    print(f"  C float  (gcc -O2)           {c_float:10.1f} ns   double / float = {c_double / c_float:.2f}")
    print(f"  Python real-time object      {py_rt:10.1f} ns   / C double = {py_rt / c_double:.0f}")
    print(f"  NumPy transcription          {py_np:10.1f} ns   / C double = {py_np / c_double:.0f}")
    print(f"  (the NumPy transcription agrees with the law to {worst:.1e} relative)")
    print(f"  target: two-link under 200 ns in C: {'met' if c_double < 200 else 'NOT met'}")


if __name__ == "__main__":
    main()

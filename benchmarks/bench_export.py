"""ns per call of the exported law (``fxsmc export-c``, gcc -O2) for FCFSMC (Table 1's gains,
M0 nominal, s0 = 5e-3) on the two-link arm (examples/fcfsmc_paper.toml) and on the 7-joint
Panda (examples/panda_fcfsmc.toml: nominal model from URDF with armature, b0 = 15, b2 = 1,
m1 = 0.9, m2 = 1.1), in double and in float, against the Python real-time object
(``controller.realtime()``) and a direct NumPy transcription of eqs. (30)-(35), (67) (for the
Panda, with M0, C0 q̇, G0 from Pinocchio's CRBA and RNEA); all measured in this run, best of 5.

    python benchmarks/bench_export.py            # about 60 s on 2 cores (the Panda's first compile included)
    python benchmarks/bench_export.py two-link   # one of them: two-link, panda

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

SCENARIOS = {"two-link": ROOT / "examples" / "fcfsmc_paper.toml", "panda": ROOT / "examples" / "panda_fcfsmc.toml"}
#: the C harness's calls per timing: REPEATS x N_STATES, REPEATS per robot (about 0.2 s a timing)
N_STATES, BEST_OF = 1024, 5
REPEATS = {"two-link": 2000, "panda": 150}
TARGET_NS = {"two-link": 200.0, "panda": 2000.0}

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "PFX_law.h"

#define M NSTATES
typedef PFXU_REAL real;
#define NJ PFXU_N
static real q[M][NJ], dq[M][NJ], qd[M][NJ], dqd[M][NJ], ddqd[M][NJ];
static const double center[NJ] = CENTER;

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
        for (j = 0; j < NJ; ++j) {
            qd[i][j] = (real)(center[j] + uniform(&seed, -0.9, 0.9));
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
                real tau[NJ];
                PFX_control((real)0.0, q[i], dq[i], qd[i], dqd[i], ddqd[i], tau);
                check += tau[0] + tau[NJ - 1];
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


def c_ns_per_call(scenario, precision: str, folder: Path, center, repeats: int, robot_code: str = "straight") -> float:
    """The law compiled separately (its own translation unit, -O2) and timed by the harness."""
    prefix = f"bench_{precision}_{robot_code}"
    for name, text in render(scenario, precision, prefix, robot_code).items():
        (folder / name).write_text(text)
    harness = (HARNESS.replace("PFXU", prefix.upper()).replace("PFX", prefix).replace("NSTATES", str(N_STATES))
               .replace("REPEATS", str(repeats)).replace("BEST", str(BEST_OF))
               .replace("CENTER", "{" + ", ".join(repr(float(v)) for v in center) + "}"))
    (folder / f"{prefix}_main.c").write_text(harness)
    exe = folder / prefix
    cc = shutil.which("gcc") or shutil.which("cc")
    subprocess.check_call([cc, "-std=c99", "-O2", str(folder / f"{prefix}_main.c"), str(folder / f"{prefix}_law.c"),
                           "-o", str(exe), "-lm"])
    return float(subprocess.check_output([str(exe)]).decode().split()[0])


def two_link_terms(m):
    """M(q), C(q, q̇) q̇, G(q) of eq. (68) in NumPy."""
    l1, l2, m1, m2, I1, I2, g = m.l1, m.l2, m.m1, m.m2, m.I1, m.I2, m.g
    a = m2 * l1 * l2

    def terms(q, dq):
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        M0 = np.array([[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * a * c2 + I1, m2 * l2**2 + a * c2],
                       [m2 * l2**2 + a * c2, m2 * l2**2 + I2]])
        cq = np.array([-a * s2 * dq[1] * (2 * dq[0] + dq[1]), a * s2 * dq[0] ** 2])
        c12 = np.cos(q[0] + q[1])
        G = np.array([(m1 + m2) * g * l1 * np.cos(q[0]) + m2 * g * l2 * c12, m2 * l2 * g * c12])
        return M0, cq, G

    return terms


def pinocchio_terms(robot):
    """M(q) (CRBA, armature included), C(q, q̇) q̇ and G(q) (RNEA) of a robot by Pinocchio."""
    import pinocchio as pin

    model = robot.pinocchio_model()
    data = model.createData()
    zero = np.zeros(robot.n)

    def terms(q, dq):
        M0 = pin.crba(model, data, q).copy()
        M0 = np.triu(M0) + np.triu(M0, 1).T  # Pinocchio fills the upper triangle
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        cq = pin.rnea(model, data, q, dq, zero) - G
        return M0, cq, G

    return terms


def numpy_fcfsmc(c: FCFSMC, terms):
    """Eqs. (30)-(35) with (67), written directly in NumPy (M0 nominal) around ``terms``."""
    n = c.model.n
    K0, K1, K2 = (np.broadcast_to(np.asarray(k, float), (n,)) for k in (c.K0, c.K1, c.K2))
    p, q_, r, delta, s0 = c.p, c.q, c.r, c.delta, c.s0
    L1 = (0.5 * p * p - 2.5 * p + 3.0) * delta ** (p - 1.0)
    L2 = (-p * p + 4.0 * p - 3.0) * delta ** (p - 2.0)
    L3 = (0.5 * p * p - 1.5 * p + 1.0) * delta ** (p - 3.0)
    gamma = (c.m2 - c.m1) / (c.m2 + c.m1)

    def law(t, q, dq, qd, dqd, ddqd):
        e, de = q - qd, dq - dqd
        ae = np.abs(e)
        outer = ae >= delta
        with np.errstate(divide="ignore", invalid="ignore"):
            sp = np.where(outer, np.sign(e) * ae**p, L1 * e + L2 * e * ae + L3 * e**3)
            fp = np.where(outer, p * ae ** (p - 1.0), L1 + 2.0 * L2 * ae + 3.0 * L3 * e * e)
        s = de + K1 * sp + K2 * np.sign(e) * ae**q_
        M0, cq, G = terms(q, dq)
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


def bench(robot: str) -> None:
    scenario = load(SCENARIOS[robot])
    c = scenario.controller
    n = c.model.n
    center = np.full(n, 1.1) if robot == "two-link" else np.asarray(scenario.reference.offset, float)
    rng = np.random.default_rng(0)
    qd = center + rng.uniform(-0.9, 0.9, (N_STATES, n))
    states = [(qd[i] + rng.uniform(-0.5, 0.5, n), rng.uniform(-2, 2, n), qd[i], rng.uniform(-1.5, 1.5, n),
               rng.uniform(-3, 3, n)) for i in range(N_STATES)]
    rt = c.realtime()
    law = numpy_fcfsmc(c, two_link_terms(c.model) if robot == "two-link" else pinocchio_terms(c.model))
    worst = max(np.max(np.abs(law(0.0, *row) - rt(0.0, *row)) / np.max(np.abs(rt(0.0, *row)))) for row in states)
    rt(0.0, *states[0])  # compiled already; warm the call path
    with tempfile.TemporaryDirectory() as tmp:
        c_double = c_ns_per_call(scenario, "double", Path(tmp), center, REPEATS[robot])
        c_float = c_ns_per_call(scenario, "float", Path(tmp), center, REPEATS[robot])
        if robot != "two-link":  # the robot's dynamics as loops over tables instead of straight-line code
            tables = [c_ns_per_call(scenario, p, Path(tmp), center, REPEATS[robot], "tables") for p in ("double", "float")]
    py_rt = python_ns_per_call(rt, states)
    py_np = python_ns_per_call(law, states)
    what = "Table 1" if robot == "two-link" else f"{n} joints, URDF + armature"
    print(f"{robot} FCFSMC ({what}, M0 nominal, s0 = 5e-3), ns per call, best of {BEST_OF}:")
    print(f"  C double (gcc -O2)           {c_double:10.1f} ns")
    print(f"  C float  (gcc -O2)           {c_float:10.1f} ns   double / float = {c_double / c_float:.2f}")
    if robot != "two-link":
        print(f"  C double, model as tables    {tables[0]:10.1f} ns   / straight-line = {tables[0] / c_double:.2f}")
        print(f"  C float,  model as tables    {tables[1]:10.1f} ns   / straight-line = {tables[1] / c_float:.2f}")
    print(f"  Python real-time object      {py_rt:10.1f} ns   / C double = {py_rt / c_double:.0f}")
    print(f"  NumPy transcription          {py_np:10.1f} ns   / C double = {py_np / c_double:.0f}")
    print(f"  (the NumPy transcription agrees with the law to {worst:.1e} relative)")
    target = TARGET_NS[robot]
    print(f"  target: {robot} under {target:.0f} ns in C double: {'met' if c_double < target else 'NOT met'}")


def main() -> None:
    names = sys.argv[1:] or list(SCENARIOS)
    unknown = [r for r in names if r not in SCENARIOS]
    if unknown:
        raise SystemExit(f"unknown robot {unknown[0]!r}; choose from {', '.join(SCENARIOS)}")
    for robot in names:
        bench(robot)


if __name__ == "__main__":
    main()

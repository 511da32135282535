"""The Panda (example-robot-data, 7 joints, fingers locked) in fxsmc's generic compiled kernels
against Pinocchio's C++ called from Python; all numbers measured in this run.

1. per call: ABA, RNEA, CRBA (and M + C q̇ + G in one call) inside a Numba loop, and called
   from Python; Pinocchio's ``aba``, ``rnea``, ``crba``, ``nonLinearEffects`` from Python, and a
   trivial Pinocchio call (``neutral``) to show the Python-call overhead;
2. a short closed loop (RK4, dt = 1e-5, the law evaluated every step with the nominal model's
   M0, C0 q̇, G0 as FCFSMC's τ0 and τ1 need them, a 1.5 kg payload and armature 0.1 on the true
   plant): Pinocchio called from Python at every RK4 stage vs the kernels in a Numba loop, and
   MuJoCo stepping the same plant for comparison;
3. first-call compile time of the kernels in a fresh process with an empty NUMBA_CACHE_DIR,
   then with the cache warm, and the first call for a second robot (UR5) after the Panda.

    python benchmarks/bench_robot.py            # about a minute on 2 cores
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import numba
import pinocchio as pin

from fxsmc.plants.rigid_body import robot_forward, robot_inverse, robot_mass_matrix, robot_terms, robot_workspace_size
from fxsmc.plants.robot import RobotArm

T_LOOP, DT = 0.2, 1e-5
KP, KD = 400.0, 40.0


def best_of(fn, repeat):
    """Best-of-``repeat`` seconds of one call and its result (the machine is shared: take the least disturbed run)."""
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def per_call(fn, repeat=5, number=20000) -> float:
    """Best-of-``repeat`` seconds per call."""
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
    return best


@numba.njit(cache=True)
def _loop_aba(par, q, dq, f, ddq, work, count):
    for _ in range(count):
        q[0] += 1e-12  # a new state each call, so nothing is hoisted out of the loop
        robot_forward(par, q, dq, f, ddq, work)


@numba.njit(cache=True)
def _loop_rnea(par, q, dq, ddq, tau, work, count):
    for _ in range(count):
        q[0] += 1e-12
        robot_inverse(par, q, dq, ddq, tau, work)


@numba.njit(cache=True)
def _loop_crba(par, q, M, work, count):
    for _ in range(count):
        q[0] += 1e-12
        robot_mass_matrix(par, q, M, work)


@numba.njit(cache=True)
def _loop_terms(par, q, dq, M, cq, g, work, count):
    for _ in range(count):
        q[0] += 1e-12
        robot_terms(par, q, dq, M, cq, g, work)


def in_numba(loop, *args, count=200000) -> float:
    loop(*args, 10)
    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        loop(*args, count)
        best = min(best, (time.perf_counter() - t) / count)
    return best


@numba.njit(cache=True)
def _law(M0, cq0, g0, q, dq, qd, dqd, ddqd, tau, v):
    n = q.shape[0]
    for i in range(n):
        v[i] = ddqd[i] - KD * (dq[i] - dqd[i]) - KP * (q[i] - qd[i])
    for i in range(n):
        acc = cq0[i] + g0[i]
        for j in range(n):
            acc += M0[i, j] * v[j]
        tau[i] = acc


@numba.njit(cache=True)
def compiled_loop(par_true, par_nom, q, dq, qd, steps, dt, work):
    """RK4 with the law held over each step: every stage an ABA of the true plant."""
    n = q.shape[0]
    M0, cq0, g0, tau, v = np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    zero = np.zeros(n)
    k1q, k1v, k2q, k2v = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    k3q, k3v, k4q, k4v = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    xq, xv = np.empty(n), np.empty(n)
    for _ in range(steps):
        robot_terms(par_nom, q, dq, M0, cq0, g0, work)
        _law(M0, cq0, g0, q, dq, qd, zero, zero, tau, v)
        k1q[:] = dq
        robot_forward(par_true, q, dq, tau, k1v, work)
        for i in range(n):
            xq[i] = q[i] + 0.5 * dt * k1q[i]
            xv[i] = dq[i] + 0.5 * dt * k1v[i]
        k2q[:] = xv
        robot_forward(par_true, xq, xv, tau, k2v, work)
        for i in range(n):
            xq[i] = q[i] + 0.5 * dt * k2q[i]
            xv[i] = dq[i] + 0.5 * dt * k2v[i]
        k3q[:] = xv
        robot_forward(par_true, xq, xv, tau, k3v, work)
        for i in range(n):
            xq[i] = q[i] + dt * k3q[i]
            xv[i] = dq[i] + dt * k3v[i]
        k4q[:] = xv
        robot_forward(par_true, xq, xv, tau, k4v, work)
        for i in range(n):
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
            dq[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
    return q, dq


def pinocchio_loop(true, nom, q, dq, qd, steps, dt):
    """The same loop with Pinocchio called from Python at every stage."""
    dt_true, dt_nom = true.createData(), nom.createData()
    for _ in range(steps):
        M0 = pin.crba(nom, dt_nom, q)
        M0 = np.triu(M0) + np.triu(M0, 1).T
        tau = M0 @ (-KD * dq - KP * (q - qd)) + pin.nonLinearEffects(nom, dt_nom, q, dq)
        k1q, k1v = dq, pin.aba(true, dt_true, q, dq, tau).copy()
        k2q = dq + 0.5 * dt * k1v
        k2v = pin.aba(true, dt_true, q + 0.5 * dt * k1q, k2q, tau).copy()
        k3q = dq + 0.5 * dt * k2v
        k3v = pin.aba(true, dt_true, q + 0.5 * dt * k2q, k3q, tau).copy()
        k4q = dq + dt * k3v
        k4v = pin.aba(true, dt_true, q + dt * k3q, k4q, tau).copy()
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        dq = dq + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q, dq


def mujoco_loop(robot, q, dq, qd, steps, dt):
    """MuJoCo stepping the true plant (RK4), the law from the kernels, called from Python."""
    import mujoco

    from fxsmc.engines.mujoco import mujoco_model

    mj = mujoco_model(robot, dt)
    data = mujoco.MjData(mj.model)
    mj.set_state(data, q, dq)
    nominal = robot.nominal()
    for _ in range(steps):
        q, dq = data.qpos[mj.qpos], data.qvel[mj.dof]
        M0, cq0, g0 = nominal.terms(q, dq)
        data.qfrc_applied[mj.dof] = M0 @ (-KD * dq - KP * (q - qd)) + cq0 + g0
        mujoco.mj_step(mj.model, data)
    return mj.state(data)


def pinocchio_fcfsmc_loop(true, law, reference, q, dq, steps, dt):
    """FCFSMC held over each RK4 step, Pinocchio's ABA called from Python at every stage; the law is
    fxsmc's compiled FCFSMC through its real-time object (it evaluates the nominal model itself)."""
    data = true.createData()
    for k in range(steps):
        qd, dqd, ddqd = reference.evaluate(k * dt)
        tau = law(k * dt, q, dq, qd, dqd, ddqd).copy()
        k1v = pin.aba(true, data, q, dq, tau).copy()
        k2q = dq + 0.5 * dt * k1v
        k2v = pin.aba(true, data, q + 0.5 * dt * dq, k2q, tau).copy()
        k3q = dq + 0.5 * dt * k2v
        k3v = pin.aba(true, data, q + 0.5 * dt * k2q, k3q, tau).copy()
        k4q = dq + dt * k3v
        k4v = pin.aba(true, data, q + dt * k3q, k4q, tau).copy()
        q = q + dt / 6 * (dq + 2 * k2q + 2 * k3q + k4q)
        dq = dq + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q, dq


def fcfsmc_engines(robot, q0, steps) -> None:
    """FCFSMC on the Panda: fxsmc.simulate (the compiled engine), the same loop with Pinocchio
    from Python, and MuJoCo integrating the plant (fxsmc.engines.mujoco)."""
    from fxsmc import FCFSMC, simulate
    from fxsmc.engines.mujoco import simulate_mujoco
    from fxsmc.references import sine_reference

    ref = sine_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3],
                         [1.0, 0.8, 1.2, 0.9, 1.1, 0.7, 1.3])
    law = FCFSMC(model=robot.nominal(), b0=15.0, m1=0.9, m2=1.1)
    t_final = steps * DT
    kw = dict(q0=q0, t_final=t_final, dt=DT)
    simulate(robot, law, ref, q0=q0, t_final=10 * DT, dt=DT)  # compile
    t_sim, r = best_of(lambda: simulate(robot, law, ref, keep_every=steps, **kw), 3)
    t_pin, (qp, _) = best_of(lambda: pinocchio_fcfsmc_loop(robot.pinocchio_model(), law.realtime(), ref, np.array(q0),
                                                            np.zeros(robot.n), steps, DT), 1)
    t_mj, m = best_of(lambda: simulate_mujoco(robot, law, ref, keep_every=steps, **kw), 1)
    print(f"\nFCFSMC (nominal M0 every step), {t_final:g} s at dt = {DT:g}, RK4; seconds, projected to 5 s, ratio")
    for name, sec in (("fxsmc.simulate (compiled engine)", t_sim), ("Python loop, Pinocchio ABA per stage", t_pin),
                      ("MuJoCo RK4 (fxsmc.engines.mujoco)", t_mj)):
        print(f"  {name:38s}{sec:8.3f} s   5 s run: {sec * 5.0 / t_final:7.1f} s   ratio to compiled: {sec / t_sim:6.1f}")
    print(f"  final-state difference, compiled vs Pinocchio loop: {np.abs(r.q[-1] - qp).max():.2e} rad; "
          f"vs MuJoCo: {np.abs(r.q[-1] - m.q[-1]).max():.2e} rad")


def compile_times() -> tuple[float, float, float]:
    # import, build the robot, and a first FCFSMC closed loop through fxsmc.simulate (compiles the
    # loop, the law and the kernels); then a second robot
    code = ("import time, numpy as np; t=time.perf_counter(); from fxsmc import FCFSMC, simulate, constant_reference; "
            "from fxsmc.plants.robot import RobotArm; r=RobotArm.example('panda'); "
            "simulate(r, FCFSMC(model=r.nominal(), m1=0.9, m2=1.1), constant_reference([0.1]*7), q0=[0.0]*7, t_final=1e-3, dt=1e-4); "
            "t1=time.perf_counter(); u=RobotArm.example('ur5'); "
            "simulate(u, FCFSMC(model=u.nominal(), m1=0.9, m2=1.1), constant_reference([0.1]*6), q0=[0.0]*6, t_final=1e-3, dt=1e-4); "
            "print(t1-t, time.perf_counter()-t1)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold, second_robot = map(float, subprocess.check_output([sys.executable, "-c", code], env=env).decode().split()[-2:])
        warm = float(subprocess.check_output([sys.executable, "-c", code], env=env).decode().split()[-2])
    return cold, warm, second_robot


def main() -> None:
    robot = RobotArm.example("panda", armature=0.1, payload_mass=1.5, payload_com=(0.0, 0.0, 0.1))
    nominal = robot.nominal()
    model = robot.pinocchio_model()
    data = model.createData()
    n = robot.n
    par = robot.params()
    rng = np.random.default_rng(0)
    q, dq, ddq, tau = rng.uniform(-1, 1, n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n) * 10
    work = np.empty(robot_workspace_size(n))
    M, cq, g, out = np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n)

    print("Panda, 7 joints; per call (us), best of 5")
    rows = [
        ("ABA", in_numba(_loop_aba, par, q.copy(), dq, tau, out, work), per_call(lambda: robot_forward(par, q, dq, tau, out, work)),
         per_call(lambda: pin.aba(model, data, q, dq, tau))),
        ("RNEA", in_numba(_loop_rnea, par, q.copy(), dq, ddq, out, work), per_call(lambda: robot_inverse(par, q, dq, ddq, out, work)),
         per_call(lambda: pin.rnea(model, data, q, dq, ddq))),
        ("CRBA", in_numba(_loop_crba, par, q.copy(), M, work), per_call(lambda: robot_mass_matrix(par, q, M, work)),
         per_call(lambda: pin.crba(model, data, q))),
        ("M, Cq, G", in_numba(_loop_terms, par, q.copy(), dq, M, cq, g, work), per_call(lambda: robot_terms(par, q, dq, M, cq, g, work)),
         per_call(lambda: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, dq), pin.computeGeneralizedGravity(model, data, q)))),
    ]
    trivial = per_call(lambda: pin.neutral(model))
    print(f"{'':10s}{'fxsmc in Numba':>16s}{'fxsmc from Py':>15s}{'Pinocchio from Py':>19s}{'Pin - trivial':>15s}{'ratio':>8s}")
    for name, nb, py, pn in rows:
        print(f"{name:10s}{nb * 1e6:16.3f}{py * 1e6:15.3f}{pn * 1e6:19.3f}{(pn - trivial) * 1e6:15.3f}{pn / nb:8.2f}")
    print(f"trivial Pinocchio call (neutral): {trivial * 1e6:.3f} us; ratio = Pinocchio from Python / fxsmc in Numba")

    steps = int(round(T_LOOP / DT))
    qd = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    q0 = np.array([0.2, -0.45, 0.1, -2.0, -0.2, 2.15, 0.7])
    compiled_loop(par, nominal.params(), q0.copy(), np.zeros(n), qd, 10, DT, work)  # compile
    t_compiled, (qc, _) = best_of(lambda: compiled_loop(par, nominal.params(), q0.copy(), np.zeros(n), qd, steps, DT, work), 3)
    t_pin, (qp, _) = best_of(lambda: pinocchio_loop(model, nominal.pinocchio_model(), q0.copy(), np.zeros(n), qd, steps, DT), 2)
    t_mj, (qm, _) = best_of(lambda: mujoco_loop(robot, q0.copy(), np.zeros(n), qd, steps, DT), 2)
    print(f"\nclosed loop, {T_LOOP:g} s at dt = {DT:g} (RK4, {steps} steps, best of 3/2/2); seconds, and projected to a 5 s run")
    for name, sec in (("fxsmc kernels in a Numba loop", t_compiled), ("Pinocchio from Python every stage", t_pin),
                      ("MuJoCo mj_step (law from Python)", t_mj)):
        print(f"  {name:36s}{sec:8.3f} s   5 s run: {sec * 5.0 / T_LOOP:7.1f} s   ratio to compiled: {sec / t_compiled:6.1f}")
    print(f"  final-state difference, compiled vs Pinocchio: {np.abs(qc - qp).max():.2e} rad; vs MuJoCo (law at the step start only): "
          f"{np.abs(qc - qm).max():.2e} rad")
    print(f"  compiled: {t_compiled / steps * 1e6:.2f} us per step, of which 4 ABA + 1 (M, Cq, G) are "
          f"{(4 * rows[0][1] + rows[3][1]) * 1e6:.2f} us by the per-call times above")

    fcfsmc_engines(robot, q0.tolist(), steps)

    cold, warm, second = compile_times()
    print(f"\nimport + first FCFSMC run on the Panda in a fresh process: {cold:.1f} s with an empty NUMBA_CACHE_DIR, "
          f"{warm:.2f} s with it warm; a second robot (UR5) afterwards: {second * 1e3:.1f} ms (no recompile)")


if __name__ == "__main__":
    main()

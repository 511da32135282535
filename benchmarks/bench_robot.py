"""The Panda (example-robot-data, 7 joints, fingers locked): the rows of issue #19, each against
its baseline measured in this run.

1. per call: ABA, RNEA, CRBA, M + C q̇ + G inside a Numba loop, by the generic kernels and by the
   robot's straight-line kernels (plants/straight_kernels.py: the C backend, compiled once and
   called through ctypes, and the Numba backend), against Pinocchio's C++ from Python less the
   cost of a trivial Pinocchio call;
2. FCFSMC, RK4 at dt = 1e-5, projected to a 5 s run: ``fxsmc.simulate`` with the straight-line
   dynamics and with the generic ones, a Python loop over Pinocchio's ABA, and MuJoCo;
   and, on one compiled loop, the robot's paths against each other (round 2): the law's model
   terms by M0 formed or by two RNEA passes (the law split at eqs. 31-32), q̈ by the terms and a
   Cholesky solve or by ABA through the plant's forward pointer;
   and where one step goes (round 3): the plant's four ABA, the law's model terms, the law, the
   loop, each part replaced in turn by a trivial function; the straight-line graphs' operations
   by kind; the C kernels with and without fused multiply-adds (round 4);
3. a hand-written Numba RK4 loop over the generic kernels (what the loop costs without fxsmc's
   loop around it);
4. a first FCFSMC run in a fresh process with an empty NUMBA_CACHE_DIR, straight-line and
   generic (FXSMC_STRAIGHT=off), and again with the cache warm; a second robot afterwards;
5. ``fxsmc bounds`` on the Panda (2000 samples), straight-line and generic.

    python benchmarks/bench_robot.py            # about three minutes on 2 cores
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

from fxsmc.plants import straight_kernels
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


@numba.njit
def _loop_forward(fn, par, q, dq, f, ddq, work, count):
    for _ in range(count):
        q[0] += 1e-12
        fn(par, q, dq, f, ddq, work)


@numba.njit
def _loop_inverse(fn, par, q, dq, ddq, tau, work, count):
    for _ in range(count):
        q[0] += 1e-12
        fn(par, q, dq, ddq, tau, work)


@numba.njit
def _loop_kernel_terms(fn, par, q, dq, M, cq, g, work, count):
    for _ in range(count):
        q[0] += 1e-12
        fn(par, q, dq, M, cq, g, work)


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


def fcfsmc_engines(robot, q0, steps) -> dict:
    """FCFSMC on the Panda: fxsmc.simulate with the straight-line and the generic dynamics, the
    same loop with Pinocchio from Python, and MuJoCo integrating the plant (fxsmc.engines.mujoco)."""
    import dataclasses

    from fxsmc import FCFSMC, simulate
    from fxsmc.engines.mujoco import simulate_mujoco
    from fxsmc.references import sine_reference

    ref = sine_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3],
                         [1.0, 0.8, 1.2, 0.9, 1.1, 0.7, 1.3])
    t_final = steps * DT
    kw = dict(q0=q0, t_final=t_final, dt=DT)  # RK4, the default of both
    times, finals = {}, {}
    for dynamics in ("straight", "generic"):
        plant = dataclasses.replace(robot, dynamics=dynamics)
        law = FCFSMC(model=plant.nominal(), b0=15.0, m1=0.9, m2=1.1)
        simulate(plant, law, ref, q0=q0, t_final=10 * DT, dt=DT)  # compile
        times[dynamics], r = best_of(lambda: simulate(plant, law, ref, keep_every=steps, **kw), 3)
        finals[dynamics] = r.q[-1]
    law = FCFSMC(model=robot.nominal(), b0=15.0, m1=0.9, m2=1.1)
    t_pin, (qp, _) = best_of(lambda: pinocchio_fcfsmc_loop(robot.pinocchio_model(), law.realtime(), ref, np.array(q0),
                                                            np.zeros(robot.n), steps, DT), 1)
    t_mj, m = best_of(lambda: simulate_mujoco(robot, law, ref, keep_every=steps, **kw), 1)
    base = times["straight"]
    print(f"\nFCFSMC (nominal M0 every step), {t_final:g} s at dt = {DT:g}, RK4; seconds, projected to 5 s, ratio")
    for name, sec in (("fxsmc.simulate, straight-line dynamics", base), ("fxsmc.simulate, generic kernels", times["generic"]),
                      ("Python loop, Pinocchio ABA per stage", t_pin), ("MuJoCo RK4 (fxsmc.engines.mujoco)", t_mj)):
        print(f"  {name:40s}{sec:8.3f} s   5 s run: {sec * 5.0 / t_final:7.2f} s   ratio to straight-line: {sec / base:6.2f}")
    print(f"  per step: straight-line {base / steps * 1e6:.2f} us, generic {times['generic'] / steps * 1e6:.2f} us; "
          f"final-state difference straight vs generic {np.abs(finals['straight'] - finals['generic']).max():.1e} rad, "
          f"vs Pinocchio loop {np.abs(finals['straight'] - qp).max():.1e}, vs MuJoCo {np.abs(finals['straight'] - m.q[-1]).max():.1e}")
    return {"straight": base * 5.0 / t_final, "generic": times["generic"] * 5.0 / t_final}


def _timed_loop(robot, run, system, steps):
    """Thread CPU seconds of ``steps`` steps of ``run`` (a prepared run) on the one compiled loop
    with ``system`` in place of its own, and the final q."""
    from fxsmc.metrics import new_accumulator
    from fxsmc.simulation import _loop
    from fxsmc.simulation._system import new_workspace, record_width

    n = robot.n
    x, ws = run.x0.copy(), new_workspace(n, robot.workspace_size(), robot.workspace_size(), 0)
    t = time.thread_time()
    _loop.run_fixed(system, run.cfg._replace(keep_every=steps), 0, steps + 1, steps, x, ws, new_accumulator(n),
                    np.zeros((2, record_width(n))))
    return time.thread_time() - t, x[0]


def loop_paths(robot, q0, steps, repeat=7) -> dict:
    """The Panda's FCFSMC run on one compiled loop (fxsmc.simulation._loop.run_fixed) with the law
    whole (M0 formed by the terms) or split at its model terms (two RNEA passes), and q̈ by the
    terms and a Cholesky solve or by ABA: best-of-``repeat`` thread CPU time per step (the paths
    interleaved, so that the machine's load falls on all of them), and the final states' spread."""
    from fxsmc import FCFSMC
    from fxsmc.plugins import law_functions, plant_functions
    from fxsmc.references import sine_reference
    from fxsmc.simulation.simulate import prepare_run

    ref = sine_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3],
                         [1.0, 0.8, 1.2, 0.9, 1.1, 0.7, 1.3])
    law = FCFSMC(model=robot.nominal(), b0=15.0, m1=0.9, m2=1.1)
    run = prepare_run(robot, law, ref, q0=q0, t_final=steps * DT, dt=DT)
    k, base = robot.straight_kernels(), run.system
    whole = law_functions(type(law).kernel)._asdict()
    paths = {}
    for law_path in ("M0 formed", "RNEA, split law"):
        for forward in ("Cholesky", "ABA"):
            plant = base.plant._replace(**plant_functions(k.terms, k.forward if forward == "ABA" else None,
                                                          k.model_terms)._asdict())
            system = base._replace(plant=plant)
            if law_path == "M0 formed":
                system = system._replace(law=base.law._replace(**whole))
            paths[f"model terms: {law_path:15s} q̈: {forward:8s}"] = system
    best, finals = {name: np.inf for name in paths}, {}
    for _ in range(repeat):
        for name, system in paths.items():
            sec, finals[name] = _timed_loop(robot, run, system, steps)
            best[name] = min(best[name], sec)
    first = next(iter(paths))
    print(f"\nthe robot's paths on one compiled loop, {steps * DT:g} s at dt = {DT:g}, RK4; thread CPU time per step, "
          f"best of {repeat}, interleaved (round 2; default: the last)")
    for name in paths:
        print(f"  {name}  {best[name] / steps * 1e6:6.2f} us/step   5 s run: {best[name] * 5.0 / (steps * DT):6.2f} s   "
              f"ratio {best[name] / best[first]:5.3f}   final q vs the first {np.abs(finals[name] - finals[first]).max():.1e}")
    return {name: best[name] * 5.0 / (steps * DT) for name in paths}


@numba.njit(_nrt=False)
def _no_forward(par, q, dq, f, ddq, work):
    """Stands in for the plant's ABA in :func:`step_profile` (q̈ small, so the run stays near its start)."""
    for i in range(q.shape[0]):
        ddq[i] = 1e-9 * f[i]
    return True


@numba.njit(_nrt=False)
def _no_model_terms(par, q, dq, a, b, ya, yb, work):
    for i in range(q.shape[0]):
        ya[i] = a[i]
        yb[i] = b[i]


@numba.njit(_nrt=False)
def _no_law(par, gains, state, t, x, M0, out, W):
    for i in range(x.shape[1]):
        out[0, i] = 0.0
    return 0


def step_profile(robot, q0, steps, repeat=7) -> dict:
    """What one RK4 step of the Panda's FCFSMC run costs (round 3): the default loop, then with
    the plant's ABA, the law's model terms and the law itself replaced in turn by trivial compiled
    functions of the same signatures; each difference is that part's share of the step (thread
    CPU time, best of ``repeat``, interleaved)."""
    from fxsmc import FCFSMC
    from fxsmc.plugins import as_law, plant_functions
    from fxsmc.references import sine_reference
    from fxsmc.simulation.simulate import prepare_run

    ref = sine_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3],
                         [1.0, 0.8, 1.2, 0.9, 1.1, 0.7, 1.3])
    law = FCFSMC(model=robot.nominal(), b0=15.0, m1=0.9, m2=1.1)
    run = prepare_run(robot, law, ref, q0=q0, t_final=steps * DT, dt=DT)
    k, system = robot.straight_kernels(), run.system
    stages = {"the step (split law, model terms by RNEA, 4 ABA)": system}
    system = system._replace(plant=system.plant._replace(**plant_functions(k.terms, _no_forward, k.model_terms)._asdict()))
    stages["  less the plant's 4 ABA"] = system
    system = system._replace(model=system.model._replace(**plant_functions(k.terms, None, _no_model_terms)._asdict()))
    stages["  less the law's model terms"] = system
    trivial = as_law(_no_law)
    system = system._replace(law=system.law._replace(fn=trivial, begin=trivial, finish=trivial))
    stages["  less the law: the loop alone"] = system
    best = {name: np.inf for name in stages}
    for _ in range(repeat):
        for name, system in stages.items():
            best[name] = min(best[name], _timed_loop(robot, run, system, steps)[0])
    print(f"\nwhere a step goes (round 3), {steps * DT:g} s at dt = {DT:g}, RK4; thread CPU time per step, best of {repeat}, "
          "each part replaced in turn by a trivial function")
    names, us = list(stages), [best[name] / steps * 1e6 for name in stages]
    for i, name in enumerate(names):
        part = f"   that part: {us[i - 1] - us[i]:6.3f} us" if i else ""
        print(f"  {name:50s}{us[i]:7.3f} us/step{part}")
    return dict(zip(names, us))


def contraction(robot, q0, steps, repeat=7) -> float:
    """The Panda's run on one compiled loop (the default paths) with the C kernels as compiled now
    (fused multiply-adds, ``-ffp-contract=fast``: round 4) and without contraction (round 3),
    interleaved; returns the ratio of the two."""
    from fxsmc import FCFSMC
    from fxsmc.plants import straight_kernels as sk
    from fxsmc.plugins import plant_functions
    from fxsmc.references import sine_reference
    from fxsmc.simulation.simulate import prepare_run

    par = robot.params()
    if sk.c_compiler() is None or robot.straight_kernels().backend != "c":
        return float("nan")
    unfused = tuple((tuple("-ffp-contract=off" if f.startswith("-ffp-contract") else f for f in flags), libs)
                    for flags, libs in sk._C_ATTEMPTS)
    off = sk._c_library(f"{sk.structure_hash(par)}_unfused", par, unfused)
    ref = sine_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3],
                         [1.0, 0.8, 1.2, 0.9, 1.1, 0.7, 1.3])
    run = prepare_run(robot, FCFSMC(model=robot.nominal(), b0=15.0, m1=0.9, m2=1.1), ref, q0=q0, t_final=steps * DT,
                      dt=DT)
    base = run.system
    # one structure: the same kernels serve the plant and the nominal model (inertias read at run time)
    swap = lambda k: base._replace(plant=base.plant._replace(**plant_functions(k.terms, k.forward, k.model_terms)._asdict()),  # noqa: E731
                                   model=base.model._replace(**plant_functions(k.terms, None, k.model_terms)._asdict()))
    systems = {"fused multiply-adds (now)": base, "no contraction (round 3)": swap(off)}
    best, finals = {name: np.inf for name in systems}, {}
    for _ in range(repeat):
        for name, system in systems.items():
            sec, finals[name] = _timed_loop(robot, run, system, steps)
            best[name] = min(best[name], sec)
    print(f"\nthe C kernels with and without fused multiply-adds (round 4), {steps * DT:g} s at dt = {DT:g}, RK4, the "
          f"default paths; thread CPU time per step, best of {repeat}, interleaved")
    names = list(systems)
    for name in names:
        print(f"  {name:28s}{best[name] / steps * 1e6:7.3f} us/step   5 s run: {best[name] * 5.0 / (steps * DT):6.2f} s")
    ratio = best[names[0]] / best[names[1]]
    print(f"  ratio {ratio:.3f}; final q apart by {np.abs(finals[names[0]] - finals[names[1]]).max():.1e} rad")
    return ratio


def graph_operations(robot) -> None:
    """The robot's straight-line graphs (inertias read at run time, as the simulator's kernels):
    operations by kind after folding (round 3: where the ABA's time goes)."""
    from collections import Counter

    from fxsmc.plants.straight_line import Arm

    arm = Arm(robot.params(), inertia_from_par=True)
    print("\nthe straight-line graphs' operations after folding (the simulator's kernels, inertias read at run time)")
    for name, (_, make) in straight_kernels.KERNELS.items():
        ops = Counter(op for _, op, _ in make(arm).live())
        text = ", ".join(f"{op} {ops[op]}" for op in ("*", "+", "-", "/", "neg", "cos", "sin", "friction") if ops[op])
        print(f"  {name:12s}{sum(ops.values()):6d}: {text}")


_FIRST_RUN = ("import time, numpy as np; t=time.perf_counter(); from fxsmc import FCFSMC, simulate, constant_reference; "
              "from fxsmc.plants.robot import RobotArm; r=RobotArm.example('panda'); "
              "simulate(r, FCFSMC(model=r.nominal(), m1=0.9, m2=1.1), constant_reference([0.1]*7), q0=[0.0]*7, t_final=1e-3, dt=1e-4); "
              "t1=time.perf_counter(); u=RobotArm.example('ur5'); "
              "simulate(u, FCFSMC(model=u.nominal(), m1=0.9, m2=1.1), constant_reference([0.1]*6), q0=[0.0]*6, t_final=1e-3, dt=1e-4); "
              "print(t1-t, time.perf_counter()-t1)")


def compile_times(straight: str) -> tuple[float, float, float]:
    """(cold, warm, second robot) seconds of import + a first FCFSMC run on the Panda in a fresh
    process; ``straight`` is FXSMC_STRAIGHT ("" for the default, "off" for the generic kernels)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "FXSMC_STRAIGHT": straight}
        cold, second = map(float, subprocess.check_output([sys.executable, "-c", _FIRST_RUN], env=env).decode().split()[-2:])
        warm = float(subprocess.check_output([sys.executable, "-c", _FIRST_RUN], env=env).decode().split()[-2])
    return cold, warm, second


def bounds_time(straight: str) -> float:
    """Seconds of ``estimate_bounds`` as ``fxsmc bounds examples/panda_fcfsmc.toml`` runs it
    (2000 samples; the kernels compiled beforehand), in a fresh process."""
    code = ("import time; from fxsmc.scenario import load; from fxsmc.model_bounds import estimate_bounds; "
            "sc = load('examples/panda_fcfsmc.toml'); c = sc.controller; s = sc.simulation; "
            "run = lambda: estimate_bounds(sc.plant, c.model, sc.reference, sc.disturbance, M0=c.M0, "
            "t_final=s.get('t_final', 5.0), samples=2000, control_period=s.get('control_period', s['dt']), s0=c.s0, k=c.k); "
            "run(); t = time.perf_counter(); run(); print(time.perf_counter() - t)")
    env = {**os.environ, "FXSMC_STRAIGHT": straight}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return float(subprocess.check_output([sys.executable, "-c", code], env=env, cwd=root).decode().split()[-1])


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
    backends = {}
    for backend in ("c", "numba"):
        if backend == "c" and straight_kernels.c_compiler() is None:
            continue
        t = time.perf_counter()
        k = straight_kernels.straight_kernels(par, backend)
        k.forward(par, q, dq, tau, out, work), k.inverse(par, q, dq, ddq, out, work), k.terms(par, q, dq, M, cq, g, work)
        backends[backend] = (k, time.perf_counter() - t)

    trivial = per_call(lambda: pin.neutral(model))
    print("Panda, 7 joints; per call (us) inside a Numba loop, best of 5; Pinocchio's C++ from Python less a trivial call "
          f"({trivial * 1e6:.2f} us)")
    cols = ["generic"] + [f"straight {b}" for b in backends]
    print(f"{'':10s}" + "".join(f"{c:>16s}" for c in cols) + f"{'Pinocchio':>12s}{'generic/straight':>18s}{'Pin/straight':>14s}")
    rows = {
        "ABA": (lambda fn: in_numba(_loop_forward, fn, par, q.copy(), dq, tau, out, work), robot_forward, "forward",
                lambda: pin.aba(model, data, q, dq, tau)),
        "RNEA": (lambda fn: in_numba(_loop_inverse, fn, par, q.copy(), dq, ddq, out, work), robot_inverse, "inverse",
                 lambda: pin.rnea(model, data, q, dq, ddq)),
        "M, Cq, G": (lambda fn: in_numba(_loop_kernel_terms, fn, par, q.copy(), dq, M, cq, g, work), robot_terms, "terms",
                     lambda: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, dq),
                              pin.computeGeneralizedGravity(model, data, q))),
    }
    per = {}
    for name, (loop, generic, attr, pinocchio) in rows.items():
        times = [loop(generic)] + [loop(getattr(k, attr)) for k, _ in backends.values()]
        pn = per_call(pinocchio) - trivial
        best = min(times[1:]) if len(times) > 1 else times[0]
        per[name] = times
        print(f"{name:10s}" + "".join(f"{x * 1e6:16.3f}" for x in times) + f"{pn * 1e6:12.3f}{times[0] / best:18.2f}{pn / best:14.2f}")
    print("straight-line kernels for the Panda, generation + compile + first calls in this process (a C library already "
          "in the cache is only loaded): "
          + ", ".join(f"{b}: {sec:.1f} s" for b, (_, sec) in backends.items()))

    graph_operations(robot)

    steps = int(round(T_LOOP / DT))
    qd = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    q0 = np.array([0.2, -0.45, 0.1, -2.0, -0.2, 2.15, 0.7])
    projected = fcfsmc_engines(robot, q0.tolist(), steps)
    paths = loop_paths(robot, q0.tolist(), steps // 2)
    step_profile(robot, q0.tolist(), steps // 2)
    fused = contraction(robot, q0.tolist(), steps // 2)

    compiled_loop(par, nominal.params(), q0.copy(), np.zeros(n), qd, 10, DT, work)  # compile
    t_compiled, _ = best_of(lambda: compiled_loop(par, nominal.params(), q0.copy(), np.zeros(n), qd, steps, DT, work), 3)
    print(f"\nhand-written Numba RK4 loop over the generic kernels (PD + nominal model): {t_compiled / steps * 1e6:.2f} us per step; "
          f"4 ABA + 1 (M, Cq, G) are {(4 * per['ABA'][0] + per['M, Cq, G'][0]) * 1e6:.2f} us of it")

    first = {label: compile_times(env) for label, env in (("straight-line", ""), ("generic", "off"))}
    print("\nimport + first FCFSMC run on the Panda in a fresh process (s): empty NUMBA_CACHE_DIR, warm, then a second robot (UR5)")
    for label, (cold, warm, second) in first.items():
        print(f"  {label:14s} cold {cold:6.1f}   warm {warm:6.2f}   UR5 after the Panda {second:6.2f}")

    bounds = {label: bounds_time(env) for label, env in (("straight-line", ""), ("generic", "off"))}
    print("\nfxsmc bounds examples/panda_fcfsmc.toml (2000 samples), seconds: "
          + ", ".join(f"{label} {sec:.2f}" for label, sec in bounds.items()))

    aba = min(per["ABA"][1:]) if len(per["ABA"]) > 1 else per["ABA"][0]
    print("\nissue #19, measured here against its goals (the machine's load is not controlled):")
    print(f"  Panda ABA per call            {aba * 1e6:6.2f} us straight-line (generic {per['ABA'][0] * 1e6:.2f})   goal <= 0.4 us")
    print(f"  Panda FCFSMC 5 s, dt 1e-5     {projected['straight']:6.2f} s  (generic {projected['generic']:.2f})       goal <= 1 s")
    cpu = list(paths.values())
    print(f"    on one loop, CPU time: {cpu[-1]:.2f} s split law + ABA (the default) against {cpu[0]:.2f} s M0 formed + Cholesky")
    print(f"    fused multiply-adds in the C kernels: {fused:.3f} x the step without contraction")
    print(f"  first run, empty cache        {first['straight-line'][0]:6.1f} s  (generic {first['generic'][0]:.1f})       goal <= 10 s")
    print(f"  fxsmc bounds, Panda, 2000     {bounds['straight-line']:6.2f} s  (generic {bounds['generic']:.2f})       goal <= 1 s")


if __name__ == "__main__":
    main()

"""``simulate``: validate a closed loop, run the compiled core, and return one result object."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from .._validation import ParameterError
from ..controllers import Controller
from ..disturbances import no_disturbance
from ..metrics import Metrics, new_accumulator
from ..plants import Plant
from ..references import paper_reference
from ..signals import Signal
from . import _loop
from .checks import check_run, check_signal
from .result import SimulationDiverged, SimulationResult
from .sensors import Sensor

INTEGRATORS = {"euler": _loop.EULER, "rk4": _loop.RK4, "dopri5": _loop.DOPRI5}
_STATUS = {
    _loop.OK: ("ok", ""),
    _loop.NONFINITE: ("diverged", "the state became non-finite"),
    _loop.LIMIT: ("diverged", "|q| or |q̇| exceeded the divergence limit"),
    _loop.SINGULAR: ("diverged", "the mass matrix M(q) lost positive definiteness"),
    _loop.MAX_STEPS: ("failed", "the adaptive integrator reached max_steps or a step below 1e-14 s"),
}


def simulate(
    plant: Plant,
    controller: Controller,
    reference: Signal | None = None,
    disturbance: Signal | None = None,
    *,
    q0,
    dq0=None,
    t_final: float = 5.0,
    dt: float = 1e-5,
    integrator: str = "rk4",
    control_period: float | None = None,
    torque_limit=None,
    sensor: Sensor | None = None,
    settling_threshold: float = 1e-4,
    keep_every: int = 1,
    rtol: float | None = None,
    atol: float | None = None,
    max_steps: int | None = None,
    divergence_limit: float = 1e6,
    t0: float = 0.0,
    progress: Callable[[float], None] | None = None,
    raise_on_divergence: bool = True,
) -> SimulationResult:
    """Simulate ``plant`` under ``controller`` tracking ``reference`` (eq. 69 by default).

    Every argument is checked before anything runs or is allocated (:mod:`.checks`, the same
    checks as scenario files); a bad one raises :class:`~fxsmc.ParameterError` naming it.

    Parameters
    ----------
    plant : the true manipulator (eq. 9); the controller carries its own nominal model.
    controller : any :class:`~fxsmc.controllers.Controller` whose model has the plant's n joints.
    reference : q_d(t), a signal of n channels, finite over the run (default: eq. 69).
    disturbance : τ_d(t) of eq. (9), n channels (default: 0).
    q0 : initial joint positions, n finite values inside ``divergence_limit``.
    dq0 : initial joint velocities (default: 0).
    t_final : end of the run in seconds, > t0.
    dt : integration step in seconds, 0 < dt <= t_final - t0. With ``integrator="dopri5"``, the
        spacing of the uniform grid on which the dense output is sampled for the metrics.
    integrator : ``"euler"`` (semi-implicit), ``"rk4"`` (fixed step) or ``"dopri5"`` (adaptive
        Dormand-Prince 5(4) with error control ``rtol``/``atol``; continuous laws only).
    control_period : zero-order-hold period of the law, a multiple of ``dt`` and at most the
        horizon (default ``dt``, as in the paper's Simulink runs); not for ``"dopri5"``.
    torque_limit : symmetric saturation |τ_i| <= limit_i, > 0 (scalar or per joint; inf or
        None: no limit).
    sensor : encoder quantisation and velocity differencing (None: the exact state); not for
        ``"dopri5"``.
    settling_threshold : |e_i| below which an error counts as settled (Table 3: 1e-4), > 0.
    keep_every : keep every k-th sample in the result (the metrics always use every sample);
        the stored samples may take at most ``checks.MAX_TRAJECTORY_BYTES`` (2 GiB).
    rtol, atol : relative and absolute tolerances of ``"dopri5"`` (default 1e-8, 1e-10), > 0;
        an error with the fixed-step integrators, which would ignore them.
    max_steps : most accepted and rejected steps of ``"dopri5"`` (default 2e6), an integer >= 1;
        an error with the fixed-step integrators.
    divergence_limit : the run stops as diverged when some |q_i| or |q̇_i| exceeds it, > 0.
    t0 : start time in seconds (default 0).
    progress : called with the completed fraction in [0, 1] while running.
    raise_on_divergence : raise :class:`SimulationDiverged` (carrying the partial result)
        instead of returning it with ``status="diverged"``.
    """
    n = plant.n
    reference = paper_reference() if reference is None else reference
    disturbance = no_disturbance(n) if disturbance is None else disturbance
    run = check_run(n, q0=q0, dq0=dq0, t0=t0, t_final=t_final, dt=dt, integrator=integrator,
                    control_period=control_period, torque_limit=torque_limit, sensor=sensor,
                    settling_threshold=settling_threshold, keep_every=keep_every, rtol=rtol, atol=atol,
                    max_steps=max_steps, divergence_limit=divergence_limit,
                    continuous_law=controller.is_continuous, law_name=controller.name)
    if controller.model.n != n:
        raise ParameterError(f"controller model has {controller.model.n} joints but the plant has {n}")
    check_signal("reference", reference, n, run.t0, run.t_final)
    check_signal("disturbance", disturbance, n, run.t0, run.t_final)
    # the checked, normalised values under the names the run below uses
    q0, dq0, t0, t_final, dt, integrator = run.q0, run.dq0, run.t0, run.t_final, run.dt, run.integrator
    period, ctrl_every, tau_max, sensor = run.control_period, run.ctrl_every, run.tau_max, run.sensor
    settling_threshold, keep_every, divergence_limit = run.settling_threshold, run.keep_every, run.divergence_limit
    rtol, atol, max_steps = run.rtol, run.atol, run.max_steps

    sys_ = (
        plant.kind, plant.params(),
        controller.model.kind, controller.model.params(),
        controller.kind, controller.pack(),
        reference.kind, reference.pack(),
        disturbance.kind, disturbance.pack(),
        tau_max,
    )
    cfg = np.zeros(_loop.CFG_SIZE)
    cfg[_loop.CFG_T0] = t0
    cfg[_loop.CFG_DT] = dt
    cfg[_loop.CFG_CTRL_EVERY] = ctrl_every
    cfg[_loop.CFG_QUANTUM] = sensor.quantum
    cfg[_loop.CFG_VEL_MODE] = _loop.VEL_DIFFERENCE if sensor.velocity == "difference" else _loop.VEL_TRUE
    cfg[_loop.CFG_VEL_ALPHA] = sensor.filter_alpha(period)
    cfg[_loop.CFG_THRESHOLD] = settling_threshold
    cfg[_loop.CFG_LIMIT] = divergence_limit
    cfg[_loop.CFG_KEEP] = keep_every
    cfg[_loop.CFG_INTEGRATOR] = INTEGRATORS[integrator]
    cfg[_loop.CFG_RTOL] = rtol
    cfg[_loop.CFG_ATOL] = atol
    cfg[_loop.CFG_T_FINAL] = t_final
    cfg[_loop.CFG_MAX_STEPS] = max_steps

    x = np.concatenate([q0, dq0])
    H = np.zeros((_loop.H_ROWS, n))
    acc = new_accumulator(n)
    n_samples = int(math.floor((t_final - t0) / dt + 1e-9)) + 1
    out = np.zeros((n_samples // keep_every + 1, _loop.record_width(n)))
    info = dict(integrator=integrator, dt=dt, control_period=period, t0=t0, t_final=t_final, n=n,
                controller=controller.name, keep_every=keep_every)
    start = time.perf_counter()
    if integrator == "dopri5":
        if not controller.is_continuous:
            raise ParameterError(
                f"integrator 'dopri5' needs a continuous law; {controller.name} as configured is discontinuous "
                "(give it a boundary layer s0 > 0, or use 'rk4'/'euler')"
            )
        if ctrl_every != 1 or not sensor.is_ideal:
            raise ParameterError("integrator 'dopri5' runs the law in continuous time: it takes neither a control_period nor a sensor model")
        counters = np.zeros(4, dtype=np.int64)
        code, done = _loop.run_dopri5(sys_, cfg, x, H, acc, out, counters)
        if progress:
            progress(1.0)
        info.update(accepted_steps=int(counters[0]), rejected_steps=int(counters[1]), rhs_evaluations=int(counters[2]),
                    rtol=rtol, atol=atol)
    else:
        n_steps = n_samples - 1
        chunks = 40 if progress else 1
        bounds = np.linspace(0, n_samples, chunks + 1).astype(np.int64)
        code, done = _loop.OK, 0
        for a, b in zip(bounds[:-1], bounds[1:]):
            code, done = _loop.run_fixed(sys_, cfg, int(a), int(b), n_steps, x, H, acc, out)
            if progress:
                progress(done / n_samples)
            if code != _loop.OK:
                break
        info.update(steps=done - 1 if code == _loop.OK else done, rhs_evaluations=(4 if integrator == "rk4" else 1) * max(done - 1, 0))
    info["wall_time_s"] = time.perf_counter() - start

    kept = (done - 1) // keep_every + 1 if done > 0 else 0
    status, why = _STATUS[int(code)]
    t_stop = t0 + (done - 1) * dt if done > 0 else t0
    message = "" if status == "ok" else f"simulation {status} at t = {t_stop:.6g} s: {why} (last good sample kept)"
    result = _result(out[:kept], n, Metrics.from_accumulator(acc, n, settling_threshold), status, message, info)
    if status != "ok" and raise_on_divergence:
        raise SimulationDiverged(message, result)
    return result


def _result(rec: np.ndarray, n: int, metrics: Metrics, status: str, message: str, info: dict) -> SimulationResult:
    def cols(block):
        return rec[:, 1 + block * n : 1 + (block + 1) * n].copy()

    return SimulationResult(
        t=rec[:, 0].copy(), q=cols(0), dq=cols(1), q_d=cols(2), dq_d=cols(3), s=cols(4), tau=cols(5),
        tau_parts=np.stack([cols(6), cols(7), cols(8)]), metrics=metrics, status=status, message=message, info=info,
    )

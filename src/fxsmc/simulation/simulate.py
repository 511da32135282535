"""``simulate``: validate a closed loop, run the compiled core, and return one result object."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .._validation import ParameterError, check_choice, check_greater
from ..controllers import Controller
from ..disturbances import no_disturbance
from ..metrics import Metrics, new_accumulator
from ..plants import Plant
from ..references import paper_reference
from ..signals import Signal
from .._kinds import (INTEGRATOR_DOPRI5, INTEGRATOR_EULER, INTEGRATOR_RK4, STATUS_LAW_FAILED, STATUS_LIMIT,
                      STATUS_MAX_STEPS, STATUS_NONFINITE, STATUS_OK, STATUS_REFERENCE_NONFINITE, STATUS_SINGULAR,
                      STATUS_TORQUE_NONFINITE, VELOCITY_DIFFERENCE, VELOCITY_TRUE)
from . import _loop
from ._system import RECORD, Config, System, new_workspace, record_width
from .result import SimulationDiverged, SimulationResult
from .sensors import Sensor

INTEGRATORS = {"euler": INTEGRATOR_EULER, "rk4": INTEGRATOR_RK4, "dopri5": INTEGRATOR_DOPRI5}
_STATUS = {
    STATUS_OK: ("ok", ""),
    STATUS_NONFINITE: ("diverged", "the state became non-finite"),
    STATUS_LIMIT: ("diverged", "|q| or |q̇| exceeded the divergence limit"),
    STATUS_SINGULAR: ("diverged", "the mass matrix M(q) of the plant lost positive definiteness"),
    STATUS_MAX_STEPS: ("failed", "the adaptive integrator reached max_steps or a step below 1e-14 s"),
    STATUS_LAW_FAILED: ("failed", "the control law could not be evaluated (e.g. a singular nominal M0)"),
    STATUS_TORQUE_NONFINITE: ("diverged", "the control law returned a non-finite torque"),
    STATUS_REFERENCE_NONFINITE: ("failed", "the reference q_d(t) or its derivatives are not finite"),
}


class PreparedRun(NamedTuple):
    """A validated, packed closed loop: what ``simulate`` and ``simulate_batch`` run."""

    system: System
    cfg: Config
    x0: np.ndarray  # (2, n)
    n_samples: int
    disturbance: Signal
    info: dict


def prepare_run(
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
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_steps: int = 2_000_000,
    divergence_limit: float = 1e6,
    t0: float = 0.0,
) -> PreparedRun:
    """Validate a run's arguments (the parameters of :func:`simulate`) and pack them."""
    n = plant.n
    reference = paper_reference() if reference is None else reference
    disturbance = no_disturbance(n) if disturbance is None else disturbance
    for what, obj in (("controller model", controller.model), ("reference", reference), ("disturbance", disturbance)):
        if obj.n != n:
            raise ParameterError(f"{what} has {obj.n} channels but the plant has {n} joints")
    q0 = _vector("q0", q0, n)
    dq0 = np.zeros(n) if dq0 is None else _vector("dq0", dq0, n)
    check_greater("dt", dt, 0.0, "simulation step")
    check_greater("t_final", t_final - t0, 0.0, "simulation horizon t_final - t0")
    check_choice("integrator", integrator, tuple(INTEGRATORS), "simulation")
    check_greater("settling_threshold", settling_threshold, 0.0, "Table 3")
    if not (isinstance(keep_every, (int, np.integer)) and keep_every >= 1):
        raise ParameterError(f"keep_every must be an integer >= 1, got {keep_every!r}")
    sensor = Sensor() if sensor is None else sensor
    if torque_limit is None:
        tau_max = np.full(n, np.inf)
    else:  # a scalar limit applies to every joint
        tau_max = _vector("torque_limit", np.full(n, torque_limit) if np.ndim(torque_limit) == 0 else torque_limit, n)
    if np.any(tau_max <= 0):
        raise ParameterError(f"torque_limit must be > 0 on every joint, got {tau_max.tolist()}")
    period = dt if control_period is None else float(control_period)
    ctrl_every = int(round(period / dt))
    if ctrl_every < 1 or abs(ctrl_every * dt - period) > 1e-9 * max(period, dt):
        raise ParameterError(f"control_period must be a positive multiple of dt = {dt:g} s, got {period:g} s")

    if integrator == "dopri5":
        if not controller.is_continuous:
            raise ParameterError(
                f"integrator 'dopri5' needs a continuous law; {controller.name} as configured is discontinuous "
                "(give it a boundary layer s0 > 0, or use 'rk4'/'euler')"
            )
        if ctrl_every != 1 or not sensor.is_ideal:
            raise ParameterError("integrator 'dopri5' runs the law in continuous time: it takes neither a control_period nor a sensor model")
        if controller.state_size > 0:
            raise ParameterError(f"integrator 'dopri5' cannot run {controller.name}: a law with state needs a fixed step "
                                 "(the adaptive integrator evaluates the law at stages it may reject); use 'rk4'")

    system = System(plant.compiled(), controller.model.compiled(), controller.compiled(), reference.compiled(),
                    disturbance.compiled(), np.ascontiguousarray(tau_max, dtype=float))
    cfg = Config(
        t0=float(t0), dt=float(dt), ctrl_every=int(ctrl_every), quantum=float(sensor.quantum),
        velocity=VELOCITY_DIFFERENCE if sensor.velocity == "difference" else VELOCITY_TRUE,
        velocity_alpha=float(sensor.filter_alpha(period)), threshold=float(settling_threshold),
        divergence_limit=float(divergence_limit), keep_every=int(keep_every), integrator=INTEGRATORS[integrator],
        rtol=float(rtol), atol=float(atol), t_final=float(t_final), max_steps=int(max_steps),
    )
    n_samples = int(math.floor((t_final - t0) / dt + 1e-9)) + 1
    info = dict(integrator=integrator, dt=dt, control_period=period, t0=t0, t_final=t_final, n=n,
                controller=controller.name, keep_every=keep_every)
    return PreparedRun(system, cfg, np.ascontiguousarray(np.stack([q0, dq0])), n_samples, disturbance, info)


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
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_steps: int = 2_000_000,
    divergence_limit: float = 1e6,
    t0: float = 0.0,
    progress: Callable[[float], None] | None = None,
    raise_on_divergence: bool = True,
) -> SimulationResult:
    """Simulate ``plant`` under ``controller`` tracking ``reference`` (eq. 69 by default).

    Parameters
    ----------
    plant : the true manipulator (eq. 9); the controller carries its own nominal model.
    controller : any :class:`~fxsmc.controllers.Controller`.
    reference, disturbance : signals of the plant's dimension (τ_d = 0 by default).
    q0, dq0 : initial joint positions and velocities (dq0 = 0 by default).
    t_final, dt : horizon and integration step in seconds. With ``integrator="dopri5"``, ``dt``
        is the spacing of the uniform grid on which the dense output is sampled for metrics.
    integrator : ``"euler"`` (semi-implicit), ``"rk4"`` (fixed step) or ``"dopri5"`` (adaptive
        Dormand-Prince 5(4) with error control ``rtol``/``atol``; continuous laws only).
    control_period : zero-order-hold period of the law, a multiple of ``dt`` (default ``dt``,
        as in the paper's Simulink runs).
    torque_limit : symmetric saturation |τ_i| <= limit_i (scalar or per joint; None: none).
    sensor : encoder quantisation and velocity differencing (None: exact state).
    settling_threshold : |e_i| below which an error counts as settled (Table 3: 1e-4).
    keep_every : keep every k-th sample in the result (metrics always use every sample).
    progress : called with the completed fraction in [0, 1] while running.
    raise_on_divergence : raise :class:`SimulationDiverged` (carrying the partial result)
        instead of returning it with ``status="diverged"``.
    """
    run = prepare_run(plant, controller, reference, disturbance, q0=q0, dq0=dq0, t_final=t_final, dt=dt,
                      integrator=integrator, control_period=control_period, torque_limit=torque_limit, sensor=sensor,
                      settling_threshold=settling_threshold, keep_every=keep_every, rtol=rtol, atol=atol,
                      max_steps=max_steps, divergence_limit=divergence_limit, t0=t0)
    system, cfg, x, n_samples = run.system, run.cfg, run.x0.copy(), run.n_samples
    n = plant.n
    ws = new_workspace(n, controller.model.workspace_size(), plant.workspace_size())
    acc = new_accumulator(n)
    out = np.zeros((n_samples // keep_every + 1, record_width(n)))
    info = dict(run.info)
    start = time.perf_counter()
    if integrator == "dopri5":
        counters = np.zeros(4, dtype=np.int64)
        code, done = _loop.run_dopri5(system, cfg, x, ws, acc, out, np.zeros((7, 2, n)), np.zeros((4, 2, n)), counters)
        if progress:
            progress(1.0)
        info.update(accepted_steps=int(counters[0]), rejected_steps=int(counters[1]), rhs_evaluations=int(counters[2]),
                    rtol=rtol, atol=atol)
    else:
        n_steps = n_samples - 1
        chunks = 40 if progress else 1
        bounds = np.linspace(0, n_samples, chunks + 1).astype(np.int64)
        code, done = STATUS_OK, 0
        for a, b in zip(bounds[:-1], bounds[1:]):
            code, done = _loop.run_fixed(system, cfg, int(a), int(b), n_steps, x, ws, acc, out)
            if progress:
                progress(done / n_samples)
            if code != STATUS_OK:
                break
        info.update(steps=done - 1 if code == STATUS_OK else done,
                    rhs_evaluations=(4 if integrator == "rk4" else 1) * max(done - 1, 0))
    info["wall_time_s"] = time.perf_counter() - start

    kept = (done - 1) // keep_every + 1 if done > 0 else 0
    status, why = _STATUS[int(code)]
    t_stop = t0 + (done - 1) * dt if done > 0 else t0
    message = "" if status == "ok" else f"simulation {status} at t = {t_stop:.6g} s: {why} (last good sample kept)"
    result = result_from_record(out[:kept], n, Metrics.from_accumulator(acc, n, settling_threshold), status, message, info)
    if status != "ok" and raise_on_divergence:
        raise SimulationDiverged(message, result)
    return result


def _vector(name: str, value, n: int) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape != (n,):
        raise ParameterError(f"{name} must have {n} entries, one per joint, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def result_from_record(rec: np.ndarray, n: int, metrics: Metrics, status: str, message: str, info: dict) -> SimulationResult:
    def cols(name):
        block = RECORD.names.index(name)
        return rec[:, 1 + block * n : 1 + (block + 1) * n].copy()

    return SimulationResult(
        t=rec[:, 0].copy(), q=cols("q"), dq=cols("dq"), q_d=cols("q_d"), dq_d=cols("dq_d"), s=cols("s"),
        tau=cols("tau"), tau_parts=np.stack([cols("part0"), cols("part1"), cols("part2")]), metrics=metrics,
        status=status, message=message, info=info,
    )

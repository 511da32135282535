"""``simulate``: validate a closed loop, run the compiled core, and return one result object."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .._validation import ParameterError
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
from ._noise import stream_key
from ._system import RECORD, STATE, Config, System, record_width, workspace
from .actuator import Actuator
from .checks import check_run, check_signal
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
    x0: np.ndarray  # (2, n), or (3, n) with a torque loop (rows of _system.STATE)
    n_samples: int
    disturbance: Signal
    info: dict
    actuator: Actuator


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
    rtol: float | None = None,
    atol: float | None = None,
    max_steps: int | None = None,
    divergence_limit: float = 1e6,
    t0: float = 0.0,
    actuator: Actuator | None = None,
) -> PreparedRun:
    """Validate a run's arguments (the parameters of :func:`simulate`) and pack them."""
    n = plant.n
    reference = paper_reference() if reference is None else reference
    disturbance = no_disturbance(n) if disturbance is None else disturbance
    run = check_run(n, q0=q0, dq0=dq0, t0=t0, t_final=t_final, dt=dt, integrator=integrator,
                    control_period=control_period, torque_limit=torque_limit, sensor=sensor,
                    settling_threshold=settling_threshold, keep_every=keep_every, rtol=rtol, atol=atol,
                    max_steps=max_steps, divergence_limit=divergence_limit, actuator=actuator,
                    continuous_law=controller.is_continuous, law_name=controller.name)
    if controller.model.n != n:
        raise ParameterError(f"controller model has {controller.model.n} joints but the plant has {n}")
    check_signal("reference", reference, n, run.t0, run.t_final)
    check_signal("disturbance", disturbance, n, run.t0, run.t_final)
    if run.integrator == "dopri5" and controller.state_size > 0:
        raise ParameterError(f"integrator 'dopri5' cannot run {controller.name}: a law with state needs a fixed step "
                             "(the adaptive integrator evaluates the law at stages it may reject); use 'rk4'")
    # the checked, normalised values under the names the packing below uses
    q0, dq0, t0, t_final, dt, integrator = run.q0, run.dq0, run.t0, run.t_final, run.dt, run.integrator
    period, ctrl_every, tau_max, sensor = run.control_period, run.ctrl_every, run.tau_max, run.sensor
    settling_threshold, keep_every, divergence_limit = run.settling_threshold, run.keep_every, run.divergence_limit
    rtol, atol, max_steps, actuator = run.rtol, run.atol, run.max_steps, run.actuator

    system = System(plant.compiled(), controller.model.compiled(), controller.compiled(), reference.compiled(),
                    disturbance.compiled(), np.ascontiguousarray(tau_max, dtype=float), np.uint64(stream_key(sensor.seed, 0)))
    cfg = Config(
        t0=float(t0), dt=float(dt), ctrl_every=int(ctrl_every), quantum=float(sensor.quantum),
        velocity=VELOCITY_DIFFERENCE if sensor.velocity == "difference" else VELOCITY_TRUE,
        velocity_alpha=float(sensor.filter_alpha(period)), threshold=float(settling_threshold),
        divergence_limit=float(divergence_limit), keep_every=int(keep_every), integrator=INTEGRATORS[integrator],
        rtol=float(rtol), atol=float(atol), t_final=float(t_final), max_steps=int(max_steps),
        delay=int(actuator.delay), lag_rate=float(actuator.lag_rate), torque_noise=float(actuator.torque_noise),
        noise_q=float(sensor.noise_q), noise_dq=float(sensor.noise_dq), seed=int(sensor.seed),
    )
    n_samples = int(math.floor((t_final - t0) / dt + 1e-9)) + 1
    info = dict(integrator=integrator, dt=dt, control_period=period, t0=t0, t_final=t_final, n=n,
                controller=controller.name, keep_every=keep_every)
    if not actuator.is_ideal:
        info.update(actuator_delay=actuator.delay, actuator_bandwidth_hz=actuator.bandwidth_hz,
                    actuator_torque_noise=actuator.torque_noise)
    rows = STATE.size if actuator.lag_rate > 0.0 else 2  # τ_a(0) = 0
    x0 = np.zeros((rows, n))
    x0[0], x0[1] = q0, dq0
    return PreparedRun(system, cfg, x0, n_samples, disturbance, info, actuator)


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
    actuator: Actuator | None = None,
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
    sensor : encoder quantisation, velocity differencing and sensor noise (None: the exact
        state); not for ``"dopri5"``.
    settling_threshold : |e_i| below which an error counts as settled (Table 3: 1e-4), > 0.
    keep_every : keep every k-th sample in the result (the metrics always use every sample);
        the stored samples may take at most ``checks.MAX_TRAJECTORY_BYTES`` (2 GiB).
    rtol, atol : relative and absolute tolerances of ``"dopri5"`` (default 1e-8, 1e-10), > 0;
        an error with the fixed-step integrators, which would ignore them.
    max_steps : most accepted and rejected steps of ``"dopri5"`` (default 2e6), an integer >= 1;
        an error with the fixed-step integrators.
    divergence_limit : the run stops as diverged when some |q_i| or |q̇_i| exceeds it, > 0.
    t0 : start time in seconds (default 0).
    actuator : delay, torque-loop bandwidth and torque noise between the saturated command and
        the joint (:class:`~fxsmc.Actuator`; None: the ideal actuator). With ``"dopri5"`` only
        the bandwidth.
    progress : called with the completed fraction in [0, 1] while running.
    raise_on_divergence : raise :class:`SimulationDiverged` (carrying the partial result)
        instead of returning it with ``status="diverged"``.
    """
    run = prepare_run(plant, controller, reference, disturbance, q0=q0, dq0=dq0, t_final=t_final, dt=dt,
                      integrator=integrator, control_period=control_period, torque_limit=torque_limit, sensor=sensor,
                      settling_threshold=settling_threshold, keep_every=keep_every, rtol=rtol, atol=atol,
                      max_steps=max_steps, divergence_limit=divergence_limit, t0=t0, actuator=actuator)
    system, cfg, x, n_samples = run.system, run.cfg, run.x0.copy(), run.n_samples
    n = plant.n
    ws = workspace(n, controller.model.workspace_size(), plant.workspace_size(), cfg.delay)
    acc = new_accumulator(n)
    out = np.zeros((n_samples // keep_every + 1, record_width(n)))
    info = dict(run.info)
    start = time.perf_counter()
    if integrator == "dopri5":
        counters = np.zeros(4, dtype=np.int64)
        code, done = _loop.run_dopri5(system, cfg, x, ws, acc, out, np.zeros((7, x.shape[0], n)),
                                         np.zeros((4, x.shape[0], n)), counters)
        if progress:
            progress(1.0)
        info.update(accepted_steps=int(counters[0]), rejected_steps=int(counters[1]), rhs_evaluations=int(counters[2]),
                    rtol=cfg.rtol, atol=cfg.atol)
    else:
        n_steps = n_samples - 1
        chunks = 40 if progress else 1
        bounds = np.linspace(0, n_samples, chunks + 1).astype(np.int64)
        code, done = STATUS_OK, 0
        # the loop of this integrator over this plant's and law's forms: compiles nothing else
        loop = _loop.fixed_step_loop(x.shape[0], cfg.integrator, _loop.loop_forms(system))
        for a, b in zip(bounds[:-1], bounds[1:]):
            code, done = loop(system, cfg, int(a), int(b), n_steps, x, ws, acc, out)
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


def result_from_record(rec: np.ndarray, n: int, metrics: Metrics, status: str, message: str, info: dict) -> SimulationResult:
    def cols(name):
        block = RECORD.names.index(name)
        return rec[:, 1 + block * n : 1 + (block + 1) * n].copy()

    return SimulationResult(
        t=rec[:, 0].copy(), q=cols("q"), dq=cols("dq"), q_d=cols("q_d"), dq_d=cols("dq_d"), s=cols("s"),
        tau=cols("tau"), tau_parts=np.stack([cols("part0"), cols("part1"), cols("part2")]), metrics=metrics,
        status=status, message=message, info=info,
    )

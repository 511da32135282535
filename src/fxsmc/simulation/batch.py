"""``simulate_batch``: many closed loops of one plant, law and reference, in parallel compiled code.

Each run has its own initial state, its own noise stream (drawn from the sensor's seed and the
run's index), and optionally its own true-plant parameters and disturbance amplitude; they share
everything else (the law's gains, the reference, the step, the actuator, the loop). Runs are independent, each with its own buffers, so the results are bitwise the same
whatever the thread count (``tests/test_batch.py``). Per-run metrics come back as arrays; the
full trajectories only for the runs named in ``keep``.
"""

from __future__ import annotations

import functools
import math
import threading
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
from numba import prange
from numba.core.errors import NumbaExperimentalFeatureWarning

from .._jit import bound_kernel, jit
from .._kinds import INTEGRATOR_DOPRI5, INTEGRATOR_EULER, INTEGRATOR_RK4, STATUS_OK
from .._validation import ParameterError
from ..controllers import Controller
from ..controllers.base import with_state
from ..metrics import Metrics, new_accumulator
from ..plants import Plant
from ..plants._dispatch import with_parameters
from ..signals import Signal, SignalData
from . import _lanes, _loop
from ._noise import stream_key
from ._system import STATE, System, new_workspace, record_width
from .actuator import Actuator
from .simulate import _STATUS, prepare_run, result_from_record


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Per-run metrics of a batch (arrays with one row per run; per-joint ones (runs, n)).

    ``settling_time`` and ``chattering`` are NaN where a joint never settled; ``status`` holds
    the run's outcome ("ok", "diverged", "failed") and ``message`` why.
    """

    q0: np.ndarray
    dq0: np.ndarray
    settling_time: np.ndarray
    torque_min: np.ndarray
    torque_max: np.ndarray
    max_torque_jump: np.ndarray
    total_variation: np.ndarray
    mae: np.ndarray
    energy_sum: np.ndarray
    energy_integral: np.ndarray
    saturated_fraction: np.ndarray
    chattering: np.ndarray
    status: np.ndarray
    message: np.ndarray
    trajectories: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return self.q0.shape[0]

    @property
    def peak_torque(self) -> np.ndarray:
        """max_i max_t |τ_i| per run."""
        return np.maximum(np.abs(self.torque_min), np.abs(self.torque_max)).max(axis=1)

    @property
    def settled(self) -> np.ndarray:
        """Runs that ended "ok" with every joint settled."""
        return (self.status == "ok") & np.all(np.isfinite(self.settling_time), axis=1)


@jit(inline="always")  # with reference counting: it returns views into the batch's arrays
def _system_of_run(plant, model, law, states, plant_pars, reference, dist_kind, dist_pars, tau_max, r, seed, run):
    """Run r's closed loop: its own plant parameters, law state, disturbance and noise stream (that
    of the batch's run index ``run``), the rest shared."""
    return System(with_parameters(plant, plant_pars[r]), model, with_state(law, states[r]),
                  reference, SignalData(dist_kind, dist_pars[r]), tau_max, stream_key(seed, run))


@jit(inline="always")
def _fixed_batch(plant, model, law, states, plant_pars, reference, dist_kind, dist_pars, tau_max, cfg, cfg_kept,
                 kept, x0, accs, records, codes, done, first, model_work, plant_work, loop):
    """Runs first + r of the batch, r < runs of this chunk, each by the fixed-step ``loop``."""
    runs, n = x0.shape[0], x0.shape[2]
    n_samples = int(math.floor((cfg.t_final - cfg.t0) / cfg.dt + 1e-9)) + 1
    for r in prange(runs):
        system = _system_of_run(plant, model, law, states, plant_pars, reference, dist_kind, dist_pars, tau_max, r,
                                cfg.seed, first + r)
        ws = new_workspace(n, model_work, plant_work, cfg.delay)
        x = x0[r].copy()
        if kept[r] >= 0:
            codes[r], done[r] = loop(system, cfg_kept, 0, n_samples, n_samples - 1, x, ws, accs[r], records[kept[r]])
        else:
            codes[r], done[r] = loop(system, cfg, 0, n_samples, n_samples - 1, x, ws, accs[r],
                                     np.zeros((1, records.shape[2])))


#: the fixed-step loop a copy of :func:`_fixed_batch_body` runs (bound per copy: _fixed_batch_kernel)
_LOOP = _loop.run_fixed


def _fixed_batch_body(plant, model, law, states, plant_pars, reference, dist_kind, dist_pars, tau_max, cfg, cfg_kept,
                      kept, x0, accs, records, codes, done, first, model_work, plant_work):
    """:func:`_fixed_batch` with the loop ``_LOOP`` of its copy."""
    _fixed_batch(plant, model, law, states, plant_pars, reference, dist_kind, dist_pars, tau_max, cfg, cfg_kept, kept,
                 x0, accs, records, codes, done, first, model_work, plant_work, _LOOP)


_BATCH_KERNEL_LOCK = threading.Lock()


# one batch kernel per integrator, state layout and forms of the plant and law (_loop.loop_forms),
# each calling the loop of those only, the one simulate picks: a single run and a batch of the
# same scenario share one compiled loop; a batch kernel calling run_fixed, which takes the
# integrator from the Config, also compiled Euler's loop for an RK4 batch and linked both
@functools.lru_cache(maxsize=None)
def _fixed_batch_kernel(torque_loop: bool, integrator: int, forms: tuple[str, str]):
    variant = f"{'rk4' if integrator == INTEGRATOR_RK4 else 'euler'}{'_torque_loop' if torque_loop else ''}"
    return bound_kernel(_fixed_batch_body, f"_run_fixed_batch_{variant}__{'__'.join(forms)}",
                        f":func:`_fixed_batch` of runs of {variant} over the forms {forms}.",
                        compile_with=lambda f: jit(f, parallel=True, nogil=True),
                        _LOOP=_loop.fixed_step_loop(STATE.size if torque_loop else 2, integrator, forms))


@jit(parallel=True, nogil=True)
def _run_dopri5_batch(plant, model, law, states, plant_pars, reference, dist_kind, dist_pars, tau_max, cfg, cfg_kept,
                      kept, x0, accs, records, codes, done, first, counters, model_work, plant_work):
    """Adaptive DOPRI5 per run: each run has its own step control (``counters`` (runs, 4))."""
    runs, rows, n = x0.shape[0], x0.shape[1], x0.shape[2]
    for r in prange(runs):
        system = _system_of_run(plant, model, law, states, plant_pars, reference, dist_kind, dist_pars, tau_max, r,
                                cfg.seed, first + r)
        ws = new_workspace(n, model_work, plant_work, cfg.delay)
        x = x0[r].copy()
        K = np.zeros((7, rows, n))
        stage = np.zeros((4, rows, n))
        if kept[r] >= 0:
            codes[r], done[r] = _loop.run_dopri5(system, cfg_kept, x, ws, accs[r], records[kept[r]], K, stage,
                                                 counters[r])
        else:
            codes[r], done[r] = _loop.run_dopri5(system, cfg, x, ws, accs[r], np.zeros((1, records.shape[2])), K,
                                                 stage, counters[r])


def _lane_engine(plant, controller, plant_pars) -> tuple[str, str]:
    """Which lane engine fits the plant and the law's model: ("two-link", "") for the arm of eq.
    (68) (:mod:`._lanes`), ("robot", "") for a robot with straight-line lane kernels
    (:mod:`._robot_lanes`), else ("", why not)."""
    from .._kinds import PLANT_TWO_LINK
    from ..plants import TwoLinkArm
    from ..plants.robot import RobotArm

    if all(isinstance(p, TwoLinkArm) and p.kind == PLANT_TWO_LINK for p in (plant, controller.model)):
        return "two-link", ""
    if not all(isinstance(p, RobotArm) for p in (plant, controller.model)):
        return "", "the plant and the law's model are neither the two-link arm of eq. (68) nor a robot"
    from ..plants.robot_model import HEADER_SIZE, J_FC, JOINT_STRIDE
    from ..plants.straight_kernels import folded_entries

    if plant.dynamics != "straight" or controller.model.dynamics != "straight":
        return "", 'the robot\'s dynamics are not "straight"'
    folded = folded_entries(plant.params())
    if not all(np.array_equal(folded_entries(p), folded) for p in (controller.model.params(), *plant_pars)):
        return "", "the runs' plants and the law's model do not share one structure (joints, axes, placements)"
    fc = HEADER_SIZE + J_FC + JOINT_STRIDE * np.arange(plant.n)
    if np.any(plant_pars[:, fc] != 0.0) or np.any(controller.model.params()[fc] != 0.0):
        return "", "Coulomb friction (fc != 0): its tanh does not vectorise"
    return "robot", ""


def _lanes_do_not_apply(plant, controller, prep, disturbance_scale, keep, plant_pars=None) -> str:
    """Why the lane paths (:mod:`._lanes`, :mod:`._robot_lanes`) cannot run this batch ("" if one can):
    the plant, then the blocks of the control instant (.blocks: a block with no lane form, or
    settings its lane form refuses: the sensor, the law, the actuator), then the batch's own."""
    from .blocks import LANE_ENGINES, lanes_refusal

    cfg = prep.cfg
    if plant_pars is None:
        plant_pars = plant.params()[None, :]
    engine, why_plant = _lane_engine(plant, controller, plant_pars)
    blocks = lanes_refusal(engine or LANE_ENGINES[0], controller, prep)
    checks = (
        (engine, why_plant),
        (not blocks, blocks),
        (cfg.integrator in (INTEGRATOR_RK4, INTEGRATOR_EULER), "the integrator is not fixed-step"),
        (disturbance_scale is None, "a per-run disturbance_scale is given"),
        (not keep, "trajectories are kept"),
    )
    return "; ".join(why for ok, why in checks if not ok)


def simulate_batch(
    plant: Plant,
    controller: Controller,
    reference: Signal | None = None,
    disturbance: Signal | None = None,
    *,
    q0s,
    dq0s=None,
    plant_params=None,
    disturbance_scale=None,
    keep: Sequence[int] = (),
    keep_every: int = 1,
    threads: int | None = None,
    chunk: int | None = None,
    progress: Callable[[float], None] | None = None,
    fast: bool | None = None,
    t_final: float = 5.0,
    dt: float = 1e-5,
    integrator: str = "rk4",
    control_period: float | None = None,
    torque_limit=None,
    sensor=None,
    settling_threshold: float = 1e-4,
    divergence_limit: float = 1e6,
    t0: float = 0.0,
    rtol: float | None = None,
    atol: float | None = None,
    max_steps: int | None = None,
    actuator: Actuator | None = None,
) -> BatchResult:
    """Run one closed loop from many initial states (and plant variations) in parallel.

    Parameters
    ----------
    plant, controller, reference, disturbance : as for :func:`~fxsmc.simulate`.
    q0s, dq0s : initial positions and velocities, shape (runs, n) (dq0s = 0 by default).
    plant_params : optional (runs, p) true-plant parameter vectors, one per run, each packed
        like ``plant.params()`` (e.g. ``[plant.replace(m2=m).params() for m in masses]``).
    disturbance_scale : optional (runs,) factors on the disturbance amplitude.
    keep : indices of the runs whose full trajectory is returned (every ``keep_every``-th sample).
    threads : worker threads (default: Numba's, one per core); results do not depend on it.
    chunk : runs per parallel call (progress is reported after each).
    progress : called with the completed fraction.
    fast : use a structure-of-arrays path (8 runs per SIMD lane group; same results up to
        rounding, tested) when it applies: the two-link arm (:mod:`._lanes`) or a robot with
        straight-line dynamics and no Coulomb friction (:mod:`._robot_lanes`) under FCFSMC or
        Fixed TSMC, fixed step, exact sensor, ideal actuator, no disturbance scale, no kept
        trajectories; otherwise the generic path runs.
        None (default): whenever it applies; False: never; True: required (an error if not).
    t_final, dt, integrator, control_period, torque_limit, sensor, settling_threshold,
    divergence_limit, t0, rtol, atol, max_steps, actuator : as for :func:`~fxsmc.simulate`; run r
        draws its sensor and actuator noise from its own stream (the seed and r), so a batch is
        reproducible whatever the thread count and chunking. With
        ``integrator="dopri5"`` every run has its own adaptive step control, and the trajectory
        steps counted in ``info`` are the accepted steps.
    """
    q0s = np.ascontiguousarray(np.atleast_2d(np.asarray(q0s, dtype=float)))
    runs = q0s.shape[0]
    if runs < 1:
        raise ParameterError("q0s must hold at least one initial state")
    dq0s = np.zeros_like(q0s) if dq0s is None else np.ascontiguousarray(np.atleast_2d(np.asarray(dq0s, dtype=float)))
    if dq0s.shape != q0s.shape:
        raise ParameterError(f"dq0s must have the shape of q0s {q0s.shape}, got {dq0s.shape}")
    prep = prepare_run(plant, controller, reference, disturbance, q0=q0s[0], dq0=dq0s[0], keep_every=keep_every,
                       t_final=t_final, dt=dt, integrator=integrator, control_period=control_period,
                       torque_limit=torque_limit, sensor=sensor, settling_threshold=settling_threshold,
                       divergence_limit=divergence_limit, t0=t0, rtol=rtol, atol=atol, max_steps=max_steps,
                       actuator=actuator)
    adaptive = prep.cfg.integrator == INTEGRATOR_DOPRI5
    n = plant.n
    for name, arr in (("q0s", q0s), ("dq0s", dq0s)):
        if arr.shape[1] != n:
            raise ParameterError(f"{name} must have {n} columns, one per joint, got {arr.shape[1]}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name} must be finite")
    system = prep.system
    if plant_params is None:
        plant_pars = np.repeat(system.plant.par[None, :], runs, axis=0)
    else:
        plant_pars = np.ascontiguousarray(plant_params, dtype=float)
        if plant_pars.shape != (runs, system.plant.par.size):
            raise ParameterError(f"plant_params must have shape ({runs}, {system.plant.par.size}), got {plant_pars.shape}")
    dist = prep.disturbance
    if disturbance_scale is None:
        dist_pars = np.repeat(system.disturbance.par[None, :], runs, axis=0)
    else:
        scale = np.asarray(disturbance_scale, dtype=float)
        if scale.shape != (runs,) or not np.all(np.isfinite(scale)):
            raise ParameterError(f"disturbance_scale must be {runs} finite factors, one per run")
        dist_pars = np.stack([dist.scaled(float(k)).compiled().par for k in scale])
    keep = sorted({int(k) for k in keep})
    if any(not 0 <= k < runs for k in keep):
        raise ParameterError(f"keep must name runs in 0..{runs - 1}, got {keep}")
    kept = np.full(runs, -1, dtype=np.int64)
    kept[keep] = np.arange(len(keep))
    cfg = prep.cfg._replace(keep_every=prep.n_samples + 1)  # only row 0 of a dummy record
    width = record_width(n)
    records = np.zeros((max(len(keep), 1), prep.n_samples // keep_every + 1, width))
    states0 = controller.compiled().state
    states = np.repeat(states0[None, :], runs, axis=0)
    x0 = np.zeros((runs, prep.x0.shape[0], n))  # rows of prep.x0: q, q̇ (and τ_a(0) = 0)
    x0[:, 0], x0[:, 1] = q0s, dq0s
    accs = np.repeat(new_accumulator(n)[None, :], runs, axis=0)
    codes = np.zeros(runs, dtype=np.int64)
    done = np.zeros(runs, dtype=np.int64)
    counters = np.zeros((runs, 4), dtype=np.int64)
    chunk = runs if chunk is None else max(int(chunk), 1)
    why_not = _lanes_do_not_apply(plant, controller, prep, disturbance_scale, keep, plant_pars)
    engine = _lane_engine(plant, controller, plant_pars)[0] if not why_not and fast is not False else ""
    if engine == "robot":
        from ..plants.straight_lanes import lane_kernels, table_rows

        kernels = lane_kernels(plant.params())  # generated here, on the first batch that needs them
        if kernels is None:
            why_not = "the robot is too large to unroll into straight-line lane kernels"
    if fast and why_not:
        raise ParameterError(f"fast=True, but the lane path does not apply: {why_not}")
    lanes = bool(engine) and not why_not
    if lanes:
        gains = controller.gain_values()
        G = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(gains[k], dtype=float), (n,)) for k in
                                           ("K0", "K1", "K2")]))
        lp = _lanes.law_scalars(controller)
    if lanes and engine == "two-link":
        names = plant.layout.names
        arm = np.ascontiguousarray(plant_pars[:, [names.index(k) for k in _lanes.ARM.names]])
        nom = _lanes.arm_model(controller.model)
        G = _lanes.arm_gains(G)
    elif lanes:
        from . import _robot_lanes

        size = plant.params().size
        ft, tt = table_rows("forward", size, n, kernels.pre("forward")), table_rows("terms", size, n)
        kf, ks, kt = kernels.forward, kernels.forward_setup, kernels.law_kernel(lp.M0_scalar > 0.0)  # compiled on first use
        nom = np.ascontiguousarray(controller.model.params(), dtype=float)
    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(int(threads))
    start = time.perf_counter()
    try:
        for a in range(0, runs, chunk):
            b = min(a + chunk, runs)
            args = (system.plant, system.model, system.law, states[a:b], plant_pars[a:b], system.reference,
                    system.disturbance.kind, dist_pars[a:b], system.tau_max, cfg, prep.cfg, kept[a:b], x0[a:b],
                    accs[a:b], records, codes[a:b], done[a:b], a)
            if lanes and engine == "robot":
                with warnings.catch_warnings():  # the lane kernels come as first-class functions, "experimental" in Numba
                    warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
                    _robot_lanes.run_robot_lanes(kf, ks, kt, ft, tt, plant_pars[a:b], nom, lp, G,
                                                 system.reference.kind, system.reference.par, system.disturbance.kind,
                                                 system.disturbance.par, system.tau_max, prep.cfg, x0[a:b], accs[a:b],
                                                 codes[a:b], done[a:b])
            elif lanes:
                _lanes.run_lanes(arm[a:b], nom, lp, G, system.reference.kind, system.reference.par,
                                 system.disturbance.kind, system.disturbance.par, system.tau_max, prep.cfg, x0[a:b],
                                 accs[a:b], codes[a:b], done[a:b])
            elif adaptive:
                _run_dopri5_batch(*args, counters[a:b], controller.model.workspace_size(), plant.workspace_size())
            else:
                with _BATCH_KERNEL_LOCK:  # made once per process, whatever the threads
                    fixed = _fixed_batch_kernel(x0.shape[1] > STATE.index.tau_a, prep.cfg.integrator,
                                                _loop.loop_forms(system))
                fixed(*args, controller.model.workspace_size(), plant.workspace_size())
            if progress:
                progress(b / runs)
    finally:
        numba.set_num_threads(previous)
    wall = time.perf_counter() - start
    threshold = prep.cfg.threshold
    metrics = [Metrics.from_accumulator(accs[r], n, threshold) for r in range(runs)]
    status = np.array([_STATUS[int(c)][0] for c in codes])
    message = np.array(["" if c == STATUS_OK else _STATUS[int(c)][1] for c in codes])

    def per_joint(name):
        return np.array([[np.nan if v is None else v for v in getattr(m, name)] for m in metrics], dtype=float)

    trajectories = {}
    for r in keep:
        d = int(done[r])
        rows = (d - 1) // keep_every + 1 if d > 0 else 0
        trajectories[r] = result_from_record(records[kept[r], :rows], n, metrics[r], str(status[r]), str(message[r]),
                                             dict(prep.info, run=r))
    steps = int(counters[:, 0].sum()) if adaptive else int(np.maximum(done - 1, 0).sum())
    info = dict(prep.info, runs=runs, wall_time_s=wall, trajectory_steps=steps,
                throughput_traj_steps_per_s=steps / wall if wall > 0 else float("inf"),
                threads=int(threads) if threads is not None else previous, path="lanes" if lanes else "generic")
    if adaptive:
        info.update(accepted_steps=counters[:, 0].copy(), rejected_steps=counters[:, 1].copy(),
                    rhs_evaluations=int(counters[:, 2].sum()))
    return BatchResult(
        q0=q0s, dq0=dq0s, settling_time=per_joint("settling_time"), torque_min=per_joint("torque_min"),
        torque_max=per_joint("torque_max"), max_torque_jump=per_joint("max_torque_jump"),
        total_variation=np.array([m.total_variation for m in metrics]), mae=np.array([m.mae for m in metrics]),
        energy_sum=np.array([m.energy_sum for m in metrics]), energy_integral=np.array([m.energy_integral for m in metrics]),
        saturated_fraction=per_joint("saturated_fraction"), chattering=per_joint("chattering"), status=status,
        message=message, trajectories=trajectories, info=info,
    )


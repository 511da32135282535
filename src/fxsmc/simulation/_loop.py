r"""The compiled closed loop: reference → sensor → law → saturation → actuator → plant + disturbance,
advanced by an explicit Runge-Kutta method given as data (:mod:`.tableaus`).

The loop's blocks are declared once, in :mod:`.blocks`: the control instant run here (and by the
MuJoCo driver, :func:`control_instant_call`) is generated from that declaration, and the stage
right-hand side the generated steps call is its :data:`.blocks.STAGE`. This module holds what is
the loop's own: the sample clock, the hold, the metrics, the records and the integrators.

Everything about a run that is not a type is runtime data (the NamedTuples of
:mod:`._system`: kind codes, packed parameters, the law as a function pointer), so the loop
compiles once (and is cached on disk across processes); a sweep over gains, models, laws or
initial states never recompiles.

Compiled per form
-----------------
The loop of every plant and law (``run_fixed_rk4`` and the others below, ``run_fixed``) chooses
the plant's forward dynamics and the law's form at run time, so it holds all of them: the
two-link arm's closed form at each RK4 stage, the general path of a robot or a user's plant, the
split law and the whole one. ``simulate`` and the generic batch run the loop compiled for the
forms of their run instead (:func:`loop_forms`, :func:`fixed_step_loop`): the same body
(``_jit.bound_kernel``) with the step's stages bound to the plant's form and the control
instant's law block to the law's, so it holds the statements of the branches that run takes,
no other, and computes the same bits. A first run compiles one loop of its forms; another plant
family or law form compiles another, once, each with its own disk cache.

The state is ``x`` of shape (2, n): x[0] = q, x[1] = q̇; with a torque loop of finite bandwidth
(:class:`~.actuator.Actuator`) a third row holds its output τ_a, integrated with q and q̇.

Time stepping (fixed step)
--------------------------
Sample k is the state at t_k = t0 + k·dt (multiplied, not accumulated, so rounding does not
compound). At each control instant (every ``ctrl_every`` samples) the sensor reads the state,
the law computes τ, and τ is saturated and held (zero-order hold) until the next instant; the
actuator delays it by whole control periods and adds its noise, and the plant receives that
torque, or the torque loop's output τ_a driven by it.
The metrics see every sample, as the paper's Simulink runs do. The disturbance is evaluated at
each integrator stage.

The adaptive Dormand-Prince 5(4) loop evaluates the law inside the right-hand side (continuous
time, no hold; so no delay or noise, which are per control period) and takes its samples from the
dense output on a uniform grid.
"""

from __future__ import annotations

import functools
import math
import threading

import numba
from numba import njit

from .._jit import bound_kernel, inline_kernel, inlined, kernel
from .._kinds import (INTEGRATOR_EULER, INTEGRATOR_RK4, STATUS_LIMIT, STATUS_MAX_STEPS, STATUS_NONFINITE, STATUS_OK,
                      STATUS_SINGULAR)
from ..metrics import control_update, metrics_update
from ..plants._dispatch import forward_form
from ..plugins import IN, OUT
from ._block_actuator import delay_and_noise
from ._block_law import law_form, law_of_form
from ._block_sensor import read
from ._block_stage import slopes_of_form, stage_slopes
from ._stages import explicit_step
from ._system import HELD, RECORD, STATE
from .blocks import STAGE_SLOPES, STAGE_SLOPES_TORQUE_LOOP, control_instant
from .tableaus import (DOPRI5_A, DOPRI5_C, DOPRI5_D, DOPRI5_E, EULER_B, EULER_B_DENOMINATOR, RK4_A, RK4_B,
                       RK4_B_DENOMINATOR, RK4_C)

HD = HELD.index
RC = RECORD.index
ST = STATE.index


# the blocks of the loop (.blocks): the control instant generated from its declaration, in its
# sampled form (run_fixed) and its continuous one (run_dopri5); the stage right-hand sides. The
# sensor and actuator kernels under the names the tests address them by.
_measure = read
_actuate = delay_and_noise
_instant = control_instant()
_instant_continuous = control_instant(continuous=True)
_slopes_ideal = STAGE_SLOPES
_slopes_torque_loop = STAGE_SLOPES_TORQUE_LOOP
_stage_slopes = stage_slopes


@kernel
def control_instant_call(sys_, cfg, k, j, t, q, dq, ws):
    """One control instant (:data:`.blocks.CONTROL_INSTANT`) at sample k, instant j, time t on the
    true state (q, q̇), as a call: the MuJoCo driver's, once per control period. Returns a status;
    the held torques are in ws.held, the law's input and output in ws.x_law, ws.y_law."""
    return _instant(sys_, cfg, k, j, t, q, dq, ws)


def control_instant_entry(sys_, cfg, q, ws):
    """:func:`control_instant_call` compiled for the types of these arguments (q: a state vector)
    and returned as its entry point, for a driver that calls it from Python once per control
    period (the MuJoCo engine): dispatching on the types at every call costs about 0.4 ms for a
    robot's System of function pointers, unboxing the arguments about 50 µs (measured, Panda)."""
    sig = tuple(numba.typeof(a) for a in (sys_, cfg, 0, 0, 0.0, q, q, ws))
    control_instant_call.compile(sig)
    return control_instant_call.get_overload(sig)


@kernel
def _record(out, row, t, q, dq, ws):
    n = q.shape[0]
    x, y = ws.x_law, ws.y_law
    out[row, 0] = t
    for i in range(n):
        out[row, 1 + RC.q * n + i] = q[i]
        out[row, 1 + RC.dq * n + i] = dq[i]
        out[row, 1 + RC.q_d * n + i] = x[IN.q_d, i]
        out[row, 1 + RC.dq_d * n + i] = x[IN.dq_d, i]
        out[row, 1 + RC.s * n + i] = y[OUT.s, i]
        out[row, 1 + RC.tau * n + i] = ws.held[HD.tau, i]
        out[row, 1 + RC.part0 * n + i] = y[OUT.part0, i]
        out[row, 1 + RC.part1 * n + i] = y[OUT.part1, i]
        out[row, 1 + RC.part2 * n + i] = y[OUT.part2, i]


@inline_kernel
def _check_state(x, limit):
    for a in range(2):
        for i in range(x.shape[1]):
            v = x[a, i]
            if not math.isfinite(v):
                return STATUS_NONFINITE
            if abs(v) > limit:
                return STATUS_LIMIT
    return STATUS_OK


def _semi_implicit_euler(slopes, rows, inline):
    """Semi-implicit Euler (:data:`.tableaus.EULER_B`) over ``rows`` state rows with the right-hand
    side ``slopes``: velocity first, then the position with the new velocity; the torque loop's
    state explicitly. One per right-hand side, so that without a torque loop the step has no τ_a
    row and no branch on it (as for RK4, ._stages)."""

    def step(sys_, t, dt, x, tau_in, lag, ws):
        n = x.shape[1]
        K = ws.K[0]
        if not slopes(sys_, t, x, tau_in, lag, K, ws):
            return False
        h = dt * (EULER_B[0] / EULER_B_DENOMINATOR)
        for i in range(n):
            x[ST.dq, i] += h * K[ST.dq, i]
            x[ST.q, i] += h * x[ST.dq, i]
        for a in range(ST.tau_a, rows):
            for i in range(n):
                x[a, i] += h * K[a, i]
        return True

    # compiled into, and cached with, run_fixed
    return inlined(step) if inline else njit(_nrt=False, nogil=True)(step)


_step_euler = _semi_implicit_euler(_slopes_ideal, 2, inline=True)
_step_euler_torque_loop = _semi_implicit_euler(_slopes_torque_loop, STATE.size, inline=False)


# RK4 over the rows q, q̇ (inlined: the hot path) and over q, q̇, τ_a with a torque loop (a call),
# each generated from the tableau with the rows a constant (see ._stages for why)
_step_rk4 = explicit_step("_step_rk4", RK4_C, RK4_A, RK4_B, RK4_B_DENOMINATOR, rows=2, slopes=_slopes_ideal)
_step_rk4_torque_loop = explicit_step("_step_rk4_torque_loop", RK4_C, RK4_A, RK4_B, RK4_B_DENOMINATOR,
                                      rows=STATE.size, slopes=_slopes_torque_loop, inline=False)


def _fixed_step_loop(sys_, cfg, k_begin, k_end, n_steps, x, ws, acc, out):
    """Samples k_begin <= k < k_end of a fixed-step run (n_steps steps, n_steps + 1 samples), each
    step by the global ``step`` (bound per kernel by :func:`_loop_kernel`: one integrator over one
    state layout); ``x`` is advanced in place, ``ws`` carries the held control between calls.
    Returns (status, next k); on a non-OK status the state that failed is not recorded and the run
    stops."""
    n = x.shape[1]
    t0, dt = cfg.t0, cfg.dt
    ctrl_every = cfg.ctrl_every
    keep = cfg.keep_every
    limit = cfg.divergence_limit
    threshold = cfg.threshold
    lag = cfg.lag_rate
    tau_max = sys_.tau_max
    q, dq = x[ST.q], x[ST.dq]
    e = ws.tmp[0]
    held_tau, tau_in = ws.held[HD.tau], ws.held[HD.tau_in]
    # countdowns instead of k % period: an integer division per step is measurable here
    to_control = (-k_begin) % ctrl_every
    to_keep = (-k_begin) % keep
    instant = (k_begin + ctrl_every - 1) // ctrl_every  # the next control instant's index j
    for k in range(k_begin, k_end):
        t = t0 + k * dt
        if to_control == 0:
            to_control = ctrl_every
            status = _instant(sys_, cfg, k, instant, t, q, dq, ws)
            if status != STATUS_OK:
                return status, k
            instant += 1
            for i in range(n):
                e[i] = q[i] - ws.x_law[IN.q_d, i]
            control_update(acc, ws.y_law[OUT.tau], held_tau, tau_max, e, threshold)
        for i in range(n):
            e[i] = q[i] - ws.x_law[IN.q_d, i]
        metrics_update(acc, t, e, held_tau, dt if k < n_steps else 0.0, threshold)
        to_control -= 1
        if to_keep == 0:
            to_keep = keep
            _record(out, k // keep, t, q, dq, ws)
        to_keep -= 1
        if k == n_steps:
            return STATUS_OK, k + 1
        if not step(sys_, t, dt, x, tau_in, lag, ws):  # noqa: F821 (the step bound to this copy)
            return STATUS_SINGULAR, k + 1
        status = _check_state(x, limit)
        if status != STATUS_OK:
            return status, k + 1
    return STATUS_OK, k_end


def _loop_kernel(step, name: str, what: str):
    """:func:`_fixed_step_loop` compiled with ``step`` as its step (``_jit.bound_kernel``)."""
    return bound_kernel(_fixed_step_loop, name, f"{_fixed_step_loop.__doc__.splitlines()[0]} ({what}).", step=step)


# One compiled loop per integrator and state layout, chosen by the driver (fixed_step_loop), so a
# first run compiles its own integrator's step only: the torque loop's steps compiled into the
# plain loop made every first run compile them (a quarter of a two-link first run's compile time),
# and Euler's step beside RK4's, with the loop inlined into its kernel (a second copy of its whole
# IR, Numba copying an inlined callee's IR block by block), cost a first RK4 run 3 s of CPU
# (docs/performance.md, "Compile time (round 4)"). Inlined, as before: the step into the loop,
# the stage right-hand side into the step (called, they cost 20 % and 140 % of the warm RK4 run).
run_fixed_rk4 = _loop_kernel(_step_rk4, "run_fixed_rk4", "RK4 over the rows q, q̇")
run_fixed_euler = _loop_kernel(_step_euler, "run_fixed_euler", "semi-implicit Euler over the rows q, q̇")
run_fixed_rk4_torque_loop = _loop_kernel(_step_rk4_torque_loop, "run_fixed_rk4_torque_loop",
                                         "RK4 over the rows q, q̇, τ_a")
run_fixed_euler_torque_loop = _loop_kernel(_step_euler_torque_loop, "run_fixed_euler_torque_loop",
                                           "semi-implicit Euler over the rows q, q̇, τ_a")

_TORQUE_LOOP_ROWS = STATE.size


@kernel
def run_fixed(sys_, cfg, k_begin, k_end, n_steps, x, ws, acc, out):
    """:func:`_fixed_step_loop` over the rows q, q̇ (no torque loop: x has 2 rows) with the
    integrator of ``cfg``: for a caller that chooses it at run time (the generic batch)."""
    if x.shape[0] != ST.tau_a:
        raise ValueError("run_fixed integrates q and q̇ only; a state with a torque loop's row needs run_fixed_torque_loop")
    if cfg.integrator == INTEGRATOR_EULER:
        return run_fixed_euler(sys_, cfg, k_begin, k_end, n_steps, x, ws, acc, out)
    return run_fixed_rk4(sys_, cfg, k_begin, k_end, n_steps, x, ws, acc, out)


@kernel
def run_fixed_torque_loop(sys_, cfg, k_begin, k_end, n_steps, x, ws, acc, out):
    """:func:`_fixed_step_loop` over the rows q, q̇, τ_a (a torque loop of finite bandwidth) with
    the integrator of ``cfg``."""
    if x.shape[0] != _TORQUE_LOOP_ROWS:
        raise ValueError("run_fixed_torque_loop needs the rows q, q̇ and the torque loop's τ_a")
    if cfg.integrator == INTEGRATOR_EULER:
        return run_fixed_euler_torque_loop(sys_, cfg, k_begin, k_end, n_steps, x, ws, acc, out)
    return run_fixed_rk4_torque_loop(sys_, cfg, k_begin, k_end, n_steps, x, ws, acc, out)


_LOOPS = {(False, INTEGRATOR_RK4): run_fixed_rk4, (False, INTEGRATOR_EULER): run_fixed_euler,
          (True, INTEGRATOR_RK4): run_fixed_rk4_torque_loop, (True, INTEGRATOR_EULER): run_fixed_euler_torque_loop}
_VARIANTS = {INTEGRATOR_RK4: "rk4", INTEGRATOR_EULER: "euler"}


def loop_forms(system) -> tuple[str, str]:
    """The forms of a run's :class:`~._system.System` that its loop is compiled for: the true
    plant's forward dynamics (``plants._dispatch.forward_form``) and the law block's
    (``_block_law.law_form``: split, or the whole law over the model's terms of its form)."""
    return forward_form(system.plant), law_form(system.law, system.model)


#: threads of one process (experiments._common.run_all) make each loop of forms once: two
#: dispatchers of one loop would each compile it
_FORMS_LOCK = threading.Lock()


@functools.lru_cache(maxsize=None)
def _instant_of_law(law: str):
    """:data:`_instant` (the control instant of the declaration) with its law block of the form
    ``law`` (``_block_law.law_of_form``)."""
    # the generated instant calls each block by the name block_<its name> (.blocks._sequence_source)
    return bound_kernel(_instant.py_func, f"control_instant_{law}", f"The control instant, the law of form {law!r}",
                        compile_with=inlined, block_law=law_of_form(law))


@functools.lru_cache(maxsize=None)
def _loop_of_forms(torque_loop: bool, integrator: int, forward: str, law: str):
    """:func:`_fixed_step_loop` of one integrator and state layout over one plant and law form:
    its step's stages call the plant's forward dynamics of that form only, its control instant
    the law of that form only. Made on first use: own qualified name, own disk cache."""
    slopes = slopes_of_form(forward)[1 if torque_loop else 0]
    rows = STATE.size if torque_loop else 2
    variant = _VARIANTS[integrator] + ("_torque_loop" if torque_loop else "")
    if integrator == INTEGRATOR_RK4:
        step = explicit_step(f"_step_{variant}", RK4_C, RK4_A, RK4_B, RK4_B_DENOMINATOR, rows=rows, slopes=slopes,
                             inline=not torque_loop)
    else:
        step = _semi_implicit_euler(slopes, rows, inline=not torque_loop)
    what = f"{variant} over the plant's forward dynamics {forward!r} and the law {law!r}"
    return bound_kernel(_fixed_step_loop, f"run_fixed_{variant}__{forward}__{law}",
                        f"{_fixed_step_loop.__doc__.splitlines()[0]} ({what}).", step=step, _instant=_instant_of_law(law))


def fixed_step_loop(rows: int, integrator: int | None = None, forms: tuple[str, str] | None = None):
    """The compiled fixed-step loop for a state of ``rows`` rows (:data:`._system.STATE`) and the
    integrator code ``integrator`` (``_kinds``; None: the one that takes it from the Config at run
    time, which compiles both). ``forms`` (:func:`loop_forms` of the run's System; needs the
    integrator): the loop compiled for those forms only, which is what a first run then compiles
    (docs/performance.md, "Compile time (round 5)"); None: the loop of every plant and law, their
    choice made at run time."""
    torque_loop = rows > ST.tau_a
    if integrator is None:
        if forms is not None:
            raise ValueError("a loop compiled for a run's forms needs its integrator")
        return run_fixed_torque_loop if torque_loop else run_fixed
    if forms is None:
        return _LOOPS[torque_loop, integrator]
    with _FORMS_LOCK:
        return _loop_of_forms(torque_loop, integrator, *forms)


# ----------------------------------------------------------------------------------------------
# Adaptive Dormand-Prince 5(4), FSAL, with Hairer's 4th-order dense output (DOPRI5)
# ----------------------------------------------------------------------------------------------

# the tableau: DOPRI5_C, DOPRI5_A, DOPRI5_E, DOPRI5_D of .tableaus


@kernel
def _rhs(sys_, cfg, t, y, dy, ws):
    """Closed-loop ẏ with the law evaluated at (t, y) (continuous time), the torque loop's
    2πf (τ_c − τ_a) included when y has its row. Returns a status."""
    status = _instant_continuous(sys_, cfg, 0, 0, t, y[ST.q], y[ST.dq], ws)
    if status != STATUS_OK:
        return status
    if not _stage_slopes(sys_, t, y, ws.held[HD.tau_in], cfg.lag_rate, dy, ws):
        return STATUS_SINGULAR
    return STATUS_OK


@kernel
def run_dopri5(sys_, cfg, x, ws, acc, out, K, stage, counters):
    """Adaptive DOPRI5 from t0 to t_final; samples (metrics, records) on the grid t0 + j·dt.

    ``K`` is (7, rows of x, n) stage slopes, ``stage`` (4, rows of x, n) scratch states; ``counters`` receives
    [accepted steps, rejected steps, right-hand-side evaluations, samples].
    Returns (status, samples taken).
    """
    rows, n = x.shape[0], x.shape[1]
    m = rows * n
    t0, t_final, grid = cfg.t0, cfg.t_final, cfg.dt
    rtol, atol = cfg.rtol, cfg.atol
    keep = cfg.keep_every
    limit = cfg.divergence_limit
    max_steps = cfg.max_steps
    threshold = cfg.threshold
    n_samples = int(math.floor((t_final - t0) / grid + 1e-9)) + 1
    tau_max = sys_.tau_max
    y_new, ys, r5, yi = stage[0], stage[1], stage[2], stage[3]
    e = ws.tmp[0]
    t = t0
    status = _rhs(sys_, cfg, t, x, K[0], ws)
    if status != STATUS_OK:
        return status, 0
    counters[2] += 1
    # sample 0 at the initial state
    for i in range(n):
        e[i] = x[0, i] - ws.x_law[IN.q_d, i]
    metrics_update(acc, t0, e, ws.held[HD.tau], grid if n_samples > 1 else 0.0, threshold)
    control_update(acc, ws.y_law[OUT.tau], ws.held[HD.tau], tau_max, e, threshold)
    _record(out, 0, t0, x[0], x[1], ws)
    j = 1
    # initial step: a small fraction of the scale of the solution (Hairer's heuristic, simplified)
    d0 = 0.0
    d1 = 0.0
    for a in range(rows):
        for i in range(n):
            sc = atol + rtol * abs(x[a, i])
            d0 += (x[a, i] / sc) ** 2
            d1 += (K[0, a, i] / sc) ** 2
    d0 = math.sqrt(d0 / m)
    d1 = math.sqrt(d1 / m)
    h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h = min(h, t_final - t0)
    steps = 0
    while t < t_final and j < n_samples:
        if steps >= max_steps:
            return STATUS_MAX_STEPS, j
        steps += 1
        h = min(h, t_final - t)
        for st in range(1, 7):
            for a in range(rows):
                for i in range(n):
                    acc_ = x[a, i]
                    for l in range(st):
                        acc_ += h * DOPRI5_A[st, l] * K[l, a, i]
                    ys[a, i] = acc_
            if st == 6:
                for a in range(rows):
                    for i in range(n):
                        y_new[a, i] = ys[a, i]
            status = _rhs(sys_, cfg, t + DOPRI5_C[st] * h, ys, K[st], ws)
            if status != STATUS_OK:
                return status, j
            counters[2] += 1
        err = 0.0
        for a in range(rows):
            for i in range(n):
                ei = 0.0
                for l in range(7):
                    ei += DOPRI5_E[l] * K[l, a, i]
                sc = atol + rtol * max(abs(x[a, i]), abs(y_new[a, i]))
                err += (h * ei / sc) ** 2
        err = math.sqrt(err / m)
        if not math.isfinite(err):
            err = 1e10
        if err <= 1.0:
            counters[0] += 1
            t_new = t + h
            # dense-output coefficients for the step [t, t_new]
            for a in range(rows):
                for i in range(n):
                    acc_ = 0.0
                    for l in range(7):
                        acc_ += DOPRI5_D[l] * K[l, a, i]
                    r5[a, i] = h * acc_
            while j < n_samples:
                tj = t0 + j * grid
                if tj > t_new + 1e-12 * max(1.0, abs(t_new)):
                    break
                th = (tj - t) / h
                th1 = 1.0 - th
                for a in range(rows):
                    for i in range(n):
                        ydiff = y_new[a, i] - x[a, i]
                        bspl = h * K[0, a, i] - ydiff
                        yi[a, i] = x[a, i] + th * (ydiff + th1 * (bspl + th * ((ydiff - h * K[6, a, i] - bspl)
                                                                                + th1 * r5[a, i])))
                status = _instant_continuous(sys_, cfg, 0, 0, tj, yi[0], yi[1], ws)
                if status != STATUS_OK:
                    return status, j
                for i in range(n):
                    e[i] = yi[0, i] - ws.x_law[IN.q_d, i]
                control_update(acc, ws.y_law[OUT.tau], ws.held[HD.tau], tau_max, e, threshold)
                metrics_update(acc, tj, e, ws.held[HD.tau], grid if j + 1 < n_samples else 0.0, threshold)
                if j % keep == 0:
                    _record(out, j // keep, tj, yi[0], yi[1], ws)
                j += 1
            for a in range(rows):
                for i in range(n):
                    x[a, i] = y_new[a, i]
                    K[0, a, i] = K[6, a, i]  # first same as last
            t = t_new
            status = _check_state(x, limit)
            if status != STATUS_OK:
                return status, j
            fac = 0.9 * err ** (-0.2) if err > 0.0 else 5.0
            h = h * min(5.0, max(0.2, fac))
        else:
            counters[1] += 1
            h = h * max(0.2, 0.9 * err ** (-0.2))
        if h < 1e-14 * max(1.0, abs(t)):
            return STATUS_MAX_STEPS, j
    counters[3] = j
    return STATUS_OK, j

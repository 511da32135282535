r"""A structure-of-arrays fast path of the batch engine: 8 runs side by side ("lanes"), for the
two-link arm of eq. (68) under FCFSMC (30-35, 67) or Fixed TSMC (70), fixed step (RK4 or
semi-implicit Euler), exact sensor, ideal actuator, no per-run disturbance scale and no kept
trajectories.

Every quantity of a run is a row of 8 lanes of one table (:data:`._lane_tables.ARM_TABLE`, rows at
declared compile-time offsets) and every step is a loop over the lanes with no calls that stop
LLVM from vectorising it (AVX2/AVX-512 across runs). The engine is built from the loop's
declaration: its control instant is generated from :data:`.blocks.CONTROL_INSTANT` (each block's
lane form, :class:`.blocks.LaneForm`; the law's is controllers.fcfsmc's per-joint kernels,
:mod:`._lane_law`), its integrator step from the tableau (:mod:`._lane_stages`, with the arm's
slopes, plants.two_link_kernel's two_link_accel, as its plant). What is left here is the engine's
own: the sample clock, the metrics (written out over the lanes: see docs/equations.md) and the
lanes' bookkeeping. Two things differ from the generic loop (:mod:`._loop`) and nothing else:

* sin and cos are :func:`._lane_math.sincos`, fdlibm's kernels with a Cody-Waite reduction,
  written so that the lane loop vectorises (libm's are calls LLVM cannot vectorise; Numba's SVML
  path needs an llvmlite this package does not require). They are within one unit in the last
  place of libm's (tests/test_batch.py), so a run's trajectory differs from the generic loop's by
  rounding only.
* the reference q_d(t) and the disturbance τ_d(t) are evaluated once per step for all 8 lanes.

No fastmath (no reassociation, no contraction). An n-joint robot has its own lane engine,
:mod:`._robot_lanes`, built from the same declaration. ``simulate_batch`` uses this path where it
applies (``batch._lanes_do_not_apply``); ``fast=False`` forces the generic one. Agreement with the
generic loop: docs/verify.md.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import _cached
from .._kinds import INTEGRATOR_EULER, STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK, STATUS_SINGULAR
from ..metrics import (ABS_E, CHAT_COUNT, CHAT_PREV, CHAT_SUM, COUNT, CTRL_COUNT, ENERGY_INT, ENERGY_SUM, JUMP,
                       JUMP_T, LAST_T, N_BLOCKS, PREV, SAT, SETTLE, TMAX, TMIN, TV)
from ..plants.two_link_kernel import two_link_accel
from ..signals import signal_eval
from ._lane_math import lane_kernel, sincos
from ._lane_stages import lane_euler, lane_step
from ._lane_tables import ARM, ARM_TABLE, AT, LANE_LAW, LANES, LW, ArmLanes, arm_gains, arm_model, law_scalars
from .blocks import lane_instant
from .tableaus import RK4_A, RK4_B, RK4_B_DENOMINATOR, RK4_C

_lane = lane_kernel
#: the metrics accumulator's first row in the lane table (fxsmc.metrics' layout from there on)
_A = ARM_TABLE.size


@_lane
def _forward(l1, l2, m1, m2, I1, I2, grav, q1, q2, w1, w2, f1, f2):
    """(ok, q̈1, q̈2) of eq. (68) for one lane: plants.two_link_kernel.two_link_accel at :func:`sincos`."""
    s2, c2 = sincos(q2)
    return two_link_accel(l1, l2, m1, m2, I1, I2, grav, sincos(q1)[1], s2, c2, sincos(q1 + q2)[1], w1, w2, f1, f2)


@_lane
def _arm_inputs(ctx, t):
    """The stage's input besides the state: τ_d(t) of both joints (zero without a disturbance)."""
    dist_kind, dist_par, dist = ctx
    if dist_kind != 0:
        signal_eval(dist_kind, dist_par, t, dist[0], dist[1], dist[2])
    return dist[0, 0], dist[0, 1]


@_lane
def _arm_begin(ctx, inp, Z, src, first):
    """Nothing over all lanes at once: the arm's slopes are per lane."""


@_lane
def _arm_slopes(ctx, inp, Z, src, groups, i, l):
    """(q̇1, q̇2, q̈1, q̈2) of lane l at the state in rows src of Z, under the actuator's output
    plus τ_d (``inp``); a mass matrix that is not positive definite clears the lane's ok row."""
    L = LANES
    qa, qb = Z[(src + 0) * L + l], Z[(src + 1) * L + l]
    wa, wb = Z[(src + 2) * L + l], Z[(src + 3) * L + l]
    good, a1, a2 = _forward(Z[(AT.arm + 0) * L + l], Z[(AT.arm + 1) * L + l], Z[(AT.arm + 2) * L + l],
                            Z[(AT.arm + 3) * L + l], Z[(AT.arm + 4) * L + l], Z[(AT.arm + 5) * L + l],
                            Z[(AT.arm + 6) * L + l], qa, qb, wa, wb, Z[(AT.tau_in + 0) * L + l] + inp[0],
                            Z[(AT.tau_in + 1) * L + l] + inp[1])
    Z[AT.ok * L + l] = Z[AT.ok * L + l] if good else 0.0
    return wa, wb, a1, a2


# the arm's state is one group of 4 rows (q1, q2, q̇1, q̇2); the steps are generated from the
# tableaus (._lane_stages), in the fused form, over the kernels above
_step_rk4 = lane_step("_step_rk4", RK4_C, RK4_A, RK4_B, RK4_B_DENOMINATOR, 4, _arm_inputs, _arm_begin, _arm_slopes,
                      one_group=True)
_step_euler = lane_euler("_step_euler", 4, _arm_inputs, _arm_begin, _arm_slopes, one_group=True)
#: the control instant over the lanes, generated from the declaration (.blocks.CONTROL_INSTANT,
#: each block's lane form)
_instant = lane_instant("two-link")


@_cached
@njit(_nrt=False, error_model="numpy", nogil=True)
def _block(arm, first, runs_total, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs, codes,
           done, Z, ref, dist, run_of, alive):
    """Runs first .. first + LANES - 1 (the last lanes repeat the last run past the end); the
    buffers after ``done`` are this block's own (:func:`run_lanes` allocates them: no reference
    counting in the loop, whose inlined kernels pass arrays and tuples of them around)."""
    L = LANES
    n = 2
    size = N_BLOCKS * n
    t0, dt, ctrl_every, thr, limit = cfg.t0, cfg.dt, cfg.ctrl_every, cfg.threshold, cfg.divergence_limit
    n_samples = int(math.floor((cfg.t_final - cfg.t0) / cfg.dt + 1e-9)) + 1
    n_steps = n_samples - 1
    euler = cfg.integrator == INTEGRATOR_EULER
    width = accs.shape[1]
    for l in range(L):
        r = min(first + l, runs_total - 1)
        run_of[l] = r
        alive[l] = first + l < runs_total
        for j in range(arm.shape[1]):
            Z[(AT.arm + j) * L + l] = arm[r, j]
        Z[(AT.x + 0) * L + l] = x0[r, 0, 0]
        Z[(AT.x + 1) * L + l] = x0[r, 0, 1]
        Z[(AT.x + 2) * L + l] = x0[r, 1, 0]
        Z[(AT.x + 3) * L + l] = x0[r, 1, 1]
        Z[AT.ok * L + l] = 1.0
        for j in range(width):
            Z[(_A + j) * L + l] = accs[r, j]
    tm1, tm2 = tau_max[0], tau_max[1]
    # the law's data as named tuples (registers): loads from arrays inside the lane loop would
    # need alias checks against the stores into Z
    ctx = ArmLanes(Z, ref, ref_kind, ref_par, nom, lp, G, tau_max, lp.half > 0.0, lp.fcfsm > 0.0)
    to_control = 0
    instant = n_steps - n_steps  # 0 as an int64: a literal 0 would type the instant for Literal[int](0) too
    for k in range(n_samples):
        t = t0 + k * dt
        if to_control == 0:
            to_control = ctrl_every
            status = _instant(ctx, k, instant, t)
            instant += 1
            if status != STATUS_OK:
                for l in range(L):
                    if alive[l]:
                        _finish(Z, accs, codes, done, run_of, alive, l, status, k)
                return
            for l in range(L):  # a lane a block stopped ends before the metrics see the instant
                if alive[l] and Z[AT.stop * L + l] != 0.0:
                    _finish(Z, accs, codes, done, run_of, alive, l, int(Z[AT.stop * L + l]), k)
                Z[AT.stop * L + l] = 0.0
            qd1, qd2 = ref[0, 0], ref[0, 1]
            first_ctrl = Z[(_A + size + CTRL_COUNT) * L] == 0.0
            for l in range(L):
                q1, q2 = Z[(AT.x + 0) * L + l], Z[(AT.x + 1) * L + l]
                c1, c2 = Z[(AT.cmd + 0) * L + l], Z[(AT.cmd + 1) * L + l]
                h1, h2 = Z[(AT.tau + 0) * L + l], Z[(AT.tau + 1) * L + l]
                # metrics.control_update
                for i in range(n):
                    e = (q1 - qd1) if i == 0 else (q2 - qd2)
                    tau = h1 if i == 0 else h2
                    c = c1 if i == 0 else c2
                    tmax_i = tm1 if i == 0 else tm2
                    Z[(_A + SAT * n + i) * L + l] += 1.0 if abs(c) >= tmax_i else 0.0
                    settled = abs(e) < thr
                    cs = Z[(_A + CHAT_SUM * n + i) * L + l]
                    cc = Z[(_A + CHAT_COUNT * n + i) * L + l]
                    cp = Z[(_A + CHAT_PREV * n + i) * L + l]
                    Z[(_A + CHAT_SUM * n + i) * L + l] = (cs if first_ctrl else cs + abs(tau - cp)) if settled else 0.0
                    Z[(_A + CHAT_COUNT * n + i) * L + l] = (cc if first_ctrl else cc + 1.0) if settled else 0.0
                    Z[(_A + CHAT_PREV * n + i) * L + l] = tau
                Z[(_A + size + CTRL_COUNT) * L + l] += 1.0
        # metrics.metrics_update
        first_sample = Z[(_A + size + COUNT) * L] == 0.0
        dt_next = dt if k < n_steps else 0.0
        for l in range(L):
            sq = 0.0
            for i in range(n):
                e = Z[(AT.x + i) * L + l] - ref[0, i]
                st = Z[(_A + SETTLE * n + i) * L + l]
                Z[(_A + SETTLE * n + i) * L + l] = (t if math.isnan(st) else st) if abs(e) < thr else np.nan
                ti = Z[(AT.tau + i) * L + l]
                Z[(_A + TMIN * n + i) * L + l] = min(Z[(_A + TMIN * n + i) * L + l], ti)
                Z[(_A + TMAX * n + i) * L + l] = max(Z[(_A + TMAX * n + i) * L + l], ti)
                Z[(_A + ABS_E * n + i) * L + l] += abs(e)
                jump = abs(ti - Z[(_A + PREV * n + i) * L + l])
                tv = Z[(_A + TV * n + i) * L + l]
                Z[(_A + TV * n + i) * L + l] = tv if first_sample else tv + jump
                jm = Z[(_A + JUMP * n + i) * L + l]
                bigger = (not first_sample) and jump > jm
                Z[(_A + JUMP * n + i) * L + l] = jump if bigger else jm
                Z[(_A + JUMP_T * n + i) * L + l] = t if bigger else Z[(_A + JUMP_T * n + i) * L + l]
                Z[(_A + PREV * n + i) * L + l] = ti
                sq += ti * ti
            Z[(_A + size + ENERGY_SUM) * L + l] += sq
            Z[(_A + size + ENERGY_INT) * L + l] += sq * dt_next
            Z[(_A + size + COUNT) * L + l] += 1.0
            Z[(_A + size + LAST_T) * L + l] = t
        to_control -= 1
        if k == n_steps:
            for l in range(L):
                if alive[l]:
                    _finish(Z, accs, codes, done, run_of, alive, l, STATUS_OK, k + 1)
            return
        # integrate with the held torque (plus the disturbance at each stage)
        if euler:
            _step_euler((dist_kind, dist_par, dist), Z, AT.x, Z, AT.stage, Z, AT.k, 1, t, dt)
        else:
            _step_rk4((dist_kind, dist_par, dist), Z, AT.x, Z, AT.stage, Z, AT.k, 1, t, dt)
        for l in range(L):
            if alive[l]:
                if Z[AT.ok * L + l] == 0.0:
                    _finish(Z, accs, codes, done, run_of, alive, l, STATUS_SINGULAR, k + 1)
                else:
                    code = lane_state_status(Z, AT.x, 4, l, limit)
                    if code != STATUS_OK:
                        _finish(Z, accs, codes, done, run_of, alive, l, code, k + 1)
            if not alive[l]:  # keep a finished lane finite and cheap: park it at rest
                for j in range(4):
                    Z[(AT.x + j) * L + l] = 0.0
                Z[AT.ok * L + l] = 1.0


@_lane
def lane_state_status(Z, first, count, l, limit):
    """:func:`._loop._check_state` for lane ``l`` of a lane table: rows first .. first + count - 1
    (q, then q̇) finite and inside the divergence limit."""
    for j in range(count):
        v = Z[(first + j) * LANES + l]
        if not math.isfinite(v):
            return STATUS_NONFINITE
        if abs(v) > limit:
            return STATUS_LIMIT
    return STATUS_OK


@_cached
@njit(_nrt=False, error_model="numpy")
def _finish(Z, accs, codes, done, run_of, alive, l, code, k):
    r = run_of[l]
    for j in range(accs.shape[1]):
        accs[r, j] = Z[(_A + j) * LANES + l]
    codes[r] = code
    done[r] = k
    alive[l] = False


@_cached
@njit(parallel=True, nogil=True, error_model="numpy")
def run_lanes(arm, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs, codes, done):
    """Every run of a batch, LANES at a time, blocks in parallel."""
    runs = x0.shape[0]
    blocks = (runs + LANES - 1) // LANES
    width = accs.shape[1]
    for b in prange(blocks):
        _block(arm, b * LANES, runs, nom, lp, G, ref_kind, ref_par, dist_kind, dist_par, tau_max, cfg, x0, accs, codes,
               done, np.zeros((_A + width) * LANES), np.zeros((3, 2)), np.zeros((3, 2)), np.empty(LANES, dtype=np.int64),
               np.ones(LANES, dtype=np.bool_))


__all__ = ["run_lanes", "sincos", "lane_state_status", "LANES", "ARM", "LANE_LAW", "LW", "law_scalars", "arm_gains",
           "arm_model"]

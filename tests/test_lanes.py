"""The lane engines' integrator (fxsmc.simulation._lane_stages): a tableau's fused lane step is
bitwise the generic loop's step (fxsmc.simulation._stages) on every lane."""

from collections import namedtuple

import numpy as np
import pytest
from numba import njit

from fxsmc.simulation import _loop, _stages, tableaus
from fxsmc.simulation._lane_stages import LANES, lane_euler, lane_step

N = 3  # joints: three groups of rows (q_i, q̇_i)
WS = namedtuple("WS", "K stage")


@njit(_nrt=False, inline="always")
def accel(q, v, tau, t):
    """A nonlinear, time-varying test plant: q̈ = τ - 2 q - 0.3 q̇ + 0.1 q³ + 0.5 t²."""
    return tau - 2.0 * q - 0.3 * v + 0.1 * q * q * q + 0.5 * t * t


@njit(_nrt=False, inline="always")
def generic_slopes(sys_, t, xs, tau_in, lag, k_out, ws):
    for i in range(xs.shape[1]):
        k_out[0, i] = xs[1, i]
        k_out[1, i] = accel(xs[0, i], xs[1, i], tau_in[i], t)
    return True


@njit(_nrt=False, inline="always")
def lane_inputs(ctx, t):
    return t


@njit(_nrt=False, inline="always")
def lane_begin(ctx, inp, src, so, first):
    pass


@njit(_nrt=False, inline="always")
def lane_slopes(ctx, inp, src, so, groups, i, l):
    q, v = src[(so + i) * LANES + l], src[(so + groups + i) * LANES + l]
    return v, accel(q, v, ctx[i * LANES + l], inp)


# Kutta's third-order method has a stage with two nonzero coefficients (and a negative one), Heun's
# third-order method a zero weight: the generator must keep both as the generic step does
KUTTA3 = ([0.0, 0.5, 1.0], [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [-1.0, 2.0, 0.0]], [1.0, 4.0, 1.0], 6.0)
HEUN3 = ([0.0, 1.0 / 3.0, 2.0 / 3.0], [[0.0, 0.0, 0.0], [1.0 / 3.0, 0.0, 0.0], [0.0, 2.0 / 3.0, 0.0]],
         [1.0, 0.0, 3.0], 4.0)
RK4 = (tableaus.RK4_C, tableaus.RK4_A, tableaus.RK4_B, tableaus.RK4_B_DENOMINATOR)


def _runner(step):
    @njit(_nrt=False)
    def run(ctx, T, xo, so, ko, groups, t0, dt, steps):
        for k in range(steps):
            step(ctx, T, xo, T, so, T, ko, groups, t0 + k * dt, dt)
    return run


def _starts():
    rng = np.random.default_rng(4)
    return rng.uniform(-1.5, 1.5, (LANES, 2, N)), rng.uniform(-3.0, 3.0, (LANES, N))


@njit(_nrt=False, inline="always")
def lane_slopes_one_group(ctx, inp, src, so, groups, i, l):
    """Every joint in one group of 2 N rows (as the two-link lanes have it): q_1..q_N, q̇_1..q̇_N."""
    return (src[(so + 3) * LANES + l], src[(so + 4) * LANES + l], src[(so + 5) * LANES + l],
            accel(src[(so + 0) * LANES + l], src[(so + 3) * LANES + l], ctx[0 * LANES + l], inp),
            accel(src[(so + 1) * LANES + l], src[(so + 4) * LANES + l], ctx[1 * LANES + l], inp),
            accel(src[(so + 2) * LANES + l], src[(so + 5) * LANES + l], ctx[2 * LANES + l], inp))


@pytest.mark.parametrize("one_group", [False, True], ids=["groups", "one-group"])
@pytest.mark.parametrize("name, tableau", [("rk4", RK4), ("kutta3", KUTTA3), ("heun3", HEUN3), ("euler", None)])
def test_a_tableaus_lane_step_is_the_generic_step_bitwise(name, tableau, one_group):
    """Per lane, the generated lane step (rows in N groups of 2, or one group of 2 N at constant
    offsets) gives exactly the generic loop's step of the same tableau and right-hand side."""
    x0, tau = _starts()
    width, slopes = (2 * N, lane_slopes_one_group) if one_group else (2, lane_slopes)
    if tableau is None:
        lane = lane_euler("lane_euler", width, lane_inputs, lane_begin, slopes, one_group=one_group)
        generic = _loop._semi_implicit_euler(generic_slopes, 2, inline=False)
        stages = 1
    else:
        C, A, B, Bd = (np.asarray(a, dtype=float) for a in tableau)
        lane = lane_step("lane_" + name, C, A, B, float(Bd), width, lane_inputs, lane_begin, slopes,
                         one_group=one_group)
        generic = _stages.explicit_step("generic_" + name, C, A, B, float(Bd), 2, generic_slopes, inline=False)
        stages = len(C)
    _assert_lanes_are_the_generic_step(name, lane, generic, stages, np.ascontiguousarray(tau.T).reshape(-1), x0, tau)


def _assert_lanes_are_the_generic_step(name, lane, generic, stages, ctx, x0, tau):
    """50 steps of ``lane`` over one lane table against ``generic`` on each lane: bitwise."""
    # one lane table: the state at row 0, the stage state after it, the slopes after that (offsets
    # that are not zero, so a wrong row shows)
    xo, so, ko = 1, 1 + 2 * N, 1 + 4 * N
    T = np.full((ko + stages * 2 * N) * LANES, np.nan)
    T[xo * LANES:(xo + 2 * N) * LANES] = x0.transpose(1, 2, 0).reshape(-1)  # row r * N + i, lane l
    dt, steps, t0 = 0.01, 50, 0.3
    _runner(lane)(ctx, T, xo, so, ko, N, t0, dt, steps)
    got = T[xo * LANES:(xo + 2 * N) * LANES].reshape(2, N, LANES).transpose(2, 0, 1)
    run_generic = _generic_runner(generic)
    for l in range(LANES):
        x = x0[l].copy()
        ws = WS(np.zeros((max(stages, 1), 2, N)), np.zeros((2, N)))
        run_generic(x, tau[l], ws, t0, dt, steps)
        assert np.array_equal(got[l], x), (name, l)
    assert np.all(np.isfinite(got)) and not np.array_equal(got, x0)  # it moved, and nothing read a NaN row


@njit(_nrt=False, inline="always")
def rows_begin(ctx, inp, src, so, first):
    """The rows form's plant: every lane's slopes (q̇_i, q̈_i) into the rows of ctx's table D."""
    tau, D = ctx
    for i in range(N):
        for l in range(LANES):
            q, v = src[(so + i) * LANES + l], src[(so + N + i) * LANES + l]
            D[i * LANES + l] = v
            D[(N + i) * LANES + l] = accel(q, v, tau[i * LANES + l], inp)


@njit(_nrt=False, inline="always")
def rows_slopes(ctx, inp, src, so, groups):
    D = ctx[1]
    return D[:groups * LANES], D[groups * LANES:2 * groups * LANES]


@pytest.mark.parametrize("name, tableau", [("rk4", RK4), ("kutta3", KUTTA3), ("heun3", HEUN3), ("euler", None)])
def test_the_rows_form_is_the_generic_step_bitwise(name, tableau):
    """The rows form of the lane step (the robot lanes': slopes left in rows by the plant, loops over
    row views) gives exactly the generic loop's step of the same tableau on every lane."""
    from fxsmc.simulation._lane_stages import lane_euler_rows, lane_step_rows

    x0, tau = _starts()
    if tableau is None:
        lane = lane_euler_rows("rows_euler", 2, lane_inputs, rows_begin, rows_slopes)
        generic = _loop._semi_implicit_euler(generic_slopes, 2, inline=False)
        stages = 1
    else:
        C, A, B, Bd = (np.asarray(a, dtype=float) for a in tableau)
        lane = lane_step_rows("rows_" + name, C, A, B, float(Bd), 2, lane_inputs, rows_begin, rows_slopes)
        generic = _stages.explicit_step("generic_" + name, C, A, B, float(Bd), 2, generic_slopes, inline=False)
        stages = len(C)
    ctx = (np.ascontiguousarray(tau.T).reshape(-1), np.full(2 * N * LANES, np.nan))  # τ and the slopes' rows
    _assert_lanes_are_the_generic_step(name, lane, generic, stages, ctx, x0, tau)


def test_the_rows_form_loops_over_row_views():
    """One loop per stage that copies the slopes and one that forms the stage state, each over the
    rows' views (the index m, no lane loop at run-time offsets), the zero coefficients left out."""
    from fxsmc.simulation._lane_stages import lane_step_rows_source

    C, A, B, Bd = (np.asarray(a, dtype=float) for a in KUTTA3)
    text = lane_step_rows_source("s", C, A, B, float(Bd), 2)
    assert text.count("for m in range(N)") == 2 * 2 + 1 and "for l in" not in text
    assert "(-1.0 * dt)" in text and "(2.0 * dt)" in text and "(0.0 * dt)" not in text
    assert text.count("stage_inputs(ctx") == 3


def _generic_runner(step):
    @njit(_nrt=False)
    def run(x, tau, ws, t0, dt, steps):
        for k in range(steps):
            step(None, t0 + k * dt, dt, x, tau, 0.0, ws)
    return run


def test_the_fused_step_has_one_lane_loop_per_stage_and_no_zero_coefficient():
    from fxsmc.simulation._lane_stages import lane_step_source

    C, A, B, Bd = (np.asarray(a, dtype=float) for a in KUTTA3)
    text = lane_step_source("s", C, A, B, float(Bd), 2)
    assert text.count("for l in range(LANES)") == 3
    assert "(-1.0 * dt)" in text and "(2.0 * dt)" in text and "(0.0 * dt)" not in text
    assert text.count("stage_inputs(ctx") == 3  # three distinct nodes
    rk4 = lane_step_source("s", *RK4[:3], float(RK4[3]), 4)
    assert rk4.count("stage_inputs(ctx") == 3  # stages 1 and 2 share the node 1/2

"""Robot batches in SIMD lanes (simulation._robot_lanes, plants.straight_lanes) against the generic
loop: the same starts give the same metrics to rounding, and the fall-back rules name their reason."""

import dataclasses

import numpy as np
import pytest

from fxsmc import FixedTSMC, ParameterError, simulate_batch
from fxsmc.scenario import load
from fxsmc.simulation.sensors import Sensor


@pytest.fixture(scope="module")
def panda():
    sc = load("examples/panda_fcfsmc.toml")
    return sc.plant, sc.controller, sc.reference


def starts(runs, seed=3):
    rng = np.random.default_rng(seed)
    q0 = np.array([0.2, -0.45, 0.1, -2.0, -0.2, 2.15, 0.7])
    return q0 + rng.uniform(-0.3, 0.3, (runs, 7)), rng.uniform(-0.5, 0.5, (runs, 7))


def test_lane_kernels_equal_the_scalar_straight_line_kernels(panda):
    """The lane printer and the scalar printer of the same graphs: ABA (its model-only values from
    its setup kernel), the terms and RNEA agree to a few ulps (libm's sin/cos against the lanes'
    sincos), the pivot flag stays set on a regular arm."""
    from fxsmc.plants.straight_kernels import straight_kernels
    from fxsmc.plants.straight_lanes import FORWARD_TABLE, LANES, TERMS_TABLE, lane_kernels, table_rows

    robot = panda[0]
    par, n = robot.params(), robot.n
    lanes, scalar = lane_kernels(par), straight_kernels(par)
    ft = dict(zip(FORWARD_TABLE.names, table_rows("forward", par.size, n, lanes.pre("forward"))))
    assert 0 < lanes.pre("forward") < ft["pre"]
    tt = dict(zip(TERMS_TABLE.names, table_rows("terms", par.size, n)))
    q, dq = starts(LANES, seed=5)
    f = np.random.default_rng(6).uniform(-20, 20, (LANES, n))
    Zf, Zt = np.zeros((ft["size"], LANES)), np.zeros((tt["size"], LANES))
    for Z, rows in ((Zf, ft), (Zt, tt)):
        Z[:par.size] = par[:, None]
        Z[rows["q"]:rows["q"] + n], Z[rows["dq"]:rows["dq"] + n] = q.T, dq.T
    Zf[ft["f"]:ft["f"] + n], Zf[ft["ok"]] = f.T, 1.0
    ddqs = np.random.default_rng(7).uniform(-5, 5, (LANES, n))
    Zt[tt["ddq"]:tt["ddq"] + n] = ddqs.T
    lanes.module.forward_setup(Zf.reshape(-1))
    lanes.module.forward(Zf.reshape(-1))
    lanes.module.terms(Zt.reshape(-1))
    lanes.module.inverse(Zt.reshape(-1))
    ddq, M, cq, g, work = np.zeros(n), np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(1)
    tau = np.zeros(n)
    for l in range(LANES):
        assert scalar.forward(par, q[l], dq[l], f[l], ddq, work)
        np.testing.assert_allclose(Zf[ft["ddq"]:ft["ddq"] + n, l], ddq, rtol=1e-12, atol=1e-12)
        scalar.terms(par, q[l], dq[l], M, cq, g, work)
        np.testing.assert_allclose(Zt[tt["M"]:tt["M"] + n * n, l], M.ravel(), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(Zt[tt["cq"]:tt["cq"] + n, l], cq, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(Zt[tt["g"]:tt["g"] + n, l], g, rtol=1e-13, atol=1e-13)
        scalar.inverse(par, q[l], dq[l], ddqs[l], tau, work)
        np.testing.assert_allclose(Zt[tt["tau"]:tt["tau"] + n, l], tau, rtol=1e-12, atol=1e-12)
    assert np.all(Zf[ft["ok"]] == 1.0)


# ABA (lanes) against CRBA + Cholesky (generic loop), and sincos against libm: differences at
# rounding level, which the closed loop (a boundary layer of high gain, s0 = 0.05) amplifies
# like any rounding: the yardstick is the generic loop's own change when every start moves by one
# part in 1e15 (measured: torque extremes and total variation about 1e-7 relative either way,
# MAE 2e-12). The lanes must stay within 10 times that. Fixed TSMC under saturation (the third
# case) is chaotic on the Panda, its yardstick large (a start moved by 1e-15 changes the total
# variation by 15 %): that case checks the code path (saturation, control period, eq. 70), not
# the digits.
ROBOT_CASES = [
    (None, dict(dt=1e-4)),
    (dict(M0="scalar", p=0.6, q=1.4, s0=0.05), dict(dt=1e-4, integrator="euler")),
    ("fixed-tsmc", dict(dt=1e-4, torque_limit=80.0, control_period=5e-4)),
]


@pytest.mark.parametrize("change, kw", ROBOT_CASES)
def test_robot_lane_path_agrees_with_the_generic_loop(panda, change, kw):
    robot, law, ref = panda
    if change == "fixed-tsmc":
        v = law.parameter_values()
        law = FixedTSMC(model=law.model, p=0.7, delta1=0.05, b0=v["b0"], b2=v["b2"], m1=law.m1, m2=law.m2, s0=0.05)
    elif change:
        law = dataclasses.replace(law, **change)
    q0s, dq0s = starts(17)  # two full lane groups and a partial one
    pars = np.stack([dataclasses.replace(robot, payload_mass=m).params() for m in np.linspace(0.0, 3.0, 17)])
    run = dict(q0s=q0s, dq0s=dq0s, plant_params=pars, t_final=0.15, settling_threshold=2e-2, **kw)
    g = simulate_batch(robot, law, ref, fast=False, **run)
    f = simulate_batch(robot, law, ref, threads=1, **run)
    f2 = simulate_batch(robot, law, ref, threads=2, chunk=9, **run)
    assert f.info["path"] == "lanes" and g.info["path"] == "generic"
    for name in ("settling_time", "torque_min", "torque_max", "total_variation", "mae", "energy_sum", "chattering"):
        assert np.array_equal(getattr(f, name), getattr(f2, name), equal_nan=True), name  # threads: bitwise
    assert list(f.status) == list(g.status) == ["ok"] * 17
    assert np.array_equal(f.settling_time, g.settling_time, equal_nan=True)
    assert np.isfinite(f.settling_time).any()  # some joints settle: the comparison has teeth
    nudged = simulate_batch(robot, law, ref, fast=False, **dict(run, q0s=q0s * (1.0 + 1e-15)))
    for name in ("torque_min", "torque_max", "max_torque_jump", "total_variation", "mae", "energy_sum",
                 "energy_integral", "chattering", "saturated_fraction"):
        lanes, generic, yardstick = getattr(f, name), getattr(g, name), getattr(nudged, name)
        finite = np.isfinite(generic)
        assert np.array_equal(finite, np.isfinite(lanes)), name
        allowed = 10.0 * np.max(np.abs(yardstick - generic)[finite]) + 1e-12 * np.max(np.abs(generic[finite]))
        assert np.max(np.abs(lanes - generic)[finite]) <= allowed, name


def test_robot_lanes_stop_a_diverging_lane_like_the_generic_loop(panda):
    robot, law, ref = panda
    q0s, dq0s = starts(9)
    dq0s[4, 2] = 1e7  # beyond the divergence limit after one step
    g = simulate_batch(robot, law, ref, q0s=q0s, dq0s=dq0s, t_final=0.01, dt=1e-4, fast=False)
    f = simulate_batch(robot, law, ref, q0s=q0s, dq0s=dq0s, t_final=0.01, dt=1e-4)
    assert f.info["path"] == "lanes"
    assert list(f.status) == list(g.status) == ["ok"] * 4 + ["diverged"] + ["ok"] * 4
    assert f.message[4] == g.message[4]
    np.testing.assert_allclose(f.mae, g.mae, rtol=1e-10)


def test_robot_lane_fall_backs_name_their_reason(panda):
    robot, law, ref = panda
    q0s = starts(2)[0]
    rough = dataclasses.replace(robot, friction_coulomb=0.5)
    b = simulate_batch(rough, law, ref, q0s=q0s, t_final=0.002, dt=1e-4)
    assert b.info["path"] == "generic"
    with pytest.raises(ParameterError, match="Coulomb friction"):
        simulate_batch(rough, law, ref, q0s=q0s, t_final=0.002, dt=1e-4, fast=True)
    with pytest.raises(ParameterError, match="the robot's dynamics are not"):
        simulate_batch(dataclasses.replace(robot, dynamics="generic"), law, ref, q0s=q0s, t_final=0.002, dt=1e-4,
                       fast=True)
    with pytest.raises(ParameterError, match="the sensor is not exact"):
        simulate_batch(robot, law, ref, q0s=q0s, t_final=0.002, dt=1e-4, sensor=Sensor(encoder_bits=16), fast=True)


@pytest.mark.parametrize("a", [1.2, 1.01, 1.5, 2.5, 3.0, 0.5, 0.7, -0.5])
def test_lane_pow_is_within_an_ulp_of_libm(a):
    """The robot lanes' vectorisable |x|^a (simulation._lane_math.lane_pow) against libm's pow over
    what the reaching term -K0 sig^r(s) can see: |s| from the subnormals to the overflow threshold,
    both signs, and the special values (0, inf, NaN) exactly libm's."""
    from numba import njit

    from fxsmc.functions import _sig
    from fxsmc.simulation._lane_math import lane_pow, lane_sig

    @njit(error_model="numpy")
    def both(x, a, out, sig, ref_sig):
        for i in range(x.size):
            out[i] = lane_pow(abs(x[i]), a)
            sig[i] = lane_sig(x[i], a)
            ref_sig[i] = _sig(x[i], a)

    rng = np.random.default_rng(7)
    mag = np.concatenate([10.0 ** rng.uniform(-320, 308.2, 40000), rng.uniform(0.0, 3.0, 20000),
                          [5e-324, 1e-310, 2.2250738585072014e-308, 1.0, 2.0, 0.5, 1.7976931348623157e308]])
    x = np.concatenate([mag, -mag, [0.0, -0.0, np.inf, -np.inf, np.nan]])
    out, sig, ref_sig = np.empty_like(x), np.empty_like(x), np.empty_like(x)
    both(x, a, out, sig, ref_sig)
    with np.errstate(all="ignore"):
        ref = np.power(np.abs(x), a)
    nonzero = np.isfinite(ref) & (ref > 0.0)
    assert nonzero.sum() > 50000  # the comparison covers results from subnormal to huge
    ulps = np.abs(out[nonzero] - ref[nonzero]) / np.spacing(ref[nonzero])
    assert ulps.max() <= 1.0
    special = ~nonzero  # 0, underflow to 0, overflow to inf, inf, NaN: exactly libm's
    assert np.array_equal(out[special], ref[special], equal_nan=True)
    # sig^a: the sign of x, 0 at x = 0 (functions._sig's convention), within two ulps of
    # functions._sig (whose square-root paths at a = 0.5, 1.5 are within an ulp themselves)
    finite = np.isfinite(ref_sig) & (ref_sig != 0.0)
    assert np.array_equal(np.sign(sig[finite]), np.sign(x[finite]))
    assert np.max(np.abs(sig[finite] - ref_sig[finite]) / np.spacing(np.abs(ref_sig[finite]))) <= 2.0
    assert sig[x.size - 5] == 0.0 and sig[x.size - 4] == 0.0


@pytest.mark.parametrize("m0", ["nominal", "scalar"])
def test_robot_lane_law_equals_the_whole_law(panda, m0):
    """The robot lanes' law block (simulation._lane_law.robot_law) on 8 lanes of states against the
    law's own whole kernel (controllers.fcfsmc, M0 formed by CRBA) lane by lane: with the full
    nominal model the lanes take τ0 + τ1 from one RNEA at q̈_d - v (M0 not formed), with eq.
    (41)'s scalar M0 from the terms kernel; both to 1e-12 of the torque."""
    import warnings

    from numba import njit
    from numba.core.errors import NumbaExperimentalFeatureWarning

    from fxsmc.plants.straight_lanes import LANES, TERMS_TABLE, lane_kernels, table_rows
    from fxsmc.simulation._lane_law import LAW_BLOCKS, robot_law
    from fxsmc.simulation._lane_tables import RobotLanes, law_scalars

    robot, law, _ = panda
    law = dataclasses.replace(law, M0=m0)
    n, nominal = robot.n, law.model.params()
    lp = law_scalars(law)
    gains = law.gain_values()
    G = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(gains[k], dtype=float), (n,)) for k in
                                       ("K0", "K1", "K2")]))
    kernels = lane_kernels(nominal)
    tt = table_rows("terms", nominal.size, n)
    rows = dict(zip(TERMS_TABLE.names, tt))
    q, dq = starts(LANES, seed=11)
    rng = np.random.default_rng(12)
    ref = np.stack([q[0] + rng.uniform(-0.2, 0.2, n), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n)])
    Zt = np.zeros((rows["size"], LANES))
    Zt[:nominal.size] = nominal[:, None]
    Zt[rows["q"]:rows["q"] + n], Zt[rows["dq"]:rows["dq"] + n] = q.T, dq.T
    X = np.concatenate([q.T, dq.T]).reshape(-1)
    CMD = np.zeros(n * LANES)
    ctx = RobotLanes(X, Zt.reshape(-1), tt, kernels.law_kernel(m0 == "scalar"), ref, 0, np.zeros(1), lp, G,
                     lp.M0_scalar, lp.half > 0.0, lp.fcfsm > 0.0, np.zeros(LAW_BLOCKS * n * LANES), np.zeros(4 * LANES),
                     CMD, np.zeros(n * LANES), np.zeros(n * LANES), np.full(n, np.inf), np.zeros(LANES))

    @njit
    def block(ctx):
        return robot_law(ctx, 0, 0, 0.0)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
        assert block(ctx) == 0
    rt = law.realtime()
    tau = CMD.reshape(n, LANES)
    for l in range(LANES):
        whole = rt(0.0, q[l], dq[l], ref[0], ref[1], ref[2])
        assert np.abs(whole).max() > 1.0  # the law acts
        assert np.max(np.abs(tau[:, l] - whole)) < 1e-12 * np.abs(whole).max()


def test_lane_metrics_are_the_per_lane_metrics_bitwise():
    """The robot lanes' metrics over a lane table (_metrics_lanes, _control_lanes: the updates as
    selects) are fxsmc.metrics.metrics_update and control_update run lane by lane, bit for bit:
    settling and unsettling, torque jumps, saturation, chattering, a NaN error."""
    from fxsmc.metrics import control_update, metrics_update, new_accumulator
    from fxsmc.simulation._lane_tables import LANES as L
    from fxsmc.simulation._robot_lanes import _control_lanes, _metrics_lanes

    n, thr, dt = 3, 0.05, 1e-3
    rng = np.random.default_rng(7)
    tau_max = np.array([2.0, np.inf, 1.5])
    accs = [new_accumulator(n) for _ in range(L)]
    AC = np.ascontiguousarray(np.stack(accs).T).reshape(-1)  # entry j of lane l at j * L + l
    X, HELD, CMD, QD, SQ = np.zeros(2 * n * L), np.zeros(n * L), np.zeros(n * L), np.zeros(n * L), np.zeros(L)
    for k in range(60):
        t = k * dt
        qd = rng.normal(size=n)
        q = qd[:, None] + rng.choice([0.01, 0.2], size=(n, L)) * rng.normal(size=(n, L))  # in and out of the band
        if k == 41:
            q[1, 5] = np.nan
        tau = np.round(rng.normal(scale=2.0, size=(n, L)), 1)  # repeats: some jumps are equal or zero
        X[:n * L], HELD[:], QD[:] = q.reshape(-1), tau.reshape(-1), np.repeat(qd, L)
        if k % 3 == 0:  # a control instant
            cmd = tau + rng.normal(scale=0.5, size=(n, L))
            CMD[:] = cmd.reshape(-1)
            _control_lanes(AC, X, CMD, HELD, QD, tau_max, n, thr)
            for l in range(L):
                control_update(accs[l], cmd[:, l].copy(), tau[:, l].copy(), tau_max, q[:, l] - qd, thr)
        dt_next = dt if k < 59 else 0.0
        _metrics_lanes(AC, X, HELD, QD, SQ, n, t, dt_next, thr)
        for l in range(L):
            metrics_update(accs[l], t, q[:, l] - qd, tau[:, l].copy(), dt_next, thr)
    lanes = AC.reshape(-1, L).T
    for l in range(L):
        assert np.array_equal(lanes[l], accs[l], equal_nan=True), l
    from fxsmc.metrics import CHAT_COUNT, SAT, SETTLE

    block = lambda b: np.stack([a[b * n:(b + 1) * n] for a in accs])  # noqa: E731
    settle = block(SETTLE)
    assert np.isfinite(settle).any() and np.isnan(settle).any()  # joints settled at the end and not
    assert block(SAT).any() and block(CHAT_COUNT).any()  # saturated instants, chattering counted

"""The exported C never returns a non-finite torque: every law (from the emitter registry), both
precisions, the two-link arm and a URDF arm with a prismatic joint, with and without
``torque_limit``, on 10^5 random inputs each, huge (±1e308), infinite, NaN and singular ones
among them; the return code says which safe torque was written (docs/export-c.md)."""

from __future__ import annotations

import ctypes
import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from fxsmc.export import render
from fxsmc.export.law_file import ERROR_CODES
from fxsmc.export.laws_c import EMITTERS
from fxsmc.scenario import build

from _c_build import FLOAT_FLAGS, compile_c, needs_cc

LAWS = sorted(cls.name for cls in EMITTERS)  # a new law with an emitter is picked up here unasked
PRECISIONS = ("double", "float")
INPUTS = 100_000
OK, NONFINITE_Q, NONFINITE_INPUT, NONFINITE_TORQUE, NONFINITE_GRAVITY = (
    ERROR_CODES[k] for k in ("OK", "E_NONFINITE_Q", "E_NONFINITE_INPUT", "E_NONFINITE_TORQUE", "E_NONFINITE_GRAVITY"))

#: a 3-joint arm: revolute, prismatic (its G0 grows with q2 without bound), unaligned revolute
SLIDER_URDF = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.1 0 0.2"/><mass value="2.0"/>
    <inertia ixx="0.02" iyy="0.03" izz="0.01" ixy="0.001" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0.05 0"/><mass value="1.5"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0.002" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.1 0 -0.05"/><mass value="0.8"/>
    <inertia ixx="0.004" iyy="0.005" izz="0.003" ixy="0" ixz="0" iyz="0.0005"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="100" velocity="3"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0.2" rpy="0 0.4 0"/>
    <axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="100" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.2 0 0.1" rpy="1.0 0.3 -0.5"/>
    <axis xyz="0 0.6 0.8"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
</robot>
"""
#: gains valid for any n (PD + gravity's defaults have two entries)
ANY_N = {"pd-gravity": {"kp": 200.0, "kd": 40.0}, "nftsmc": {"s0": 5e-3}}
PLANTS = {
    "two-link": lambda folder: ({}, {}),
    "slider": lambda folder: ({"model": "robot", "urdf": str(folder / "slider.urdf"), "armature": 0.05},
                              {"type": "constant", "value": [0.1, 0.1, 0.2]}),
}
LIMITS = {"two-link": [40.0, 20.0], "slider": [60.0, 60.0, 30.0]}

#: the driver: the law's translation unit and a loop over m inputs (one ctypes call per build)
DRIVER = """#include "fxsmc_law.c"
void run_many(long m, const real *t, const real *q, const real *dq, const real *qd, const real *dqd,
              const real *ddqd, real *tau, int *codes)
{
    long k;
    for (k = 0; k < m; ++k)
        codes[k] = fxsmc_control(t[k], q + k * N, dq + k * N, qd + k * N, dqd + k * N, ddqd + k * N, tau + k * N);
}
"""


def scenario(law, plant, limited, folder):
    plant_table, reference = PLANTS[plant](folder)
    data = {"plant": plant_table, "controller": {"type": law, **ANY_N.get(law, {})}}
    if reference:
        data["reference"] = reference
    data["simulation"] = {"q0": [0.0] * len(LIMITS[plant])}
    if limited:
        data["simulation"]["torque_limit"] = LIMITS[plant]
    return build(data)


def compiled(law, plant, limited, precision, folder):
    sc = scenario(law, plant, limited, folder)
    folder = folder / f"{law}-{plant}-{limited}-{precision}"
    folder.mkdir()
    for name, text in render(sc, precision).items():
        (folder / name).write_text(text)
    (folder / "driver.c").write_text(DRIVER)
    extra = ["-shared", "-fPIC", f"-I{folder}"] + (FLOAT_FLAGS if precision == "float" else [])
    return sc, compile_c([folder / "driver.c"], folder / "libdriver.so", extra)


def hostile(rng, m, n):
    """(t, q, dq, qd, dqd, ddqd) of m random inputs: each entry ordinary (N(0, 2)), huge
    (10^U(0, 308), either sign), ±1e308, tiny, 0, ±inf or NaN; some rows all finite but huge,
    some singular (q = qd, dq = dqd: e = 0, s = 0)."""
    specials = np.array([0.0, 1e308, -1e308, np.finfo(float).max, -np.finfo(float).max, 5e-324, -1e-308,
                         3.4e38, -3.4e38, np.inf, -np.inf, np.nan])

    def draw(shape):
        kind = rng.integers(0, 4, size=shape)
        ordinary = rng.normal(0.0, 2.0, size=shape)
        huge = np.sign(rng.normal(size=shape)) * 10.0 ** rng.uniform(0.0, 308.0, size=shape)
        special = rng.choice(specials, size=shape)
        return np.choose(kind, [ordinary, ordinary, huge, special])

    t = draw((m,))
    arrays = [draw((m, n)) for _ in range(5)]
    rows = rng.random(m)
    finite_huge = rows < 0.2  # every input finite, many of them huge: the law's overflow path
    for a in arrays:
        a[finite_huge] = np.where(np.isfinite(a[finite_huge]), a[finite_huge], 1e308)
    t[finite_huge] = 0.0
    singular = (rows >= 0.2) & (rows < 0.3)
    arrays[2][singular] = arrays[0][singular]  # qd = q
    arrays[3][singular] = arrays[1][singular]  # dqd = dq
    arrays[0][:4] = [1e308] * n  # the reported case: q = (1e308, 1e308), dq = 0, qd = (0.2, 2), ...
    arrays[1][:4] = 0.0
    return t, arrays


def call(lib, precision, t, arrays, n):
    dtype = np.float64 if precision == "double" else np.float32
    real = ctypes.c_double if precision == "double" else ctypes.c_float
    with np.errstate(over="ignore"):  # 1e308 is inf in float: an input like any other
        t = np.ascontiguousarray(t, dtype=dtype)
        arrays = [np.ascontiguousarray(a, dtype=dtype) for a in arrays]
    m = t.shape[0]
    tau = np.full((m, n), 7.0, dtype=dtype)
    codes = np.full(m, -1, dtype=np.intc)
    fn = ctypes.CDLL(str(lib)).run_many
    fn.argtypes = [ctypes.c_long] + [ctypes.POINTER(real)] * 7 + [ctypes.POINTER(ctypes.c_int)]
    ptr = lambda a: a.ctypes.data_as(ctypes.POINTER(real))  # noqa: E731
    fn(m, ptr(t), *map(ptr, arrays), ptr(tau), codes.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
    return t, arrays, tau.astype(np.float64), codes


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    pytest.importorskip("pinocchio", reason="the URDF arm needs Pinocchio (the robots extra)")
    folder = tmp_path_factory.mktemp("finite")
    # written once, before the threads: rewritten by each build, one thread's Pinocchio could read
    # the file while another truncated it (seen once in CI as "does not parse as a URDF")
    (folder / "slider.urdf").write_text(SLIDER_URDF)
    keys = [(law, plant, limited, precision) for law in LAWS for plant in PLANTS for limited in (False, True)
            for precision in PRECISIONS]
    with ThreadPoolExecutor(2) as pool:
        done = list(pool.map(lambda k: compiled(*k, folder), keys))
    return dict(zip(keys, done))


@needs_cc
@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("law", LAWS)
def test_torque_is_finite_for_any_input(builds, law, precision, rng):
    """10^5 hostile inputs per plant and limit (4 x 10^5 per law and precision): tau is finite,
    the code follows the documented rules, and the zero-torque fallback is exactly 0."""
    seen = set()
    for plant in PLANTS:
        for limited in (False, True):
            sc, lib = builds[(law, plant, limited, precision)]
            n = sc.plant.n
            t, arrays = hostile(rng, INPUTS, n)
            t, arrays, tau, codes = call(lib, precision, t, arrays, n)
            where = f"{law} {plant} {precision} limit={limited}"
            assert np.all(np.isfinite(tau)), f"{where}: {np.sum(~np.isfinite(tau).all(axis=1))} non-finite torques"
            q_bad = ~np.isfinite(arrays[0]).all(axis=1)
            other_bad = ~np.isfinite(t) | np.any([~np.isfinite(a).all(axis=1) for a in arrays[1:]], axis=0)
            assert np.array_equal(codes == NONFINITE_Q, q_bad), where
            assert np.all(np.isin(codes[~q_bad & other_bad], (NONFINITE_INPUT, NONFINITE_GRAVITY))), where
            assert np.all(np.isin(codes[~q_bad & ~other_bad], (OK, NONFINITE_TORQUE, NONFINITE_GRAVITY))), where
            assert np.all(tau[np.isin(codes, (NONFINITE_Q, NONFINITE_GRAVITY))] == 0.0), where
            if limited:
                limit = np.array(LIMITS[plant], dtype=np.float32 if precision == "float" else np.float64)
                assert np.all(np.abs(tau) <= limit.astype(np.float64)), where
            if plant == "two-link" and precision == "double":  # cos(q1 + q2) at 1e308 + 1e308 is NaN: the reported case, now code 4
                assert np.all(codes[:4] == NONFINITE_GRAVITY) and np.all(tau[:4] == 0.0), (where, codes[:4])
            seen.update(np.unique(codes).tolist())
    assert {OK, NONFINITE_Q, NONFINITE_INPUT, NONFINITE_GRAVITY} <= seen, (law, precision, seen)


@pytest.mark.parametrize("controller, key", [({"k": 1e300}, "[controller] k"), ({"b0": 1e-300}, "[controller] b0"),
                                             ({"p": 0.5, "delta": 1e-100}, "[controller] delta"),
                                             ({"K1": [3.0, 1e40]}, "[controller] K1[1]")])
def test_a_constant_float_cannot_hold_is_named_not_exported(controller, key):
    # found by tests/test_fuzz_commands.py: `static const real c_k = 1e+300f;` does not compile (and
    # 1e-300f would be 0): in float precision such a value is refused by its key; double takes it
    from fxsmc.export import ExportError

    with pytest.raises(ExportError, match=re.escape(key) + r" = .* does not fit --precision float"):
        render(build({"controller": controller}), "float")
    assert render(build({"controller": controller}), "double")

"""``fxsmc export-c`` for robots from URDF: the exported CRBA/RNEA agree with the compiled Python
kernels, every law agrees with its Python real-time object on the Panda and the UR5, and the
example loop on the true robot settles like ``fxsmc simulate``."""

from __future__ import annotations

import copy
import ctypes
import re
import tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="robots need Pinocchio (the robots extra)")
pytest.importorskip("example_robot_data", reason="the Panda and the UR5 come from example-robot-data")

from fxsmc.export import render  # noqa: E402
from fxsmc.functions import fixed_tsm, s_p, sfsm, sig  # noqa: E402
from fxsmc.scenario import build  # noqa: E402

from _c_build import FLOAT_FLAGS, compile_c, needs_cc, run_example  # noqa: E402

EXAMPLES = {"panda": "examples/panda_fcfsmc.toml", "ur5": "examples/ur5_fcfsmc.toml"}
#: every law, with gains for any n (the two-link defaults of PD + gravity have 2 entries)
LAWS = {
    "fcfsmc": {"type": "fcfsmc", "b0": 15.0, "b1": 0.0, "b2": 1.0, "m1": 0.9, "m2": 1.1},
    "fcfsmc-scalar": {"type": "fcfsmc", "M0": "scalar", "m1": 0.9, "m2": 1.1, "K1": 3.0},
    "fixed-tsmc": {"type": "fixed-tsmc", "include_b1": True, "m1": 0.9, "m2": 1.1},
    "sfsmc": {"type": "sfsmc", "m1": 0.9, "m2": 1.1},
    "sfsmc-boundary-exact": {"type": "sfsmc", "switching": "boundary-layer", "eta_slope": "exact", "M0": "scalar"},
    "nftsmc": {"type": "nftsmc", "s0": 5e-3},
    "pd-gravity": {"type": "pd-gravity", "kp": 200.0, "kd": 40.0},
}
#: laws whose torque is continuous in the state (with s0 > 0; Fixed TSMC's slope jumps at delta1)
CONTINUOUS = {"fcfsmc", "fcfsmc-scalar", "sfsmc-boundary-exact", "nftsmc", "pd-gravity"}
M_STATES = 10_000


def scenario_data(robot: str, law: str | None = None) -> dict:
    data = tomllib.loads(open(EXAMPLES[robot]).read())
    if law is not None:
        data["controller"] = copy.deepcopy(LAWS[law])
    return data


#: a shim in the law's translation unit: the static model functions, callable through ctypes
SHIM = """#include "fxsmc_law.c"
void shim_terms(const real *q, const real *dq, real *M, real *cq, real *g) { nom_terms(q, dq, (real (*)[N])M, cq, g); }
void shim_gravity(const real *q, real *g) { nom_gravity(q, g); }
"""


class Export:
    """An export compiled as a shared library (the compile is the strict-flags check)."""

    def __init__(self, scenario, precision, folder, robot_code="straight"):
        self.scenario, self.precision, self.n = scenario, precision, scenario.plant.n
        self.files = render(scenario, precision, robot_code=robot_code)
        folder.mkdir(parents=True)
        for name, text in self.files.items():
            (folder / name).write_text(text)
        with_terms = scenario.controller.name != "pd-gravity"
        source = folder / "fxsmc_law.c"
        if with_terms:
            (folder / "shim.c").write_text(SHIM)
            source = folder / "shim.c"
        extra = ["-shared", "-fPIC", f"-I{folder}"] + (FLOAT_FLAGS if precision == "float" else [])
        self.lib = ctypes.CDLL(str(compile_c([source], folder / "libfxsmc_law.so", extra)))
        self.real = ctypes.c_double if precision == "double" else ctypes.c_float
        self.dtype = np.float64 if precision == "double" else np.float32
        self.lib.fxsmc_control.argtypes = [self.real] + [ctypes.c_void_p] * 6
        self.lib.fxsmc_control.restype = ctypes.c_int

    def _rows(self, arrays):
        return [np.ascontiguousarray(a, dtype=self.dtype) for a in arrays]

    def control(self, t, *arrays):
        """(tau (m, n), codes (m,)) over m states."""
        arrays = self._rows(arrays)
        m = arrays[0].shape[0]
        tau = np.zeros((m, self.n), dtype=self.dtype)
        codes = np.zeros(m, dtype=int)
        ptrs = [a.ctypes.data for a in arrays] + [tau.ctypes.data]
        step = self.n * np.dtype(self.dtype).itemsize
        for k in range(m):
            codes[k] = self.lib.fxsmc_control(t, *(p + k * step for p in ptrs))
        return tau.astype(np.float64), codes

    def terms(self, q, dq):
        q, dq = self._rows([q, dq])
        m, n = q.shape
        M, cq, g = np.zeros((m, n, n), self.dtype), np.zeros((m, n), self.dtype), np.zeros((m, n), self.dtype)
        g_alone = np.zeros((m, n), self.dtype)
        sz = np.dtype(self.dtype).itemsize
        for k in range(m):
            self.lib.shim_terms(ctypes.c_void_p(q.ctypes.data + k * n * sz), ctypes.c_void_p(dq.ctypes.data + k * n * sz),
                                ctypes.c_void_p(M.ctypes.data + k * n * n * sz), ctypes.c_void_p(cq.ctypes.data + k * n * sz),
                                ctypes.c_void_p(g.ctypes.data + k * n * sz))
            self.lib.shim_gravity(ctypes.c_void_p(q.ctypes.data + k * n * sz), ctypes.c_void_p(g_alone.ctypes.data + k * n * sz))
        return M.astype(float), cq.astype(float), g.astype(float), g_alone.astype(float)


KEYS = [(robot, law, precision) for robot in EXAMPLES for law in LAWS for precision in ("double", "float")]


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    root = tmp_path_factory.mktemp("export-robot")
    keys = KEYS + [("panda", "fcfsmc", "double-tables"), ("panda", "fcfsmc", "float-tables")]

    def make(key):
        robot, law, precision = key
        code = "tables" if precision.endswith("-tables") else "straight"
        return Export(build(scenario_data(robot, law)), precision.removesuffix("-tables"), root / "-".join(key), code)

    with ThreadPoolExecutor(2) as pool:
        return dict(zip(keys, pool.map(make, keys)))


def joint_states(plant, rng, m):
    """q uniform within the position limits (a margin of 0.1 rad), dq in [-2, 2] rad/s."""
    lo, hi = plant.position_limits
    lo, hi = np.where(np.isfinite(lo), lo + 0.1, -np.pi), np.where(np.isfinite(hi), hi - 0.1, np.pi)
    return rng.uniform(lo, hi, (m, plant.n)), rng.uniform(-2.0, 2.0, (m, plant.n))


def law_states(controller, plant, rng, m=M_STATES):
    """Random states, 30 % with small errors, and a third at the laws' singular points:
    e = 0 (and s = 0 with it), |e| = delta exactly and just inside, s = 0 on the law's surface."""
    n = plant.n
    q, dq = joint_states(plant, rng, m)
    e = rng.uniform(-0.5, 0.5, (m, n))
    small = rng.random(m) < 0.3
    e[small] = rng.choice([-1, 1], (small.sum(), n)) * 10.0 ** rng.uniform(-8, -0.5, (small.sum(), n))
    dqd = rng.uniform(-1.5, 1.5, (m, n))
    ddqd = rng.uniform(-3.0, 3.0, (m, n))
    k = m // 12
    e[:k] = 0.0
    dq[: k // 2] = dqd[: k // 2]
    delta = next((getattr(controller, d) for d in ("delta", "delta1", "delta2") if hasattr(controller, d)), 0.01)
    sign = rng.choice([-1.0, 1.0], (2 * k, n))
    e[k:2 * k] = sign[:k] * delta
    e[2 * k:3 * k] = sign[k:] * np.nextafter(delta, 0.0)
    es = e[3 * k:4 * k]
    gain = lambda name: np.broadcast_to(np.asarray(getattr(controller, name), float), (n,))  # noqa: E731
    if controller.name in ("fcfsmc", "fixed-tsmc"):
        sp = s_p(es, controller.p, controller.delta) if controller.name == "fcfsmc" else fixed_tsm(es, controller.p, controller.delta1)
        de = -(gain("K1") * sp + gain("K2") * sig(es, controller.q))
    elif controller.name == "sfsmc":
        de = -(gain("K1") * sfsm(es, controller.delta2) + gain("K2") * sig(es, controller.beta))
    elif controller.name == "nftsmc":
        w = es + np.sign(es) * np.abs(es) ** gain("Gamma1")
        de = -np.sign(w) * np.abs(w) ** (1.0 / gain("Gamma2"))
    else:
        de = np.zeros_like(es)
    dq[3 * k:4 * k] = dqd[3 * k:4 * k] + de
    return q, dq, q - e, dqd, ddqd


def python_law(controller, *args):
    rt = controller.realtime()
    return np.array([rt(0.0, *row).copy() for row in zip(*args)])


def relative(err, ref, axis):
    scale = np.max(np.abs(ref), axis=axis)
    return np.max(np.abs(err), axis=axis) / np.where(scale > 0, scale, 1.0)


@needs_cc
@pytest.mark.parametrize("robot, code", [("panda", "straight"), ("ur5", "straight"), ("panda", "tables")])
def test_exported_crba_and_rnea_agree_with_the_compiled_kernels(exports, robot, code, rng):
    """M0 (CRBA), C0 q̇ and G0 (RNEA) on 10 000 random states, both ways of writing them:
    double within 1e-12 of ``plant.terms`` relative to each term's scale (measured: bitwise
    equal); float (inputs rounded to float first) within 1e-4 (measured: up to 6e-6)."""
    for precision in ("double", "float"):
        ex = exports[robot, "fcfsmc", precision if code == "straight" else f"{precision}-tables"]
        nominal = ex.scenario.controller.model
        q, dq = joint_states(nominal, rng, M_STATES)
        if precision == "float":
            q, dq = q.astype(np.float32).astype(float), dq.astype(np.float32).astype(float)
        M, cq, g, g_alone = ex.terms(q, dq)
        ref = [nominal.terms(a, b) for a, b in zip(q, dq)]
        errors = {"M0": relative((M - [r[0] for r in ref]).reshape(M_STATES, -1), np.array([r[0] for r in ref]).reshape(M_STATES, -1), 1),
                  "C0 dq": relative(cq - [r[1] for r in ref], np.array([r[1] for r in ref]), 1),
                  "G0": relative(g - [r[2] for r in ref], np.array([r[2] for r in ref]), 1),
                  "G0 alone": relative(g_alone - [r[2] for r in ref], np.array([r[2] for r in ref]), 1)}
        print(f"{robot} {code} {precision}: " + ", ".join(f"{k} max {v.max():.1e}" for k, v in errors.items()))
        for name, err in errors.items():
            assert err.max() <= (1e-12 if precision == "double" else 1e-4), f"{robot} {precision} {name}: {err.max():.3g}"


@needs_cc
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("robot", EXAMPLES)
def test_every_law_on_the_robot_agrees_with_the_python_law(exports, robot, law, rng):
    """10 000 states per law: double within 1e-12 of ``controller.realtime()`` relative to the
    torque's scale (measured: at most 2.1e-16, bitwise equal on at least 99.95 %); float
    (inputs rounded to float first) reported and bounded as on the two-link arm: within 1e-4
    of the scale away from the singular points (measured: up to 1.8e-6), within 1e-2 at them
    for a continuous law (measured: up to 3.1e-3, NFTSMC)."""
    ex = exports[robot, law, "double"]
    c = ex.scenario.controller
    args = law_states(c, ex.scenario.plant, rng)
    tau, codes = ex.control(0.5, *args)
    ref = python_law(c, *args)
    assert np.all(codes == 0)
    err = relative(tau - ref, ref, 1)
    print(f"{robot} {law}: double max {err.max():.1e}, bitwise equal on {np.mean(err == 0):.1%}")
    assert err.max() <= 1e-12, f"max relative error {err.max():.3g} at state {err.argmax()}"
    exf = exports[robot, law, "float"]
    args = [a.astype(np.float32).astype(float) for a in args]
    tau, codes = exf.control(0.5, *args)
    ref = python_law(c, *args)
    assert np.all(codes == 0)
    err = relative(tau - ref, ref, 1)
    singular = 4 * (M_STATES // 12)
    generic = err[singular:]
    print(f"{robot} {law}: float median {np.median(generic):.1e}, max {generic.max():.1e}; "
          f"singular points max {err[:singular].max():.1e}")
    assert np.median(generic) < 1e-6 and generic.max() < 1e-4
    if law in CONTINUOUS:  # where the law jumps, a float rounding can land on the other side
        assert err[:singular].max() < 1e-2


@needs_cc
def test_float_robot_export_has_no_double(exports):
    for robot in EXAMPLES:
        code = re.sub(r"/\*.*?\*/", "", exports[robot, "fcfsmc", "float"].files["fxsmc_law.c"], flags=re.S)
        assert not re.search(r"\bdouble\b", code) and "cosf(" in code


@needs_cc
def test_non_finite_input_on_a_robot_gives_nominal_gravity(exports):
    ex = exports["panda", "fcfsmc", "double"]
    nominal = ex.scenario.controller.model
    q = np.array([[0.1, -0.3, 0.2, -2.0, 0.1, 2.0, 0.7]])
    ok = np.zeros((1, 7))
    bad = ok.copy()
    bad[0, 3] = np.nan
    tau, code = ex.control(0.0, q, bad, ok, ok, ok)
    assert code[0] == 2 and np.allclose(tau[0], nominal.gravity(q[0]), rtol=1e-13, atol=1e-13)
    tau, code = ex.control(0.0, bad, ok, ok, ok, ok)
    assert code[0] == 1 and np.all(tau == 0.0)


@needs_cc
@pytest.mark.parametrize("robot", EXAMPLES)
def test_example_loop_on_the_robot_settles_like_simulate(robot, tmp_path):
    """The example scenario (Panda: sine reference, payload; UR5: quintic reference, payload
    and friction), t_final shortened to 1.5 s after every joint has settled. The C plant solves
    M from CRBA by Cholesky where the simulator runs ABA: the accelerations agree to rounding,
    so the settling times agree to one sample (a rounding can move a threshold crossing by a
    step) and the final states to 1e-9 rad."""
    data = scenario_data(robot)
    data["simulation"]["t_final"] = 1.5
    scenario = build(data)
    settle, q_final = run_example(scenario, tmp_path / "d")
    result = scenario.run(keep_every=1000)
    expected = result.metrics.settling_time
    dt = scenario.simulation["dt"]
    print(f"{robot}: C {settle}, simulate {list(expected)}")
    assert len(settle) == scenario.plant.n and all(s is not None for s in expected)
    for got, want in zip(settle, expected):
        assert got is not None and abs(got - want) <= 1.01 * dt
    assert q_final == pytest.approx(result.q[-1], abs=1e-9)


#: a serial arm with what the Panda and the UR5 lack: a prismatic joint, an unaligned revolute
#: axis and placements with general rotations, so that no constant folds away by accident
PRISMATIC_URDF = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.02 0.01 0.2" rpy="0.1 0.2 0.3"/><mass value="3.0"/>
    <inertia ixx="0.05" ixy="0.001" ixz="0.002" iyy="0.04" iyz="0.003" izz="0.03"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0.0 0.05" rpy="0 0 0"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.01"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.0 0.05 0.1" rpy="0.3 -0.2 0.1"/><mass value="1.0"/>
    <inertia ixx="0.01" ixy="0.0005" ixz="0" iyy="0.012" iyz="0.001" izz="0.008"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="100" velocity="3"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.1 0.05 0.3" rpy="0.4 -0.7 0.2"/>
    <axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="100" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.2 0 0.1" rpy="1.0 0.3 -0.5"/>
    <axis xyz="0 0.6 0.8"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
</robot>
"""


@needs_cc
def test_prismatic_and_unaligned_joints_agree_with_the_compiled_kernels(tmp_path, rng):
    """The export of a URDF arm with a prismatic joint, an unaligned axis and general
    placements: M0, C0 q̇, G0 and NFTSMC (Cholesky and Jacobi at n = 3) in double, bitwise
    or within 1e-12 of the Python kernels on 10 000 states."""
    (tmp_path / "slider.urdf").write_text(PRISMATIC_URDF)
    data = {"plant": {"model": "robot", "urdf": "slider.urdf", "armature": 0.05},
            "controller": dict(LAWS["nftsmc"]), "reference": {"type": "constant", "value": [0.1, 0.1, 0.2]},
            "simulation": {"q0": [0.0, 0.0, 0.0]}}
    scenario = build(data, base_dir=tmp_path)
    ex = Export(scenario, "double", tmp_path / "nftsmc")
    nominal = scenario.controller.model
    q, dq = joint_states(nominal, rng, M_STATES)
    M, cq, g, g_alone = ex.terms(q, dq)
    for k in range(M_STATES):
        M_ref, cq_ref, g_ref = nominal.terms(q[k], dq[k])
        assert np.max(np.abs(M[k] - M_ref)) <= 1e-12 * np.max(np.abs(M_ref))
        assert np.max(np.abs(cq[k] - cq_ref)) <= 1e-12 * max(np.max(np.abs(cq_ref)), 1e-300)
        assert np.max(np.abs(g[k] - g_ref)) <= 1e-12 * np.max(np.abs(g_ref)) and np.array_equal(g[k], g_alone[k])
    args = law_states(scenario.controller, nominal, rng)
    tau, codes = ex.control(0.0, *args)
    ref = python_law(scenario.controller, *args)
    err = relative(tau - ref, ref, 1)
    print(f"slider nftsmc: double max {err.max():.1e}, bitwise equal on {np.mean(err == 0):.1%}")
    assert np.all(codes == 0) and err.max() <= 1e-12

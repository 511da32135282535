"""``fxsmc export-c``: the exported C compiles strictly, agrees with the Python laws, closes the
loop like ``fxsmc.simulate``, and rejects bad input without writing anything."""

from __future__ import annotations

import ctypes
import re
import subprocess
import tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from typer.testing import CliRunner

from fxsmc.cli import app
from fxsmc.export import ExportError, export_c, render
from fxsmc.export.laws_c import EMITTERS
from fxsmc.functions import fixed_tsm, s_p, sfsm, sig
from fxsmc.scenario import build

from _c_build import FLOAT_FLAGS, compile_c, needs_cc, run_example

EXAMPLE = "examples/fcfsmc_paper.toml"

#: every law and option: (controller table, simulation table)
VARIANTS = {
    "fcfsmc": ({"type": "fcfsmc"}, {}),
    "fcfsmc-scalar": ({"type": "fcfsmc", "M0": "scalar"}, {}),
    "fcfsmc-s0-zero": ({"type": "fcfsmc", "s0": 0.0, "p": 0.7, "q": 1.3, "K1": [2.0, 3.0], "K0": [1.5, 2.5]}, {}),
    "fcfsmc-saturated": ({"type": "fcfsmc"}, {"torque_limit": [20.0, 10.0]}),
    "fixed-tsmc": ({"type": "fixed-tsmc"}, {}),
    "fixed-tsmc-b1-scalar": ({"type": "fixed-tsmc", "include_b1": True, "M0": "scalar", "p": 0.2}, {}),
    "sfsmc-sign": ({"type": "sfsmc"}, {}),
    "sfsmc-boundary-exact": ({"type": "sfsmc", "switching": "boundary-layer", "eta_slope": "exact", "M0": "scalar"}, {}),
    "nftsmc": ({"type": "nftsmc"}, {}),
    "nftsmc-s0-scalar": ({"type": "nftsmc", "s0": 5e-3, "M0": "scalar", "Gamma1": [2.0, 2.5]}, {}),
    "pd-gravity": ({"type": "pd-gravity"}, {}),
    "pd-gravity-printed": ({"type": "pd-gravity", "sign": "printed"}, {"torque_limit": 30.0}),
}
# and every law with a C emitter, as defaulted: a new law with C export is tested unasked
VARIANTS.update({cls.name: ({"type": cls.name}, {}) for cls in EMITTERS if cls.name not in VARIANTS})
#: laws whose torque is continuous in the state (Fixed TSMC is not: its slope jumps at |e| = delta1)
CONTINUOUS = {"fcfsmc", "fcfsmc-scalar", "fcfsmc-saturated", "sfsmc-boundary-exact", "nftsmc-s0-scalar",
              "pd-gravity", "pd-gravity-printed"}
M_STATES = 12_000
#: states() puts the singular points first: e = 0, |e| = delta, just inside delta, s = 0
SINGULAR_ROWS = 4 * (M_STATES // 12)


class Law:
    """A compiled export, called through ctypes."""

    def __init__(self, scenario, precision, folder):
        self.scenario, self.precision = scenario, precision
        self.files = render(scenario, precision)
        folder.mkdir(parents=True)
        for name, text in self.files.items():
            (folder / name).write_text(text)
        self.folder = folder
        extra = ["-shared", "-fPIC"] + (FLOAT_FLAGS if precision == "float" else [])
        lib = ctypes.CDLL(str(compile_c([folder / "fxsmc_law.c"], folder / "libfxsmc_law.so", extra)))
        self.real = ctypes.c_double if precision == "double" else ctypes.c_float
        self.dtype = np.float64 if precision == "double" else np.float32
        lib.fxsmc_control.argtypes = [self.real] + [ctypes.c_void_p] * 6
        lib.fxsmc_control.restype = ctypes.c_int
        self.fn = lib.fxsmc_control

    def __call__(self, t, *arrays):
        """Evaluate at m states (arrays of shape (m, 2)); returns (tau (m, 2), codes (m,))."""
        arrays = [np.ascontiguousarray(a, dtype=self.dtype) for a in arrays]
        m = arrays[0].shape[0]
        tau = np.zeros((m, 2), dtype=self.dtype)
        codes = np.zeros(m, dtype=int)
        ptrs = [a.ctypes.data for a in arrays] + [tau.ctypes.data]
        step = 2 * np.dtype(self.dtype).itemsize
        for k in range(m):
            codes[k] = self.fn(t, *(p + k * step for p in ptrs))
        return tau.astype(np.float64), codes


def scenario_of(name):
    controller, simulation = VARIANTS[name]
    return build({"controller": controller, "simulation": simulation})


@pytest.fixture(scope="module")
def laws(tmp_path_factory):
    """Every variant in both precisions, compiled once (the compile is the strict-flags check)."""
    root = tmp_path_factory.mktemp("export")
    keys = [(name, precision) for name in VARIANTS for precision in ("double", "float")]
    with ThreadPoolExecutor(2) as pool:
        built = pool.map(lambda key: Law(scenario_of(key[0]), key[1], root / f"{key[0]}-{key[1]}"), keys)
        return dict(zip(keys, built))


def states(controller, rng, m=M_STATES):
    """Random states around the paper's scenario (the Section 4 trajectories and beyond), a
    quarter of them at the singular points of the law: e = 0, |e| = delta, s = 0."""
    q = rng.uniform(-0.5, 2.5, (m, 2))
    dq = rng.uniform(-3.0, 3.0, (m, 2))
    qd = rng.uniform(0.0, 2.5, (m, 2))
    dqd = rng.uniform(-1.5, 1.5, (m, 2))
    ddqd = rng.uniform(-3.0, 3.0, (m, 2))
    small = rng.random(m) < 0.3  # errors near the origin, where every law switches regime
    qd[small] = q[small] - rng.choice([-1, 1], (small.sum(), 2)) * 10.0 ** rng.uniform(-8, -0.5, (small.sum(), 2))
    k = m // 12
    qd[:k] = q[:k]  # e = 0
    dq[:k // 2] = dqd[:k // 2]  # e = 0 and de = 0: s = 0 exactly
    delta = next((getattr(controller, d) for d in ("delta", "delta1", "delta2") if hasattr(controller, d)), 0.01)
    sign = rng.choice([-1.0, 1.0], (k, 2))
    q[k:2 * k] = sign * delta  # |e| = delta exactly (qd = 0)
    qd[k:2 * k] = 0.0
    q[2 * k:3 * k] = qd[2 * k:3 * k] + sign * np.nextafter(delta, 0.0)  # just inside the zone
    # s = 0 up to rounding: de = -(K1 s(e) + K2 sig^q(e)) on the law's own surface
    e = q[3 * k:4 * k] - qd[3 * k:4 * k]
    if controller.name in ("fcfsmc", "fixed-tsmc"):
        sp = s_p(e, controller.p, controller.delta) if controller.name == "fcfsmc" else fixed_tsm(e, controller.p, controller.delta1)
        de = -(np.asarray(controller.K1) * sp + np.asarray(controller.K2) * sig(e, controller.q))
    elif controller.name == "sfsmc":
        de = -(np.asarray(controller.K1) * sfsm(e, controller.delta2) + np.asarray(controller.K2) * sig(e, controller.beta))
    elif controller.name == "nftsmc":  # s3 = e + sig^G1(e) + sig^G2(de) = 0
        g1, g2 = (np.broadcast_to(np.asarray(g, float), (2,)) for g in (controller.Gamma1, controller.Gamma2))
        w = e + np.sign(e) * np.abs(e) ** g1
        de = -np.sign(w) * np.abs(w) ** (1.0 / g2)
    else:
        de = np.zeros_like(e)
    dq[3 * k:4 * k] = dqd[3 * k:4 * k] + de
    return q, dq, qd, dqd, ddqd


def python_law(scenario, q, dq, qd, dqd, ddqd):
    """The Python real-time object over the states, saturated like the simulator."""
    rt = scenario.controller.realtime()
    tau = np.array([rt(0.0, *row).copy() for row in zip(q, dq, qd, dqd, ddqd)])  # rt reuses its buffer
    limit = scenario.simulation.get("torque_limit")
    return tau if limit is None else np.clip(tau, -np.asarray(limit, float), np.asarray(limit, float))


def relative_error(tau, ref):
    """Per state: max_i |Δτ_i| / max_i |τ_i| (the torque vector's scale)."""
    scale = np.max(np.abs(ref), axis=1)
    return np.max(np.abs(tau - ref), axis=1) / np.where(scale > 0, scale, 1.0)


@needs_cc
@pytest.mark.parametrize("name", VARIANTS)
def test_double_export_agrees_with_the_python_law(laws, name, rng):
    law = laws[name, "double"]
    args = states(law.scenario.controller, rng)
    tau, codes = law(0.5, *args)
    ref = python_law(law.scenario, *args)
    assert np.all(codes == 0)
    err = relative_error(tau, ref)
    print(f"{name}: double relative error max {err.max():.1e}, bitwise equal on {np.mean(err == 0):.1%} of the states")
    assert err.max() <= 1e-12, f"{name}: max relative error {err.max():.3g} at state {err.argmax()}"


@needs_cc
@pytest.mark.parametrize("name", VARIANTS)
def test_float_export_error_is_bounded(laws, name, rng):
    """Inputs rounded to float first, so that the error measured is the law's float arithmetic.

    On the random states: within 1e-4 of the torque scale for every law (measured: up to
    2.3e-5, median 8e-8, about float's 6e-8 rounding). At the singular points the law's own
    conditioning amplifies the rounding of e and s: with a boundary layer s0 the torque is
    continuous and stays within 1e-2 (measured: up to 5e-3, from rounding of s against s0 =
    5e-3); where the law jumps (sgn(s2) of SFSMC, s/||s|| with s0 = 0, Fixed TSMC's slope at
    |e| = delta1) a float rounding can land on the other side of the jump, and the error there is
    the jump itself: reported, not bounded."""
    law = laws[name, "float"]
    args = [a.astype(np.float32).astype(np.float64) for a in states(law.scenario.controller, rng)]
    tau, codes = law(0.5, *args)
    ref = python_law(law.scenario, *args)
    assert np.all(codes == 0)
    err = relative_error(tau, ref)
    generic, singular = err[SINGULAR_ROWS:], err[:SINGULAR_ROWS]
    print(f"{name}: float relative error, random states: median {np.median(generic):.1e}, max {generic.max():.1e}; "
          f"singular points: max {singular.max():.1e}")
    assert generic.max() < 1e-4 and np.median(generic) < 1e-6
    if name in CONTINUOUS:
        assert singular.max() < 1e-2


@needs_cc
def test_float_export_has_no_double(laws):
    for name in VARIANTS:
        for file in ("fxsmc_law.h", "fxsmc_law.c"):
            code = re.sub(r"/\*.*?\*/", "", laws[name, "float"].files[file], flags=re.S)
            assert not re.search(r"\bdouble\b", code), f"{name} {file}"
            assert "sqrtf(" in code or file.endswith(".h")


@needs_cc
def test_non_finite_input_gives_the_code_and_a_finite_safe_torque(laws):
    law = laws["fcfsmc-saturated", "double"]
    nominal = law.scenario.controller.model
    q, ok = np.array([[1.0, 1.5]]), np.array([[0.1, -0.2]])
    g0 = np.clip(nominal.gravity(q[0]), [-20.0, -10.0], [20.0, 10.0])
    for bad in (np.nan, np.inf, -np.inf):
        tau, code = law(0.0, [[bad, 1.5]], ok, ok, ok, ok)
        assert code[0] == 1 and np.all(tau == 0.0)
        for slot in range(1, 5):
            args = [q, ok, ok, ok, ok]
            args[slot] = np.array([[0.1, bad]])
            tau, code = law(0.0, *args)
            assert code[0] == 2 and np.allclose(tau[0], g0, rtol=1e-14)
    tau, code = law(float("nan"), q, ok, ok, ok, ok)
    assert code[0] == 2 and np.allclose(tau[0], g0, rtol=1e-14)
    # finite inputs whose torque overflows (||dq||^2 in eq. 34)
    tau, code = law(0.0, q, [[1e200, 0.0]], ok, ok, ok)
    assert code[0] == 3 and np.allclose(tau[0], g0, rtol=1e-14)
    tau, code = laws["fcfsmc", "float"](0.0, q, [[np.nan, 0.0]], ok, ok, ok)
    assert code[0] == 2 and np.allclose(tau[0], nominal.gravity(q[0]), rtol=1e-6)


@needs_cc
def test_saturation_reaches_the_limit(laws, rng):
    law = laws["fcfsmc-saturated", "double"]
    tau, _ = law(0.0, *states(law.scenario.controller, rng, 2000))
    assert np.abs(tau).max(axis=0) == pytest.approx([20.0, 10.0], abs=0)


def experiment_scenario():
    """Section 5's 5 ms loop: cobot, 17-bit encoder, differenced velocity, torque limits. With
    the moving reference and the encoder grid its errors stay above 1e-4: settled is 1e-2."""
    data = tomllib.loads(open("examples/experiment_fcfsmc.toml").read())
    data["simulation"]["settling_threshold"] = 1e-2
    return data


EXAMPLE_SCENARIOS = {
    "paper": {"simulation": {"t_final": 2.0}},
    "paper-disturbed-sfsmc": {"controller": {"type": "sfsmc"}, "disturbance": {"type": "paper"},
                              "simulation": {"t_final": 2.5, "integrator": "euler", "settling_threshold": 1e-3}},
    "experiment": experiment_scenario(),
    "constant-scalar-1ms": {"controller": {"type": "fcfsmc", "M0": "scalar"}, "reference": {"type": "constant", "value": [1.0, 1.2]},
                            "simulation": {"t_final": 3.0, "dt": 1e-4, "control_period": 1e-3, "q0": [0.5, 0.5],
                                           "torque_limit": 200.0}},
}


@needs_cc
@pytest.mark.parametrize("name", EXAMPLE_SCENARIOS)
def test_example_loop_settles_like_simulate(name, tmp_path):
    """Same loop, same arithmetic: the settling times agree to one sample (a rounding
    difference can move a threshold crossing by a step) and the final states closely."""
    scenario = build(EXAMPLE_SCENARIOS[name])
    settle, q_final = run_example(scenario, tmp_path / "d")
    result = scenario.run(keep_every=1000)
    dt = scenario.simulation.get("dt", 1e-5)
    expected = result.metrics.settling_time
    assert [s is None for s in settle] == [s is None for s in expected]
    assert any(s is not None for s in expected)
    for got, want in zip(settle, expected):
        if want is not None:
            assert abs(got - want) <= 1.01 * dt
    assert q_final == pytest.approx(result.q[-1], abs=1e-9)


@needs_cc
def test_example_loop_in_float_settles_close_to_double(tmp_path):
    scenario = build(EXAMPLE_SCENARIOS["paper"])
    settle_d, _ = run_example(scenario, tmp_path / "d")
    settle_f, _ = run_example(scenario, tmp_path / "f", "float")
    assert settle_f == pytest.approx(settle_d, rel=1e-2)


@needs_cc
def test_prefix_renames_public_names_and_files(tmp_path):
    export_c(EXAMPLE, tmp_path / "out", prefix="arm1")
    files = sorted(p.name for p in (tmp_path / "out").iterdir() if not p.name.startswith("."))
    assert files == ["arm1_law.c", "arm1_law.h", "example_loop.c"]
    header = (tmp_path / "out" / "arm1_law.h").read_text()
    assert "#define ARM1_N 2" in header and "int arm1_control(double t" in header and "fxsmc" not in header.replace("fxsmc export-c", "")
    exe = compile_c([tmp_path / "out" / "example_loop.c", tmp_path / "out" / "arm1_law.c"], tmp_path / "ex")
    symbols = subprocess.run(["nm", str(exe)], capture_output=True, text=True).stdout
    assert re.search(r"\bT arm1_control\b", symbols) and "fxsmc_control" not in symbols
    # two laws, two prefixes, two precisions: one program
    export_c(EXAMPLE, tmp_path / "out", prefix="arm2", precision="float")
    (tmp_path / "out" / "both.c").write_text(
        '#include "arm1_law.h"\n#include "arm2_law.h"\n'
        "int main(void) { double q[ARM1_N] = {1.0, 1.5}, z[ARM1_N] = {0}, a[ARM1_N]; float qf[ARM2_N] = {1.0f, 1.5f},"
        " zf[ARM2_N] = {0}, b[ARM2_N];\n  return arm1_control(0.0, q, z, z, z, z, a) != ARM1_OK"
        " || arm2_control(0.0f, qf, zf, zf, zf, zf, b) != ARM2_OK; }\n")
    both = compile_c([tmp_path / "out" / f for f in ("both.c", "arm1_law.c", "arm2_law.c")], tmp_path / "both")
    assert subprocess.run([str(both)]).returncode == 0


def test_default_export_has_the_pinned_interface(tmp_path):
    export_c(EXAMPLE, tmp_path / "out")
    header = (tmp_path / "out" / "fxsmc_law.h").read_text()
    assert "#define FXSMC_N 2" in header
    assert re.search(r"int fxsmc_control\(double t, const double q\[FXSMC_N\], const double dq\[FXSMC_N\],\s+"
                     r"const double qd\[FXSMC_N\], const double dqd\[FXSMC_N\],\s+"
                     r"const double ddqd\[FXSMC_N\], double tau\[FXSMC_N\]\);", header)
    code = (tmp_path / "out" / "fxsmc_law.c").read_text()
    assert re.findall(r"#include <(\w+\.h)>", code) == ["math.h"]
    assert not re.search(r"\b(malloc|calloc|free)\b", code)


@pytest.mark.parametrize("args, message", [
    (["--precision", "half"], "--precision must be one of double, float, got 'half'"),
    (["--prefix", "9lives"], "--prefix must be a C identifier"),
    (["--prefix", "static"], "not a C keyword"),
    (["--prefix", "_x"], "--prefix must be a C identifier"),
])
def test_cli_rejects_bad_options_and_writes_nothing(tmp_path, args, message):
    res = CliRunner().invoke(app, ["export-c", EXAMPLE, "--out", str(tmp_path / "out"), *args])
    assert res.exit_code == 2 and message in " ".join(res.output.split())
    assert list(tmp_path.iterdir()) == []


def test_law_without_export_and_output_file_are_errors_with_nothing_written(tmp_path):
    scen = tmp_path / "open.toml"
    scen.write_text('[controller]\ntype = "open-loop"\n')
    with pytest.raises(ExportError, match="type 'open-loop' has no C export; exported laws: fcfsmc"):
        export_c(scen, tmp_path / "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["open.toml"]
    res = CliRunner().invoke(app, ["export-c", str(scen), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "has no C export" in " ".join(res.output.split())
    res = CliRunner().invoke(app, ["export-c", EXAMPLE, "--out", str(scen)])
    assert res.exit_code == 2 and "exists and is not a folder" in " ".join(res.output.split())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["open.toml"]


def test_export_into_an_existing_folder_keeps_other_files(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "fxsmc_law.c").write_text("old")
    res = CliRunner().invoke(app, ["export-c", EXAMPLE, "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["example_loop.c", "fxsmc_law.c",
                                                                                 "fxsmc_law.h", "notes.txt"]
    assert (out / "notes.txt").read_text() == "mine" and "fxsmc_control" in (out / "fxsmc_law.c").read_text()
    assert [p.name for p in tmp_path.iterdir() if p.name != ".out.lock"] == ["out"]  # no temporary folder left


def test_output_set_moves_nothing_when_the_writer_fails(tmp_path):
    from fxsmc._io import output_set

    with pytest.raises(RuntimeError):
        with output_set(tmp_path / "out") as tmp:
            (tmp / "half.c").write_text("int x;")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    with output_set(tmp_path / "out") as tmp:
        (tmp / "whole.c").write_text("int x;")
    assert [p.name for p in tmp_path.iterdir() if p.name != ".out.lock"] == ["out"]
    assert (tmp_path / "out" / "whole.c").exists()

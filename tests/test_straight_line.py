"""The straight-line kernels of one robot (plants/straight_line.py, printed as C and as Python for
Numba) against Pinocchio at 1e-10, against the generic kernels (friction, which Pinocchio has
not), in the compiled closed loop and in a batch over payloads, and their disk cache."""

import dataclasses
import os
import re
import subprocess
import sys

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

from fxsmc import FCFSMC, PDGravity, simulate, simulate_batch  # noqa: E402
from fxsmc.plants import straight_kernels as sk  # noqa: E402
from fxsmc.plants.rigid_body import robot_forward, robot_inverse, robot_terms, robot_workspace_size  # noqa: E402
from fxsmc.plants.robot import EXAMPLES, RobotArm, example_urdf  # noqa: E402
from fxsmc.references import sine_reference  # noqa: E402

TOL = 1e-10
UNCERTAIN = dict(armature=0.1, payload_mass=1.5, payload_com=(0.01, -0.02, 0.1), mass_scale=1.2)
HAS_CC = sk.c_compiler() is not None
needs_cc = pytest.mark.skipif(not HAS_CC, reason="the 'c' backend needs a C compiler")


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory, monkeypatch):
    """Generated kernels in a folder of this test session (the Numba machine code too)."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "numba"))


def rel(x, y):
    return np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300)


def states(robot, count, seed):
    rng = np.random.default_rng(seed)
    lo, hi = robot.position_limits
    for _ in range(count):
        q = rng.uniform(np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi))
        yield q, rng.normal(0, 2, robot.n), rng.normal(0, 3, robot.n), rng.normal(0, 20, robot.n)


def check_against_pinocchio(robot, kernels, count=20):
    model = robot.pinocchio_model()
    data = model.createData()
    par, n = robot.params(), robot.n
    work = np.zeros(robot_workspace_size(n))
    for q, dq, ddq, tau in states(robot, count, n):
        M, cq, g = np.full((n, n), np.nan), np.full(n, np.nan), np.full(n, np.nan)
        kernels.terms(par, q, dq, M, cq, g, work)
        M_pin = pin.crba(model, data, q).copy()
        assert rel(M, np.triu(M_pin) + np.triu(M_pin, 1).T) < TOL
        assert rel(cq + g, pin.nonLinearEffects(model, data, q, dq)) < TOL
        assert rel(g, pin.computeGeneralizedGravity(model, data, q)) < TOL
        g_alone = np.full(n, np.nan)
        kernels.gravity(par, q, g_alone, work)
        assert rel(g_alone, g) < TOL
        out = np.full(n, np.nan)
        kernels.inverse(par, q, dq, ddq, out, work)
        assert rel(out, pin.rnea(model, data, q, dq, ddq)) < TOL
        out = np.full(n, np.nan)
        assert kernels.forward(par, q, dq, tau, out, work)
        assert rel(out, pin.aba(model, data, q, dq, tau)) < TOL
        # a law's model terms (eqs. 31-32) by two RNEA passes: M a + C q̇ + G and M b
        ya, yb = np.full(n, np.nan), np.full(n, np.nan)
        kernels.model_terms(par, q, dq, ddq, tau, ya, yb, work)
        assert rel(ya, pin.rnea(model, data, q, dq, ddq)) < TOL
        assert rel(yb, (np.triu(M_pin) + np.triu(M_pin, 1).T) @ tau) < TOL


@needs_cc
@pytest.mark.parametrize("uncertain", [False, True], ids=["urdf", "uncertain"])
@pytest.mark.parametrize("name", EXAMPLES)
def test_c_kernels_agree_with_pinocchio(name, uncertain):
    robot = RobotArm.example(name, **(UNCERTAIN if uncertain else {}))
    kernels = sk.straight_kernels(robot.params(), "c")
    assert kernels is not None and kernels.backend == "c"
    check_against_pinocchio(robot, kernels)


@needs_cc
def test_tree_with_prismatic_joints(tmp_path):
    """The Panda with its fingers free: 9 joints, two prismatic ones on the same parent. (Its URDF
    couples the fingers by a <mimic>, which fxsmc refuses: the copy here drops it.)"""
    free = tmp_path / "panda_free_fingers.urdf"
    free.write_text(open(example_urdf("panda")[0]).read().replace('<mimic joint="panda_finger_joint1"/>', ""))
    robot = RobotArm.from_urdf(free, locked_joints=(), name="panda", **UNCERTAIN)
    assert robot.n == 9
    check_against_pinocchio(robot, sk.straight_kernels(robot.params(), "c"))


@pytest.mark.parametrize("name", ["double_pendulum", "ur5"])
def test_numba_kernels_agree_with_pinocchio(name):
    """The Python printer of the same graphs (compiled by Numba; slower to compile, so two robots)."""
    robot = RobotArm.example(name, **UNCERTAIN)
    kernels = sk.straight_kernels(robot.params(), "numba")
    assert kernels.backend == "numba"
    check_against_pinocchio(robot, kernels, count=10)


@pytest.mark.parametrize("backend", [pytest.param("c", marks=needs_cc), "ur5-numba"])
def test_friction_agrees_with_the_generic_kernels(backend):
    name, backend = ("ur5", "numba") if backend == "ur5-numba" else ("panda", "c")
    robot = RobotArm.example(name, friction_viscous=[0.5 * (i + 1) for i in range(6 if name == "ur5" else 7)],
                             friction_coulomb=2.0, friction_smoothing=0.05, **UNCERTAIN)
    kernels = sk.straight_kernels(robot.params(), backend)
    par, n = robot.params(), robot.n
    work = np.zeros(robot_workspace_size(n))
    for q, dq, ddq, tau in states(robot, 10, 3):
        got, want = [np.empty((n, n)), np.empty(n), np.empty(n)], [np.empty((n, n)), np.empty(n), np.empty(n)]
        kernels.terms(par, q, dq, *got, work)
        robot_terms(par, q, dq, *want, work)
        for a, b in zip(got, want):
            assert rel(a, b) < TOL
        a, b = np.empty(n), np.empty(n)
        kernels.inverse(par, q, dq, ddq, a, work)
        robot_inverse(par, q, dq, ddq, b, work)
        assert rel(a, b) < TOL
        assert kernels.forward(par, q, dq, tau, a, work) and robot_forward(par, q, dq, tau, b, work)
        assert rel(a, b) < TOL
        ya, yb = np.empty(n), np.empty(n)  # the law's model terms, friction in ya as in the RNEA
        kernels.model_terms(par, q, dq, ddq, tau, ya, yb, work)
        robot_inverse(par, q, dq, ddq, b, work)
        assert rel(ya, b) < TOL
        assert rel(yb, want[0] @ tau) < TOL


def test_structure_folds_kinematics_and_reads_inertia():
    """One kernel per structure: the nominal model, its true plant and every payload share it;
    a changed joint placement or gravity is another robot."""
    panda = RobotArm.example("panda", friction_viscous=0.3, **UNCERTAIN)
    key = sk.structure_hash(panda.params())
    assert sk.structure_hash(panda.nominal().params()) == key
    assert sk.structure_hash(dataclasses.replace(panda, payload_mass=3.0, mass_scale=0.7).params()) == key
    moved = panda.params().copy()
    moved[sk.HEADER_SIZE + 2 * sk.JOINT_STRIDE + sk.J_TRANS] += 1e-3
    assert sk.structure_hash(moved) != key
    heavier = panda.params().copy()
    heavier[sk.H_GRAVITY + 2] = -9.8
    assert sk.structure_hash(heavier) != key
    # and the generated code has no zero products: every operand of a product is a name or a
    # number other than 0, 1, -1 (nor within 1e-14 of one: the quarter turns' cos(π/2) = 6e-17),
    # and no negation feeds an operation (its sign is carried into a subtraction or a constant)
    for kernel in ("forward", "inverse", "terms", "model_terms"):
        live = sk.KERNELS[kernel][1](sk.Arm(panda.params(), inertia_from_par=True)).live()
        negations = {name for name, op, _ in live if op == "neg"}
        for _, op, args in live:
            if op == "*":
                assert all(isinstance(a, str) or min(abs(a), abs(abs(a) - 1.0)) > 1e-14 for a in args)
            if op in ("*", "+", "-", "/"):
                assert not negations.intersection(a for a in args if isinstance(a, str))


def test_printed_order_is_the_graph_rescheduled():
    """Graph.scheduled: the live nodes, each once, every operand computed before its use."""
    graph = sk.KERNELS["forward"][1](sk.Arm(RobotArm.example("panda").params(), inertia_from_par=True))
    order, live = graph.scheduled(), graph.live()
    assert sorted(order) == sorted(live) and order != live
    done = set()
    for name, _, args in order:
        assert all(a in done for a in args if isinstance(a, str) and re.fullmatch(r"t\d+", a))
        done.add(name)


def test_quarter_turns_are_read_as_exact_permutations():
    """exact_rotation: the Panda's rpy = ±π/2 placements become signed permutations (entries
    exactly 0, ±1, within 1e-14 of the packed ones); any other rotation is kept as packed."""
    from fxsmc.plants.straight_line import exact_rotation

    panda = RobotArm.example("panda")
    par = panda.params()
    quarter = 0
    for j in range(panda.n):
        b = sk.HEADER_SIZE + j * sk.JOINT_STRIDE + sk.J_ROT
        R = [float(x) for x in par[b:b + 9]]
        snapped = exact_rotation(R)
        assert max(abs(x - y) for x, y in zip(R, snapped)) <= 1e-14
        assert set(snapped) <= {0.0, 1.0, -1.0}
        quarter += snapped != R
    assert quarter == 6  # every joint but the first has a quarter turn about x
    c, s = np.cos(0.3), np.sin(0.3)
    turn = [1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c]
    assert exact_rotation(turn) == turn
    nearly = [1.0, 0.0, 0.0, 0.0, 1e-12, -1.0, 0.0, 1.0, 1e-12]  # beyond the tolerance: as packed
    assert exact_rotation(nearly) == nearly
    shear = [1.0, 1e-15, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0]  # snapped, not a permutation: as packed
    assert exact_rotation(shear) == shear


@needs_cc
def test_c_kernels_without_the_vector_library(tmp_path, monkeypatch):
    """The C backend's cos and sin by libm, joint by joint (a host without libmvec or AVX2): the
    same agreement with Pinocchio, and no vector call in the library."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(sk, "_LOADED", {})
    monkeypatch.setattr(sk, "_C_ATTEMPTS", sk._C_ATTEMPTS[1:])
    robot = RobotArm.example("panda", **UNCERTAIN)
    kernels = sk.straight_kernels(robot.params(), "c")
    check_against_pinocchio(robot, kernels, count=5)
    (lib,) = (tmp_path / "fxsmc_straight").glob("*.so")
    assert b"_ZGVdN4v_" not in lib.read_bytes()  # glibc's vector cos and sin are not linked


@needs_cc
def test_generated_files_are_cached_by_structure(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(sk, "_LOADED", {})
    robot = RobotArm.example("ur3")
    first = sk.straight_kernels(robot.params(), "c")
    key = sk.structure_hash(robot.params())
    files = sorted(p.name for p in (tmp_path / "fxsmc_straight").iterdir() if p.is_file())
    assert files == [f"robot_c_{key}.c", f"robot_c_{key}.py", f"robot_c_{key}.so"]  # the C, the wrappers, the library
    assert sk.straight_kernels(robot.nominal().params(), "c") is first  # same structure, same kernels
    monkeypatch.setattr(sk, "_LOADED", {})
    stamp = (tmp_path / "fxsmc_straight" / f"robot_c_{key}.so").stat().st_mtime_ns
    again = sk.straight_kernels(robot.params(), "c")  # the library is read, not rebuilt
    assert again is not first and (tmp_path / "fxsmc_straight" / f"robot_c_{key}.so").stat().st_mtime_ns == stamp


@needs_cc
def test_the_c_backends_wrappers_are_read_from_numbas_cache(tmp_path):
    """The loop's function pointers over the C library compile once per structure, then every
    process reads them from Numba's disk cache (the C is called by its symbols, not by ctypes
    addresses, which Numba cannot cache)."""
    script = ("import fxsmc.plants.straight_kernels as sk; from fxsmc.plants import RobotArm; "
              "k = sk.straight_kernels(RobotArm.example('ur3').params(), 'c'); k.functions; "
              "print([(sum(w.stats.cache_hits.values()), sum(w.stats.cache_misses.values())) "
              "for w in (k.terms, k.forward, k.model_terms)])")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300)
            for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], [r.stderr[-2000:] for r in runs]
    assert runs[0].stdout.strip() == "[(0, 1), (0, 1), (0, 1)]"  # (cache hits, misses): compiled and written
    assert runs[1].stdout.strip() == "[(1, 0), (1, 0), (1, 0)]"  # a new process reads them


def test_too_large_a_model_keeps_the_generic_kernels(tmp_path, monkeypatch):
    """The fallback: the generic terms kernel behind the same function pointer."""
    from fxsmc._kinds import PLANT_USER

    def loop_terms(robot):
        data = robot.compiled()
        assert data.kind == PLANT_USER
        return data.terms.dispatcher

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # nothing generated yet
    monkeypatch.setattr(sk, "_LOADED", {})
    monkeypatch.setattr(sk, "MAX_NODES", 100)
    robot = RobotArm.example("ur3")
    assert robot.straight_kernels() is None and loop_terms(robot) is robot_terms
    assert not any(tmp_path.rglob("robot_*"))
    monkeypatch.setattr(sk, "MAX_NODES", 40_000)
    assert loop_terms(dataclasses.replace(robot, dynamics="generic")) is robot_terms
    monkeypatch.setenv("FXSMC_STRAIGHT", "off")
    assert loop_terms(robot) is robot_terms
    monkeypatch.delenv("FXSMC_STRAIGHT")
    monkeypatch.setattr(sk, "_LOADED", {})
    straight = sk.straight_kernels(robot.params())
    assert loop_terms(robot) is straight.terms is not robot_terms


def test_bad_dynamics_option_is_refused():
    from fxsmc._validation import ParameterError

    with pytest.raises(ParameterError, match="dynamics must be one of 'straight', 'generic'"):
        RobotArm.example("ur3", dynamics="fast")


Q0 = [0.2, -0.45, 0.1, -2.0, -0.2, 2.15, 0.7]
REFERENCE = sine_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3],
                           [1.0, 0.8, 1.2, 0.9, 1.1, 0.7, 1.3], [0.0] * 7)


def _panda_and_law(dynamics):
    panda = RobotArm.example("panda", armature=0.1, payload_mass=1.5, payload_com=(0.0, 0.0, 0.1),
                             friction_viscous=0.2, friction_coulomb=0.1, dynamics=dynamics)
    return panda, FCFSMC(model=panda.nominal(), b0=15.0, m1=0.9, m2=1.1)


@pytest.mark.parametrize("law", ["fcfsmc", "pd-gravity"])
def test_closed_loop_agrees_with_the_generic_kernels(law):
    """The same run on the Panda with both paths: the straight-line terms and a Cholesky solve
    against the generic kernels' ABA, over 3000 RK4 steps. States agree to rounding; so do the
    torques of PD + gravity, while FCFSMC's fractional powers of e (eq. 30) amplify rounding near
    e = 0 into its torque (measured: 2e-2 N m at the largest), so its run is compared by metrics."""
    runs = {}
    for dynamics in ("straight", "generic"):
        panda, fcfsmc = _panda_and_law(dynamics)
        controller = fcfsmc if law == "fcfsmc" else PDGravity(model=panda.nominal(), kp=400.0, kd=40.0)
        runs[dynamics] = simulate(panda, controller, REFERENCE, q0=Q0, t_final=0.3, dt=1e-4, integrator="rk4")
    a, b = runs["straight"], runs["generic"]
    assert a.status == b.status == "ok"
    assert np.abs(a.q - b.q).max() < 1e-8
    assert np.abs(a.e[-1]).max() < np.abs(a.e[0]).max()  # and the law acts
    if law == "pd-gravity":
        assert np.abs(a.tau - b.tau).max() < 1e-7
    else:
        assert np.allclose(a.metrics.mae, b.metrics.mae, rtol=1e-7)
        assert np.allclose(a.metrics.energy_integral, b.metrics.energy_integral, rtol=1e-6)


def test_batch_over_payloads_reads_the_inertia_of_each_run():
    panda, law = _panda_and_law("straight")
    generic, _ = _panda_and_law("generic")
    pars = np.stack([dataclasses.replace(panda, payload_mass=m).params() for m in (0.0, 1.5, 4.0)])
    q0s = np.tile(Q0, (3, 1))
    a = simulate_batch(panda, law, REFERENCE, q0s=q0s, t_final=0.1, dt=1e-4, plant_params=pars)
    b = simulate_batch(generic, dataclasses.replace(law, model=generic.nominal()), REFERENCE, q0s=q0s, t_final=0.1,
                       dt=1e-4, plant_params=pars)
    assert np.allclose(a.mae, b.mae, rtol=1e-8, atol=0)
    assert np.allclose(a.torque_max, b.torque_max, rtol=1e-8, atol=1e-12)
    assert not np.allclose(a.mae[0], a.mae[2], rtol=1e-3)  # the payloads did change the runs


def test_loop_paths_agree_model_terms_by_rnea_and_aba():
    """The robot's default in the loop (the law split at its model terms, evaluated by two RNEA
    passes, and q̈ by ABA) against M0 formed for the whole law and q̈ by the terms and a Cholesky
    solve, on one compiled loop: the same run to rounding, torque parts included (the recorded
    τ0, τ1, τ2 are the same quantities either way)."""
    from fxsmc.metrics import new_accumulator
    from fxsmc.plugins import law_functions, plant_functions
    from fxsmc.simulation import _loop
    from fxsmc.simulation._system import new_workspace, record_width
    from fxsmc.simulation.simulate import prepare_run

    panda, law = _panda_and_law("straight")
    kernels = panda.straight_kernels()
    run = prepare_run(panda, law, REFERENCE, q0=Q0, t_final=0.05, dt=1e-4)
    fast = run.system
    assert fast.law.split and fast.model.has_model_terms and fast.plant.has_forward
    matrix = fast._replace(law=fast.law._replace(**law_functions(type(law).kernel)._asdict()),
                           plant=fast.plant._replace(**plant_functions(kernels.terms)._asdict()),
                           model=fast.model._replace(**plant_functions(kernels.terms)._asdict()))
    records = []
    for system in (fast, matrix):
        x, n = run.x0.copy(), panda.n
        out = np.zeros((run.n_samples, record_width(n)))
        code, done = _loop.run_fixed(system, run.cfg, 0, run.n_samples, run.n_samples - 1, x,
                                     new_workspace(n, panda.workspace_size(), panda.workspace_size(), 0),
                                     new_accumulator(n), out)
        assert code == 0 and done == run.n_samples
        records.append(out)
    a, b = records
    assert np.abs(a[:, 1:1 + 2 * 7] - b[:, 1:1 + 2 * 7]).max() < 1e-12  # q, q̇
    parts = slice(1 + 5 * 7, None)  # τ and its parts τ0, τ1, τ2
    assert rel(a[:, parts], b[:, parts]) < 1e-12
    assert np.abs(a[:, parts]).max() > 1.0  # the law acts


def test_split_law_is_the_whole_law():
    """FCFSMC's two parts around the model terms give the whole kernel's torque and parts, on a
    robot (the RNEA passes, to rounding) and for eq. (41)'s scalar reading (not split: the whole
    law runs)."""
    from fxsmc.controllers.fcfsmc import fixed_time_smc_begin, fixed_time_smc_finish
    from fxsmc.plugins import IN, LAW_INPUT, LAW_OUTPUT, OUT, SPLIT_A, SPLIT_B, SPLIT_YA, SPLIT_YB, law_scratch_shape

    panda, law = _panda_and_law("straight")
    assert law.compiled().split
    assert not dataclasses.replace(law, M0="scalar").compiled().split
    assert not FCFSMC().compiled().split  # the two-link arm's model has no model terms: the whole law
    kernels, nominal = panda.straight_kernels(), panda.nominal()
    par_m, n = nominal.params(), panda.n
    work = np.zeros(robot_workspace_size(n))
    rt = law.realtime()
    for k, (q, dq, ddq, _) in enumerate(states(panda, 5, 7)):
        qd, dqd = q + 0.05 * np.sin(k + np.arange(n)), dq * 0.5
        whole = rt(0.0, q, dq, qd, dqd, ddq).copy(), rt.parts.copy()
        x, out, W = np.zeros((LAW_INPUT.size, n)), np.zeros((LAW_OUTPUT.size, n)), np.zeros(law_scratch_shape(n))
        x[IN.q], x[IN.dq], x[IN.q_d], x[IN.dq_d], x[IN.ddq_d] = q, dq, qd, dqd, ddq
        data = law.compiled()
        args = (data.par, data.gains, data.state, 0.0, x, np.zeros((n, n)), out, W)
        assert fixed_time_smc_begin(*args) == 0
        kernels.model_terms(par_m, q, dq, W[SPLIT_A], W[SPLIT_B], W[SPLIT_YA], W[SPLIT_YB], work)
        assert fixed_time_smc_finish(*args) == 0
        assert rel(out[OUT.tau], whole[0]) < 1e-12
        assert rel(out[OUT.part0:OUT.part2 + 1], whole[1]) < 1e-12

"""Robots in the compiled loop: every law runs on n = 7, the closed loop agrees with MuJoCo
integrating the same URDF, and the estimated bounds hold on states they were not fitted on."""

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

from fxsmc import FCFSMC, NFTSMC, SFSMC, FixedTSMC, PDGravity, simulate  # noqa: E402
from fxsmc.model_bounds import estimate_bounds  # noqa: E402
from fxsmc.plants.robot import RobotArm  # noqa: E402
from fxsmc.references import sine_reference  # noqa: E402

Q0 = [0.2, -0.45, 0.1, -2.0, -0.2, 2.15, 0.7]
REFERENCE = sine_reference([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3],
                           [1.0, 0.8, 1.2, 0.9, 1.1, 0.7, 1.3], [0.0] * 7)


@pytest.fixture(scope="module")
def panda():
    return RobotArm.example("panda", armature=0.1, payload_mass=1.5, payload_com=(0.0, 0.0, 0.1))


@pytest.mark.parametrize("law", [FCFSMC(b0=15.0, m1=0.9, m2=1.1), FixedTSMC(m1=0.9, m2=1.1),
                                 SFSMC(m1=0.9, m2=1.1, switching="boundary-layer"), NFTSMC(s0=0.01),
                                 PDGravity(kp=400.0, kd=40.0)], ids=lambda c: c.name)
def test_every_law_runs_on_a_seven_joint_arm(panda, law):
    import dataclasses

    law = dataclasses.replace(law, model=panda.nominal())
    r = simulate(panda, law, REFERENCE, q0=Q0, t_final=0.3, dt=1e-4, keep_every=100)
    assert r.status == "ok" and r.q.shape[1] == 7
    # the law acts: the error shrinks from the start (|e(0)| = 0.2 rad on joint 1)
    assert np.abs(r.e[-1]).max() < np.abs(r.e[0]).max()


def test_fcfsmc_settles_the_panda_under_an_unknown_payload(panda):
    c = FCFSMC(model=panda.nominal(), b0=15.0, m1=0.9, m2=1.1)
    r = simulate(panda, c, REFERENCE, q0=Q0, t_final=3.0, dt=1e-4, settling_threshold=1e-3, keep_every=1000)
    assert all(t is not None and t < 1.0 for t in r.metrics.settling_time)


def test_compiled_closed_loop_agrees_with_mujoco(panda):
    pytest.importorskip("mujoco")
    from fxsmc.engines.mujoco import simulate_mujoco

    c = FCFSMC(model=panda.nominal(), b0=15.0, m1=0.9, m2=1.1)
    kw = dict(q0=Q0, t_final=0.1, dt=1e-4)
    ours = simulate(panda, c, REFERENCE, integrator="rk4", keep_every=100, **kw)
    theirs = simulate_mujoco(panda, c, REFERENCE, keep_every=100, **kw)
    assert ours.t[-1] == pytest.approx(theirs.t[-1])
    assert np.abs(ours.q[-1] - theirs.q[-1]).max() < 1e-8
    assert np.abs(ours.dq[-1] - theirs.dq[-1]).max() < 1e-6


def test_estimated_bounds_hold_on_held_out_states(panda):
    b = estimate_bounds(panda, panda.nominal(), REFERENCE, M0="nominal", t_final=2.0, samples=600, seed=3)
    assert 0 < b.gamma < 1 and min(b.b0, b.b1, b.b2) >= 0
    assert (b.m2 - b.m1) / (b.m2 + b.m1) == pytest.approx(b.gamma)
    # an independent check: eq. (38)'s parts at fresh states, computed here from the plant methods
    rng = np.random.default_rng(99)
    lo, hi = panda.position_limits
    v = np.asarray(b.velocity_envelope)
    model = panda.nominal()
    for _ in range(100):
        q, dq = rng.uniform(lo, hi), rng.uniform(-v, v)
        M, cq, g = panda.terms(q, dq)
        M0, cq0, g0 = model.terms(q, dq)
        E = np.eye(7) - M0 @ np.linalg.inv(M)
        r = E @ (cq + g) - (cq - cq0) - (g - g0)
        assert np.linalg.norm(E, 2) <= b.gamma
        assert np.linalg.norm(r) < b.b0 + b.b1 * np.linalg.norm(q) + b.b2 * dq @ dq


def test_scalar_reading_bounds_the_inverse_inertia_eigenvalues():
    from fxsmc import TwoLinkArm, paper_reference

    arm = TwoLinkArm.paper_true()
    b = estimate_bounds(arm, TwoLinkArm.paper_nominal(), paper_reference(), M0="scalar", samples=200)
    lo, hi = arm.inverse_mass_eigenvalue_range()
    assert b.m1 < lo and b.m2 > hi  # eq. (36) with its margin
    assert b.held_out["gamma_violations"] == 0 and b.held_out["b_violations"] == 0


@pytest.mark.parametrize("amplitude, says", [
    (1e308, "velocity envelope max |dq_d| + velocity_margin"),  # its square overflows: no state box
    (1e150, "is not finite at 200 of 200 sampled states"),  # C(q, dq) dq overflows at every state
    (1e60, "could not fit b0, b1, b2 (eq. 38) over states with |dq| up to 1e+60"),  # finite, but no LP
])
def test_bounds_refuse_a_reference_too_fast_to_sample_naming_it(amplitude, says):
    """A hostile reference gives a ParameterError naming the reference, never an overflow or a
    solver's traceback."""
    from fxsmc import ParameterError, TwoLinkArm
    from fxsmc.signals import SeriesSignal, Term

    fast = SeriesSignal((0.0, 0.0), (Term(0, "sin", amplitude, 1.0), Term(1, "sin", 0.1, 1.0)))
    with pytest.raises(ParameterError, match=r"\[reference\]") as info:
        estimate_bounds(TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal(), fast, samples=200)
    assert says in str(info.value)


def _generic_run(plant, law, **kw):
    """The run of ``simulate(plant, law, REFERENCE, **kw)`` on the loop of every plant and law
    (_loop.run_fixed: the forms chosen at run time), its final state and records."""
    from fxsmc.metrics import new_accumulator
    from fxsmc.simulation import _loop
    from fxsmc.simulation._system import record_width, workspace
    from fxsmc.simulation.simulate import prepare_run

    prep = prepare_run(plant, law, REFERENCE, **kw)
    x = prep.x0.copy()
    ws = workspace(plant.n, law.model.workspace_size(), plant.workspace_size(), prep.cfg.delay)
    out = np.zeros((prep.n_samples + 1, record_width(plant.n)))
    code, done = _loop.run_fixed(prep.system, prep.cfg, 0, prep.n_samples, prep.n_samples - 1, x, ws,
                                 new_accumulator(plant.n), out)
    assert code == 0 and done == prep.n_samples
    return x, out[:done]


@pytest.mark.parametrize("dynamics", ["straight", "generic"])
@pytest.mark.parametrize("law", [FCFSMC(b0=15.0, m1=0.9, m2=1.1), PDGravity(kp=400.0, kd=40.0)], ids=lambda c: c.name)
def test_the_loop_of_a_robots_forms_is_the_loop_of_every_plant_bit_for_bit(law, dynamics):
    """simulate runs the loop compiled for the run's forms (the robot's own ABA or its terms and a
    Cholesky solve; the split law or the whole one over the model's terms function), the
    generic loop chooses them at run time: the same statements, so the same bits."""
    import dataclasses

    from fxsmc.simulation import _loop
    from fxsmc.simulation._system import RECORD
    from fxsmc.simulation.simulate import prepare_run

    arm = RobotArm.example("panda", armature=0.1, payload_mass=1.5, payload_com=(0.0, 0.0, 0.1), dynamics=dynamics)
    law = dataclasses.replace(law, model=arm.nominal())
    kw = dict(q0=Q0, t_final=0.02, dt=1e-4)
    r = simulate(arm, law, REFERENCE, **kw)
    forms = _loop.loop_forms(prepare_run(arm, law, REFERENCE, **kw).system)
    assert forms == ("own_forward" if dynamics == "straight" else "general",
                     "split" if law.name == "fcfsmc" and dynamics == "straight" else "user")
    x, rec = _generic_run(arm, law, **kw)
    assert np.array_equal(r.q[-1], x[0]) and np.array_equal(r.dq[-1], x[1])
    for name in ("q", "dq", "s", "tau"):
        block = RECORD.names.index(name)
        assert np.array_equal(getattr(r, name), rec[:, 1 + block * 7:1 + (block + 1) * 7]), name


FIRST_RUN = """from numba.core import event
compiled = []
class L(event.Listener):
    def on_start(self, e): compiled.append(e.data['dispatcher'].py_func.__qualname__)
    def on_end(self, e): pass
from fxsmc import FCFSMC, constant_reference, simulate
from fxsmc.plants.robot import RobotArm
arm = RobotArm.example('panda')
with event.install_listener('numba:compile', L()):
    simulate(arm, FCFSMC(model=arm.nominal(), m1=0.9, m2=1.1), constant_reference([0.1] * 7), q0=[0.0] * 7,
             t_final=1e-3, dt=1e-4)
print(*compiled)
"""


@pytest.mark.slow
def test_a_first_panda_run_compiles_the_loop_of_its_forms_only(tmp_path):
    """With an empty cache, the Panda's first run compiles the loop of its own ABA and the split
    law, not the general forward dynamics (terms and Cholesky) nor the loop of every plant and
    law, which holds the two-link arm's closed form at each RK4 stage."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    compiled = subprocess.run([sys.executable, "-c", FIRST_RUN], env=env, check=True, capture_output=True,
                              text=True).stdout.split()
    assert "run_fixed_rk4__own_forward__split" in compiled and "fixed_time_smc_begin" in compiled
    assert not {"_forward_general", "run_fixed_rk4", "run_fixed", "fixed_time_smc_law"} & set(compiled), compiled

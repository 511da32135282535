"""A user's own law and plant run in the compiled loop without editing fxsmc."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from fxsmc._kinds import INTEGRATOR_RK4
from fxsmc import FCFSMC, ParameterError, SimulationDiverged, TwoLinkArm, UserPlant, paper_reference, simulate
from fxsmc.plants.two_link_kernel import two_link_terms
from fxsmc.plugins import STATUS_LAW_FAILED, law_kernel, plant_kernel
from fxsmc.simulation import _loop

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "super_twisting.py"


@pytest.fixture(scope="module")
def super_twisting():
    spec = importlib.util.spec_from_file_location("super_twisting", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules["super_twisting"] = module  # Numba's cache re-imports a kernel's module by name
    spec.loader.exec_module(module)
    return module.SuperTwisting


def test_super_twisting_example_settles_in_the_compiled_loop(super_twisting):
    simulate(TwoLinkArm.paper_true(), FCFSMC(), q0=[1.0, 1.5], t_final=0.01, dt=1e-4)
    loop = _loop.fixed_step_loop(2, INTEGRATOR_RK4, ("two_link", "two_link"))  # the paper arm's loop
    compiled = len(loop.signatures)
    r = simulate(TwoLinkArm.paper_true(), super_twisting(), paper_reference(), q0=[1.0, 1.5], t_final=4.0, dt=1e-4,
                 settling_threshold=1e-3, keep_every=100)
    assert r.status == "ok"
    assert all(t is not None and t < 3.0 for t in r.metrics.settling_time)
    assert np.all(np.abs(r.e[-1]) < 1e-5)
    assert len(loop.signatures) == compiled == 1  # no recompile for a new law


def test_the_law_state_persists_between_calls_and_resets(super_twisting):
    rt = super_twisting().realtime()
    q, z = np.array([0.5, 0.5]), np.zeros(2)
    first = rt(0.0, q, z, z, z, z).copy()
    later = rt(0.1, q, z, z, z, z).copy()  # the integral v has grown over 0.1 s of s > 0
    assert not np.allclose(first, later)
    rt.reset()
    assert rt(0.0, q, z, z, z, z) == pytest.approx(first)


def test_a_stateful_law_is_refused_by_the_adaptive_integrator(super_twisting):
    with pytest.raises(ParameterError, match="law with state"):
        simulate(TwoLinkArm.paper_true(), super_twisting(), q0=[1.0, 1.5], t_final=0.1, integrator="dopri5")


@plant_kernel
def user_two_link_terms(par, q, dq, M, cq, g, work):
    two_link_terms(par, q, dq, M, cq, g)


def test_a_user_plant_runs_the_general_path_and_matches_the_closed_form():
    arm = TwoLinkArm.paper_true()
    user = UserPlant(user_two_link_terms, n=2, parameters=arm.params())
    q, dq, tau = np.array([0.3, -0.7]), np.array([1.1, -0.4]), np.array([2.0, -1.0])
    assert user.forward_dynamics(q, dq, tau) == pytest.approx(arm.forward_dynamics(q, dq, tau), rel=1e-12)
    a = simulate(arm, FCFSMC(), q0=[1.0, 1.5], t_final=0.5, dt=1e-4, keep_every=100)
    b = simulate(user, FCFSMC(model=UserPlant(user_two_link_terms, n=2, parameters=TwoLinkArm.paper_nominal().params())),
                 q0=[1.0, 1.5], t_final=0.5, dt=1e-4, keep_every=100)
    assert b.q == pytest.approx(a.q, abs=1e-9)
    assert b.tau == pytest.approx(a.tau, rel=1e-9, abs=1e-9)


@law_kernel
def failing_law(par, gains, state, t, x, M0, out, W):
    for i in range(x.shape[1]):
        out[0, i] = 0.0
    return STATUS_LAW_FAILED if t >= 0.05 else 0


def test_a_law_that_fails_stops_the_run_with_a_message_and_keeps_what_it_computed():
    from dataclasses import dataclass, field

    from fxsmc import Controller

    @dataclass(frozen=True)
    class Failing(Controller):
        model: TwoLinkArm = field(default_factory=TwoLinkArm.paper_nominal)
        name = "failing"
        kernel = failing_law
        is_continuous = True

    with pytest.raises(SimulationDiverged, match="control law could not be evaluated") as err:
        simulate(TwoLinkArm.paper_true(), Failing(), q0=[1.0, 1.5], t_final=0.2, dt=1e-3)
    assert err.value.result.t[-1] == pytest.approx(0.049)


@pytest.mark.parametrize("law", ["fcfsmc", "fixed-tsmc", "sfsmc", "nftsmc", "pd-gravity"])
def test_the_realtime_object_does_not_allocate(law):
    """A real control loop calls it every period: no array may be created per call."""
    import tracemalloc

    from fxsmc.controllers import CONTROLLERS

    rt = CONTROLLERS[law]().realtime()
    q, dq, z = np.array([1.0, 1.5]), np.array([0.1, -0.2]), np.zeros(2)
    for _ in range(50):
        rt(0.0, q, dq, z, z, z)
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for k in range(2000):
        rt(k * 1e-3, q, dq, z, z, z)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    assert grown < 4096  # bytes over 2000 calls: nothing kept per call

"""The one body of eq. (68): the scalar kernels, their array wrappers, and the C traced from them."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from fxsmc import TwoLinkArm
from fxsmc._jit import jit
from fxsmc.plants.two_link_kernel import two_link_accel, two_link_forward, two_link_scalars, two_link_terms


@jit
def _wrappers(par, q, dq, f):
    M, cq, g, ddq = np.zeros((2, 2)), np.zeros(2), np.zeros(2), np.full(2, np.nan)
    two_link_terms(par, q, dq, M, cq, g)
    ok = two_link_forward(par, q, dq, f, ddq)
    return M, cq, g, ok, ddq


@jit
def _scalars(par, q, dq, f):
    trig = math.cos(q[0]), math.sin(q[1]), math.cos(q[1]), math.cos(q[0] + q[1])
    s = two_link_scalars(par[0], par[1], par[2], par[3], par[4], par[5], par[6], trig[0], trig[1], trig[2], trig[3],
                         dq[0], dq[1])
    a = two_link_accel(par[0], par[1], par[2], par[3], par[4], par[5], par[6], trig[0], trig[1], trig[2], trig[3],
                       dq[0], dq[1], f[0], f[1])
    return s, a


def states(rng, k=200):
    return rng.uniform(-4, 4, (k, 2)), rng.uniform(-5, 5, (k, 2)), rng.normal(0, 30, (k, 2))


@pytest.mark.parametrize("arm", [TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal()], ids=["true", "nominal"])
def test_wrappers_are_the_scalar_kernels_bitwise(arm, rng):
    par = arm.params()
    for q, dq, f in zip(*states(rng)):
        M, cq, g, ok, ddq = _wrappers(par, q, dq, f)
        (m11, m12, m22, cq1, cq2, g1, g2), (ok_s, a1, a2) = _scalars(par, q, dq, f)
        assert M.tolist() == [[m11, m12], [m12, m22]] and cq.tolist() == [cq1, cq2] and g.tolist() == [g1, g2]
        assert ok and ok_s and ddq.tolist() == [a1, a2]


def test_accel_solves_the_scalars_system(rng):
    """q̈ of two_link_accel satisfies M q̈ = f - C q̇ - G with the entries of two_link_scalars."""
    par = TwoLinkArm.paper_true().params()
    for q, dq, f in zip(*states(rng)):
        (m11, m12, m22, cq1, cq2, g1, g2), (ok, a1, a2) = _scalars(par, q, dq, f)
        M, r = np.array([[m11, m12], [m12, m22]]), np.array([f[0] - cq1 - g1, f[1] - cq2 - g2])
        assert ok and M @ [a1, a2] == pytest.approx(r, rel=1e-12, abs=1e-12 * np.abs(r).max())


def test_forward_refuses_an_indefinite_mass_matrix_and_leaves_ddq():
    par = TwoLinkArm.paper_true().params().copy()
    par[4] = -50.0  # I1 < 0: M11 < 0 < M22, det M < 0 at q2 = 0
    _, _, _, ok, ddq = _wrappers(par, np.zeros(2), np.zeros(2), np.ones(2))
    assert not ok and np.isnan(ddq).all()
    _, (ok_s, a1, a2) = _scalars(par, np.zeros(2), np.zeros(2), np.ones(2))
    assert not ok_s and (a1, a2) == (0.0, 0.0)


# --- the C's graph: the same kernels traced (fxsmc.export.trace) --------------------------------
def evaluate(graph, inputs: dict):
    """Run a traced graph on numbers, one node at a time: an interpreter independent of Numba and C.
    Returns (outputs by target, whether every check holds)."""
    env = dict(inputs)
    ops = {"*": lambda a, b: a * b, "+": lambda a, b: a + b, "-": lambda a, b: a - b, "/": lambda a, b: a / b,
           "neg": lambda a: -a, "cos": math.cos, "sin": math.sin}
    value = lambda a: a if isinstance(a, float) else env[a]  # noqa: E731
    for name, op, args in graph.live():
        with np.errstate(all="ignore"):
            env[name] = ops[op](*(np.float64(value(a)) for a in args))
    return {key: float(value(v)) for key, v in graph.outputs}, all(value(c) > 0.0 for c in graph.checks)


def named_inputs(arm, name, **arrays):
    out = {f"{name}_{field}": float(getattr(arm, field)) for field in ("l1", "l2", "m1", "m2", "I1", "I2", "g")}
    for array, values in arrays.items():
        out.update({f"{array}[{k}]": float(v) for k, v in enumerate(values)})
    return out


def test_traced_graphs_compute_what_the_compiled_kernels_compute(rng):
    """Operation by operation: the graph the C is printed from, run on numbers, equals the
    compiled kernels bitwise (the same operations in the same order and association)."""
    from fxsmc.export.model_c import forward_graph, terms_graph

    arm = TwoLinkArm.paper_nominal()
    terms, gravity, forward = terms_graph("nom"), terms_graph("nom", gravity_only=True), forward_graph("nom")
    assert {key[0] for key, _ in gravity.outputs} == {"g"} and gravity.size() < terms.size()
    for q, dq, f in zip(*states(rng, 100)):
        M, cq, g, ok, ddq = _wrappers(arm.params(), q, dq, f)
        out, _ = evaluate(terms, named_inputs(arm, "nom", q=q, dq=dq))
        assert [[out["M", i, j] for j in range(2)] for i in range(2)] == M.tolist()
        assert [out["cq", 0], out["cq", 1]] == cq.tolist() and [out["g", 0], out["g", 1]] == g.tolist()
        out_g, _ = evaluate(gravity, named_inputs(arm, "nom", q=q))
        assert [out_g["g", 0], out_g["g", 1]] == g.tolist()
        out, holds = evaluate(forward, named_inputs(arm, "nom", q=q, dq=dq, f=f))
        assert holds and ok and [out["ddq", 0], out["ddq", 1]] == ddq.tolist()


def test_traced_forward_checks_det_m():
    from fxsmc.export.model_c import forward_graph

    arm = SimpleNamespace(**{**vars(TwoLinkArm()), "I1": -50.0})  # M11 < 0 < M22: det M < 0 at q2 = 0
    _, holds = evaluate(forward_graph("nom"), named_inputs(arm, "nom", q=[0.0, 0.0], dq=[0.0, 0.0], f=[1.0, 1.0]))
    assert not holds


def _compare(x):
    return x if x < 1.0 else 0.0


def _branch(x):
    return 1.0 if x else 0.0


def _atan(x):
    return math.atan2(x, 1.0)


def _test_against_one(x):
    return 1.0 if x > 1.0 else 0.0


@pytest.mark.parametrize("fn, message", [(_compare, "no Python truth value, order"), (_branch, "no Python truth value"),
                                         (_atan, "math.atan2 cannot be traced"), (_test_against_one, "x > 0.0 only")])
def test_what_has_no_straight_line_c_is_refused(fn, message):
    from fxsmc.export.trace import Inputs, TraceError, traced
    from fxsmc.plants.straight_line import Graph

    with pytest.raises(TraceError, match=message):
        traced(fn)(Inputs(Graph(), "x")[0])

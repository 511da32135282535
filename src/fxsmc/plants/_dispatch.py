"""Compiled dispatch from a plant's kind code to its dynamics.

The loop evaluates a plant through a :class:`PlantData` (kind code, packed parameters, and the
compiled functions of a ``PLANT_USER``, :class:`~fxsmc.plugins.PlantFunctions`). The two-link arm
has a closed-form forward dynamics that is inlined into every integrator stage (it is the inner
loop); every other model goes through its own forward dynamics where it brings one (a robot's
ABA), else its terms and a Cholesky solve, kept out of line.

Adding a built-in model: a kind code in ``fxsmc._kinds``, a branch here, and a
:class:`~fxsmc.plants.base.Plant` subclass. A user's model needs no edit: see :mod:`fxsmc.plugins`.

Forms
-----
:func:`plant_forward` and :func:`plant_terms` choose at run time, so one loop compiles every
model's path. A run's plant has one of them, known before the loop is compiled: the *forms*
(:data:`FORWARD_FORMS`, :data:`TERMS_FORMS`, chosen by :func:`forward_form`, :func:`terms_form`)
are each one path alone, the same statements as that branch, for a loop compiled per form
(:func:`fxsmc.simulation._loop.fixed_step_loop`): the Panda's loop then holds no closed form of
the two-link arm at its four RK4 stages, the two-link arm's no general path.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import inline_kernel, jit, kernel
from .._kinds import PLANT_TWO_LINK, PLANT_USER
from .._linalg import solve_spd
from ..plugins import CompiledFunction, PlantFunctions, as_plant_terms
from .two_link_kernel import two_link_forward, two_link_terms


class PlantData(NamedTuple):
    """A plant as the compiled core sees it."""

    kind: int
    par: np.ndarray  # float64[:], the model's own layout
    # a PLANT_USER's compiled functions (fxsmc.plugins.PlantFunctions, flat: a parallel loop
    # cannot take a tuple inside a tuple), placeholders otherwise
    terms: CompiledFunction
    forward: CompiledFunction
    model_terms: CompiledFunction
    has_forward: bool
    has_model_terms: bool


@inline_kernel
def with_parameters(plant, par):
    """``plant`` with the packed parameters ``par`` (a batch run's own plant)."""
    return PlantData(plant.kind, par, plant.terms, plant.forward, plant.model_terms, plant.has_forward,
                     plant.has_model_terms)


@kernel
def _no_terms(par, q, dq, M, cq, g, work):
    """Placeholder terms function of the built-in models (never called)."""


def no_terms() -> PlantFunctions:
    return as_plant_terms(_no_terms)


@inline_kernel
def builtin_terms(kind, par, q, dq, M, cq, g, work):
    """M(q), C(q, q̇) q̇ and G(q) of a built-in model."""
    if kind == PLANT_TWO_LINK:
        two_link_terms(par, q, dq, M, cq, g)
    else:
        raise ValueError("unknown plant kind")


@inline_kernel
def plant_terms(plant, q, dq, M, cq, g, work):
    """Fill M(q), C(q, q̇) q̇ and G(q) of eq. (9)."""
    if plant.kind == PLANT_USER:
        plant.terms(plant.par, q, dq, M, cq, g, work)
    else:
        builtin_terms(plant.kind, plant.par, q, dq, M, cq, g, work)


@inline_kernel
def plant_forward(plant, q, dq, f, ddq, M, cq, g, L, work):
    """q̈ = M(q)^-1 (f - C q̇ - G): closed form where the model has one, else the plant's own
    forward dynamics where it brings one (a robot's ABA), else from :func:`plant_terms` and a
    Cholesky solve (M, cq, g, L, work are scratch). False if M is not positive definite."""
    if plant.kind == PLANT_TWO_LINK:
        return two_link_forward(plant.par, q, dq, f, ddq)
    # a robot arrives as PLANT_USER with its functions (RobotArm.compiled): no robot kernel is
    # compiled into the loop, which then compiles in half the time for every plant
    return _forward_general(plant, q, dq, f, ddq, M, cq, g, L, work)


@kernel
def _forward_general(plant, q, dq, f, ddq, M, cq, g, L, work):
    """The general path of :func:`plant_forward`, kept out of line: inlined at every integrator
    stage it would multiply the compile time for models that have a closed form."""
    if plant.has_forward:
        return plant.forward(plant.par, q, dq, f, ddq, work)
    plant_terms(plant, q, dq, M, cq, g, work)
    n = q.shape[0]
    for i in range(n):
        f[i] -= cq[i] + g[i]
    return solve_spd(M, f, ddq, L)


@inline_kernel
def two_link_forward_of(plant, q, dq, f, ddq, M, cq, g, L, work):
    """:func:`plant_forward` of the two-link arm (eq. 68): its closed form."""
    return two_link_forward(plant.par, q, dq, f, ddq)


@inline_kernel
def own_forward(plant, q, dq, f, ddq, M, cq, g, L, work):
    """:func:`plant_forward` of a plant that brings its own forward dynamics (a robot's ABA)."""
    return plant.forward(plant.par, q, dq, f, ddq, work)


@inline_kernel
def two_link_terms_of(plant, q, dq, M, cq, g, work):
    """:func:`plant_terms` of the two-link arm (eq. 68)."""
    two_link_terms(plant.par, q, dq, M, cq, g)


@inline_kernel
def user_terms(plant, q, dq, M, cq, g, work):
    """:func:`plant_terms` of a PLANT_USER: its terms function."""
    plant.terms(plant.par, q, dq, M, cq, g, work)


#: :func:`plant_forward` by form (see the module's docstring): "general" is the path of every
#: model without a closed form, the plant's own forward dynamics or its terms and a Cholesky solve
FORWARD_FORMS = {"two_link": two_link_forward_of, "own_forward": own_forward, "general": _forward_general}
#: :func:`plant_terms` by form; "general" is the run-time choice itself
TERMS_FORMS = {"two_link": two_link_terms_of, "user": user_terms, "general": plant_terms}


def forward_form(plant: PlantData) -> str:
    """The :data:`FORWARD_FORMS` key of ``plant``'s forward dynamics (the branch of
    :func:`plant_forward` it takes)."""
    if plant.kind == PLANT_TWO_LINK:
        return "two_link"
    return "own_forward" if plant.has_forward else "general"


def terms_form(plant: PlantData) -> str:
    """The :data:`TERMS_FORMS` key of ``plant``'s terms (the branch of :func:`plant_terms` it takes)."""
    if plant.kind == PLANT_TWO_LINK:
        return "two_link"
    return "user" if plant.kind == PLANT_USER else "general"


@jit
def evaluate_builtin_terms(kind, par, q, dq, M, cq, g, work):
    """Python entry to :func:`builtin_terms`: arrays and scalars only, so that Numba's fast
    argument path applies (typing a NamedTuple from Python costs about 20 µs a call)."""
    builtin_terms(kind, par, q, dq, M, cq, g, work)


@jit
def evaluate_forward(plant, q, dq, f, ddq, work):
    """Python entry to :func:`plant_forward` (allocates its scratch)."""
    n = q.shape[0]
    return plant_forward(plant, q, dq, f, ddq, np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros((n, n)), work)

"""Compiled dispatch from a plant kind code to its dynamics kernel.

Adding a compiled model: give it a code here, a kernel with the signature of
``two_link_terms`` (and optionally a closed-form forward dynamics like ``two_link_forward``)
and a :class:`~fxsmc.plants.base.Plant` subclass whose ``kind`` is the code.
"""

from __future__ import annotations


from .._jit import inline_kernel, kernel
from .._linalg import solve_spd
from .two_link_kernel import two_link_forward, two_link_terms

TWO_LINK = 1


@inline_kernel
def plant_terms(kind, par, q, dq, M, cq, g):
    """Fill M(q), C(q, q̇) q̇ and G(q) for the model ``kind`` with parameters ``par``."""
    if kind == TWO_LINK:
        two_link_terms(par, q, dq, M, cq, g)
    else:
        raise ValueError("unknown plant kind")


@inline_kernel
def plant_forward(kind, par, q, dq, f, ddq, M, cq, g, L):
    """q̈ = M(q)^-1 (f - C q̇ - G): closed form where the model has one, else from
    :func:`plant_terms` and a Cholesky solve (M, cq, g, L are scratch). False if M is singular."""
    if kind == TWO_LINK:
        return two_link_forward(par, q, dq, f, ddq)
    return _forward_from_terms(kind, par, q, dq, f, ddq, M, cq, g, L)


@kernel
def _forward_from_terms(kind, par, q, dq, f, ddq, M, cq, g, L):
    """The general path of :func:`plant_forward`, kept out of line: inlined at every integrator
    stage it would multiply the compile time for models that have a closed form."""
    plant_terms(kind, par, q, dq, M, cq, g)
    for i in range(q.shape[0]):
        f[i] -= cq[i] + g[i]
    return solve_spd(M, f, ddq, L)

"""Compiled dispatch from a plant kind code to its dynamics kernel.

Adding a compiled model: give it a code here, a kernel with the signature of
``two_link_terms`` and a :class:`~fxsmc.plants.base.Plant` subclass whose ``kind`` is the code.
"""

from __future__ import annotations


from .._jit import inline_kernel

from .two_link_kernel import two_link_terms

TWO_LINK = 1


@inline_kernel
def plant_terms(kind, par, q, dq, M, cq, g):
    """Fill M(q), C(q, q̇) q̇ and G(q) for the model ``kind`` with parameters ``par``."""
    if kind == TWO_LINK:
        two_link_terms(par, q, dq, M, cq, g)
    else:
        raise ValueError("unknown plant kind")

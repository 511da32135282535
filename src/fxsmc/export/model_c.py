"""The two-link arm of eq. (68) in C, traced from its one Python body: M(q), C(q, q̇) q̇ and G(q)
for the law's nominal model, and the closed-form forward dynamics for the example's true plant.

The C functions are the kernels of :mod:`fxsmc.plants.two_link_kernel` (``two_link_terms``,
``two_link_forward``, which call ``two_link_scalars`` and ``two_link_accel``) run on symbols
(:mod:`fxsmc.export.trace`) and printed by :func:`fxsmc.export.straight_c.c_body`: the same
operations in the same order and association, so the C cannot drift from the Python. The arm's
parameters (the public fields of :class:`~fxsmc.plants.TwoLinkArm`, in the kernel's layout) are
constants named ``<name>_l1`` etc.
"""

from __future__ import annotations

from ..plants import TwoLinkArm
from ..plants.straight_line import Graph
from ..plants.two_link_kernel import PARAMETERS, two_link_forward, two_link_terms
from ._target import ExportError, Target
from .straight_c import c_body
from .trace import Inputs, Outputs, traced

#: the arm's parameters, in the kernel's layout (fields of TwoLinkArm of the same names)
FIELDS = PARAMETERS.names
#: the parameters that G(q) depends on (I1, I2 enter M only)
GRAVITY_FIELDS = ("l1", "l2", "m1", "m2", "g")


def check_model(model, what: str):
    """The models export-c writes: the two-link arm of eq. (68) and robots from URDF."""
    from .robot_c import is_robot

    if not (isinstance(model, TwoLinkArm) or is_robot(model)):
        raise ExportError(f"{what} is a {type(model).__name__}; export-c writes the two-link arm of eq. (68) "
                          "(model = 'two-link' or 'cobot') and robots from URDF (model = 'robot') only")
    return model


def constants(arm: TwoLinkArm, name: str, target: Target, real: str = "real", fields=FIELDS) -> str:
    """``static const real nom_l1 = 1.0;`` ... for the parameters of eq. (68) in ``fields``."""
    return "\n".join(f"static const {real} {name}_{f} = {target.lit(getattr(arm, f))};" for f in fields)


def traced_graph(kernel, name: str, inputs: tuple[str, ...], outputs: tuple[str, ...]) -> Graph:
    """``kernel(par, *inputs, *outputs)`` run on symbols: ``par[k]`` is the constant ``name_<field k>``."""
    graph = Graph()
    par = Inputs(graph, lambda k: f"{name}_{FIELDS[k]}")
    traced(kernel)(par, *(Inputs(graph, a) for a in inputs), *(Outputs(graph, a) for a in outputs))
    return graph


def terms_graph(name: str, gravity_only: bool = False) -> Graph:
    """``two_link_terms`` traced (outputs M, cq, g), or its G alone."""
    graph = traced_graph(two_link_terms, name, ("q", "dq"), ("M", "cq", "g"))
    if gravity_only:  # G alone: the printer drops every node that M and C q̇ needed only
        graph.outputs = [(key, value) for key, value in graph.outputs if key[0] == "g"]
    return graph


def forward_graph(name: str) -> Graph:
    """``two_link_forward`` traced (outputs ddq; its check det M > 0)."""
    return traced_graph(two_link_forward, name, ("q", "dq", "f"), ("ddq",))


def terms_function(t: Target, name: str = "nom") -> str:
    """``nom_terms(q, dq, M, cq, g)``: M(q), C(q, q̇) q̇ and G(q) of eq. (68) in the law's real type."""
    body = c_body(terms_graph(name), t, "real", {"cos": "fx_cos", "sin": "fx_sin"})
    return f"""
/* M(q), C(q, dq) dq and G(q) of eq. (68), traced from fxsmc.plants.two_link_kernel.two_link_terms:
   point masses at the link ends, I1 in M11 and I2 in M22 only, gravity in the plane of the arm
   with q1 from the horizontal */
static void {name}_terms(const real q[N], const real dq[N], real M[N][N], real cq[N], real g[N])
{{
{body}
}}
"""


def gravity_function(t: Target, name: str = "nom") -> str:
    """``nom_gravity(q, g)``: G(q) of eq. (68) alone (the safe value of a rejected input)."""
    body = c_body(terms_graph(name, gravity_only=True), t, "real", {"cos": "fx_cos", "sin": "fx_sin"})
    return f"""
/* G(q) of eq. (68), traced from fxsmc.plants.two_link_kernel.two_link_terms */
static void {name}_gravity(const real q[N], real g[N])
{{
{body}
}}
"""


def forward_function(t: Target, name: str = "plant") -> str:
    """``plant_forward(q, dq, f, ddq)``: q̈ = M(q)^-1 (f - C q̇ - G) of eq. (68) in closed form,
    in double (the example's true plant, ``t`` a double target); returns 0 if M is not positive
    definite."""
    body = c_body(forward_graph(name), t, "double", {"cos": "cos", "sin": "sin"})
    return f"""
/* ddq = M(q)^-1 (f - C(q, dq) dq - G(q)) of eq. (68) in closed form, traced from
   fxsmc.plants.two_link_kernel.two_link_forward; 0 if M is not positive definite */
static int {name}_forward(const double q[2], const double dq[2], const double f[2], double ddq[2])
{{
{body}
}}
"""

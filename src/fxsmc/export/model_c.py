"""The two-link arm of eq. (68) in C: M(q), C(q, q̇) q̇ and G(q) for the law's nominal model,
and the closed-form forward dynamics for the example's true plant.

Transcribed from :mod:`fxsmc.plants.two_link_kernel` (the same operations in the same order),
with the arm's parameters (the public fields of :class:`~fxsmc.plants.TwoLinkArm`) written as
constants named ``<name>_l1`` etc.
"""

from __future__ import annotations

from ..plants import TwoLinkArm
from ._target import ExportError, Target

FIELDS = ("l1", "l2", "m1", "m2", "I1", "I2", "g")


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


#: the parameters that G(q) depends on (I1, I2 enter M only)
GRAVITY_FIELDS = ("l1", "l2", "m1", "m2", "g")


def terms_function(name: str = "nom") -> str:
    """``nom_terms(q, dq, M, cq, g)``: M(q), C(q, q̇) q̇ and G(q) of eq. (68)."""
    return f"""
/* M(q), C(q, dq) dq and G(q) of eq. (68): point masses at the link ends, I1 in M11 and I2 in
   M22 only, gravity in the plane of the arm with q1 from the horizontal */
static void {name}_terms(const real q[N], const real dq[N], real M[N][N], real cq[N], real g[N])
{{
    const real l1 = {name}_l1, l2 = {name}_l2, m1 = {name}_m1, m2 = {name}_m2;
    const real c2 = fx_cos(q[1]);
    const real s2 = fx_sin(q[1]);
    const real a = m2 * l1 * l2;
    const real c12 = fx_cos(q[0] + q[1]);
    M[0][0] = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + R(2.0) * a * c2 + {name}_I1;
    M[0][1] = m2 * l2 * l2 + a * c2;
    M[1][0] = M[0][1];
    M[1][1] = m2 * l2 * l2 + {name}_I2;
    cq[0] = -a * s2 * dq[1] * (R(2.0) * dq[0] + dq[1]);
    cq[1] = a * s2 * dq[0] * dq[0];
    g[0] = (m1 + m2) * {name}_g * l1 * fx_cos(q[0]) + m2 * {name}_g * l2 * c12;
    g[1] = m2 * l2 * {name}_g * c12;
}}
"""


def gravity_function(name: str = "nom") -> str:
    """``nom_gravity(q, g)``: G(q) of eq. (68) alone (the safe value of a rejected input)."""
    return f"""
/* G(q) of eq. (68) */
static void {name}_gravity(const real q[N], real g[N])
{{
    const real l1 = {name}_l1, l2 = {name}_l2, m1 = {name}_m1, m2 = {name}_m2;
    const real c12 = fx_cos(q[0] + q[1]);
    g[0] = (m1 + m2) * {name}_g * l1 * fx_cos(q[0]) + m2 * {name}_g * l2 * c12;
    g[1] = m2 * l2 * {name}_g * c12;
}}
"""


def forward_function(name: str = "plant") -> str:
    """``plant_forward(q, dq, f, ddq)``: q̈ = M(q)^-1 (f - C q̇ - G) of eq. (68) in closed form,
    in double (the example's true plant); returns 0 if M is not positive definite."""
    return f"""
/* ddq = M(q)^-1 (f - C(q, dq) dq - G(q)) of eq. (68) in closed form; 0 if M is singular */
static int {name}_forward(const double q[2], const double dq[2], const double f[2], double ddq[2])
{{
    const double l1 = {name}_l1, l2 = {name}_l2, m1 = {name}_m1, m2 = {name}_m2;
    const double q1 = q[0], q2 = q[1], w1 = dq[0], w2 = dq[1];
    const double c2 = cos(q2);
    const double s2 = sin(q2);
    const double a = m2 * l1 * l2;
    const double b = m2 * l2 * l2;
    const double m11 = (m1 + m2) * l1 * l1 + b + 2.0 * a * c2 + {name}_I1;
    const double m12 = b + a * c2;
    const double m22 = b + {name}_I2;
    const double c12 = cos(q1 + q2);
    const double g2 = m2 * l2 * {name}_g * c12;
    const double g1 = (m1 + m2) * {name}_g * l1 * cos(q1) + g2;
    const double r1 = f[0] + a * s2 * w2 * (2.0 * w1 + w2) - g1;
    const double r2 = f[1] - a * s2 * w1 * w1 - g2;
    const double det = m11 * m22 - m12 * m12;
    if (!(det > 0.0))
        return 0;
    ddq[0] = (m22 * r1 - m12 * r2) / det;
    ddq[1] = (m11 * r2 - m12 * r1) / det;
    return 1;
}}
"""

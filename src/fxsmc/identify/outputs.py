"""What ``fxsmc identify`` writes: ``identified.urdf``, ``identify.json``, ``residuals.png``.

Standard deviations of a body's mass, centre of mass and inertia come from the base parameters'
covariance, propagated to first order (gradient g of the quantity in the parameters x:
var = gᵀ F⁺ g, F = Kᵀ cov(β̂)⁻¹ K the information the log carries about x). A quantity whose
gradient leaves the span of F (a grouped parameter, or one the log does not excite) has no
standard deviation from the data: it is written as null, and its value is the consistent fit's
choice pulled toward the URDF.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import output_set, save_figure, write_json
from ..report import write_report
from .run import IdentifyResult
from .solve import body_properties
from .urdf import write_identified_urdf

FILES = ("identified.urdf", "identify.json", "residuals.png", "report.html")


def _properties_vector(theta10: np.ndarray) -> np.ndarray:
    m, c, I = body_properties(theta10)
    return np.r_[m, c, I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]]


def property_std(result: IdentifyResult) -> list[np.ndarray | None]:
    """Per identified body (all, or the payload), the standard deviations of
    [m, c (3), Ixx, Ixy, Ixz, Iyy, Iyz, Izz] (None where the data does not determine it)."""
    ident = result.identification
    F = ident.information
    w, V = np.linalg.eigh(0.5 * (F + F.T))
    keep = w > w.max() * 1e-12
    Fp = (V[:, keep] / w[keep]) @ V[:, keep].T
    P = V[:, keep] @ V[:, keep].T  # projector on the span of F
    nbody = 1 if ident.options.payload else ident.n
    out = []
    for j in range(nbody):
        th = ident.x[10 * j : 10 * j + 10]
        f0 = _properties_vector(th)
        G = np.zeros((f0.size, ident.x.size))
        for k in range(10):
            h = 1e-7 * max(abs(th[k]), 1e-3)
            e = np.zeros(10)
            e[k] = h
            G[:, 10 * j + k] = (_properties_vector(th + e) - _properties_vector(th - e)) / (2 * h)
        std = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", G, Fp, G), 0.0))
        seen = np.linalg.norm(G - G @ P, axis=1) <= 1e-6 * np.maximum(np.linalg.norm(G, axis=1), 1e-300)
        out.append(np.where(seen, std, np.nan))
    return out


def _known(values, free) -> list:
    """``values`` as floats, null where the log leaves the parameter free (its variance unbounded)."""
    return [None if f else float(v) for v, f in zip(values, free)]


def summary(result: IdentifyResult) -> dict:
    """The content of ``identify.json`` (docs/identify.md lists the keys)."""
    ident = result.identification
    n = ident.n
    names = result.arm.joint_names
    stds = property_std(result)
    bodies = []
    for j in range(n):
        m, c, I = body_properties(ident.theta[10 * j : 10 * j + 10])
        std = None
        if not ident.options.payload:
            std = stds[j]
        elif j == n - 1:
            std = stds[0]  # the payload's uncertainty is the last body's
        entry = dict(joint=names[j], mass=m, com=c.tolist(), inertia=I.tolist(),
                     source="identified" if (not ident.options.payload or j == n - 1) else "urdf")
        entry["mass_std"] = None if std is None else std[0]
        entry["com_std"] = None if std is None else std[1:4].tolist()
        entry["inertia_std"] = None if std is None else _sym(std[4:]).tolist()
        bodies.append(entry)
    nb = ident.beta.size
    free = np.zeros(nb, bool) if ident.beta_undetermined is None else ident.beta_undetermined
    friction = [dict(joint=names[j], viscous=float(ident.phi[3 * j]), coulomb=float(ident.phi[3 * j + 1]),
                     offset=float(ident.phi[3 * j + 2])) for j in range(n)]
    out = dict(
        samples=result.samples, train=len(result.train), test=len(result.test),
        base_parameters=dict(
            names=ident.base.labels(), values=ident.beta.tolist(), std=_known(np.sqrt(np.diag(ident.beta_cov)), free),
            groups=ident.base.groups(),
            covariance=[[None] * len(row) if free[i] else _known(row, free) for i, row in enumerate(ident.beta_cov)],
            unexcited=list(ident.unexcited),
            # the random states that chose which parameters are independent (the labels depend on
            # them, the span does not): fxsmc bounds rebuilds the same structure from it
            structure_seed=ident.options.seed),
        condition_number=ident.condition_number,
        rms_urdf=result.rms["urdf"], rms_identified=result.rms["identified"],
        max_abs_identified_test=result.max_abs_identified_test,
        bodies=bodies, friction=friction, friction_smoothing=ident.options.friction_smoothing,
        physically_consistent=ident.physically_consistent,
    )
    if ident.options.payload:
        m, c, I = body_properties(ident.payload)
        out["payload"] = dict(mass=m, com=c.tolist(), inertia=I.tolist())
    return out


def _sym(v6: np.ndarray) -> np.ndarray:
    xx, xy, xz, yy, yz, zz = v6
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def residuals_figure(result: IdentifyResult):
    """Measured and predicted torque on the held-out part, one panel per joint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = result.identification.n
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.6 * n + 0.8), sharex=True, squeeze=False)
    t = result.test.t
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(t, result.test.tau[:, j], "k", lw=1.0, label="measured")
        ax.plot(t, result.tau_urdf_test[:, j], color="tab:red", lw=0.8, alpha=0.8, label="URDF")
        ax.plot(t, result.tau_identified_test[:, j], color="tab:blue", lw=0.8, ls="--", label="identified")
        ax.set_ylabel(f"τ{j + 1} (N m)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", ncol=3, fontsize=8)
    axes[-1, 0].set_xlabel("t (s), held-out part")
    fig.tight_layout()
    return fig


def write_outputs(result: IdentifyResult, out: str | Path) -> Path:
    """The three files into ``out``, whole or not at all."""
    import matplotlib.pyplot as plt

    arm = result.arm
    data = summary(result)
    fig = residuals_figure(result)
    try:
        with output_set(out) as tmp:
            write_identified_urdf(arm.urdf, dict(arm.locked_joints), result.identification.theta, tmp / "identified.urdf")
            write_json(tmp / "identify.json", data)
            save_figure(fig, tmp / "residuals.png")
            write_report(tmp)
    finally:
        plt.close(fig)
    return Path(out)


__all__ = ["FILES", "summary", "write_outputs", "residuals_figure", "property_std"]

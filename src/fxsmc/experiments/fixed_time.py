"""Fixed time against finite time: settling time against the initial error norm ‖e(0)‖ from
1e-3 to 1e3 rad for FCFSMC (30-35), Fixed TSMC (70), SFSMC (71) and NFTSMC (72) on the paper's
arm, beside Theorem 2's T_max (eqs. 44-46). The fixed-time laws' settling time should flatten as
‖e(0)‖ grows, the finite-time ones' grow; the peak torque says what a motor would need."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..bounds import settling_time_bound
from ..plants import TwoLinkArm
from ..plotting import plt
from ..references import paper_reference
from ..simulation import simulate_batch
from ._common import dump, paper_controller, save

LAWS = ("fcfsmc", "fixed-tsmc", "sfsmc", "nftsmc")
#: ‖e(0)‖ in rad, half a decade apart
NORMS = np.logspace(-3, 3, 13)
#: e(0) along (1, 1)/√2 with ė(0) = 0: both joints start equally far from q_d(0)
DIRECTION = np.array([1.0, 1.0]) / np.sqrt(2.0)


def _later_joint(b) -> np.ndarray:
    """Settling time of the later joint per run (NaN unless every joint settled)."""
    return np.where(b.settled, np.max(np.nan_to_num(b.settling_time, nan=np.inf), axis=1), np.nan)


def _starts(norms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q(0), q̇(0) at ‖e(0)‖ = norms along DIRECTION, ė(0) = 0."""
    qd0, dqd0 = paper_reference().evaluate(0.0)[:2]
    return qd0 + norms[:, None] * DIRECTION, np.repeat(dqd0[None, :], norms.size, axis=0)


def _batch(law, q0s, dq0s, t_final: float, dt: float):
    return simulate_batch(TwoLinkArm.paper_true(), law, paper_reference(), q0s=q0s, dq0s=dq0s, t_final=t_final, dt=dt,
                          integrator="rk4")


def warm_ups(M0: str = "nominal", dt: float = 1e-5) -> list:
    """Independent compile jobs of :func:`run` (:mod:`._warmup`), each its batches over a few
    steps: the lane engine of FCFSMC and Fixed TSMC, then the generic batch of SFSMC and NFTSMC."""
    def batches(names):
        q0s, dq0s = _starts(NORMS[:1])
        for name in names:
            _batch(paper_controller(name, M0=M0), q0s, dq0s, 10 * dt, dt)
    return [lambda: batches(LAWS[:2]), lambda: batches(LAWS[2:])]


def run(out: Path, t_final: float = 6.0, dt: float = 1e-5, M0: str = "nominal", progress=None) -> dict:
    q0s, dq0s = _starts(NORMS)
    bound = settling_time_bound(2, **{k: getattr(paper_controller("fcfsmc", M0=M0), k)
                                      for k in ("k", "K0", "K1", "K2", "r", "p", "q", "m1", "m2")})
    table = {}
    for j, name in enumerate(LAWS):
        law = paper_controller(name, M0=M0)
        b = _batch(law, q0s, dq0s, t_final, dt)
        st, peak, status, message = _later_joint(b), b.peak_torque.copy(), b.status.copy(), b.message.copy()
        used = np.full(NORMS.size, dt)
        # at large ‖e(0)‖ the torques make the loop stiff and RK4 at dt can blow up where the law
        # does not: rerun those starts at dt / 10 and say which step each point used
        bad = np.flatnonzero(status == "diverged")
        if bad.size:
            fine = _batch(law, q0s[bad], dq0s[bad], t_final, dt / 10)
            st[bad], peak[bad], status[bad], message[bad] = _later_joint(fine), fine.peak_torque, fine.status, fine.message
            used[bad] = dt / 10
        table[name] = dict(settling_time=[None if np.isnan(v) else float(v) for v in st],
                           peak_torque=[float(v) if np.isfinite(v) else None for v in peak],
                           status=[("not-settled" if s == "ok" and np.isnan(v) else str(s)) for s, v in zip(status, st)],
                           message=[str(m) for m in message], dt=used.tolist(),
                           diverged_at_dt=[bool(k in bad) for k in range(NORMS.size)])
        if progress:
            progress((j + 1) / len(LAWS))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for name in LAWS:
        st = np.array([np.nan if v is None else v for v in table[name]["settling_time"]])
        pk = np.array([np.nan if v is None else v for v in table[name]["peak_torque"]])
        line, = axes[0].loglog(NORMS, st, "o-", label=name)
        bad = np.isnan(st)
        if bad.any():
            axes[0].loglog(NORMS[bad], np.full(bad.sum(), t_final), "x", color=line.get_color(), ms=9)
        axes[1].loglog(NORMS, pk, "o-", label=name)
    axes[0].axhline(bound.T_max, color="k", ls="--", label=f"T_max = {bound.T_max:.3g} s")
    axes[0].axhline(t_final, color="0.6", ls=":", lw=1)
    axes[0].set_xlabel("‖e(0)‖ (rad)")
    axes[0].set_ylabel("settling time (s), later joint")
    axes[0].set_title(f"x: not settled within {t_final:g} s or diverged (also at dt/10)")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("‖e(0)‖ (rad)")
    axes[1].set_ylabel("peak |τ| (Nm)")
    axes[1].set_title("torque the law asks for (diverged runs: until they stop)")
    fig.tight_layout()
    data = dict(initial_error_norm=NORMS.tolist(), direction=DIRECTION.tolist(), t_final=t_final, dt=dt,
                integrator="rk4", bound=dict(T_r=bound.T_r, T_s=bound.T_s, T_max=bound.T_max), laws=table)
    files = [save(fig, out, "fixed_time_vs_error.png"), dump(out, "fixed_time.json", data)]
    return dict(files=files, **data)

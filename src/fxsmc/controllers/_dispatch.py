"""Compiled dispatch from a controller kind code to its law's kernel."""

from __future__ import annotations


from .._jit import inline_kernel

from .base import FCFSMC_KIND, FIXED_TSMC_KIND, NFTSMC_KIND, OPEN_LOOP_KIND, PD_GRAVITY_KIND, SFSMC_KIND
from .fcfsmc import fixed_time_smc_torque
from .nftsmc import nftsmc_torque
from .open_loop import open_loop_torque
from .pd_gravity import pd_gravity_torque
from .sfsmc import sfsmc_torque


@inline_kernel
def controller_torque(kind, par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W):
    """τ, its parts and s for the law ``kind`` (FCFSMC and Fixed TSMC share one kernel)."""
    if kind == FCFSMC_KIND or kind == FIXED_TSMC_KIND:
        fixed_time_smc_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W)
    elif kind == SFSMC_KIND:
        sfsmc_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W)
    elif kind == NFTSMC_KIND:
        nftsmc_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W)
    elif kind == PD_GRAVITY_KIND:
        pd_gravity_torque(par, model_kind, model_par, t, q, dq, qd, dqd, ddqd, tau, parts, s, W)
    elif kind == OPEN_LOOP_KIND:
        open_loop_torque(par, t, tau, parts, s)
    else:
        raise ValueError("unknown controller kind")

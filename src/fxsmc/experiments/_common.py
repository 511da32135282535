"""What the reproduction experiments share: the paper's setups by name, and output helpers."""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .. import plotting
from .._io import save_figure, write_json
from ..controllers import FCFSMC, NFTSMC, SFSMC, Controller, FixedTSMC
from ..disturbances import paper_disturbance
from ..plants import TwoLinkArm
from ..references import paper_reference
from ..simulation import SimulationResult, simulate

from ..paper import DT as PAPER_DT
from ..paper import Q0 as PAPER_Q0


def paper_controller(name: str, p: float | None = None, M0: str = "nominal") -> Controller:
    """The Section 4 configuration of each law (Table 1 and the text of Sections 4.1-4.2)."""
    if name == "fcfsmc":
        return FCFSMC(p=p if p is not None else 0.5, M0=M0)
    if name == "fixed-tsmc":
        return FixedTSMC(p=p if p is not None else 0.5, M0=M0)
    if name == "sfsmc":
        return SFSMC(M0=M0)
    if name == "nftsmc":
        return NFTSMC(M0=M0)
    raise ValueError(f"unknown controller {name!r}")


def paper_run(name: str, p: float | None = None, *, disturbance: bool = False, M0: str = "nominal",
              t_final: float = 5.0, q0=PAPER_Q0, keep_every: int = 100, frequency: str = "200pi",
              dt: float = PAPER_DT) -> SimulationResult:
    """One closed-loop run of Section 4 at the paper's 1e-5 s step with RK4."""
    return simulate(TwoLinkArm.paper_true(), paper_controller(name, p, M0), paper_reference(),
                    paper_disturbance(frequency) if disturbance else None, q0=list(q0), t_final=t_final, dt=dt,
                    integrator="rk4", keep_every=keep_every)


def run_all(fn, items, progress=None, share: float = 1.0) -> list:
    """``[fn(item) for item in items]`` on one thread per core: the compiled loop releases the GIL,
    and each run is independent and deterministic, so the results are those of the plain loop,
    in the same order. ``progress`` gets the completed fraction times ``share``."""
    items = list(items)
    done, lock = [0], threading.Lock()

    def one(item):
        result = fn(item)
        if progress:
            with lock:
                done[0] += 1
                progress(share * done[0] / len(items))
        return result

    workers = max(1, min(len(items), os.cpu_count() or 1))
    if workers == 1:
        return [one(item) for item in items]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, items))


def save(fig, out: Path, name: str) -> str:
    save_figure(fig, out / name)
    plotting.close(fig)
    return name


def dump(out: Path, name: str, data) -> str:
    write_json(out / name, data)
    return name


def deviation(value: float, paper: float) -> float | None:
    """Relative deviation from the paper's value (None where the paper's value is 0)."""
    return None if paper == 0 else (value - paper) / abs(paper)

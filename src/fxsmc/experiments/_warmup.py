"""Compile a reproduction's later kernels in a second process while the first experiments run.

With an empty compiled cache, ``fxsmc reproduce`` spends most of its time in Numba, one kernel
after another on one core. Kernels that do not call each other compile independently, and the
disk cache is shared between processes (:mod:`fxsmc._jit`): a kernel that another process has
compiled and saved is loaded, not compiled. So while the reproduction runs its experiments in
order, a second process compiles the kernels of the later ones: an experiment module lists its
independent compile jobs as ``warm_ups(M0)`` (its own runs over a few steps, so they compile
exactly the specialisations that the experiment will call), and the second process runs every
job of the selected experiments but the one the reproduction starts with itself.
Nothing is shared but the cache: results are those of a single process, bit for bit (the same
kernels, compiled the same way). Before a later experiment the reproduction waits until the
second process has finished that experiment's jobs (it reports each on its standard output), so
that no kernel is compiled by both: on a machine whose cores are all busy the two would share a
core and a duplicate would cost its whole compile time (measured: a full ``fxsmc reproduce`` at
load 5 on 2 cores, 190 s in one process, 335 s with both compiling the lanes).

It starts only where it can help: at least two cores, and the loop of the paper's runs (RK4 over
the two-link arm's forms, :data:`PAPER_FORMS`) not yet in the cache for these sources. ``FXSMC_WARMUP=0`` turns it off.

    python -m fxsmc.experiments._warmup --m0 nominal fixed-time:0 fixed-time:1
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

from . import EXPERIMENTS


def _jobs(name: str, M0: str) -> list:
    warm_ups = getattr(EXPERIMENTS[name][0], "warm_ups", None)
    return warm_ups(M0) if warm_ups else []


def plan(selected: list[str], M0: str) -> list[str]:
    """The jobs ("experiment:index") the second process takes: every job of the selected
    experiments in the command's order, but the first experiment's first (the reproduction
    starts with it)."""
    jobs = [f"{name}:{i}" for name in selected for i in range(len(_jobs(name, M0)))]
    return jobs[1:] if jobs and jobs[0].startswith(f"{selected[0]}:") else jobs


#: the loop forms of the reproduction's runs on the paper's arm (``simulation._loop.loop_forms``:
#: the two-link closed form, the whole law over the two-link nominal model)
PAPER_FORMS = ("two_link", "two_link")


def cache_is_cold() -> bool:
    from .._jit import is_cached
    from .._kinds import INTEGRATOR_RK4
    from ..simulation import _loop

    return not is_cached(_loop.fixed_step_loop(2, INTEGRATOR_RK4, PAPER_FORMS))


class Warmup:
    """The second process and the jobs it has reported done."""

    def __init__(self, selected: list[str], jobs: list[str], M0: str):
        self.first = selected[0]
        self.jobs = jobs
        self.done: set[str] = set()
        self.process = subprocess.Popen([sys.executable, "-m", __name__, "--m0", M0, *jobs], stdin=subprocess.DEVNULL,
                                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)

    def before(self, name: str) -> None:
        """Wait until the second process has done experiment ``name``'s jobs (or has ended);
        not for the first experiment, which the reproduction compiles alongside it."""
        if name == self.first:
            return
        wanted = {job for job in self.jobs if job.rsplit(":", 1)[0] == name}
        while not wanted <= self.done:
            line = self.process.stdout.readline()
            if not line:  # ended (or failed: the reproduction compiles what is missing itself)
                return
            self.done.add(line.split()[-1])

    def stop(self) -> None:
        """End the second process: what it has saved stays in the cache."""
        if self.process.poll() is None:
            self.process.terminate()
        self.process.wait()
        self.process.stdout.close()


def start(selected: list[str], M0: str) -> Warmup | None:
    """Start the second process for the selected experiments, or None where it would not help."""
    if os.environ.get("FXSMC_WARMUP", "1") == "0" or (os.cpu_count() or 1) < 2 or not cache_is_cold():
        return None
    jobs = plan(selected, M0)
    return Warmup(selected, jobs, M0) if jobs else None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="compile the kernels of reproduction experiments into the cache")
    parser.add_argument("--m0", default="nominal")
    parser.add_argument("jobs", nargs="+", help="experiment:index of its warm_ups()")
    args = parser.parse_args(argv)
    for job in args.jobs:
        name, index = job.rsplit(":", 1)
        _jobs(name, args.m0)[int(index)]()
        print(f"done {job}", flush=True)


if __name__ == "__main__":
    main()

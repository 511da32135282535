"""A sweep's chunks on a Dask cluster: the client, the stamp check, and the errors a lab meets.

Dask does the distributed work: it places the chunks, and reschedules the chunks of a worker
that dies (``distributed.scheduler.allowed-failures`` times). fxsmc adds two checks Dask cannot
know about:

* every worker must run the same fxsmc as this process: the compiled rows are bitwise the same
  only for the same sources, so a worker whose source stamp (:data:`fxsmc._jit.PACKAGE_STAMP`, a
  hash of the package's sources and of the Numba, NumPy and Python versions) differs is refused,
  both before the sweep (every worker connected then) and by each chunk (a worker that joins
  later);
* a lost scheduler ends the sweep with an error naming it; the journal keeps the finished
  chunks, and ``--resume`` continues against any scheduler.
"""

from __future__ import annotations

from .batch_rows import run_chunk
from .config import VerifyError

#: seconds to wait for a dask scheduler named with --scheduler to answer
SCHEDULER_TIMEOUT = 5.0
#: seconds to wait for the first worker of a scheduler that has none
WORKER_TIMEOUT = 60.0


class StampMismatch(VerifyError):
    """A worker runs another fxsmc than the client."""


def worker_stamp() -> str:
    """This process's fxsmc source stamp (run on each worker by ``Client.run``)."""
    from .._jit import PACKAGE_STAMP

    return PACKAGE_STAMP


def _mismatch(where: str, theirs: str, ours: str) -> str:
    return (f"--scheduler: the dask worker {where} runs another fxsmc (source stamp {theirs[:16]}) than this "
            f"process (source stamp {ours[:16]}); install the same fxsmc (same sources, Numba, NumPy and Python) on "
            "every worker: rows of two versions are never mixed in one sweep")


def checked_chunk(stamp: str, scenario_data: dict, columns: dict, first: int, threads, extra):
    """:func:`run_chunk` on a worker, after checking that it runs the client's fxsmc."""
    ours = worker_stamp()
    if ours != stamp:
        from distributed import get_worker

        raise StampMismatch(_mismatch(get_worker().address, ours, stamp))
    return run_chunk(scenario_data, columns, first, threads, extra)


def connect(scheduler: str | None, workers: int):
    """(client, cluster or None): a client of ``scheduler``, or of a local cluster of ``workers``
    threads in this process when none is named."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise VerifyError("--backend dask needs dask.distributed: pip install 'fxsmc[dask]'") from None
    if not scheduler:
        # worker threads in this process: the compiled batch releases the GIL (nogil), and every
        # worker shares the one compilation
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=False, dashboard_address=None)
        return Client(cluster), cluster
    try:
        client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise VerifyError(f"--scheduler {scheduler}: no dask scheduler answered within {SCHEDULER_TIMEOUT:g} s "
                          f"({type(exc).__name__})") from None
    try:
        check_workers(client, scheduler)
    except BaseException:
        client.close()
        raise
    return client, None


def check_workers(client, scheduler: str) -> None:
    """Wait for a worker, then refuse the sweep if any connected worker runs another fxsmc."""
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
    except TimeoutError:
        raise VerifyError(f"--scheduler {scheduler}: the scheduler has no worker after {WORKER_TIMEOUT:g} s; start "
                          f"`dask worker {scheduler}` on the machines that should run the sweep") from None
    ours = worker_stamp()
    try:
        stamps = client.run(worker_stamp)
    except Exception as exc:  # an fxsmc too old (or too broken) to report its stamp
        raise VerifyError(f"--scheduler {scheduler}: a dask worker could not report its fxsmc source stamp "
                          f"({type(exc).__name__}: {exc}); this process has {ours[:16]}") from None
    for address, theirs in sorted(stamps.items()):
        if theirs != ours:
            raise StampMismatch(_mismatch(address, theirs, ours))


def lost(scheduler: str | None, done: int, total: int, journal) -> VerifyError:
    """The error of a sweep whose scheduler went away."""
    name = f"--scheduler {scheduler}" if scheduler else "the local dask cluster"
    return VerifyError(f"{name}: the connection to the dask scheduler was lost after {done} of {total} chunks; "
                       f"the finished chunks are kept in {journal}: start a scheduler (and workers) and run again "
                       "with --resume to finish the sweep")

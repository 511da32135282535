"""Many processes on one study: ``--workers N`` here, ``--join STUDY --storage URL`` anywhere.

Optuna does the sharing: every process opens the same storage and runs trials until the study
holds its target of complete trials (``MaxTrialsCallback``; the target is kept in the study's
user attributes, so a joining process knows it). Each process rebuilds the problem from the
scenario file (a worker starts from nothing), checks the study's scenario hash, and seeds its
sampler apart from the others (:func:`fxsmc.tune.study.sampler_seed`). Each runs its batches on one
thread: the processes are the parallelism.

A worker that dies mid-trial leaves its trial RUNNING. On an RDB storage the surviving workers'
Optuna heartbeat check marks it failed once the grace period has passed and the retry callback
queues it again; when every local worker has ended, the starting process does the same check
itself (after the grace period), or, on the journal storage, which has no heartbeat, fails the
dead workers' trials directly. Trials still missing then run in the starting process: none is
lost, and a failed trial is never counted (only complete ones are).
"""

from __future__ import annotations

import dataclasses
import json
import secrets
import socket
import subprocess
import sys
import time
from pathlib import Path

from . import study as st
from .config import TuneError

#: user attribute of the study: the number of complete trials its processes run to
TARGET = "target_trials"


def study_for(p, law: str, heartbeat: int, worker: int, must_exist: bool = True):
    """(storage, study) of ``law`` in the plan's storage, checked against its scenario hash."""
    from .command import study_name

    db = st.open_storage(p.storage_url, heartbeat)
    name = study_name(law)
    digest = st.scenario_hash(p.data, law, p.config.fingerprint())
    exists = st.check_study(db, name, digest, True, p.storage_url)
    if must_exist and not exists:
        raise TuneError(f"--join {name}: no such study in --storage {p.storage_url}; start it with `fxsmc tune "
                        f"SCENARIO --out OUT --storage {p.storage_url}` (its studies: "
                        f"{', '.join(s.study_name for s in db.get_all_studies()) or 'none'})")
    return db, st.open_study(db, name, digest, len(p.config.objectives), p.config.sampler, p.config.seed, worker)


#: the worker process's program: its arguments are one JSON list (see run_workers)
WORKER = "import json, sys; from fxsmc.tune.workers import _work; _work(*json.loads(sys.argv[1]))"


def one_thread(problem):
    return dataclasses.replace(problem, threads=1)


def _work(path: str, out: str | None, url: str, controllers: list[str] | None, law: str, target: int, worker: int,
          heartbeat: int) -> None:
    """A worker process: run ``law``'s trials until the study holds ``target`` complete ones."""
    from .command import plan

    try:
        p = plan(Path(path), Path(out) if out else Path("."), storage=url, controllers=controllers)
        _, study = study_for(p, law, heartbeat, worker)
        st.optimize(study, one_thread(p.problems[law]), p.spaces[law], p.starts, target)
    except TuneError as exc:
        print(f"error: tune worker {worker}: {exc}", file=sys.stderr)
        sys.exit(2)


def run_workers(p, law: str, study, storage, out: Path, workers: int, target: int, heartbeat: int,
                controllers: list[str] | None, progress=None) -> dict:
    """Start ``workers`` processes on ``study`` and wait for them; recover the trials of any that
    died. Returns what happened (for tune.json)."""
    args = [str(p.scenario_path.resolve()), str(out), p.storage_url, controllers, law, target, 0, heartbeat]
    procs = []
    for i in range(workers):
        args[6] = i + 1
        # a fresh interpreter that imports only fxsmc (never the caller's __main__, as a spawned
        # multiprocessing child would), so any script may call tune(workers=N)
        procs.append(subprocess.Popen([sys.executable, "-c", WORKER, json.dumps(args)]))
    import optuna

    host = socket.gethostname()
    lost: dict[str, int] = {}
    try:
        while any(proc.poll() is None for proc in procs):
            dead = {f"{host}:{proc.pid}": proc.returncode for proc in procs
                    if proc.returncode not in (None, 0) and f"{host}:{proc.pid}" not in lost}
            if dead:  # fail its trial now, so that a surviving worker runs the retry
                lost.update(dead)
                recover(study, storage, set(dead), heartbeat, wait=False)
            if progress is not None:
                progress(st.count(study))
            time.sleep(0.5)
    finally:
        for proc in procs:
            if proc.poll() is None:  # this process was interrupted: its workers go with it
                proc.kill()
            proc.wait()
    dead = {f"{host}:{proc.pid}": proc.returncode for proc in procs if proc.returncode != 0}
    if dead and all(code > 0 for code in dead.values()) and len(dead) == workers:
        raise TuneError(f"every tune worker stopped with an error ({sorted(set(dead.values()))}); see their messages "
                        "above")
    lost.update(dead)
    if lost:
        recover(study, storage, set(lost), heartbeat, wait=True)
    goal = max(target, st.count(study) + st.count(study, optuna.trial.TrialState.WAITING))
    rest = goal - st.count(study)
    if rest > 0:  # a dead worker's share, or its retried trial: run here
        _, own = study_for(p, law, heartbeat, workers + 1)
        st.optimize(own, one_thread(p.problems[law]), p.spaces[law], p.starts, goal)
    failed = [t.number for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.FAIL,))
              if t.user_attrs.get("worker") in lost]
    return dict(workers=workers, lost_workers=sorted(lost), failed_trials=failed, run_here=max(rest, 0))


def recover(study, storage, dead: set[str], heartbeat: int, wait: bool) -> list[int]:
    """Fail the dead workers' trials still RUNNING (the retry callback queues them again);
    returns their numbers. On an RDB storage that is Optuna's heartbeat check: during the run a
    surviving worker makes it, at the end (``wait``) this process does, past the grace period. The
    journal storage has no heartbeat: the trials of processes known dead are failed at once."""
    import optuna

    running = [t for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
               if t.user_attrs.get("worker") in dead]
    if not running:
        return []
    if isinstance(storage, optuna.storages.JournalStorage):
        return st.fail_dead_workers(study, storage, dead)
    if not wait:
        return []
    time.sleep(3 * heartbeat + 1)  # past the grace period
    optuna.storages.fail_stale_trials(study)
    return [t.number for t in running]


def join(path: Path, name: str, url: str, *, trials: int | None = None, heartbeat: int = 10,
         controllers: list[str] | None = None, progress=None) -> dict:
    """``--join``: run trials of the existing study ``name`` in ``url`` until it holds its target
    (or ``trials`` more complete ones). Writes nothing but trials; the process that started the
    study writes the outputs (or ``fxsmc tune --resume --trials 0`` rewrites them)."""
    from .command import plan, study_name

    if trials is not None and trials < 0:
        raise TuneError(f"--trials must be >= 0, got {trials}")
    file = url if st.is_journal(url) else url[len("sqlite:///"):] if url.startswith("sqlite:///") else None
    if file is not None and not Path(file).is_file():  # opening it would create an empty study file
        raise TuneError(f"--join {name}: --storage {url}: no such study file {file}")
    p = plan(path, Path("."), storage=url, controllers=controllers)
    laws = [law for law in p.laws if study_name(law) == name]
    if not laws:
        raise TuneError(f"--join {name}: this scenario's studies are {', '.join(study_name(law) for law in p.laws)}; "
                        "join one of them (or name its law with --controllers)")
    law = laws[0]
    _, study = study_for(p, law, heartbeat, worker=secrets.randbits(62) + 1)  # a seed apart from every other process
    before = st.count(study)
    target = before + trials if trials is not None else study.user_attrs.get(TARGET)
    if target is None:
        raise TuneError(f"--join {name}: the study has no target number of trials; pass --trials")
    st.optimize(study, one_thread(p.problems[law]), p.spaces[law], p.starts, target,
                None if progress is None else (lambda done, size: progress(law, done - before, target - before, size)))
    return dict(study=name, storage=url, law=law, added=st.count(study) - before,
                complete=st.count(study), target=target)

"""The Optuna study: its storage, its identity (a hash of the scenario) and its trials.

Storages (``--storage``): any SQLAlchemy URL through Optuna's RDB storage (SQLite, the default
for one process; PostgreSQL, for processes on several machines), or a path ending in
``.journal``: Optuna's journal file storage, for several processes on one machine without a
server (the default with ``--workers`` > 1). An RDB storage runs Optuna's heartbeat: a trial whose
process died (kill -9, a lost machine) is marked failed once its heartbeat is older than the grace
period, and :class:`optuna.storages.RetryHeartbeatStaleTrialCallback` (formerly
``RetryFailedTrialCallback``) queues it again with the same parameters. Optuna's journal storage
has no heartbeat; there the process that started the workers fails a dead worker's trial itself
(:func:`fail_dead_workers`) and queues it through the same callback.

A study's user attributes hold the scenario's hash; a resumed study from another scenario is
refused before any trial runs, and a study is never deleted or rewritten: trials are only added.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import socket
import warnings
from collections.abc import Callable

import numpy as np

from .config import TuneError
from .objectives import feasible


def scenario_hash(data: dict, law: str, fingerprint: dict) -> str:
    """sha256 of the scenario (without [tune]), the law and the [tune] settings except trials."""
    body = {k: v for k, v in data.items() if k != "tune"}
    text = json.dumps(dict(scenario=body, law=law, tune=fingerprint), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


#: a --storage ending so is Optuna's journal file storage, anything with "://" an SQLAlchemy URL
JOURNAL_SUFFIX = ".journal"
#: retries of a trial whose process died (then it stays failed)
MAX_RETRY = 3


def is_journal(url: str) -> bool:
    return "://" not in url and url.endswith(JOURNAL_SUFFIX)


def open_storage(url: str, heartbeat: int = 10):
    """Optuna's storage for ``url``; an RDB storage with a heartbeat every ``heartbeat`` s and a
    grace period of three beats."""
    import optuna
    from optuna.storages import RetryHeartbeatStaleTrialCallback

    if "://" not in url:
        if not is_journal(url):
            raise TuneError(f"--storage {url!r} is neither a database URL (sqlite:///..., postgresql://...) nor a "
                            f"journal file (a path ending in {JOURNAL_SUFFIX})")
        from optuna.storages.journal import JournalFileBackend

        try:
            return optuna.storages.JournalStorage(JournalFileBackend(url))
        except OSError as exc:
            raise TuneError(f"--storage {url!r} cannot be opened: {exc.strerror or exc}") from None
    kwargs = dict(connect_args={"timeout": 60}) if url.startswith("sqlite") else {}  # several writers wait their turn
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # the heartbeat is "experimental"
            return optuna.storages.RDBStorage(
                url, engine_kwargs=kwargs, heartbeat_interval=heartbeat, grace_period=3 * heartbeat,
                heartbeat_stale_trial_callback=RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY))
    except Exception as exc:  # SQLAlchemy's errors vary by backend; all mean "cannot open"
        raise TuneError(f"--storage {url!r} cannot be opened: {type(exc).__name__}: {exc}".split("\n")[0]) from None


def sampler_seed(seed: int, existing: int, worker: int) -> int:
    """The sampler's seed for a process that starts on a study of ``existing`` trials as worker
    ``worker``: the [tune] seed for a fresh study's first process (reproducible), and a distinct
    seed derived from all three otherwise. A resumed or parallel sampler seeded like the first
    would draw the first run's startup points again (each a repeated trial)."""
    if existing == 0 and worker == 0:
        return seed
    return int(np.random.SeedSequence([seed, existing, worker]).generate_state(1)[0])


def study_exists(storage, name: str) -> bool:
    return any(s.study_name == name for s in storage.get_all_studies())


def check_study(storage, name: str, digest: str, resume: bool, url: str) -> bool:
    """Read-only: may this run create or resume study ``name``? Returns whether it exists."""
    import optuna

    optuna.logging.set_verbosity(logging.WARNING)
    if not study_exists(storage, name):
        return False
    if not resume:
        raise TuneError(f"study {name!r} already exists in {url}; pass --resume to continue it, or choose another "
                        "--storage or --out")
    stored = optuna.load_study(study_name=name, storage=storage).user_attrs.get("scenario_hash")
    if stored != digest:
        raise TuneError(f"study {name!r} in {url} was made from another scenario or [tune] settings "
                        f"(hash {str(stored)[:12]} != {digest[:12]}); it is left untouched. Tune into another "
                        "--storage, or resume with the scenario it was made from")
    return True


def open_study(storage, name: str, digest: str, directions: int, sampler_name: str, seed: int, worker: int = 0):
    """Create the study (with the scenario's hash) or load it, with a sampler seeded for this
    process (:func:`sampler_seed`); call :func:`check_study` first."""
    import optuna

    exists = study_exists(storage, name)
    existing = len(optuna.load_study(study_name=name, storage=storage).trials) if exists else 0
    sampler = _sampler(sampler_name, sampler_seed(seed, existing, worker), directions)
    study = optuna.create_study(storage=storage, study_name=name, sampler=sampler, load_if_exists=exists,
                                directions=["minimize"] * directions)
    if not exists:
        study.set_user_attr("scenario_hash", digest)
    return study


def _sampler(name: str, seed: int, directions: int):
    """TPE (multivariate) or NSGA-II; both read the constraints each trial sets (Optuna >= 5's
    ``Trial.set_constraint``, which replaces the deprecated ``constraints_func``)."""
    import optuna

    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=20 if directions == 1 else 50)
    # constant_liar: a running trial counts as a poor one, so parallel workers do not all sample
    # the same promising point
    return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10, constant_liar=True)


def completed(study) -> list:
    import optuna

    return [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]


def pareto_indices(points: np.ndarray) -> list[int]:
    """Indices of the non-dominated rows (minimisation), duplicates kept once."""
    keep = []
    for i, p in enumerate(points):
        dominated = np.any(np.all(points <= p, axis=1) & np.any(points < p, axis=1))
        duplicate = any(np.array_equal(points[j], p) for j in keep)
        if not dominated and not duplicate:
            keep.append(i)
    return keep


def feasible_front(trials, names) -> list:
    """The feasible trials on the Pareto front of the objectives ``names``."""
    good = [t for t in trials if feasible(t.user_attrs.get("constraints", {"x": 1.0}))]
    if not good:
        return []
    points = np.array([[t.user_attrs["objectives"][k] for k in names] for t in good])
    return [good[i] for i in pareto_indices(points)]


def count(study, *states) -> int:
    import optuna

    states = states or (optuna.trial.TrialState.COMPLETE,)
    return len(study.get_trials(deepcopy=False, states=states))


def optimize(study, problem, space: dict, starts, target: int, on_trial: Callable[[int, int], None] | None = None):
    """Run trials until the study holds ``target`` complete trials (this process's and any other
    worker's); each trial is one batch over ``starts``. A trial queued again after its process
    died (RetryHeartbeatStaleTrialCallback) comes back with its parameters fixed and runs first."""
    import optuna
    from optuna.study import MaxTrialsCallback

    names = problem.objectives
    worker = f"{socket.gethostname()}:{os.getpid()}"

    def objective(trial):
        trial.set_user_attr("worker", worker)  # who ran it: a dead worker's trial is found by this
        params = {k: trial.suggest_float(k, d.low, d.high, log=d.log) for k, d in space.items()}
        ev = problem.evaluate(params, starts)
        trial.set_user_attr("objectives", ev.objectives)
        trial.set_user_attr("constraints", ev.constraints)
        for key, value in ev.constraints.items():  # the samplers' constraint handling (feasible: all <= 0)
            trial.set_constraint(key, value)
        trial.set_user_attr("feasible", ev.feasible)
        if ev.message:
            trial.set_user_attr("message", ev.message)
        return [ev.objectives[k] for k in names]

    def callback(study, _trial):
        if on_trial is not None:
            done = completed(study)
            on_trial(len(done), len(feasible_front(done, names)))

    if count(study) >= target:
        return
    stop = MaxTrialsCallback(target, states=(optuna.trial.TrialState.COMPLETE,))
    study.optimize(objective, n_trials=None, callbacks=[stop, callback], gc_after_trial=False)


def fail_dead_workers(study, storage, dead: set[str]) -> list[int]:
    """Mark failed the running trials of the workers ``dead`` ("host:pid", processes known to be
    gone) and queue them again through the storage's retry callback (the heartbeat's job on an
    RDB storage, done here for the journal storage, which has none). Returns their numbers."""
    import optuna
    from optuna.storages import RetryHeartbeatStaleTrialCallback

    failed = []
    running = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for trial in running:
        if trial.user_attrs.get("worker") in dead:
            storage.set_trial_state_values(trial._trial_id, optuna.trial.TrialState.FAIL)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                retry = RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)
            retry(study, storage.get_trial(trial._trial_id))
            failed.append(trial.number)
    return failed

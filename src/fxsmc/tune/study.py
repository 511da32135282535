"""The Optuna study: its storage, its identity (a hash of the scenario) and its trials.

The study lives in an RDB storage (SQLite by default; any SQLAlchemy URL, so several machines
can tune one study at once, each with ``--resume``). Its user attributes hold the scenario's
hash; a resumed study from another scenario is refused before any trial runs, and a study is
never deleted or rewritten: trials are only added.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Callable

import numpy as np

from .config import TuneError
from .objectives import feasible


def scenario_hash(data: dict, law: str, fingerprint: dict) -> str:
    """sha256 of the scenario (without [tune]), the law and the [tune] settings except trials."""
    body = {k: v for k, v in data.items() if k != "tune"}
    text = json.dumps(dict(scenario=body, law=law, tune=fingerprint), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def open_storage(url: str):
    import optuna

    try:
        return optuna.storages.RDBStorage(url)
    except Exception as exc:  # SQLAlchemy's errors vary by backend; all mean "cannot open"
        raise TuneError(f"--storage {url!r} cannot be opened: {type(exc).__name__}: {exc}".split("\n")[0]) from None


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


def open_study(storage, name: str, digest: str, directions: int, sampler_name: str, seed: int):
    """Create the study (with the scenario's hash) or load it; call :func:`check_study` first."""
    import optuna

    exists = study_exists(storage, name)
    study = optuna.create_study(storage=storage, study_name=name, sampler=_sampler(sampler_name, seed, directions),
                                load_if_exists=exists, directions=["minimize"] * directions)
    if not exists:
        study.set_user_attr("scenario_hash", digest)
    return study


def _sampler(name: str, seed: int, directions: int):
    """TPE (multivariate) or NSGA-II; both read the constraints each trial sets (Optuna >= 5's
    ``Trial.set_constraint``, which replaces the deprecated ``constraints_func``)."""
    import optuna

    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=20 if directions == 1 else 50)
    return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10)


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


def optimize(study, problem, space: dict, starts, trials: int, on_trial: Callable[[int, int], None] | None = None):
    """Run ``trials`` more trials; each is one batch over ``starts``."""
    names = problem.objectives

    def objective(trial):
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

    study.optimize(objective, n_trials=trials, callbacks=[callback], gc_after_trial=False)

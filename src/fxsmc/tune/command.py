"""``fxsmc tune``: validate everything, open the studies, run the trials, write the outputs.

Order matters for bad input: the scenario, the [tune] table, the options and every study are
checked before anything is created, so an error leaves no file behind and no study changed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import plotting
from .._io import output_set, save_figure, write_json, write_text
from .._validation import ParameterError
from ..report import write_report
from ..scenario import ScenarioError, build, read_document
from ..verify.outdir import owned, preflight
from . import study as st
from .choose import choose
from .config import TuneConfig, TuneError, parse_tune
from .objectives import UNKNOWN, WORST
from .outputs import best_toml, comparison_table, pareto_figure, write_toml
from .problem import Evaluation, Problem, law_parameters
from .rule import boundary_layer_rule, layer_stability
from .space import SPACES, restrict
from .starts import sample_starts
from .workers import TARGET, run_workers


@dataclass
class Plan:
    """A validated tuning run: one study per law."""

    data: dict
    scenario_path: Path
    config: TuneConfig
    laws: list
    problems: dict
    spaces: dict
    starts: tuple
    held_out: tuple
    storage_url: str
    prefer: str | None


def read_scenario(path: Path) -> dict:
    """The scenario mapping, file names absolute (fxsmc.scenario.read_document)."""
    try:
        return read_document(path)
    except ScenarioError as exc:
        raise TuneError(str(exc)) from None


def default_storage(out: Path, workers: int = 1) -> str:
    """The study beside the outputs: an existing study.db or study.journal, else SQLite for one
    process and Optuna's journal file (no server, safe for several processes) for more."""
    db, journal = out / "study.db", out / "study.journal"
    if db.exists() or (workers == 1 and not journal.exists()):
        return f"sqlite:///{db}"
    return str(journal)


def plan(path: Path, out: Path, *, storage: str | None = None, prefer: str | None = None,
         controllers: list[str] | None = None, trials: int | None = None, workers: int = 1) -> Plan:
    """Check the scenario, its [tune] table and the options; build one Problem per law."""
    data = read_scenario(path)
    tune_raw = data.get("tune", {})
    try:  # with its [tune] table: the reader checks the table's keys like every other table's
        sc = build(data)
    except ScenarioError as exc:
        raise TuneError(str(exc)) from None
    law = sc.controller.name
    laws = list(controllers) if controllers else [law]
    for name in laws:
        if name not in SPACES:
            raise TuneError(f"--controllers: {name!r} cannot be tuned; tunable laws: {', '.join(SPACES)}")
    if len(set(laws)) != len(laws):
        raise TuneError(f"--controllers names a law twice: {laws}")
    run = {k: v for k, v in sc.simulation.items() if k not in ("q0", "dq0")}  # validated, defaults filled in
    if run["integrator"] == "dopri5":
        raise TuneError("[simulation] integrator: tuning runs batches, which take a fixed-step integrator ('rk4', 'euler')")
    n = sc.plant.n
    config = parse_tune(tune_raw, law if law in SPACES else laws[0], n, run["torque_limit"])
    if trials is not None:
        if trials < 0:
            raise TuneError(f"--trials must be >= 0, got {trials}")
        config = TuneConfig(**{**config.__dict__, "trials": trials})
    if prefer is not None and prefer not in config.objectives:
        raise TuneError(f"--prefer {prefer!r} is not an objective of this study; objectives: {', '.join(config.objectives)}")
    raw_space = tune_raw.get("space", {}) if isinstance(tune_raw, dict) else {}
    spaces = {name: restrict(name, raw_space, TuneError) if name != law else config.space for name in laws}
    table = data.get("controller", {})
    problems = {}
    for name in laws:
        problems[name] = Problem(name, sc.plant, sc.controller.model, sc.reference, sc.disturbance, sc.sensor, run,
                                 law_parameters(table, name), config.torque_limit, config.objectives,
                                 actuator=sc.actuator)
        try:
            problems[name].controller({})
        except ValueError as exc:
            raise TuneError(f"[controller] the fixed parameters are not valid for {name}: {exc}") from None
    starts, held_out = sample_starts(config, sc.reference)
    url = storage or default_storage(Path(out).resolve(), workers)
    return Plan(data, Path(path), config, laws, problems, spaces, starts, held_out, url, prefer)


KNEE = "knee (nearest the utopia point, objectives normalised over the front)"


def study_name(law: str) -> str:
    return f"fxsmc-tune-{law}"


def tune(path, out, *, storage=None, resume=False, prefer=None, controllers=None, trials=None, progress=None,
         workers: int = 1, heartbeat: int = 10) -> dict:
    """Run the studies and write the outputs into ``out``; returns the tune.json mapping.

    ``workers`` > 1 runs the trials in that many processes (:mod:`fxsmc.tune.workers`);
    ``heartbeat`` is the seconds between a running trial's heartbeats on an RDB storage (a dead
    process's trial is failed and retried after three). ``progress(law, done, total,
    pareto_size)`` is called as trials complete.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise TuneError(f"--workers must be an integer >= 1, got {workers!r}")
    if isinstance(heartbeat, bool) or not isinstance(heartbeat, int) or heartbeat < 1:
        raise TuneError(f"--heartbeat must be an integer >= 1 (seconds), got {heartbeat!r}")
    p = plan(path, out, storage=storage, prefer=prefer, controllers=controllers, trials=trials, workers=workers)
    if p.config.trials == 0 and not resume:
        raise TuneError("--trials 0 rewrites the outputs of an existing study: pass --resume")
    out = preflight(Path(out), keep_others=True)  # a parent or a set that cannot be written: now, not after the trials
    with owned(out, "tune"):  # one run per --out: a second is refused here, before it opens the study
        return _run(p, out, storage, resume, controllers, progress, workers, heartbeat)


def _run(p: Plan, out: Path, storage, resume, controllers, progress, workers: int, heartbeat: int) -> dict:
    created = not out.exists()
    if storage is None:
        out.mkdir(parents=True, exist_ok=True)
    try:
        db = st.open_storage(p.storage_url, heartbeat)
        digests = {law: st.scenario_hash(p.data, law, p.config.fingerprint()) for law in p.laws}
        for law in p.laws:  # every check before the first study is created
            if not st.check_study(db, study_name(law), digests[law], resume, p.storage_url) and p.config.trials == 0:
                raise TuneError(f"--trials 0: no study {study_name(law)!r} in {p.storage_url} to rewrite the outputs of")
    except TuneError:
        if created and storage is None:
            _remove_new(out)
        raise
    results, start = {}, time.perf_counter()
    for law in p.laws:
        study = st.open_study(db, study_name(law), digests[law], len(p.config.objectives), p.config.sampler,
                              p.config.seed)
        t0 = time.perf_counter()
        first = st.count(study)
        target = first + p.config.trials
        study.set_user_attr(TARGET, target)  # what --join processes run to
        shared = None
        if p.config.trials and workers == 1:
            st.optimize(study, p.problems[law], p.spaces[law], p.starts, target,
                        None if progress is None else
                        (lambda done, size, law=law: progress(law, done - first, p.config.trials, size)))
        elif p.config.trials:
            def polled(done, law=law, study=study):
                if progress is not None:
                    size = len(st.feasible_front(st.completed(study), p.config.objectives))
                    progress(law, done - first, p.config.trials, size)

            shared = run_workers(p, law, study, db, out, workers, target, heartbeat, controllers, polled)
        results[law] = summarise(p, law, study, time.perf_counter() - t0, digests[law], st.count(study) - first)
        results[law]["processes"] = shared or dict(workers=1)
    report = dict(results[p.laws[0]])
    report["wall_time_s"] = time.perf_counter() - start
    if len(p.laws) > 1:
        report["laws"] = results
        report["comparison"] = [dict(law=law, trials=r["trials"], feasible=r["feasible"], chosen=r["chosen"],
                                     held_out=r["held_out"], best=r["best"]) for law, r in results.items()]
    with output_set(out, keep_others=True) as tmp:  # the study's database (study.db) stays beside the set
        write_json(tmp / "tune.json", _clean(report))
        for i, law in enumerate(p.laws):
            suffix = "" if i == 0 else f"_{law}"
            r = results[law]
            fig = r.pop("_figure")
            save_figure(fig, tmp / f"pareto{suffix}.png")
            plotting.close(fig)
            if r["chosen"] is not None:
                write_toml(tmp / f"best{suffix}.toml", best_toml(p.data, law, r["chosen"]["params"]))
        if len(p.laws) > 1:
            counts = ", ".join(f"{r['law']} {r['trials']} ({r['feasible']})" for r in report["comparison"])
            text = (f"# Tuned laws on the same {p.config.starts} held-out starts\n\n"
                    f"Trials (feasible): {counts}; objectives {', '.join(p.config.objectives)} "
                    f"(worst start for {', '.join(WORST)}, mean for the rest); values on the held-out starts.\n\n")
            write_text(tmp / "compare_tuned.md", text + comparison_table(report["comparison"], p.config.objectives))
        write_report(tmp, scenario=p.scenario_path, carried=out)
    report.pop("_figure", None)
    return report


def summarise(p: Plan, law: str, study, wall: float, digest: str, added: int | None = None) -> dict:
    """Front, chosen point, held-out checks and the figure of one law's study."""
    names = p.config.objectives
    problem = p.problems[law]
    trials = st.completed(study)
    front = st.feasible_front(trials, names)
    own = problem.evaluate(problem.own_params(p.spaces[law]), p.starts)
    own_held = problem.evaluate(own.params, p.held_out)
    pareto = []
    for t in front:
        ho = problem.evaluate(dict(t.params), p.held_out)
        pareto.append(dict(trial=t.number, params=dict(t.params), objectives=_pick(t.user_attrs["objectives"], names),
                           constraints=t.user_attrs["constraints"], held_out=_held(ho, names),
                           s0_rule=_s0_rule(problem, dict(t.params)),
                           layer_stability=_layer_stability(problem, dict(t.params))))
    chosen = held = chosen_trial = None
    if front:
        k = choose(np.array([[t.user_attrs["objectives"][n] for n in names] for t in front]), names, p.prefer)
        chosen_trial = front[k]
        chosen = dict(trial=chosen_trial.number, params=dict(chosen_trial.params),
                      objectives=_pick(chosen_trial.user_attrs["objectives"], names),
                      all_objectives=chosen_trial.user_attrs["objectives"],
                      rule=f"prefer {p.prefer}" if p.prefer else KNEE)
        held = pareto[k]["held_out"]
        chosen["s0_rule"] = pareto[k]["s0_rule"]
        chosen["layer_stability"] = pareto[k]["layer_stability"]
    best = {name: min(pareto, key=lambda q, name=name: q["objectives"][name]) for name in names} if pareto else {}
    fig = pareto_figure(trials, front, chosen_trial, own, names)
    return {
        "scenario": str(p.scenario_path), "law": law, "study": study_name(law), "storage": p.storage_url,
        "scenario_hash": digest, "objectives": list(names), "sampler": p.config.sampler, "seed": p.config.seed,
        "torque_limit": p.config.torque_limit.tolist(),
        "starts": dict(count=p.config.starts, relative=p.config.relative, vertices=p.config.vertices, q0=p.config.q0.tolist(),
                       dq0=p.config.dq0.tolist(), sampler="box vertices + scrambled Sobol; held-out: the next Sobol points"),
        "space": {k: [d.low, d.high] + (["log"] if d.log else []) for k, d in p.spaces[law].items()},
        "trials": len(trials), "feasible": sum(bool(t.user_attrs.get("feasible")) for t in trials),
        "trials_this_run": added,
        "trials_this_run_per_s": added / wall if added and wall > 0 else None,
        "pareto": pareto, "chosen": chosen, "held_out": held, "best": best,
        "scenario_gains": dict(params=own.params, objectives=_pick(own.objectives, names), feasible=own.feasible,
                               constraints=own.constraints, message=own.message, held_out=_held(own_held, names)),
        "_figure": fig,
    }


def _s0_rule(problem: Problem, params: dict) -> float | None:
    """s0* = T λ_max(M^-1) ū of :mod:`fxsmc.tune.rule` for these gains (laws with u of eq. 34)."""
    if problem.law not in ("fcfsmc", "fixed-tsmc"):
        return None
    run = problem.settings()
    period = run["control_period"] or run["dt"]
    return boundary_layer_rule(problem.controller(params), problem.plant, problem.reference, period, run["t_final"])


def _layer_stability(problem: Problem, params: dict) -> dict | None:
    """:func:`fxsmc.tune.rule.layer_stability` of these gains in the scenario's loop (its actuator
    and sensor): whether the boundary layer holds on that hardware, or why the rule does not
    apply (``reason``). None for a law without u of eq. (34)."""
    if problem.law not in ("fcfsmc", "fixed-tsmc"):
        return None
    run = problem.settings()
    period = run["control_period"] or run["dt"]
    try:
        r = layer_stability(problem.controller(params), problem.plant, problem.reference, period, run["t_final"],
                            problem.actuator, problem.sensor)
    except ParameterError as exc:  # s0 = 0 or a filtered velocity: outside the rule, said so
        return dict(applies=False, reason=str(exc))
    return dict(applies=True, gain=r.gain, critical_gain=r.critical_gain, stable=r.stable,
                delay_margin=r.delay_margin, surface_slope=r.surface_slope, velocity=r.velocity)


def _pick(objectives: dict, names) -> dict:
    return {k: objectives[k] for k in names}


def _held(ev: Evaluation, names) -> dict:
    return dict(objectives=_pick(ev.objectives, names), peak_torque=ev.objectives["peak_torque"],
                chattering=ev.objectives["chattering"], settling_time=ev.objectives["settling_time"],
                constraints=ev.constraints, feasible=ev.feasible, message=ev.message)


def _clean(x):
    """JSON-ready: tuples to lists, the UNKNOWN sentinel to null, private keys dropped."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items() if not str(k).startswith("_")}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, float) and (x >= UNKNOWN or x != x):
        return None
    return x


def _remove_new(out: Path) -> None:
    """Undo the folder this run created (and the empty study file it put there)."""
    for name in ("study.db", "study.journal"):
        (out / name).unlink(missing_ok=True)
    try:
        out.rmdir()
    except OSError:
        pass

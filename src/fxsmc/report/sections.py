"""The headline sections of each kind of output set, from its JSON files.

Each builder takes the :class:`Folder` and returns HTML sections; :data:`KINDS` says which file
marks which kind (the first match wins), so a new command's output set is one builder and one
line.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .._validation import ParameterError
from .page import badge, esc, paragraph, section
from .tables import Cell, cell, fmt, generic, header, key_values, table


@dataclass
class Folder:
    """An output set being reported: the folders that hold its files (the set being written,
    then the earlier set whose files it keeps, if any), its parsed JSON files, and what the
    scenario gives that the files do not (torque limits, warnings)."""

    paths: list[Path]
    scenario_text: str | None = None
    torque_limit: list | None = None
    limit_source: str = ""
    warnings: list[str] = field(default_factory=list)
    _json: dict = field(default_factory=dict)

    def file(self, name: str) -> Path | None:
        """The file ``name`` of the set (the new set's first)."""
        for p in self.paths:
            if (p / name).is_file():
                return p / name
        return None

    def names(self, suffix: str = "") -> list[str]:
        """The names of the set's files (ending in ``suffix``), sorted."""
        return sorted({e.name for p in self.paths if p.is_dir() for e in p.iterdir()
                       if e.is_file() and e.name.endswith(suffix)})

    def json(self, name: str) -> dict | list:
        """The JSON object or list in file ``name``; a file that is neither is a bad input, named."""
        if name not in self._json:
            path = self.file(name)
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise ParameterError(f"{path}: cannot be read as JSON ({exc}); rerun the command that wrote the set") from None
            if not isinstance(data, (dict, list)):  # table3.json is a list of rows; a bare number is no set's
                raise ParameterError(f"{path}: holds a JSON {type(data).__name__}, not the object or list fxsmc "
                                     "writes; rerun the command that wrote the set")
            self._json[name] = data
        return self._json[name]

    def has(self, name: str) -> bool:
        return self.file(name) is not None


# --- simulate ----------------------------------------------------------------------------------

def simulate(f: Folder) -> list[str]:
    m = f.json("metrics.json")
    src = "metrics.json"
    n = len(m.get("settling_time") or [])
    info = m.get("info", {})
    status = [f"<p>status {badge(m.get('status', '?'))} {esc(m.get('message') or '')}</p>"]
    if m.get("nonfinite"):
        status.append(paragraph(f"non-finite values (written as null): {', '.join(m['nonfinite'])}", "bad"))
    status += [f'<p><span class="warn">warning:</span> {esc(w)}</p>' for w in f.warnings]
    rows, classes = [], []
    for i in range(n):
        limit = f.torque_limit[i] if f.torque_limit and i < len(f.torque_limit) else None
        peak = _peak(m, i)
        use = None if limit in (None, 0) or peak is None else 100.0 * peak / limit
        rows.append([i + 1, cell(m, src, f"settling_time/{i}"), cell(m, src, f"torque_min/{i}"),
                     cell(m, src, f"torque_max/{i}"), Cell(limit), Cell(use, cls="over" if use and use > 100 else ""),
                     cell(m, src, f"max_torque_jump/{i}"), cell(m, src, f"chattering/{i}"),
                     cell(m, src, f"mae_per_joint/{i}"), cell(m, src, f"total_variation_per_joint/{i}"),
                     cell(m, src, f"saturated_fraction/{i}")])
        classes.append("")
    heads = ["joint", header("settling_time"), header("torque_min", "τ min"), header("torque_max", "τ max"),
             header("torque_limit", "limit" + (f" ({f.limit_source})" if f.limit_source else "")).replace(") (", ", "),
             "max |τ| / limit (%)", header("max_torque_jump", "max |Δτ|"), header("chattering"), header("mae", "MAE"),
             header("total_variation", "TV (eq. 73)"), "saturated (fraction of periods)"]
    joints = table(heads, rows, classes)
    run = key_values(m, src, ("total_variation", "mae", "energy_sum", "energy_integral"),
                     labels=dict(total_variation="total variation, all joints (eq. 73)", mae="MAE, all joints",
                                 energy_sum="energy Σ τᵀτ", energy_integral="energy ∫ τᵀτ dt (eq. 74)"))
    settings = table(["setting", "value"], [[header(k), Cell(info[k], src, f"info/{k}")] for k in
                                            ("controller", "integrator", "dt", "control_period", "t0", "t_final",
                                             "keep_every", "steps", "wall_time_s") if k in info])
    return [section("Status and warnings", *status, anchor="status"),
            section("Per joint", joints, paragraph("settling time: first time after which |e_i| stays below the "
                                                   "threshold; chattering: mean |Δτ| per control period after "
                                                   "convergence", "muted"), anchor="joints"),
            section("Whole run", run, settings, anchor="run")]


def _peak(m: dict, i: int):
    lo, hi = (m.get("torque_min") or [None] * (i + 1))[i], (m.get("torque_max") or [None] * (i + 1))[i]
    return None if lo is None or hi is None else max(abs(lo), abs(hi))


# --- compare -----------------------------------------------------------------------------------

def compare(f: Folder) -> list[str]:
    c = f.json("compare.json")
    src = "compare.json"
    laws = c.get("controllers", {})
    rows, classes = [], []
    for name, m in laws.items():
        for i in range(len(m.get("settling_time") or [])):
            p = f"controllers/{name}"
            limit = f.torque_limit[i] if f.torque_limit and i < len(f.torque_limit) else None
            peak = _peak(m, i)
            use = None if limit in (None, 0) or peak is None else 100.0 * peak / limit
            rows.append([name, i + 1, cell(c, src, f"{p}/settling_time/{i}"), cell(c, src, f"{p}/torque_min/{i}"),
                         cell(c, src, f"{p}/torque_max/{i}"), Cell(use, cls="over" if use and use > 100 else ""),
                         cell(c, src, f"{p}/total_variation_per_joint/{i}"), cell(c, src, f"{p}/mae_per_joint/{i}"),
                         cell(c, src, f"{p}/chattering/{i}"), m.get("status", "?")])
            classes.append("")
    per_joint = table(["law", "joint", header("settling_time"), header("torque_min", "τ min"),
                       header("torque_max", "τ max"), "max |τ| / limit (%)", header("total_variation", "TV"),
                       header("mae", "MAE"), header("chattering"), "status"], rows, classes)
    totals = table(["law", "status", header("total_variation", "total TV (eq. 73)"), header("mae", "MAE"),
                    header("energy_sum", "energy Σ τᵀτ"), header("energy_integral", "energy ∫ τᵀτ dt (eq. 74)"),
                    "slowest joint (s)"],
                   [[name, m.get("status", "?"), cell(c, src, f"controllers/{name}/total_variation"),
                     cell(c, src, f"controllers/{name}/mae"), cell(c, src, f"controllers/{name}/energy_sum"),
                     cell(c, src, f"controllers/{name}/energy_integral"), Cell(_slowest(m))] for name, m in laws.items()])
    sim = c.get("simulation", {})
    settings = table(["setting", "value"], [[header(k), Cell(v, src, f"simulation/{k}")] for k, v in sim.items()
                                            if not isinstance(v, (list, dict))] + [["engine", c.get("engine", "")]])
    limit_note = paragraph(f"torque limit: {f.limit_source}" if f.limit_source else "no torque limit known", "muted")
    return [section("Every law side by side", totals, anchor="laws"),
            section("Per law and joint", per_joint, limit_note, anchor="joints"),
            section("Settings", settings, *[f'<p><span class="warn">warning:</span> {esc(w)}</p>' for w in f.warnings])]


def _slowest(m: dict):
    st = m.get("settling_time") or []
    return None if not st or any(v is None for v in st) else max(st)


# --- verify ------------------------------------------------------------------------------------

def verify(f: Folder) -> list[str]:
    v = f.json("verify.json")
    src = "verify.json"
    b = v.get("bound", {})
    T_max = b.get("T_max")
    st = v.get("settling_time", {})
    rows = []
    for k, label in (("p50", "median"), ("p99", "99th percentile"), ("max", "worst sampled start")):
        value = st.get(k)
        ratio = None if value is None or not T_max else value / T_max
        rows.append([label, cell(v, src, f"settling_time/{k}"), cell(v, src, "bound/T_max"),
                     Cell(ratio, cls="over" if ratio and ratio > 1 else "")])
    dist = table(["settling time, later joint", "value (s)", "T_max (s)", "value / T_max"], rows)
    counts = v.get("status_counts", {})
    headline = table(["quantity", "value"], [
        ["starts", cell(v, src, "starts")], [header("settled_fraction"), cell(v, src, "settled_fraction")],
        ["settled above T_max (runs)", cell(v, src, "above_T_max")], [header("horizon_s", "horizon"), cell(v, src, "horizon_s")],
        *[[f"status {k} (runs)", cell(v, src, f"status_counts/{k}")] for k in counts],
        [header("peak_torque", "peak |τ|, max over runs"), cell(v, src, "peak_torque/max")],
        [header("peak_torque", "peak |τ|, 99th percentile"), cell(v, src, "peak_torque/p99")],
        ["throughput (trajectory-steps/s)", cell(v, src, "throughput_traj_steps_per_s")],
        [header("wall_time_s", "sweep wall time"), cell(v, src, "wall_time_s")]])
    bound = table(["Theorem 2 (eqs. 44-46)", "value (s)"], [[k, cell(v, src, f"bound/{k}")] for k in ("T_r", "T_s", "T_max")])
    note = paragraph(b.get("note", ""), "muted")
    w = v.get("worst", {})
    worst = table(["worst start", "value"], [["run", cell(v, src, "worst/run")],
                                             ["q0 (rad)", ", ".join(fmt(x) for x in (w.get("q0") or []))],
                                             ["dq0 (rad/s)", ", ".join(fmt(x) for x in (w.get("dq0") or []))],
                                             [header("settling_time"), cell(v, src, "worst/settling_time")]])
    parts = [section("Settling time against T_max", dist, headline, anchor="distribution"),
             section("Theorem 2's bound", bound, note, anchor="bound"), section("Worst start", worst, anchor="worst")]
    if "search" in v:
        parts.append(section("Worst-case search", generic(v["search"], src, "search")))
    if v.get("not_settled_runs"):
        runs = v["not_settled_runs"]
        parts.append(section("Runs that did not settle", paragraph(
            f"{len(runs)} runs: {', '.join(map(str, runs[:50]))}{' …' if len(runs) > 50 else ''} (rows of runs.csv)")))
    if "run" in v:
        parts.append(section("Sweep settings", generic(v["run"], src, "run")))
    return parts


# --- tune --------------------------------------------------------------------------------------

def tune(f: Folder) -> list[str]:
    t = f.json("tune.json")
    src = "tune.json"
    laws = t.get("laws") or {t.get("law", "law"): t}
    parts = []
    for law, r in laws.items():
        prefix = f"laws/{law}/" if "laws" in t else ""
        names = r.get("objectives", [])
        params = sorted({k for p in r.get("pareto", []) for k in p.get("params", {})})
        chosen = (r.get("chosen") or {}).get("trial")
        rows, classes = [], []
        for k, p in enumerate(r.get("pareto", [])):
            base = f"{prefix}pareto/{k}"
            rows.append([cell(t, src, f"{base}/trial"), *[cell(t, src, f"{base}/objectives/{n}") for n in names],
                         *[cell(t, src, f"{base}/held_out/objectives/{n}") for n in names],
                         "yes" if p.get("held_out", {}).get("feasible") else "no",
                         *[cell(t, src, f"{base}/params/{q}") for q in params]])
            classes.append("chosen" if p.get("trial") == chosen else "")
        front = table(["trial", *[header(n) for n in names], *[header(n, f"held-out {n.replace('_', ' ')}") for n in names],
                       "feasible on held-out", *params], rows, classes)
        ch = r.get("chosen")
        if ch:
            pick = table(["chosen point", "value"], [["trial", cell(t, src, f"{prefix}chosen/trial")], ["rule", ch.get("rule", "")],
                                                     *[[header(n), cell(t, src, f"{prefix}chosen/objectives/{n}")] for n in names],
                                                     *[[q, cell(t, src, f"{prefix}chosen/params/{q}")] for q in sorted(ch.get("params", {}))]])
        else:
            pick = paragraph("no feasible trial: no point chosen", "bad")
        own = r.get("scenario_gains", {})
        own_t = table(["the scenario's own gains", "value"],
                      [["feasible", "yes" if own.get("feasible") else "no"],
                       *[[header(n), cell(t, src, f"{prefix}scenario_gains/objectives/{n}")] for n in names]])
        summary = table(["quantity", "value"], [["trials", cell(t, src, f"{prefix}trials")],
                                                ["feasible", cell(t, src, f"{prefix}feasible")],
                                                ["torque limit (N m)", ", ".join(fmt(x) for x in r.get("torque_limit", []))],
                                                ["objectives", ", ".join(names)], ["sampler", r.get("sampler", "")]])
        parts.append(section(f"{law}: the chosen point", pick, summary, own_t, anchor=f"chosen-{law}"))
        parts.append(section(f"{law}: the Pareto front ({len(rows)} points; chosen row highlighted)", front))
    return parts


# --- reproduce, identify and anything else -------------------------------------------------------

def reproduce(f: Folder) -> list[str]:
    """Table 3 first, then each experiment's numbers under what it reproduces (the registry's words)."""
    from ..experiments import EXPERIMENTS

    what = {f"{name.replace('-', '_')}.json": f"{name}: {text}" for name, (_, text) in EXPERIMENTS.items()}
    names = sorted(f.names(".json"), key=lambda n: (n != "table3.json", n))
    return [section(what.get(n, n.removesuffix(".json").replace("_", " ")), generic(f.json(n), n),
                    anchor=n.removesuffix(".json")) for n in names]


def identify(f: Folder) -> list[str]:
    """The held-out torque errors before and after, the payload, friction and bodies; the base
    parameters' names and deviations (their covariance stays in the file)."""
    d = f.json("identify.json")
    src = "identify.json"
    n = len(d.get("rms_identified", {}).get("test") or [])
    rms = table(["joint", "RMS URDF, test (N m)", "RMS identified, test (N m)", "RMS URDF, train (N m)",
                 "RMS identified, train (N m)", "max |error| identified, test (N m)"],
                [[i + 1, cell(d, src, f"rms_urdf/test/{i}"), cell(d, src, f"rms_identified/test/{i}"),
                  cell(d, src, f"rms_urdf/train/{i}"), cell(d, src, f"rms_identified/train/{i}"),
                  cell(d, src, f"max_abs_identified_test/{i}")] for i in range(n)])
    facts = table(["quantity", "value"], [
        ["samples (train + test)", f"{fmt(d.get('samples'))} ({fmt(d.get('train'))} + {fmt(d.get('test'))})"],
        ["condition number of the base regressor", cell(d, src, "condition_number")],
        ["physically consistent", "yes" if d.get("physically_consistent") else "no"],
        ["friction smoothing ε (rad/s)", cell(d, src, "friction_smoothing")]])
    parts = [section("Torque prediction on the held-out part", rms, facts)]
    if "payload" in d:
        pl = d["payload"]
        parts.append(section("Payload on the last body", table(["quantity", "value"], [
            ["mass (kg)", cell(d, src, "payload/mass")],
            *[[f"centre of mass {a} (m)", cell(d, src, f"payload/com/{k}")] for k, a in enumerate("xyz")],
            ["inertia at the centre of mass (kg m²)", "; ".join(", ".join(fmt(x) for x in row)
                                                               for row in pl.get("inertia", []))]])))
    fr = d.get("friction") or []
    if fr:
        parts.append(section("Friction per joint: τ_f = f_v q̇ + f_c tanh(q̇/ε) + f_0", table(
            ["joint", "viscous f_v (N m s/rad)", "Coulomb f_c (N m)", "offset f_0 (N m)"],
            [[i + 1, cell(d, src, f"friction/{i}/viscous"), cell(d, src, f"friction/{i}/coulomb"),
              cell(d, src, f"friction/{i}/offset")] for i in range(len(fr))])))
    bodies = d.get("bodies") or []
    if bodies:
        parts.append(section("Bodies", generic(bodies, src, "bodies")))
    base = d.get("base_parameters") or {}
    names = base.get("names") or []
    parts.append(section(f"Base parameters ({len(names)}; their covariance is in identify.json)", table(
        ["base parameter (the standard parameters it groups)", "value", "standard deviation"],
        [[nm, cell(d, src, f"base_parameters/values/{k}"), cell(d, src, f"base_parameters/std/{k}")]
         for k, nm in enumerate(names)])))
    return parts


def generic_json(name: str) -> Callable[[Folder], list[str]]:
    """Sections for an output set marked by ``name``: its JSON as tables."""
    def build(f: Folder) -> list[str]:
        return [section(name, generic(f.json(name), name))]
    return build


#: (kind, the file that marks it, the builder, the page title): the first match wins
KINDS: tuple[tuple[str, str, Callable[[Folder], list[str]], str], ...] = (
    ("compare", "compare.json", compare, "fxsmc compare"),
    ("verify", "verify.json", verify, "fxsmc verify"),
    ("tune", "tune.json", tune, "fxsmc tune"),
    ("identify", "identify.json", identify, "fxsmc identify"),
    ("excite", "excite.json", generic_json("excite.json"), "fxsmc excite"),
    ("simulate", "metrics.json", simulate, "fxsmc simulate"),
    ("reproduce", "*.json", reproduce, "fxsmc reproduce"),
)


def kind_of(folder: Folder) -> tuple[str, Callable[[Folder], list[str]], str] | None:
    for kind, marker, build, title in KINDS:
        if (folder.names(".json") if marker == "*.json" else folder.has(marker)):
            return kind, build, title
    return None

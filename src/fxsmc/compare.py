"""``fxsmc compare``: every law on the same robot, reference, disturbance and start.

Each law gets the gains of the scenario's ``[controller]`` table that it has (shared gains,
e.g. b0, K1, M0), then its own ``[controllers.NAME]`` table on top; the resulting scenario is
built and checked like any scenario file. The table has Table 3's columns per joint: settling
time, torque range, total variation (eq. 73), MAE, energy (eq. 74), plus the chattering.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import io
import math
from pathlib import Path

from .controllers import CONTROLLERS
from .scenario import SCHEMA, Context, Scenario, ScenarioError, Table, build, checked
from .simulation import SimulationDiverged, SimulationResult

DEFAULT_LAWS = ("fcfsmc", "fixed-tsmc", "sfsmc", "nftsmc", "pd-gravity")


def check_controllers_table(table: dict, ctx: Context) -> None:
    """``[controllers.NAME]``: each NAME a law, each sub-table that law's keys (checked as in
    ``[controller]``, used by this run or not). The law is the table's name: a ``type`` key
    would label one law's results with another's name, so it is refused."""
    for name, sub in table.items():
        if name not in CONTROLLERS:
            shown = name if name.replace("-", "").replace("_", "").isalnum() and name.isascii() else repr(name)
            raise ScenarioError(f"[controllers.{shown}] is not a law; valid: {', '.join(CONTROLLERS)}")
        if not isinstance(sub, dict):
            raise ScenarioError(f"[controllers.{name}] must be a table of {name}'s gains, got {type(sub).__name__} {sub!r}")
        if "type" in sub:
            raise ScenarioError(f"[controllers.{name}] type: the law of this table is its name, {name!r}; remove "
                                f"type = {sub['type']!r} (to run that law, name it in --controllers)")
        variant = SCHEMA["controller"].variants()[name]
        checked(f"controllers.{name}", sub, variant.keys, ctx, f" for {name}")


#: the [controllers] table, declared for the scenario reader (fxsmc.scenario.COMMAND_TABLES)
TABLE = Table(keys=None, check=check_controllers_table)


def parse_controllers(option: str | None) -> list[str]:
    """``--controllers``: a comma list of distinct law names; None is :data:`DEFAULT_LAWS`."""
    if option is None:
        return list(DEFAULT_LAWS)
    names = [c.strip() for c in option.split(",")]
    if not option.strip() or not all(names):
        raise ScenarioError(f"--controllers must be a comma-separated list of law names ({', '.join(CONTROLLERS)}) "
                            f"without empty entries, got {option!r}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ScenarioError(f"--controllers names {', '.join(map(repr, twice))} more than once: {option!r}")
    return names


def law_scenarios(sc: Scenario, names) -> dict[str, Scenario]:
    """One checked scenario per law name (the [controllers] tables are checked by the reader)."""
    names = list(names)
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        raise ScenarioError(f"--controllers: unknown law(s) {unknown}; valid: {', '.join(CONTROLLERS)}")
    if not names or len(set(names)) != len(names):
        raise ScenarioError(f"--controllers must name each law once, at least one, got {names}")
    overrides = sc.tables.get("controllers", {})
    shared = {k: v for k, v in sc.document.get("controller", {}).items() if k != "type"}
    out = {}
    for name in names:
        fields = {f.name for f in dataclasses.fields(CONTROLLERS[name])} - {"model"}
        doc = copy.deepcopy(sc.document)
        doc["controller"] = {"type": name, **{k: v for k, v in shared.items() if k in fields}, **overrides.get(name, {})}
        try:
            out[name] = build(doc, base_dir=sc.base_dir)
        except ScenarioError as exc:
            raise ScenarioError(f"{exc} (building the scenario of {name!r}; set its gains in [controllers.{name}])") from None
    return out


def run_all(scenarios: dict[str, Scenario], progress=None) -> dict[str, SimulationResult]:
    """Run each law's scenario; a diverging run keeps its partial result (status 'diverged')."""
    results = {}
    for k, (name, sc) in enumerate(scenarios.items()):
        try:
            results[name] = sc.run()
        except SimulationDiverged as exc:
            results[name] = exc.result
        if progress:
            progress((k + 1) / len(scenarios))
    return results


def summary(results: dict[str, SimulationResult]) -> dict:
    """compare.json's ``controllers``: per law, the metrics of Table 3 per joint and the status."""
    out = {}
    for name, r in results.items():
        m = r.metrics
        out[name] = dict(status=r.status, message=r.message, settling_time=m.settling_time, torque_min=m.torque_min,
                         torque_max=m.torque_max, total_variation=m.total_variation,
                         total_variation_per_joint=m.total_variation_per_joint, mae=m.mae, mae_per_joint=m.mae_per_joint,
                         energy_sum=m.energy_sum, energy_integral=m.energy_integral, chattering=m.chattering,
                         max_torque_jump=m.max_torque_jump)
    return out


COLUMNS = ("law", "joint", "settling_time", "torque_min", "torque_max", "total_variation", "mae", "chattering", "status")


def rows(table: dict) -> list[dict]:
    """One row per law and joint (the CSV and the Markdown table)."""
    out = []
    for name, m in table.items():
        for i, t in enumerate(m["settling_time"]):
            out.append(dict(law=name, joint=i + 1, settling_time=t, torque_min=m["torque_min"][i],
                            torque_max=m["torque_max"][i], total_variation=m["total_variation_per_joint"][i],
                            mae=m["mae_per_joint"][i], chattering=(m["chattering"] or [None] * (i + 1))[i],
                            status=m["status"]))
    return out


def to_csv(table: dict) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows(table):
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return buf.getvalue()


def _fmt(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def to_markdown(table: dict, settings: str = "") -> str:
    lines = [settings, ""] if settings else []
    lines += ["| law | joint | settling time (s) | τ range (N m) | TV | MAE (rad) | chattering (N m/period) | status |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rows(table):
        lines.append(f"| {r['law']} | {r['joint']} | {_fmt(r['settling_time'])} | [{_fmt(r['torque_min'], 3)}, "
                     f"{_fmt(r['torque_max'], 3)}] | {_fmt(r['total_variation'])} | {_fmt(r['mae'])} | "
                     f"{_fmt(r['chattering'], 3)} | {r['status']} |")
    lines += ["", "| law | total TV (eq. 73) | MAE | energy Σ τᵀτ | energy ∫ τᵀτ dt (eq. 74) |", "|---|---|---|---|---|"]
    for name, m in table.items():
        lines.append(f"| {name} | {_fmt(m['total_variation'])} | {_fmt(m['mae'])} | {_fmt(m['energy_sum'])} | "
                     f"{_fmt(m['energy_integral'])} |")
    return "\n".join(lines) + "\n"


def write(results: dict[str, SimulationResult], out: Path, meta: dict) -> list[str]:
    """compare.json, compare.csv, compare.md and the two figures into ``out``."""
    from . import plotting
    from ._io import save_figure, write_json, write_text

    table = summary(results)
    write_json(out / "compare.json", dict(meta, controllers=table))
    write_text(out / "compare.csv", to_csv(table))
    write_text(out / "compare.md", to_markdown(table, meta.get("title", "")))
    files = ["compare.json", "compare.csv", "compare.md"]
    for name, make in (("tracking.png", plotting.tracking_figure), ("torque.png", plotting.torque_figure)):
        fig = make(results, meta.get("title", ""))
        save_figure(fig, out / name)
        plotting.close(fig)
        files.append(name)
    return files

"""``report.html`` (and ``replay.html``) for an output set: one offline page a person can read
without opening the other files.

Every command calls :func:`write_report` once in its write step, inside its output set
(:func:`fxsmc._io.output_set`), so the page is written whole with the set or not at all;
``fxsmc report DIR`` calls :func:`rebuild` on an existing set. The page is built from the
files of the set (the kind of set is read from which files it holds, :mod:`.sections`), plus
the scenario, copied into the set as ``scenario.toml`` exactly as written.

Modules: :mod:`.page` (assembly, escaping, stamp), :mod:`.tables` (tables from the JSON files),
:mod:`.figures` (PNGs inline), :mod:`.sections` (one builder per kind), :mod:`.arm` (shapes and
poses), :mod:`.replay` (the three.js page).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._validation import ParameterError
from .figures import figures
from .page import document, esc, links, paragraph, preformatted, section
from .sections import Folder, kind_of

REPORT = "report.html"
REPLAY = "replay.html"
SCENARIO_COPY = "scenario.toml"
#: the absolute folder of the scenario the set was written from: the copy's relative file names
#: (``[plant] urdf``, ``[reference] file``) are relative to it, not to the set
SCENARIO_FOLDER = ".scenario-folder"
#: files never listed as data
_HIDDEN = {REPORT, ".fxsmc-output", SCENARIO_FOLDER}


class ReportError(ParameterError):
    """A folder cannot be reported (not an output set, no known files); the message names it."""


def write_report(out, scenario=None, results=None, carried=None) -> list[str]:
    """Write report.html (and replay.html for a run of a robot or a two-link arm) into ``out``.

    ``scenario``: the scenario file the command read (copied into ``out`` as scenario.toml);
    ``results``: the command's SimulationResults by name, for the replay (a simulate run: one;
    a comparison: one per law); ``carried``: the earlier set whose other files the new one keeps
    (``output_set(..., keep_others=True)``), reported with it. Returns the names of the files
    written; a replay it cannot draw is not an error: the page says why.
    """
    out = Path(out)
    folder = Folder([out] + ([Path(carried)] if carried is not None and Path(carried).is_dir() else []))
    written = []
    if scenario is not None:
        folder.scenario_text = Path(scenario).read_text(encoding="utf-8")
        (out / SCENARIO_COPY).write_text(folder.scenario_text, encoding="utf-8")
        (out / SCENARIO_FOLDER).write_text(str(Path(scenario).resolve().parent), encoding="utf-8")
        written.append(SCENARIO_COPY)
        scenario_path, origin = Path(scenario), None
    else:
        scenario_path = folder.file(SCENARIO_COPY)
        folder.scenario_text = scenario_path.read_text(encoding="utf-8") if scenario_path else None
        origin = _origin(folder)
    found = kind_of(folder)
    if found is None:
        raise ReportError(f"{folder.paths[-1]}: no output set files to report (metrics.json, compare.json, verify.json, "
                          "tune.json, identify.json or an experiment's JSON)")
    kind, build, title = found
    sc, notes = _scenario(scenario_path, folder, origin)
    body = build(folder)
    replay_note = ""
    if sc is not None and kind in ("simulate", "compare"):
        replay_note = _replay(out, folder, sc, kind, results, written)
    if REPLAY in written or folder.has(REPLAY):
        body.insert(0, section("The arm moving", f'<p><a href="{REPLAY}">open the replay</a> (3D, play/pause, '
                                                 f'time slider; the reference as a translucent arm)</p>', anchor="replay"))
    elif replay_note:
        body.insert(0, section("The arm moving", paragraph(replay_note, "muted"), anchor="replay"))
    pngs = [folder.file(n) for n in folder.names(".png")]
    body.append(section("Figures", figures(pngs) or paragraph("(no figures in this set)", "muted"), anchor="figures"))
    text = folder.scenario_text
    body.append(section("Scenario as written", preformatted(text) if text is not None else
                        paragraph("(no scenario file: this set was not written from one)", "muted"), *notes,
                        anchor="scenario"))
    files = sorted((set(folder.names()) | set(written)) - _HIDDEN)
    body.append(section("Data files", links(files), anchor="files"))
    html = "\n".join(body)
    nav = "<nav>" + "".join(f'<a href="#{a}">{esc(t)}</a>' for a, t in
                            (("replay", "the arm moving"), ("figures", "figures"), ("scenario", "scenario"),
                             ("files", "data files")) if f'id="{a}"' in html) + "</nav>"
    name = Path(scenario).name if scenario is not None else Path(carried).name if carried is not None else ""
    page = document(f"{title}: {name if name and not name.startswith('.') else 'output set'}", [nav, *body])
    from .._io import write_text

    write_text(out / REPORT, page)
    written.append(REPORT)
    return written


def _origin(folder: Folder) -> Path | None:
    """The folder of the scenario the set was written from, where it still exists."""
    record = folder.file(SCENARIO_FOLDER)
    if record is None:
        return None
    try:
        origin = Path(record.read_text(encoding="utf-8").strip())
    except (OSError, UnicodeDecodeError):
        return None
    return origin if origin.is_absolute() and origin.is_dir() else None


def _scenario(path, folder: Folder, origin: Path | None = None):
    """The built scenario (or None) and notes for the page; fills the torque limits and warnings.
    ``origin``: the folder that the copy's relative file names start at (the scenario's own folder
    when the set was written; the copy's folder when that is gone or unknown)."""
    if path is None:
        return None, []
    from ..scenario import build, load, resolve_paths

    try:
        data = _document(folder.scenario_text) if origin is not None else None
        # the copy's file names are relative to the scenario's folder, not to the set
        sc = load(path) if data is None else build(resolve_paths(data, origin), base_dir=origin)
    except ParameterError as exc:
        return None, [paragraph(f"the scenario does not build here ({exc}): limits and replay left out", "muted")]
    folder.warnings = list(sc.warnings)
    limit = sc.simulation.get("torque_limit")
    if limit is not None:
        n = sc.plant.n
        limit = list(np.broadcast_to(np.asarray(limit, dtype=float), (n,)))
        folder.torque_limit, folder.limit_source = [float(x) for x in limit], "[simulation] torque_limit, applied"
    elif hasattr(sc.plant, "effort_limits"):
        eff = [float(x) for x in sc.plant.effort_limits]
        if all(math.isfinite(x) and x > 0 for x in eff):
            folder.torque_limit, folder.limit_source = eff, "URDF effort limits, not applied"
    return sc, []


def _document(text: str | None) -> dict | None:
    """The copy's TOML, file names as written (None where it does not parse: then
    :func:`fxsmc.scenario.load` names the error)."""
    import tomllib

    try:
        return tomllib.loads((text or "").lstrip("\ufeff"))
    except tomllib.TOMLDecodeError:
        return None


def _replay(out: Path, folder: Folder, sc, kind: str, results, written: list) -> str:
    """Write replay.html; returns why not where it cannot."""
    from .arm import geometry
    from .replay import write_replay

    try:
        geo = geometry(sc.plant)
    except (ImportError, ValueError, OSError, RuntimeError) as exc:
        return f"no replay: {exc}"
    if results:
        first = next(iter(results.values()))
        t, ref = first.t, first.q_d
        runs = {name: r.q for name, r in results.items() if len(r.t) == len(t)}
    elif kind == "simulate" and folder.has("trajectory.csv"):
        t, runs, ref = _trajectory(folder.file("trajectory.csv"), sc.plant.n)
        runs = {sc.controller.name: runs}
    else:
        return "no replay: the comparison's trajectories are not in the set (the replay is written by fxsmc compare)"
    if len(t) < 2:
        return "no replay: fewer than two samples"
    write_replay(out, geo, t, runs, ref, f"{sc.controller.name if kind == 'simulate' else 'laws'} on {getattr(sc.plant, 'name', 'the two-link arm')}")
    written.append(REPLAY)
    return ""


def _trajectory(path: Path, n: int):
    """t, q and q_d from trajectory.csv (columns t, q1..qn, dq1..dqn, qd1..qdn, ...)."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 0], data[:, 1:1 + n], data[:, 1 + 2 * n:1 + 3 * n]


def rebuild(folder) -> list[str]:
    """``fxsmc report DIR``: write report.html (and replay.html where the set allows) for an
    existing output set, replacing only those files (the set's other files are kept)."""
    from .._io import MARKER, output_set

    folder = Path(folder)
    if not folder.is_dir():
        raise ReportError(f"FOLDER {folder}: no such folder")
    if not (folder / MARKER).is_file():
        raise ReportError(f"FOLDER {folder}: not an fxsmc output set (no {MARKER} marker)")
    with output_set(folder, keep_others=True) as tmp:
        try:
            return write_report(tmp, carried=folder)
        except (KeyError, IndexError, TypeError, AttributeError) as exc:
            # the set's files were written by fxsmc, then edited or damaged by hand: the input is bad
            raise ReportError(f"FOLDER {folder}: a file of the set does not hold what fxsmc writes "
                              f"({type(exc).__name__}: {exc}); rerun the command that wrote it") from None


__all__ = ["write_report", "rebuild", "ReportError", "REPORT", "REPLAY"]

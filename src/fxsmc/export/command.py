"""``fxsmc export-c``: a scenario's law as C for a control loop, written whole or not at all."""

from __future__ import annotations

import os
from pathlib import Path

from .._io import check_output_folder, output_set
from ..scenario import ScenarioError, load
from ._target import ExportError, Target
from .example_c import example_loop
from .law_file import header, source
from .laws_c import EMITTERS
from .model_c import check_model
from .robot_c import CODE_STYLES


#: the options named in the files' first line
OPTIONS = {"fcfsmc": ("M0", "s0"), "fixed-tsmc": ("M0", "s0", "include_b1"), "sfsmc": ("switching", "eta_slope", "M0"),
           "nftsmc": ("M0", "s0"), "pd-gravity": ("sign",)}


def _description(controller) -> str:
    options = ", ".join(f"{k} {getattr(controller, k)}" for k in OPTIONS.get(controller.name, ()))
    return f"the {controller.name} law ({options})"


def render(scenario, precision: str = "double", prefix: str = "fxsmc", robot_code: str = "straight") -> dict[str, str]:
    """The exported files for a built scenario: {file name: text}. ``robot_code`` chooses how a
    robot's dynamics are written (:data:`~fxsmc.export.robot_c.CODE_STYLES`)."""
    target = Target(precision, prefix)
    if robot_code not in CODE_STYLES:
        raise ExportError(f"robot_code must be one of {', '.join(CODE_STYLES)}, got {robot_code!r}")
    c = scenario.controller
    emitter = EMITTERS.get(type(c))
    if emitter is None:
        valid = ", ".join(cls.name for cls in EMITTERS)
        raise ExportError(f"[controller] type {c.name!r} has no C export; exported laws: {valid}")
    model = check_model(c.model, "the controller's nominal model")
    check_model(scenario.plant, "the scenario's plant")
    limit = scenario.simulation.get("torque_limit")
    if limit is not None:
        limit = [float(limit)] * model.n if isinstance(limit, (int, float)) else [float(v) for v in limit]
        if len(limit) != model.n or not all(v > 0 for v in limit):
            raise ExportError(f"[simulation] torque_limit must be > 0 on each of the {model.n} joints, got {limit}")
    what = _description(c)
    consts, body = emitter(c, target)
    return {
        f"{prefix}_law.h": header(target, model.n, what, limit),
        f"{prefix}_law.c": source(target, model.n, what, consts, body, model, limit, robot_code),
        "example_loop.c": example_loop(target, scenario, what, robot_code),
    }


def export_c(scenario_path: str | os.PathLike, out: str | os.PathLike, precision: str = "double",
             prefix: str = "fxsmc") -> list[Path]:
    """Write ``out/<prefix>_law.h``, ``out/<prefix>_law.c`` and ``out/example_loop.c`` for the
    scenario's law, with its gains and nominal model compiled in.

    Raises :class:`ExportError` (a ``ValueError``) naming the option or key when the scenario
    cannot be exported; nothing is written then.
    """
    Target(precision, prefix)  # the options first: a bad option needs no scenario
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {out} exists and is not a folder")
    check_output_folder(out, keep_others=True)  # a file, a read-only or immutable folder: named before any work
    try:
        scenario = load(scenario_path)
    except ScenarioError as exc:
        raise ExportError(str(exc)) from None
    files = render(scenario, precision, prefix)
    try:
        with output_set(out, keep_others=True) as tmp:  # a firmware folder keeps its other files
            for name, text in files.items():
                (tmp / name).write_text(text)
    except OSError as exc:
        raise ExportError(f"cannot write into --out {out}: {exc.strerror or exc}") from None
    return [out / name for name in files]

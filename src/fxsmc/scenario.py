"""Scenario files (TOML): parse, validate every key when the scenario is built, build the objects.

The schema is data: one :class:`Table` per TOML table, each declaring its keys with their kind
(number, integer, string, list of numbers, per-joint gain, sub-table); tables with a selector
key (``[plant] model``, ``[controller] type``, ...) declare one :class:`Variant` per value,
with its own keys and a build function. Adding a plant model, a reference type or a whole new
table is one declaration. Lengths come from the plant's n, never a fixed 2.

Every error is a :class:`ScenarioError` (a :class:`~fxsmc.ParameterError`) whose message starts
with the table and key: ``[simulation] dt must be > 0, got -1``. The run's arguments go through
the same checks as :func:`~fxsmc.simulate` (:mod:`fxsmc.simulation.checks`), so a scenario that
builds also runs, and are kept on the scenario with every default filled in
(:attr:`Scenario.simulation`): consumers read them there and keep no defaults of their own.

This is the one reader of scenario files for every command: :func:`read_document` reads the
file (UTF-8, with or without a byte-order mark) and makes every file name it holds (keys of kind
``path``: ``[plant] urdf``, ``[reference] file``) absolute against the file's folder, so the
mapping builds the same from any working folder and in any worker process. Tables that only a
command reads (``[verify]``, ``[tune]``, ``[controllers.NAME]``) are declared in
:data:`COMMAND_TABLES` with the module that declares their keys (its ``TABLE``); they are checked
when the scenario is read, by every command, like every other table; any other table is refused.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._kinds import PLANT_ROBOT
from ._validation import ParameterError
from .controllers import CONTROLLERS, Controller
from .disturbances import (PAPER_DISTURBANCE_FREQUENCIES, constant_disturbance, no_disturbance, paper_disturbance,
                           sine_disturbance, table_disturbance)
from .plants import COBOT_NOMINAL, COBOT_TRUE, PAPER_NOMINAL, PAPER_TRUE, Plant, TwoLinkArm
from .references import (constant_reference, experiment_reference, paper_reference, quintic_reference, sine_reference,
                         table_reference)
from .signals import Signal
from .simulation import Actuator, Sensor, SimulationResult, simulate
from .simulation.checks import INTEGRATOR_NAMES, check_run, check_signal


class ScenarioError(ParameterError):
    """A scenario file is malformed; the message names the table and key."""


# ---------------------------------------------------------------------------------------------
# Schema
# ---------------------------------------------------------------------------------------------

NUMBER, INTEGER, STRING, BOOL, NUMBERS, GAIN, TABLE, PATH = ("number", "integer", "string", "bool", "numbers", "gain",
                                                             "table", "path")
#: kinds of the command tables: a [low, high] range, a list of them (one per joint), a list of strings
RANGE, RANGES, STRINGS = "range", "ranges", "strings"
_KIND_WORDS = {NUMBER: "a number", INTEGER: "an integer", STRING: "a string", BOOL: "true or false",
               NUMBERS: "a list of numbers", GAIN: "a number or a list of numbers, one per joint", TABLE: "a table",
               PATH: "a file name (a non-empty string; relative to the scenario file's folder)",
               RANGE: "a range [low, high] of two finite numbers",
               RANGES: "a list of ranges [low, high] of two finite numbers, one per joint",
               STRINGS: "a list of strings"}


@dataclass(frozen=True)
class Key:
    """One key: its kind, the strings it may take, whether inf is allowed, whether a list has
    one entry per joint, and for a sub-table its own keys."""

    kind: str
    choices: tuple[str, ...] = ()
    allow_inf: bool = False
    per_joint: bool = False
    keys: Mapping[str, "Key"] | None = None


@dataclass(frozen=True)
class Variant:
    """One value of a table's selector: its keys, the ones required, and how to build it from
    the checked values and the context (the plant's n, the nominal model)."""

    keys: Mapping[str, Key]
    build: Callable[[dict, "Context"], Any]
    required: tuple[str, ...] = ()


@dataclass(frozen=True)
class Table:
    """A TOML table: plain keys, or a selector key with a default and its variants.

    A command's table may instead give ``check(data, ctx)``, called once the plant and the
    controller are built (``ctx`` holds n and the nominal model), for contents the key kinds
    cannot describe (``[controllers.NAME]``: one law's keys per sub-table)."""

    keys: Mapping[str, Key] = field(default_factory=dict)
    selector: str | None = None
    default: str | None = None
    variants: Callable[[], Mapping[str, Variant]] | None = None
    check: Callable[[dict, "Context"], None] | None = None


@dataclass
class Context:
    """What later tables need from earlier ones."""

    n: int = 0
    nominal: Plant | None = None
    default_q0: tuple[float, ...] = ()
    base_dir: Path = field(default_factory=Path)  # relative file names (urdf, reference tables) start here
    #: for the command tables' checks: the built law and the validated run arguments (Scenario.simulation)
    controller: Controller | None = None
    simulation: dict = field(default_factory=dict)


def _plant_variant(true: dict, nominal: dict, q0: tuple[float, ...]) -> Variant:
    """A two-link model (eq. 68) with default true and nominal parameters and initial state."""
    def build(data: dict, ctx: Context):
        arms = []
        for part, defaults in (("true", true), ("nominal", nominal)):
            try:
                arms.append(TwoLinkArm(**{**defaults, **data.get(part, {})}))
            except ParameterError as exc:
                raise ScenarioError(f"[plant.{part}] {exc}") from None
        ctx.n, ctx.nominal, ctx.default_q0 = arms[0].n, arms[1], q0
        return arms[0]

    keys = {part: Key(TABLE, keys=dict.fromkeys(defaults, Key(NUMBER))) for part, defaults in (("true", true), ("nominal", nominal))}
    return Variant(keys, build)


ROBOT_KEYS = {
    "robot": Key(STRING), "urdf": Key(PATH), "locked_joints": Key(TABLE), "armature": Key(GAIN),
    "payload_mass": Key(NUMBER), "payload_com": Key(NUMBERS), "mass_scale": Key(NUMBER),
    "friction_viscous": Key(GAIN), "friction_coulomb": Key(GAIN), "friction_smoothing": Key(NUMBER),
    # the controller's model from `fxsmc identify` (docs/identify.md)
    "nominal": Key(TABLE, keys={"urdf": Key(PATH), "identify": Key(PATH), "friction_viscous": Key(GAIN),
                                "friction_coulomb": Key(GAIN), "friction_smoothing": Key(NUMBER)}),
}


def _robot(data: dict, ctx: Context):
    """``model = "robot"``: an example robot (``robot = "panda"``) or a URDF (``urdf = "arm.urdf"``);
    the nominal model is the URDF with the armature, the true plant adds payload, mass scale and
    friction (docs/robots.md)."""
    try:
        from .plants.robot import EXAMPLES, RobotArm
    except ImportError as exc:
        raise ScenarioError(f"[plant] model 'robot' needs the robots extra: pip install 'fxsmc[robots]' ({exc})") from None
    if ("robot" in data) == ("urdf" in data):
        raise ScenarioError("[plant] model 'robot' needs exactly one of robot = NAME "
                            f"(one of {', '.join(EXAMPLES)}) or urdf = PATH")
    options = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items() if k not in ("robot", "urdf", "nominal")}
    if "locked_joints" in options:
        locked = options["locked_joints"]
        bad = [k for k, v in locked.items() if not _is_number(v)]
        if bad:
            raise ScenarioError(f"[plant.locked_joints] {bad[0]} must be a number (the joint's locked position)")
        options["locked_joints"] = dict(locked)
    try:
        if "robot" in data:
            true = RobotArm.example(data["robot"], **options)
        else:
            path = Path(data["urdf"])
            path = path if path.is_absolute() else ctx.base_dir / path
            if not path.is_file():
                raise ScenarioError(f"[plant] urdf file not found: {path}")
            true = RobotArm.from_urdf(path, **options)
    except ScenarioError:
        raise
    except ParameterError as exc:  # the URDF checks (plants.urdf_check), Pinocchio's parse errors, the options
        raise ScenarioError(f"[plant] {exc}") from None
    ctx.n, ctx.nominal, ctx.default_q0 = true.n, true.nominal(), ()
    if "nominal" in data:
        from .identify.nominal import identified_nominal

        try:
            ctx.nominal = identified_nominal(data["nominal"], true, ctx.base_dir)
        except (ValueError, TypeError) as exc:
            raise ScenarioError(str(exc) if str(exc).startswith("[plant") else f"[plant.nominal] {exc}") from None
    return true


def _plant_variants() -> dict[str, Variant]:
    return {"two-link": _plant_variant(PAPER_TRUE, PAPER_NOMINAL, (1.0, 1.5)),
            "cobot": _plant_variant(COBOT_TRUE, COBOT_NOMINAL, (1.0, 1.5)),
            "robot": Variant(ROBOT_KEYS, _robot)}


def _controller_variant(cls) -> Variant:
    """The keys of a law are its dataclass fields, their kind read from the default."""
    keys = {}
    for f in dataclasses.fields(cls):
        if f.name == "model":
            continue
        if isinstance(f.default, bool):
            keys[f.name] = Key(BOOL)
        elif isinstance(f.default, str):
            keys[f.name] = Key(STRING)
        elif isinstance(f.default, tuple) or "tuple" in str(f.type):
            keys[f.name] = Key(GAIN)
        else:
            keys[f.name] = Key(NUMBER)

    def build(data: dict, ctx: Context):
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        try:
            controller = cls(model=ctx.nominal, **values)
        except ParameterError as exc:
            raise ScenarioError(f"[controller] {exc}") from None
        return controller

    return Variant(keys, build)


def _reference_variants() -> dict[str, Variant]:
    return {
        "paper": Variant({}, lambda data, ctx: paper_reference()),
        "experiment": Variant({}, lambda data, ctx: experiment_reference()),
        "constant": Variant({"value": Key(NUMBERS, per_joint=True)}, lambda data, ctx: constant_reference(data["value"]),
                            required=("value",)),
        "sine": Variant({k: Key(NUMBERS, per_joint=True) for k in ("offset", "amplitude", "omega", "phase")},
                        lambda data, ctx: sine_reference(data["offset"], data["amplitude"], data["omega"], data.get("phase")),
                        required=("offset", "amplitude", "omega")),
        "quintic": Variant({"start": Key(NUMBERS, per_joint=True), "goal": Key(NUMBERS, per_joint=True),
                            "duration": Key(NUMBER)},
                           lambda data, ctx: quintic_reference(data["start"], data["goal"], data["duration"]),
                           required=("start", "goal", "duration")),
        "table": Variant({"file": Key(PATH), "smoothing": Key(NUMBER)}, _table_reference, required=("file",)),
    }


def _table_reference(data: dict, ctx: Context):
    path = Path(data["file"])
    try:
        return table_reference(path if path.is_absolute() else ctx.base_dir / path, ctx.n, smoothing=data.get("smoothing"))
    except ParameterError as exc:
        raise ScenarioError(f"[reference] {exc}") from None


def _disturbance_variants() -> dict[str, Variant]:
    return {
        "none": Variant({}, lambda data, ctx: no_disturbance(ctx.n)),
        "paper": Variant({"frequency": Key(STRING, choices=tuple(PAPER_DISTURBANCE_FREQUENCIES))},
                         lambda data, ctx: paper_disturbance(data.get("frequency", "200pi"))),
        "constant": Variant({"value": Key(NUMBERS, per_joint=True)},
                            lambda data, ctx: constant_disturbance(data["value"]), required=("value",)),
        "sine": Variant({k: Key(NUMBERS, per_joint=True) for k in ("offset", "amplitude", "omega", "phase")},
                        lambda data, ctx: sine_disturbance(data["offset"], data["amplitude"], data["omega"],
                                                           data.get("phase")),
                        required=("offset", "amplitude", "omega")),
        "table": Variant({"file": Key(PATH), "smoothing": Key(NUMBER)}, _table_disturbance, required=("file",)),
    }


def _table_disturbance(data: dict, ctx: Context):
    path = Path(data["file"])
    try:
        return table_disturbance(path if path.is_absolute() else ctx.base_dir / path, ctx.n,
                                 smoothing=data.get("smoothing"))
    except ParameterError as exc:
        raise ScenarioError(f"[disturbance] {exc}") from None


#: who integrates the true plant: fxsmc's compiled loop, or MuJoCo (extra `mujoco`, robots only)
ENGINES = ("compiled", "mujoco")
#: tables that only a command reads, not the run: name -> the module that declares it (its
#: ``TABLE``, a :class:`Table`; a module without one checks the table's contents itself). A new
#: command's table is one line here; the module is imported only when a document holds the table.
COMMAND_TABLES: dict[str, str] = {
    "controllers": "fxsmc.compare",
    "verify": "fxsmc.verify.config",
    "tune": "fxsmc.tune.config",
}

SCHEMA: dict[str, Table] = {
    "plant": Table(selector="model", default="two-link", variants=_plant_variants),
    "controller": Table(selector="type", default="fcfsmc",
                        variants=lambda: {name: _controller_variant(cls) for name, cls in CONTROLLERS.items()}),
    "reference": Table(selector="type", default="paper", variants=_reference_variants),
    "disturbance": Table(selector="type", default="none", variants=_disturbance_variants),
    "simulation": Table({
        "t_final": Key(NUMBER), "dt": Key(NUMBER), "integrator": Key(STRING, choices=INTEGRATOR_NAMES),
        "q0": Key(NUMBERS), "dq0": Key(NUMBERS), "control_period": Key(NUMBER),
        "torque_limit": Key(GAIN, allow_inf=True), "settling_threshold": Key(NUMBER), "rtol": Key(NUMBER),
        "atol": Key(NUMBER), "max_steps": Key(INTEGER), "divergence_limit": Key(NUMBER),
        "engine": Key(STRING, choices=ENGINES),
    }),
    "sensor": Table({"encoder_bits": Key(INTEGER), "velocity": Key(STRING, choices=("true", "difference")),
                     "velocity_cutoff_hz": Key(NUMBER), "noise_q": Key(NUMBER), "noise_dq": Key(NUMBER),
                     "seed": Key(INTEGER)}),
    "actuator": Table({"delay": Key(INTEGER), "bandwidth_hz": Key(NUMBER), "torque_noise": Key(NUMBER)}),
    "output": Table({"every": Key(INTEGER)}),
}
#: where each argument of simulate() lives in a scenario file
_SCENARIO_NAMES = {"keep_every": "[output] every", "sensor": "[sensor]", "actuator": "[actuator]"}
DEFAULT_EVERY = 10


def scenario_name(key: str) -> str:
    return _SCENARIO_NAMES.get(key, f"[simulation] {key}")


def declare_table(name: str, table: Table) -> None:
    """Declare a table of the run (read by every command, built into the closed loop) from the
    module that owns it; its keys are then checked like every other table's."""
    if name in SCHEMA or name in COMMAND_TABLES:
        raise ValueError(f"scenario table [{name}] is declared twice")  # a bug in fxsmc, not an input error
    SCHEMA[name] = table


def command_table(name: str) -> Table:
    """The declaration of the command table ``name`` (free-form when its module declares none)."""
    return getattr(importlib.import_module(COMMAND_TABLES[name]), "TABLE", None) or Table(keys=None)


# ---------------------------------------------------------------------------------------------
# Loading and building
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """A fully built and validated closed loop, ready to :meth:`run`."""

    plant: Plant
    controller: Controller
    reference: Signal
    disturbance: Signal
    #: simulate()'s run arguments, validated, every default filled in (see :func:`_run_settings`)
    simulation: dict = field(default_factory=dict)
    sensor: Sensor | None = None
    output_every: int = DEFAULT_EVERY
    engine: str = "compiled"
    #: the raw command tables ([controllers.NAME], [verify], [tune]), checked by their commands
    tables: dict = field(default_factory=dict)
    #: what the user should know but that is not an error (e.g. a reference outside the joint limits)
    warnings: tuple[str, ...] = ()
    #: the parsed document, for commands that derive new scenarios from it
    document: dict = field(default_factory=dict)
    base_dir: Path = field(default_factory=Path)
    actuator: Actuator | None = None

    def run(self, progress=None, keep_every: int | None = None, controller: Controller | None = None) -> SimulationResult:
        controller = self.controller if controller is None else controller
        keep = self.output_every if keep_every is None else keep_every
        if self.engine == "mujoco":
            from .engines.mujoco import simulate_mujoco

            sim = {k: v for k, v in self.simulation.items() if k in MUJOCO_KEYS}
            result = simulate_mujoco(self.plant, controller, self.reference, self.disturbance, keep_every=keep,
                                     actuator=self.actuator, sensor=self.sensor, **sim)
            if progress:
                progress(1.0)
            return result
        return simulate(self.plant, controller, self.reference, self.disturbance, sensor=self.sensor,
                        actuator=self.actuator, keep_every=keep, progress=progress, **self.simulation)


#: the [simulation] keys the MuJoCo engine takes (it integrates with RK4 at dt)
MUJOCO_KEYS = ("q0", "dq0", "t_final", "dt", "control_period", "torque_limit", "settling_threshold")


def load(path: str | Path) -> Scenario:
    """Read and build a scenario file; every failure is a :class:`ScenarioError` naming the file."""
    path = Path(path)
    return build(read_document(path), base_dir=path.parent)


def read_document(path: str | Path) -> dict:
    """The parsed scenario file, every file name in it (the schema's ``path`` keys) made absolute
    against the file's folder. A UTF-8 byte-order mark (many editors write one) is skipped; every
    failure is a :class:`ScenarioError` naming the file."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"scenario file not found: {path}") from None
    except IsADirectoryError:
        raise ScenarioError(f"scenario path is a directory, not a file: {path}") from None
    except (OSError, ValueError) as exc:  # permissions, a name too long, a NUL byte
        raise ScenarioError(f"cannot read scenario file {path!s}: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ScenarioError(f"{path}: not UTF-8 text: byte {exc.start} (line {line}) is 0x{raw[exc.start]:02x}; "
                            "save the file as UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return resolve_paths(data, path.parent)


def resolve_paths(data: dict, base_dir: str | Path) -> dict:
    """``data`` with every relative file name of a ``path`` key joined to ``base_dir`` (made
    absolute); values of the wrong kind are left for :func:`build` to refuse."""
    base = Path(os.path.abspath(base_dir))
    out = dict(data)
    for name, spec in SCHEMA.items():
        table = data.get(name)
        if not isinstance(table, dict):
            continue
        keys = spec.keys
        if spec.selector is not None:
            choice = table.get(spec.selector, spec.default)
            variant = spec.variants().get(choice) if isinstance(choice, str) else None
            keys = variant.keys if variant is not None else {}
        out[name] = _resolved(table, keys, base)
    for name in COMMAND_TABLES:  # a command's table may declare file names too
        if isinstance(data.get(name), dict) and command_table(name).keys:
            out[name] = _resolved(data[name], command_table(name).keys, base)
    return out


def _resolved(table: dict, keys: Mapping[str, Key], base: Path) -> dict:
    out = dict(table)
    for key, value in table.items():
        spec = keys.get(key)
        if spec is None:
            continue
        if spec.kind == PATH and isinstance(value, str) and value and "\0" not in value:
            out[key] = str(base / value)  # an absolute value stays as it is (pathlib's join)
        elif spec.kind == TABLE and spec.keys and isinstance(value, dict):
            out[key] = _resolved(value, spec.keys, base)
    return out


def build(data: dict, base_dir: str | Path = ".") -> Scenario:
    """Build a scenario from a parsed TOML mapping, checking every table and key; relative file
    names start at ``base_dir`` (:func:`read_document` has already made a file's absolute)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"a scenario is a TOML document of tables, got {type(data).__name__}")
    for name, value in data.items():
        if name not in SCHEMA and name not in COMMAND_TABLES:
            raise ScenarioError(f"unknown table [{name}]; valid tables: {', '.join((*SCHEMA, *COMMAND_TABLES))}")
        if not isinstance(value, dict):
            raise ScenarioError(f"[{name}] must be a table, got {_got(value)}")
    ctx = Context(base_dir=Path(base_dir))
    plant = _build_selected("plant", data.get("plant", {}), ctx)
    controller = _build_selected("controller", data.get("controller", {}), ctx)
    reference = _build_selected("reference", data.get("reference", {}), ctx)
    disturbance = _build_selected("disturbance", data.get("disturbance", {}), ctx)
    sim = checked("simulation", data.get("simulation", {}), SCHEMA["simulation"].keys, ctx)
    engine = sim.pop("engine", "compiled")
    # default start: the paper's for its arms, on the reference for a robot
    sim.setdefault("q0", list(ctx.default_q0) if ctx.default_q0 else reference.evaluate(sim.get("t0", 0.0))[0].tolist())
    sensor_data = checked("sensor", data.get("sensor", {}), SCHEMA["sensor"].keys, ctx)
    try:
        sensor = Sensor(**sensor_data) if sensor_data else None
    except ParameterError as exc:
        raise ScenarioError(f"[sensor] {exc}") from None
    actuator_data = checked("actuator", data.get("actuator", {}), SCHEMA["actuator"].keys, ctx)
    actuator = Actuator(**actuator_data) if actuator_data else None  # its messages name [actuator] keys
    every = checked("output", data.get("output", {}), SCHEMA["output"].keys, ctx).get("every", DEFAULT_EVERY)
    try:
        run = check_run(ctx.n, **sim, sensor=sensor, actuator=actuator, keep_every=every,
                        continuous_law=controller.is_continuous, law_name=controller.name, name=scenario_name)
        for table, signal in (("reference", reference), ("disturbance", disturbance)):
            kind = data.get(table, {}).get("type", SCHEMA[table].default)
            check_signal(f"[{table}] type {kind!r}", signal, ctx.n, run.t0, run.t_final)
    except ScenarioError:
        raise
    except ParameterError as exc:
        raise ScenarioError(str(exc)) from None
    if engine == "mujoco":
        _check_mujoco(plant, sim, sensor)
    settings = _run_settings(run, sim)
    ctx.controller, ctx.simulation = controller, settings
    for name in COMMAND_TABLES:  # declared keys checked like any table's, then the command's own check
        if name in data:
            table = command_table(name)
            if table.keys is not None:
                checked(name, data[name], table.keys, ctx)
            if table.check is not None:
                try:
                    table.check(data[name], ctx)
                except ScenarioError:
                    raise
                except ParameterError as exc:  # the command's own class (VerifyError, TuneError), message named
                    raise ScenarioError(str(exc)) from None
    tables = {name: data[name] for name in COMMAND_TABLES if name in data}
    return Scenario(plant, controller, reference, disturbance, settings, sensor, every, engine, tables,
                    tuple(_limit_warnings(plant, reference, run.t0, run.t_final)), data, Path(base_dir), actuator)


def _run_settings(run, given: dict) -> dict:
    """The run's keyword arguments of :func:`~fxsmc.simulate`, every default filled in (from
    the validated ``run``): what every consumer reads, so that none keeps defaults of its own.
    ``control_period`` is None for 'dopri5' (the law runs in continuous time) and ``torque_limit``
    None without a limit; rtol, atol and max_steps are present for 'dopri5' only."""
    sim = dict(given)
    sim.update(t0=run.t0, t_final=run.t_final, dt=run.dt, integrator=run.integrator, q0=run.q0.tolist(),
               dq0=run.dq0.tolist(), settling_threshold=run.settling_threshold, divergence_limit=run.divergence_limit)
    sim.setdefault("torque_limit", None)
    if run.integrator == "dopri5":
        sim.update(control_period=None, rtol=run.rtol, atol=run.atol, max_steps=run.max_steps)
    else:
        sim["control_period"] = run.control_period
    return sim


def _check_mujoco(plant, sim: dict, sensor) -> None:
    if plant.kind != PLANT_ROBOT:
        raise ScenarioError("[simulation] engine 'mujoco' needs [plant] model = 'robot' (MuJoCo reads the URDF)")
    ignored = sorted(k for k in set(sim) - set(MUJOCO_KEYS) if not (k == "integrator" and sim[k] == "rk4"))
    if ignored:  # the sensor is a block of the compiled control instant, which MuJoCo's driver runs
        raise ScenarioError(f"[simulation] engine 'mujoco' integrates with RK4 at dt (integrator 'rk4'); remove "
                            f"{', '.join(ignored)}")
    try:
        import mujoco  # noqa: F401  (only whether the extra is installed)
    except ImportError:
        raise ScenarioError("[simulation] engine 'mujoco' needs the mujoco extra: pip install 'fxsmc[mujoco]'") from None


def _limit_warnings(plant, reference, t0: float, t_final: float, samples: int = 401) -> list[str]:
    """Where the reference leaves a robot's URDF position or velocity limits."""
    if not hasattr(plant, "position_limits"):
        return []
    lo, hi = plant.position_limits
    vmax = plant.velocity_limits
    ts = np.linspace(t0, t_final, samples)
    y, dy, _ = reference.sample(ts)
    out = []
    for i, name in enumerate(plant.joint_names):
        if np.any(y[:, i] < lo[i]) or np.any(y[:, i] > hi[i]):
            out.append(f"[reference] leaves the position limits of joint {i + 1} ({name}): "
                       f"[{y[:, i].min():.3g}, {y[:, i].max():.3g}] rad against [{lo[i]:.3g}, {hi[i]:.3g}]")
        if np.isfinite(vmax[i]) and np.abs(dy[:, i]).max() > vmax[i]:
            out.append(f"[reference] exceeds the velocity limit of joint {i + 1} ({name}): "
                       f"{np.abs(dy[:, i]).max():.3g} rad/s against {vmax[i]:.3g}")
    return out


def _build_selected(table: str, data: dict, ctx: Context):
    spec = SCHEMA[table]
    variants = spec.variants()
    choice = data.get(spec.selector, spec.default)
    if not isinstance(choice, str) or choice not in variants:
        raise ScenarioError(f"[{table}] {spec.selector} must be one of {', '.join(map(repr, variants))}, got {_got(choice)}")
    variant = variants[choice]
    values = {k: v for k, v in data.items() if k != spec.selector}
    values = checked(table, values, variant.keys, ctx, f" for {spec.selector} {choice!r}", spec.selector)
    for key in variant.required:
        if key not in values:
            raise ScenarioError(f"[{table}] {key} is required for {spec.selector} {choice!r}")
    return variant.build(values, ctx)


def checked(table: str, data: dict, keys: Mapping[str, Key], ctx: Context, which: str = "", selector: str | None = None) -> dict:
    """The table's values after checking that every key is known and of the declared kind."""
    for key, value in data.items():
        if key not in keys:
            valid = ", ".join(([selector] if selector else []) + list(keys)) or "none"
            raise ScenarioError(f"[{table}] unknown key {key!r}{which}; valid keys: {valid}")
        _check_value(table, key, value, keys[key], ctx)
    return dict(data)


def _check_value(table: str, key: str, value, spec: Key, ctx: Context) -> None:
    where = f"[{table}] {key}"
    if spec.kind == TABLE:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where} must be a table, got {_got(value)}")
        if spec.keys is not None:  # None: a free-form table checked by its builder
            checked(f"{table}.{key}", value, spec.keys, ctx)
        return
    if spec.kind == GAIN and not isinstance(value, list):
        spec = dataclasses.replace(spec, kind=NUMBER)
    if spec.kind == RANGES and isinstance(value, list):  # name the entry that is not a range
        for i, entry in enumerate(value):
            if not _is_range(entry):
                raise ScenarioError(f"{where}[{i}] must be {_KIND_WORDS[RANGE]}, got {_got(entry)}")
    ok = {NUMBER: _is_number, INTEGER: lambda v: isinstance(v, int) and not isinstance(v, bool),
          STRING: lambda v: isinstance(v, str), BOOL: lambda v: isinstance(v, bool),
          PATH: lambda v: isinstance(v, str) and v.strip() != "" and "\0" not in v,
          NUMBERS: lambda v: isinstance(v, list) and all(map(_is_number, v)),
          GAIN: lambda v: isinstance(v, list) and all(map(_is_number, v)),
          RANGE: _is_range, RANGES: lambda v: isinstance(v, list) and all(map(_is_range, v)),
          STRINGS: lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v)}[spec.kind](value)
    if not ok:
        raise ScenarioError(f"{where} must be {_KIND_WORDS[spec.kind]}, got {_got(value)}")
    for item in (value if spec.kind == STRINGS else [value]):
        if spec.choices and item not in spec.choices:
            raise ScenarioError(f"{where} must {'hold names' if spec.kind == STRINGS else 'be one'} of "
                                f"{', '.join(map(repr, spec.choices))}, got {item!r}")
    numbers = (value if spec.kind in (NUMBERS, GAIN, RANGE) else [x for r in value for x in r] if spec.kind == RANGES
               else [value] if spec.kind == NUMBER else [])
    if any(math.isnan(v) or (math.isinf(v) and not spec.allow_inf) for v in numbers):
        raise ScenarioError(f"{where} must be finite{' or inf' if spec.allow_inf else ''}, got {value!r}")
    if isinstance(value, list) and (spec.per_joint or spec.kind == GAIN) and ctx.n and len(value) != ctx.n:
        raise ScenarioError(f"{where} must have {ctx.n} entries, one per joint, got {len(value)}: {value!r}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_range(v) -> bool:
    """[low, high]: two numbers (finite: checked with every number; low <= high: by the table's own check)."""
    return isinstance(v, list) and len(v) == 2 and all(map(_is_number, v))


def _got(value) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 80 else text[:77] + '...'}"

"""Scenario files (TOML): parse, validate strictly, build the objects, run.

Every table and key is checked: an unknown key or a value of the wrong type is an error that
names it (``[controller] unknown key 'pp' for type 'fcfsmc'; valid keys: ...``). The keys are a
public interface, documented in the README.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .controllers import CONTROLLERS, Controller
from .disturbances import PAPER_DISTURBANCE_FREQUENCIES, no_disturbance, paper_disturbance
from .plants import COBOT_NOMINAL, COBOT_TRUE, PAPER_NOMINAL, PAPER_TRUE, TwoLinkArm
from .references import constant_reference, experiment_reference, paper_reference
from .signals import Signal
from .simulation import INTEGRATORS, Sensor, SimulationResult, simulate


class ScenarioError(ValueError):
    """A scenario file is malformed; the message names the table and key."""


NUMBER = (int, float)
TABLES = ("plant", "controller", "reference", "disturbance", "simulation", "sensor", "output")
SIMULATION_KEYS: dict[str, Any] = {
    "t_final": NUMBER, "dt": NUMBER, "integrator": str, "q0": list, "dq0": list, "control_period": NUMBER,
    "torque_limit": (list, int, float), "settling_threshold": NUMBER, "rtol": NUMBER, "atol": NUMBER,
    "max_steps": int, "divergence_limit": NUMBER,
}
SENSOR_KEYS: dict[str, Any] = {"encoder_bits": int, "velocity": str, "velocity_cutoff_hz": NUMBER}
OUTPUT_KEYS: dict[str, Any] = {"every": int}
PAPER_Q0 = [1.0, 1.5]
#: plant models: both are the two-link form of eq. (68), with (true, nominal) defaults
PLANT_MODELS = {"two-link": (PAPER_TRUE, PAPER_NOMINAL), "cobot": (COBOT_TRUE, COBOT_NOMINAL)}


@dataclass(frozen=True)
class Scenario:
    """A fully built closed loop, ready to :meth:`run`."""

    plant: TwoLinkArm
    controller: Controller
    reference: Signal
    disturbance: Signal
    simulation: dict = field(default_factory=dict)
    sensor: Sensor | None = None
    output_every: int = 10

    def run(self, progress=None, keep_every: int | None = None) -> SimulationResult:
        return simulate(self.plant, self.controller, self.reference, self.disturbance, sensor=self.sensor,
                        keep_every=self.output_every if keep_every is None else keep_every, progress=progress,
                        **self.simulation)


def load(path: str | Path) -> Scenario:
    """Read and build a scenario file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"scenario file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return build(data)


def build(data: dict) -> Scenario:
    """Build a scenario from a parsed TOML mapping."""
    _check_keys("", data, dict.fromkeys(TABLES, dict))
    plant, model = _plant(data.get("plant", {}))
    controller = _controller(data.get("controller", {}), model)
    reference = _reference(data.get("reference", {}))
    disturbance = _disturbance(data.get("disturbance", {}))
    sim = dict(data.get("simulation", {}))
    _check_keys("simulation", sim, SIMULATION_KEYS)
    if "integrator" in sim and sim["integrator"] not in INTEGRATORS:
        raise ScenarioError(f"[simulation] integrator must be one of {sorted(INTEGRATORS)}, got {sim['integrator']!r}")
    sim.setdefault("q0", PAPER_Q0)
    for key in ("q0", "dq0"):
        if key in sim:
            _number_list("simulation", key, sim[key])
    sensor_data = data.get("sensor", {})
    _check_keys("sensor", sensor_data, SENSOR_KEYS)
    sensor = Sensor(**sensor_data) if sensor_data else None
    out = data.get("output", {})
    _check_keys("output", out, OUTPUT_KEYS)
    every = out.get("every", 10)
    if every < 1:
        raise ScenarioError(f"[output] every must be >= 1, got {every}")
    return Scenario(plant, controller, reference, disturbance, sim, sensor, every)


def _check_keys(table: str, data: dict, spec: dict) -> None:
    where = f"[{table}] " if table else ""
    for key, value in data.items():
        if key not in spec:
            raise ScenarioError(f"{where}unknown key {key!r}; valid keys: {', '.join(spec)}")
        _check_type(table, key, value, spec[key])


def _check_type(table: str, key: str, value, expected) -> None:
    types = expected if isinstance(expected, tuple) else (expected,)
    ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
    if not ok:
        named = [t for t in types if not (t is int and float in types)]  # int and float read "a number"
        names = " or ".join(_type_name(t) for t in named)
        where = f"[{table}] " if table else ""
        raise ScenarioError(f"{where}{key} must be {names}, got {type(value).__name__} {value!r}")


def _type_name(t) -> str:
    return {int: "an integer", float: "a number", str: "a string", list: "a list", dict: "a table", bool: "true/false"}.get(t, t.__name__)


def _number_list(table: str, key: str, value) -> None:
    if not all(isinstance(v, NUMBER) and not isinstance(v, bool) for v in value):
        raise ScenarioError(f"[{table}] {key} must be a list of numbers, got {value!r}")


def _plant(data: dict) -> tuple[TwoLinkArm, TwoLinkArm]:
    _check_keys("plant", data, {"model": str, "true": dict, "nominal": dict})
    model_name = data.get("model", "two-link")
    if model_name not in PLANT_MODELS:
        raise ScenarioError(f"[plant] model must be one of {', '.join(map(repr, PLANT_MODELS))}, got {model_name!r}")
    parts = []
    for key, defaults in zip(("true", "nominal"), PLANT_MODELS[model_name]):
        given = data.get(key, {})
        _check_keys(f"plant.{key}", given, dict.fromkeys(defaults, NUMBER))
        try:
            parts.append(TwoLinkArm(**{**defaults, **given}))
        except ValueError as exc:
            raise ScenarioError(f"[plant.{key}] {exc}") from None
    return parts[0], parts[1]


def _controller(data: dict, model: TwoLinkArm) -> Controller:
    data = dict(data)
    kind = data.pop("type", "fcfsmc")
    if not isinstance(kind, str) or kind not in CONTROLLERS:
        raise ScenarioError(f"[controller] type must be one of {', '.join(CONTROLLERS)}, got {kind!r}")
    cls = CONTROLLERS[kind]
    spec = {}
    for f in dataclasses.fields(cls):
        if f.name == "model":
            continue
        default = f.default
        if isinstance(default, bool):
            spec[f.name] = bool
        elif isinstance(default, str):
            spec[f.name] = str
        elif isinstance(default, tuple) or f.type in ("float | tuple",):
            spec[f.name] = (int, float, list)
        else:
            spec[f.name] = NUMBER
    try:
        _check_keys("controller", data, spec)
    except ScenarioError as exc:
        raise ScenarioError(f"{exc} (for type {kind!r})") from None
    for key, value in data.items():
        if isinstance(value, list):
            _number_list("controller", key, value)
            data[key] = tuple(value)
    try:
        return cls(model=model, **data)
    except ValueError as exc:
        raise ScenarioError(f"[controller] {exc}") from None


def _reference(data: dict) -> Signal:
    _check_keys("reference", data, {"type": str, "value": list})
    kind = data.get("type", "paper")
    if kind == "paper":
        return paper_reference()
    if kind == "experiment":
        return experiment_reference()
    if kind == "constant":
        if "value" not in data:
            raise ScenarioError("[reference] type 'constant' needs value = [q_d1, q_d2]")
        _number_list("reference", "value", data["value"])
        return constant_reference(data["value"])
    raise ScenarioError(f"[reference] type must be 'paper', 'experiment' or 'constant', got {kind!r}")


def _disturbance(data: dict) -> Signal:
    _check_keys("disturbance", data, {"type": str, "frequency": str})
    kind = data.get("type", "none")
    if kind == "none":
        return no_disturbance(2)
    if kind == "paper":
        freq = data.get("frequency", "200pi")
        if freq not in PAPER_DISTURBANCE_FREQUENCIES:
            raise ScenarioError(f"[disturbance] frequency must be one of {list(PAPER_DISTURBANCE_FREQUENCIES)}, got {freq!r}")
        return paper_disturbance(freq)
    raise ScenarioError(f"[disturbance] type must be 'none' or 'paper', got {kind!r}")

"""A property-based fuzzer of scenario files, run through the CLI in-process.

Documents are generated from the scenario schema itself (``fxsmc.scenario.SCHEMA``: every
table, selector value and key, with values of the declared kind or of any other), mutated
from valid seeds, or are random bytes and damaged TOML text. Whatever the input, the CLI must
never raise or print a traceback, must exit 0, 1 or 2, must not exit 0 with non-finite
numbers, and must leave a whole output set (exit 0 or 1) or nothing (exit 2). Runs are capped
at 800 steps so that the whole file takes well under a minute.
"""

import json
import math
import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from fxsmc._io import MARKER
from fxsmc.report import SCENARIO_FOLDER
from fxsmc.scenario import BOOL, GAIN, INTEGER, NUMBER, NUMBERS, PATH, SCHEMA, STRING, TABLE

from _toml import dumps

MAX_STEPS = 800
SET = {"metrics.json", "trajectory.csv", "tracking_error.png", "torque.png", "report.html", "scenario.toml", MARKER,
       SCENARIO_FOLDER}
def fuzz(examples: int) -> settings:
    """``FXSMC_FUZZ_SCALE=10`` runs ten times as many examples (a deeper local search)."""
    return settings(max_examples=examples * int(os.environ.get("FXSMC_FUZZ_SCALE", "1")), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# --- values ------------------------------------------------------------------------------------

SPECIAL_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e300, -1e300, 1e-300, 5e-324, 1e-100, 1e16]
MARKUP = ["[/red]", "[bold]fcfsmc", "[red]x[/red]", ":smile:", "[link=x]y[/link]", "\x1b[31m", "%s{}", "\n", "\\", '"', "", "é"]
nasty_float = st.sampled_from(SPECIAL_FLOATS) | st.floats(allow_nan=True, allow_infinity=True)
nasty_int = st.sampled_from([0, -1, 2**63 - 1, -(2**63), 1, 65]) | st.integers(-(2**63), 2**63 - 1)
scalar = nasty_float | nasty_int | st.booleans() | st.sampled_from(MARKUP) | st.text(max_size=12)
any_value = st.recursive(scalar, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
                         max_leaves=8)
plain_float = st.floats(1e-3, 10.0) | st.floats(-10.0, 10.0) | st.sampled_from([0.5, 1.0, 1.5, 2.0, 0.09, 0.2, 0.01])


def value_of(kind: str, n: int = 2):
    """Values of the declared kind, ordinary and extreme, and now and then of any other kind."""
    ordinary = {
        NUMBER: plain_float | nasty_float, INTEGER: st.integers(-3, 70) | nasty_int, BOOL: st.booleans(),
        STRING: st.sampled_from(MARKUP) | st.text(max_size=12),
        PATH: st.sampled_from(["ref.csv", "arm.urdf", "", " ", "a\0b", "/nonexistent/arm.urdf", ".", ".."]) | st.text(max_size=12),
        NUMBERS: st.lists(plain_float | nasty_float, min_size=n - 1, max_size=n + 1),
        GAIN: plain_float | st.lists(plain_float | nasty_float, min_size=n - 1, max_size=n + 1),
        TABLE: st.dictionaries(st.sampled_from(["l1", "l2", "m1", "m2", "I1", "I2", "g", "mass"]), plain_float | nasty_float, max_size=3),
    }[kind]
    return st.one_of(ordinary, ordinary, any_value)


@st.composite
def schema_table(draw, name: str):
    """One table with keys drawn from its declaration (and sometimes an unknown key)."""
    spec = SCHEMA[name]
    table = {}
    keys = dict(spec.keys)
    if spec.selector:
        variants = spec.variants()
        choice = draw(st.sampled_from(sorted(variants)) | st.sampled_from(MARKUP) | scalar)
        known = isinstance(choice, str) and choice in variants
        if draw(st.booleans()) or not known:
            table[spec.selector] = choice
        keys.update(variants[choice].keys if known else {})
    for key in draw(st.lists(st.sampled_from(sorted(keys)), unique=True, max_size=4)) if keys else []:
        table[key] = draw(value_of(keys[key].kind))
    if draw(st.integers(0, 9)) == 0:
        table[draw(st.text(min_size=1, max_size=6))] = draw(scalar)
    return table


@st.composite
def generated_document(draw):
    names = draw(st.lists(st.sampled_from(list(SCHEMA)), unique=True, max_size=len(SCHEMA)))
    doc = {name: draw(schema_table(name)) for name in names}
    if draw(st.integers(0, 14)) == 0:
        doc[draw(st.text(min_size=1, max_size=6))] = draw(any_value)
    return doc


SEEDS = [
    {"controller": {"type": "fcfsmc", "p": 0.5, "s0": 5e-3}, "simulation": {"t_final": 0.02, "dt": 1e-4}},
    {"plant": {"model": "cobot"}, "controller": {"type": "fcfsmc", "m1": 1.3, "m2": 2.1}, "reference": {"type": "experiment"},
     "simulation": {"t_final": 0.05, "dt": 1e-4, "control_period": 5e-4, "torque_limit": [157.0, 54.0]},
     "sensor": {"encoder_bits": 17, "velocity": "difference", "velocity_cutoff_hz": 50.0}, "output": {"every": 5}},
    {"controller": {"type": "sfsmc", "switching": "boundary-layer"}, "disturbance": {"type": "paper"},
     "simulation": {"t_final": 0.02, "dt": 1e-4, "integrator": "dopri5", "rtol": 1e-6}},
    {"controller": {"type": "nftsmc", "s0": 0.01}, "simulation": {"t_final": 0.02, "dt": 1e-4, "integrator": "euler"}},
    {"controller": {"type": "pd-gravity", "kp": [200.0, 200.0]}, "reference": {"type": "constant", "value": [0.5, 1.0]},
     "simulation": {"t_final": 0.02, "dt": 1e-4}},
    {"controller": {"type": "fixed-tsmc", "delta1": 0.01}, "simulation": {"t_final": 0.02, "dt": 2e-4}},
    {"controller": {"type": "open-loop", "torque": [1.0, -1.0]}, "simulation": {"t_final": 0.02, "dt": 1e-4}},
    {"controller": {"k": 1e300}, "simulation": {"t_final": 0.02, "dt": 1e-4}},  # diverges at once
    {"simulation": {"t_final": 0.02, "dt": 1e-4, "integrator": "dopri5", "max_steps": 2}},  # fails at once
]


@st.composite
def mutated_document(draw):
    """A valid seed with one to three keys set, deleted or replaced by other kinds."""
    doc = {k: dict(v) for k, v in draw(st.sampled_from(SEEDS)).items()}
    for _ in range(draw(st.integers(1, 3))):
        name = draw(st.sampled_from(list(SCHEMA)))
        action = draw(st.sampled_from(["set", "set", "set", "delete", "replace-table"]))
        table = doc.setdefault(name, {})
        if action == "replace-table":
            doc[name] = draw(any_value)
            continue
        if not isinstance(table, dict):
            continue
        if action == "delete" and table:
            table.pop(draw(st.sampled_from(sorted(table))))
            continue
        generated = draw(schema_table(name))
        generated.pop(SCHEMA[name].selector, None) if draw(st.booleans()) else None
        table.update(generated)
    return doc


def capped(doc: dict) -> dict:
    """At most MAX_STEPS steps (and adaptive steps), whatever was generated."""
    sim = doc.setdefault("simulation", {})
    if not isinstance(sim, dict):
        return doc
    sim.setdefault("t_final", 0.01)
    sim.setdefault("dt", 1e-4)
    t_final, dt = sim["t_final"], sim["dt"]
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (t_final, dt))
    if numbers and all(math.isfinite(v) and v > 0 for v in (t_final, dt)) and t_final / dt > MAX_STEPS:
        sim["t_final"] = dt * MAX_STEPS if math.isfinite(dt * MAX_STEPS) else dt
    if sim.get("integrator") == "dopri5":
        steps = sim.get("max_steps")
        if not isinstance(steps, int) or isinstance(steps, bool) or steps > 20 * MAX_STEPS:
            sim["max_steps"] = 20 * MAX_STEPS
    return doc


# --- the property ------------------------------------------------------------------------------


def check_cli(content: bytes) -> None:
    from fxsmc.cli import app

    with tempfile.TemporaryDirectory() as d:
        scen, out = Path(d) / "s.toml", Path(d) / "out"
        scen.write_bytes(content)
        res = CliRunner().invoke(app, ["simulate", str(scen), "--out", str(out)])
        assert res.exception is None or isinstance(res.exception, SystemExit), f"{res.exception!r}\n{content!r}"
        assert "Traceback" not in res.output and "internal error" not in res.output, f"{res.output}\n{content!r}"
        assert res.exit_code in (0, 1, 2), res.output
        event(f"exit {res.exit_code}")
        if res.exit_code == 2:
            assert "error:" in res.output and not out.exists(), res.output
            return
        assert {p.name for p in out.iterdir()} - {"replay.html"} == SET, res.output
        metrics = json.loads((out / "metrics.json").read_text(), parse_constant=lambda c: math.nan)
        if res.exit_code == 0:
            assert metrics["status"] == "ok" and metrics["nonfinite"] == [], f"{metrics}\n{content!r}"
            assert "nan" not in (out / "trajectory.csv").read_text().lower()
        else:
            assert "error:" in res.output


def toml_bytes(doc: dict) -> bytes:
    return dumps(capped(doc)).encode()


@fuzz(60)
@given(generated_document())
def test_documents_from_the_schema(doc):
    check_cli(toml_bytes(doc))


@fuzz(50)
@given(mutated_document())
def test_mutated_valid_documents(doc):
    check_cli(toml_bytes(doc))


@fuzz(60)
@given(st.binary(max_size=300) | st.builds(lambda d, cut, junk: toml_bytes(d)[:cut] + junk + toml_bytes(d)[cut:],
                                           mutated_document(), st.integers(0, 200), st.binary(max_size=6)))
def test_random_and_damaged_bytes(content):
    check_cli(content)

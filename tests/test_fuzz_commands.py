"""Property-based fuzzing of ``fxsmc compare``, ``bounds`` and ``export-c`` (with the exported C
called on random, huge, non-finite and singular inputs), and of URDF files mutated from the
example robots, run through the CLI in-process.

Whatever the input: no traceback and no internal error, exit 0, 1 or 2 only, exit 0 only with
finite outputs, and every error message names what is wrong (a table and key, an option, the
scenario or URDF file, a link or joint). Runs are a few hundred steps so that every fuzzer
together stays well under the CI budget (``FXSMC_FUZZ_SCALE`` multiplies the examples).
"""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from fxsmc.controllers import CONTROLLERS

from _c_build import CC, FLOAT_FLAGS, compile_c
from _toml import dumps
from test_export_finite import DRIVER, SLIDER_URDF, call, hostile
from test_fuzz_scenarios import MARKUP, SEEDS, capped, fuzz, mutated_document, nasty_float, scalar, schema_table

#: what an error message names: a [table] (with its key, where the key is the culprit), an
#: --option, a FOLDER/SCENARIO argument, a file by its name, a URDF's link or joint by its name
NAMES = re.compile(r"\[[a-z_]+(\.[^\n]*?)?\]|--[a-z][a-z-]*|\b(FOLDER|SCENARIO|LOG)\b|[\w-]+\.(toml|urdf|csv|json)\b"
                   r"|\b(link|joint) '[^']+'")
SHORT = {"t_final": 0.005, "dt": 1e-3}


def invoke(args):
    from fxsmc.cli import app

    res = CliRunner().invoke(app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), f"{res.exception!r}\n{args}"
    assert "Traceback" not in res.output and "internal error" not in res.output, f"{res.output}\n{args}"
    assert res.exit_code in (0, 1, 2), res.output
    event(f"exit {res.exit_code}")
    if res.exit_code == 2:
        assert "error:" in res.output and NAMES.search(res.output), res.output
    return res


def short(doc: dict) -> dict:
    doc = capped(doc)
    sim = doc.get("simulation")
    if isinstance(sim, dict):
        for key, value in SHORT.items():
            if isinstance(sim.get(key), (int, float)) and not isinstance(sim.get(key), bool):
                sim[key] = value
    return doc


# --- compare -----------------------------------------------------------------------------------

law_name = st.sampled_from(sorted(CONTROLLERS)) | st.sampled_from(MARKUP) | st.text(max_size=8)


def seed_or_mutant():
    """A valid seed two times in three (so that runs happen), else a mutated one."""
    seed = st.sampled_from(SEEDS[:7]).map(lambda d: {k: dict(v) for k, v in d.items()})
    return st.one_of(seed, seed, mutated_document()).map(short)


@st.composite
def compare_input(draw):
    doc = draw(seed_or_mutant())
    if draw(st.booleans()):
        laws = draw(st.lists(st.sampled_from(sorted(CONTROLLERS)), min_size=1, max_size=3, unique=True))
        option = ",".join(laws)
    else:
        laws = draw(st.lists(law_name, max_size=4))
        option = draw(st.sampled_from([",".join(laws), " , ".join(laws), ",".join(laws) + ",", "", " ", ",,"]))
    if draw(st.integers(0, 2)) == 0:
        tables = {}
        for name in draw(st.lists(law_name, max_size=2)):
            table = draw(schema_table("controller"))  # keys of any law, sometimes a type key
            tables[name] = table if draw(st.booleans()) else draw(scalar)
        doc["controllers"] = tables
    return doc, option


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@fuzz(25)
@given(compare_input())
def test_compare(case):
    doc, option = case
    with tempfile.TemporaryDirectory() as d:
        scen, out = Path(d) / "s.toml", Path(d) / "out"
        scen.write_bytes(dumps(doc).encode())
        res = invoke(["compare", scen, "--controllers", option, "--out", out])
        if res.exit_code == 2:
            assert not out.exists()
            return
        data = json.loads((out / "compare.json").read_text())
        names = [c.strip() for c in option.split(",")]
        assert list(data["controllers"]) == names  # each law once, under its own name
        if res.exit_code == 0:
            assert all(m["status"] == "ok" for m in data["controllers"].values())
            assert "nan" not in (out / "compare.csv").read_text().lower()


# --- bounds ------------------------------------------------------------------------------------

@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@fuzz(5)
@given(st.sampled_from(SEEDS[:6]), nasty_float | st.floats(0.0, 1.0), st.integers(-5, 2**64) | st.integers(0, 9),
       st.integers(-10, 10**13) | st.just(50), st.none() | st.sampled_from(["nominal", "scalar", "[/red]", ""]))
def test_bounds(seed_doc, margin, seed, samples, m0):
    with tempfile.TemporaryDirectory() as d:
        scen = Path(d) / "s.toml"
        scen.write_bytes(dumps(short({k: dict(v) for k, v in seed_doc.items()})).encode())
        args = ["bounds", scen, "--margin", repr(margin), "--seed", seed, "--samples", samples]
        res = invoke(args + (["--m0", m0] if m0 is not None else []))
        if res.exit_code == 0:  # the [controller] block to paste: every number finite
            block = res.output.split("[controller]", 1)[1]
            values = re.findall(r"^\w+ = ([-+\d.eE]+|nan|inf|-inf)$", block, re.M)
            assert all(math.isfinite(float(v)) for v in values), res.output
            assert not re.search(r"\b(nan|inf)\b", res.output, re.I), res.output


# --- export-c and the C it writes -------------------------------------------------------------

@st.composite
def export_input(draw):
    doc = draw(seed_or_mutant())
    precision = draw(st.sampled_from(["double", "float"]) | st.sampled_from(["Double", "", "long double"]))
    good = st.sampled_from(["fxsmc", "arm", "p1", "a" * 23])
    prefix = draw(st.one_of(good, good, st.sampled_from(["Arm", "a" * 30, "static", "9x", "_x"]) | st.text(max_size=6)))
    return doc, precision, prefix


@pytest.mark.skipif(CC is None, reason="no C compiler")
@fuzz(20)
@given(export_input(), st.integers(0, 2**32 - 1))
def test_export_c(case, seed):
    doc, precision, prefix = case
    with tempfile.TemporaryDirectory() as d:
        scen, out = Path(d) / "s.toml", Path(d) / "c"
        scen.write_bytes(dumps(doc).encode())
        res = invoke(["export-c", scen, "--out", out, "--precision", precision, "--prefix", prefix])
        if res.exit_code != 0:
            assert res.exit_code == 2 and not out.exists(), res.output
            return
        from fxsmc.scenario import load

        n = load(scen).plant.n
        (out / "driver.c").write_text(DRIVER.replace("fxsmc_law.c", f"{prefix}_law.c").replace("fxsmc_control", f"{prefix}_control"))
        extra = ["-shared", "-fPIC", f"-I{out}"] + (FLOAT_FLAGS if precision == "float" else [])
        lib = compile_c([out / "driver.c"], out / "libdriver.so", extra)
        compile_c([out / "example_loop.c", out / f"{prefix}_law.c"], out / "loop")  # the example compiles too
        t, arrays = hostile(np.random.default_rng(seed), 2000, n)
        _, _, tau, codes = call(lib, precision, t, arrays, n)
        assert np.all(np.isfinite(tau)) and np.all((codes >= 0) & (codes <= 4)), codes


# --- URDF files mutated from the example robots ------------------------------------------------

HAS_ROBOTS = all(importlib.util.find_spec(m) is not None for m in ("pinocchio", "example_robot_data"))
JOINTS = {"slider": 3, "double_pendulum": 2, "ur5": 6}


@functools.cache
def _robot_texts() -> dict[str, str]:
    from fxsmc.plants.robot import example_urdf

    texts = {"slider": SLIDER_URDF}
    for name in ("double_pendulum", "ur5"):
        texts[name] = Path(example_urdf(name)[0]).read_text()
    return texts


ATTRIBUTE = re.compile(r'(\b(?:value|ixx|iyy|izz|ixy|ixz|iyz|xyz|rpy|lower|upper|effort|velocity)=")([^"]*)(")')
HOSTILE_TEXT = ["heavy", "abc", "nan", "inf", "-inf", "1e400", "-1", "0", "0 0 0", "1 0", "", "1e-300", "-1e308"]


@st.composite
def mutated_urdf(draw):
    texts = _robot_texts()
    name = draw(st.sampled_from(sorted(texts)))
    text = texts[name]
    for _ in range(draw(st.integers(1, 3))):
        action = draw(st.sampled_from(["attribute", "attribute", "attribute", "mimic", "drop-inertial", "swap-limits",
                                       "truncate"]))
        if action == "attribute":
            spots = list(ATTRIBUTE.finditer(text))
            if not spots:
                continue
            m = spots[draw(st.integers(0, len(spots) - 1))]
            new = draw(st.sampled_from(HOSTILE_TEXT) | nasty_float.map(repr) | st.text(max_size=5))
            text = text[: m.start(2)] + new.replace('"', "").replace("<", "").replace("&", "") + text[m.end(2):]
        elif action == "mimic":
            joints = re.findall(r'<joint name="([^"]+)" type="(?:revolute|continuous|prismatic)"', text)
            if joints:
                j = draw(st.sampled_from(joints))
                text = text.replace(f'<joint name="{j}"', f'<joint name="{j}"', 1).replace(
                    "</joint>", f'<mimic joint="{joints[0]}"/></joint>', 1)
        elif action == "drop-inertial":
            blocks = list(re.finditer(r"<inertial>.*?</inertial>", text, re.S))
            if blocks:
                m = blocks[draw(st.integers(0, len(blocks) - 1))]
                text = text[: m.start()] + text[m.end():]
        elif action == "swap-limits":
            text = re.sub(r'lower="([^"]*)" upper="([^"]*)"', r'lower="\2" upper="\1"', text, count=1)
        else:
            text = text[: draw(st.integers(0, len(text)))]
    return name, text


@pytest.mark.skipif(not HAS_ROBOTS, reason="URDF arms need the robots extra")
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@fuzz(20)
@given(mutated_urdf())
def test_mutated_urdf(case):
    name, text = case
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "arm.urdf").write_text(text)
        doc = {"plant": {"model": "robot", "urdf": "arm.urdf"}, "controller": {"type": "pd-gravity", "kp": 50.0, "kd": 5.0},
               "reference": {"type": "constant", "value": [0.1] * JOINTS[name]},
               "simulation": {"t_final": 0.003, "dt": 1e-3}}
        (Path(d) / "s.toml").write_bytes(dumps(doc).encode())
        out = Path(d) / "out"
        res = invoke(["simulate", Path(d) / "s.toml", "--out", out])
        if res.exit_code == 2:
            assert not out.exists()
        else:
            metrics = json.loads((out / "metrics.json").read_text())
            assert res.exit_code == 1 or metrics["nonfinite"] == [], res.output

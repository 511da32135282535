"""Kernels cannot go stale: the compiled cache is keyed by a hash of the whole package."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import fxsmc
from fxsmc._jit import source_stamp

SCRIPT = ("from fxsmc import TwoLinkArm; from fxsmc.plants._dispatch import evaluate_builtin_terms as f; "
          "print(TwoLinkArm().gravity([0.3, 0.2])[1], sum(f.stats.cache_hits.values()))")


def _run(src: Path) -> tuple[float, int]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(src)
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True,
                         cwd=src).stdout.split()
    return float(out[0]), int(out[1])


def test_an_edit_in_another_file_recompiles_and_nothing_else_does(tmp_path):
    src = tmp_path / "src"
    shutil.copytree(Path(fxsmc.__file__).parent, src / "fxsmc", ignore=shutil.ignore_patterns("__pycache__"))
    g1, _ = _run(src)  # compiles and fills the cache
    g1_again, hits = _run(src)
    assert g1_again == g1 and hits >= 1  # unchanged sources: served from the cache
    # evaluate_builtin_terms lives in plants/_dispatch.py and inlines two_link_terms from
    # plants/two_link_kernel.py: Numba's own stamp would serve the old kernel after this edit
    kernel = src / "fxsmc" / "plants" / "two_link_kernel.py"
    text = kernel.read_text()
    assert "g2 = m2 * l2 * grav * c12" in text
    kernel.write_text(text.replace("g2 = m2 * l2 * grav * c12", "g2 = 2.0 * m2 * l2 * grav * c12"))
    g2, hits = _run(src)
    assert hits == 0
    assert g2 == 2.0 * g1


def test_the_stamp_covers_every_source_file_and_the_tool_versions(tmp_path, monkeypatch):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    before = source_stamp(tmp_path)
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    edited = source_stamp(tmp_path)
    assert edited != before
    (tmp_path / "sub" / "c.py").write_text("")  # a new, empty source file counts too (its path)
    added = source_stamp(tmp_path)
    assert added != edited
    (tmp_path / "notes.txt").write_text("not a source")  # a file that is not Python does not
    assert source_stamp(tmp_path) == added
    import numba

    monkeypatch.setattr(numba, "__version__", numba.__version__ + ".other")  # nor does another Numba
    assert source_stamp(tmp_path) != added


def test_a_kernel_called_with_constants_compiles_once_for_their_type(tmp_path, monkeypatch):
    (tmp_path / "constants_module.py").write_text(
        "from fxsmc._jit import kernel\n\n"
        "@kernel\ndef callee(a, code):\n    return a + code\n\n"
        "@kernel\ndef caller(a):\n    return callee(a, 1) + callee(a, 2) + callee(a, True)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import constants_module

    assert constants_module.caller(1.0) == 7.0
    # Numba alone compiles callee for Literal[int](1), Literal[int](2) and Literal[bool](True)
    assert [str(s) for s in constants_module.callee.signatures] == ["(float64, int64)", "(float64, bool)"]


BOUND_MODULE = """from fxsmc._jit import bound_kernel, kernel

@kernel
def one(a):
    return a + 1.0

@kernel
def two(a):
    return a + 2.0

def body(a):
    return 10.0 * step(a)

plus_one = bound_kernel(body, "plus_one", "10 (a + 1)", step=one)
plus_two = bound_kernel(body, "plus_two", "10 (a + 2)", step=two)
"""
BOUND_SCRIPT = ("import bound_module as m; print(m.plus_one(1.0), m.plus_two(1.0), "
                "sum(m.plus_one.stats.cache_hits.values()), sum(m.plus_two.stats.cache_hits.values()))")


def test_bound_kernels_share_a_body_call_their_own_step_and_are_cached_apart(tmp_path):
    """_jit.bound_kernel (the loop per integrator): each copy calls the kernel bound to it, and
    each has its own disk cache (one cache index per qualified name: a shared one would serve
    plus_one's code for plus_two in the second process)."""
    (tmp_path / "bound_module.py").write_text(BOUND_MODULE)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(tmp_path)}

    def run():
        out = subprocess.run([sys.executable, "-c", BOUND_SCRIPT], env=env, capture_output=True, text=True, check=True,
                             cwd=tmp_path).stdout.split()
        return float(out[0]), float(out[1]), int(out[2]), int(out[3])

    assert run() == (20.0, 30.0, 0, 0)  # compiled
    assert run() == (20.0, 30.0, 1, 1)  # both loaded from the cache, each its own


def test_a_first_run_compiles_the_loop_of_its_integrator_and_forms_only():
    """simulate picks the loop compiled for the run's integrator and its plant's and law's forms
    (_loop.fixed_step_loop), so a first RK4 run compiles neither Euler's loop, nor the run-time
    choice of the two, nor the loop of every plant and law."""
    script = ("from fxsmc import FCFSMC, TwoLinkArm, simulate; from fxsmc.simulation import _loop; "
              "simulate(TwoLinkArm(), FCFSMC(), q0=[1.0, 1.5], t_final=1e-3, dt=1e-4); "
              "own = _loop.fixed_step_loop(2, 1, ('two_link', 'two_link')); "
              "print(*(len(k.signatures) for k in (own, _loop.run_fixed_rk4, _loop.run_fixed_euler, _loop.run_fixed)))")
    # the package's cache as it is (warm: a load, which counts as a signature too; cold: a compile)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["1", "0", "0", "0"]


FIRST_RUN_SCRIPT = """from numba.core import event
compiled = []
class L(event.Listener):
    def on_start(self, e): compiled.append(e.data['dispatcher'].py_func.__qualname__)
    def on_end(self, e): pass
from fxsmc import FCFSMC, TwoLinkArm, simulate
with event.install_listener('numba:compile', L()):
    simulate(TwoLinkArm(), FCFSMC(), q0=[1.0, 1.5], t_final=1e-3, dt=1e-4)
print(*compiled)
"""


def test_a_first_two_link_run_compiles_no_path_of_another_plant_or_law(tmp_path):
    """With an empty cache, the two-link arm's first run compiles its forms' loop and not the
    general forward dynamics or the split law, which only a robot's or a user's plant calls."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    compiled = subprocess.run([sys.executable, "-c", FIRST_RUN_SCRIPT], env=env, check=True, capture_output=True,
                              text=True).stdout.split()
    assert "run_fixed_rk4__two_link__two_link" in compiled and "fixed_time_smc_law" in compiled
    assert not {"_forward_general", "split_law", "run_fixed_rk4", "run_fixed"} & set(compiled), compiled


NESTED_MODULE = """from fxsmc._jit import inline_kernel, kernel

@inline_kernel
def inner(a):
    return 2.0 * a

@inline_kernel
def outer(a):
    return inner(a) + 1.0

@kernel
def top(a):
    return outer(a)
"""


def test_inlined_kernels_are_inlined_into_the_kernel_not_into_each_other(tmp_path, monkeypatch):
    """_jit.inline_kernel's cost model: inline into the kernel being compiled (both levels end up
    in it, neither is compiled on its own), never into another inlined kernel's body."""
    from numba.core.compiler import run_frontend

    from fxsmc._jit import _into_kernels

    (tmp_path / "nested_module.py").write_text(NESTED_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    import nested_module as m

    assert m.top(3.0) == 7.0
    assert m.inner.signatures == [] and m.outer.signatures == []  # both inlined into top
    assert _into_kernels(None, run_frontend(m.top.py_func), None)
    assert not _into_kernels(None, run_frontend(m.outer.py_func), None)


def test_the_loop_is_compiled_once_for_single_runs_and_the_generic_batch():
    """The generic batch engine calls the loop of the run's integrator and forms from compiled
    code: the same loop and the same one signature of plain types as simulate's call from Python
    (it was one more, the whole loop compiled again), and the same numbers."""
    import numpy as np
    from numba.core import types

    from fxsmc import SFSMC, Sensor, TwoLinkArm, paper_reference, simulate, simulate_batch
    from fxsmc.simulation import _loop

    arm = TwoLinkArm.paper_true()
    single = simulate(arm, SFSMC(), q0=[1.0, 1.5], t_final=2e-3, dt=1e-4, sensor=Sensor(noise_q=1e-6, seed=3))
    batch = simulate_batch(arm, SFSMC(), paper_reference(), q0s=np.array([[1.0, 1.5], [1.1, 1.4]]), t_final=2e-3,
                           dt=1e-4, sensor=Sensor(noise_q=1e-6, seed=3))
    assert batch.status.tolist() == ["ok", "ok"] and single.status == "ok"
    loop = _loop.fixed_step_loop(2, 1, ("two_link", "two_link"))
    # simulate's call from Python: one signature of plain types (the batch's, from compiled code,
    # the same one, or none in this process when its kernel came from the disk cache)
    assert len(loop.signatures) == 1, loop.signatures
    assert not any(isinstance(a, types.Literal) for a in loop.signatures[0])
    # the batch's run 0 is the single run (same start, same noise stream)
    assert batch.mae[0] == single.metrics.mae and batch.torque_max[0].tolist() == single.metrics.torque_max


def test_the_reproduction_warms_up_every_later_job_in_a_second_process(monkeypatch):
    from fxsmc.experiments import _warmup

    assert _warmup.plan(["fixed-time"], "nominal") == ["fixed-time:1"]  # the reproduction starts with job 0
    assert _warmup.plan(["functions", "fixed-time"], "nominal") == ["fixed-time:0", "fixed-time:1"]
    assert _warmup.plan(["table3", "sampling"], "nominal") == []
    monkeypatch.setattr(_warmup, "cache_is_cold", lambda: False)
    assert _warmup.start(["functions", "fixed-time"], "nominal") is None  # a warm cache: nothing to do
    monkeypatch.setattr(_warmup, "cache_is_cold", lambda: True)
    monkeypatch.setenv("FXSMC_WARMUP", "0")
    assert _warmup.start(["functions", "fixed-time"], "nominal") is None


def test_a_warm_up_job_compiles_what_its_experiment_then_only_loads(tmp_path):
    """The second process's job (fixed-time's generic batches) fills an empty cache with exactly
    the specialisations the experiment's own runs then call: they compile nothing."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "FXSMC_WARMUP": "1"}
    subprocess.run([sys.executable, "-m", "fxsmc.experiments._warmup", "fixed-time:1"], env=env, check=True)
    script = ("from numba.core import event\n"
              "compiled = []\n"
              "class L(event.Listener):\n"
              "    def on_start(self, e): compiled.append(e.data['dispatcher'].py_func.__qualname__)\n"
              "    def on_end(self, e): pass\n"
              "from fxsmc.experiments import fixed_time as f, _warmup\n"
              "from fxsmc.experiments._common import paper_controller\n"
              "with event.install_listener('numba:compile', L()):\n"
              "    for name in f.LAWS[2:]:\n"
              "        b = f._batch(paper_controller(name), *f._starts(f.NORMS[:3]), 1e-3, 1e-5)\n"
              "        assert b.status.tolist() == ['ok'] * 3\n"
              "print(compiled, _warmup.cache_is_cold())\n")
    out = subprocess.run([sys.executable, "-c", script], env=env, check=True, capture_output=True, text=True).stdout
    assert out.split() == ["[]", "False"]


def test_the_reproduction_waits_for_the_jobs_of_the_experiment_it_starts(monkeypatch):
    import io

    from fxsmc.experiments import _warmup

    w = _warmup.Warmup.__new__(_warmup.Warmup)
    w.first, w.jobs, w.done = "functions", ["fixed-time:0", "fixed-time:1", "other:0"], set()
    w.process = type("P", (), {"stdout": io.StringIO("done fixed-time:0\ndone fixed-time:1\ndone other:0\n")})()
    w.before("functions")  # the first experiment: no wait
    assert w.done == set()
    w.before("fixed-time")  # reads until both of its jobs are reported, no further
    assert w.done == {"fixed-time:0", "fixed-time:1"}
    w.process.stdout = io.StringIO("")  # the second process ended without reporting: no wait
    w.before("sampling")
    w.before("other")
    assert w.done == {"fixed-time:0", "fixed-time:1"}

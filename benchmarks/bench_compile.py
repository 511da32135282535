"""Where the first run's seconds go with an empty compiled cache: Numba compile time per kernel,
for a first two-link ``simulate``, a first Panda ``simulate`` and ``fxsmc reproduce`` (each
experiment in turn, in one process, as the command runs them), against the same run with the
cache warm (measured in this run).

    python benchmarks/bench_compile.py                         # all three, several minutes
    python benchmarks/bench_compile.py two-link panda          # some of them
    python benchmarks/bench_compile.py reproduce --experiments fixed-time table3
    python benchmarks/bench_compile.py cli                     # the command itself, wall seconds only

Each scenario runs twice in a fresh process with ``NUMBA_CACHE_DIR`` an empty temporary folder:
cold (everything compiles), then warm (everything loads). The compile time of a kernel is read
from Numba's ``numba:compile`` events (a dispatcher compiling one signature; a cache load is
not one), as its *own* time: the time of the kernels it compiled on the way (its callees, also
its ``inline="always"`` callees, which Numba compiles whole before it inlines their IR) is
counted for them, not for it. Times are thread CPU seconds (compilation is single-threaded and
holds Numba's lock), so that a loaded machine inflates them less than wall seconds; the wall
seconds of the whole scenario are printed beside them.

``cli`` times the README's command, ``fxsmc reproduce --out DIR``, in wall seconds: with an empty
cache as it runs (the later experiments' kernels compiled by a second process meanwhile,
``fxsmc.experiments._warmup``), with an empty cache and ``FXSMC_WARMUP=0`` (one process), and
with the cache warm.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from numba.core import event

SCENARIOS = ("two-link", "panda", "reproduce", "cli")


# ------------------------------------------------------------------------------------------------
# the child: one scenario, compile events recorded
# ------------------------------------------------------------------------------------------------

class _Recorder(event.Listener):
    """Own (exclusive) thread CPU time and wall time of every dispatcher compile, by kernel."""

    def __init__(self):
        super().__init__()
        self.stack = []  # [key, cpu at start, wall at start, cpu of children, wall of children]
        self.kernels = {}  # key -> {"cpu", "wall", "signatures": [..], "phase"}
        self.phase = ""

    def on_start(self, event):
        d = event.data["dispatcher"]
        fn = d.py_func
        module = fn.__module__ or fn.__code__.co_filename  # a generated step has no module
        key = f"{module.removeprefix('fxsmc.')}.{fn.__qualname__}"
        self.stack.append([key, time.thread_time(), time.perf_counter(), 0.0, 0.0, event.data["args"]])

    def on_end(self, event):
        key, cpu0, wall0, child_cpu, child_wall, args = self.stack.pop()
        cpu, wall = time.thread_time() - cpu0, time.perf_counter() - wall0
        entry = self.kernels.setdefault(key, {"cpu": 0.0, "wall": 0.0, "signatures": [], "phase": self.phase})
        entry["cpu"] += cpu - child_cpu
        entry["wall"] += wall - child_wall
        entry["signatures"].append(_short_signature(args))
        if self.stack:
            self.stack[-1][3] += cpu
            self.stack[-1][4] += wall


def _short_signature(args) -> str:
    """A signature short enough to read: arrays as dtype[ndim layout], records by their class name."""
    parts = []
    for a in args:
        text = str(a)
        if hasattr(a, "dtype") and hasattr(a, "ndim") and hasattr(a, "layout"):
            text = f"{a.dtype}[{a.ndim}{a.layout}]"
        elif len(text) > 40:
            text = type(a).__name__ + ("(" + getattr(a, "instance_class", type(a)).__name__ + ")"
                                       if hasattr(a, "instance_class") else "")
        parts.append(text)
    return "(" + ", ".join(parts) + ")"


def _two_link():
    from fxsmc import FCFSMC, TwoLinkArm, simulate

    simulate(TwoLinkArm(), FCFSMC(), q0=[1.0, 1.5], t_final=0.01, dt=1e-5)


def _panda():
    from fxsmc import FCFSMC, constant_reference, simulate
    from fxsmc.plants.robot import RobotArm

    arm = RobotArm.example("panda")
    simulate(arm, FCFSMC(model=arm.nominal(), m1=0.9, m2=1.1), constant_reference([0.1] * 7), q0=[0.0] * 7,
             t_final=1e-3, dt=1e-4)


def _reproduce(recorder, experiments, out: Path) -> dict:
    from fxsmc.experiments import EXPERIMENTS

    walls = {}
    for name in experiments:
        recorder.phase = name
        module, _ = EXPERIMENTS[name]
        t = time.perf_counter()
        module.run(out, **({} if name in ("functions", "surfaces") else {"M0": "nominal"}))
        walls[name] = time.perf_counter() - t
    return walls


def child(scenario: str, experiments: list[str]) -> None:
    recorder = _Recorder()
    start = time.perf_counter()
    with event.install_listener("numba:compile", recorder):
        recorder.phase = "import"
        import fxsmc  # noqa: F401  (its import-time compiles, if any, count)

        recorder.phase = scenario
        walls = {}
        if scenario == "two-link":
            _two_link()
        elif scenario == "panda":
            _panda()
        else:
            with tempfile.TemporaryDirectory() as out:
                walls = _reproduce(recorder, experiments, Path(out))
    print(json.dumps({"wall": time.perf_counter() - start, "phases": walls, "kernels": recorder.kernels}))


# ------------------------------------------------------------------------------------------------
# the parent: cold and warm runs, the table
# ------------------------------------------------------------------------------------------------

def measure(scenario: str, experiments: list[str], cache: str | None = None) -> tuple[dict, dict]:
    """(cold, warm) records of one scenario in fresh processes sharing one empty cache folder."""
    def once(folder):
        env = {**os.environ, "NUMBA_CACHE_DIR": folder}
        cmd = [sys.executable, __file__, "--child", scenario, "--experiments", *experiments]
        return json.loads(subprocess.check_output(cmd, env=env).decode().splitlines()[-1])

    if cache is not None:
        return once(cache), once(cache)
    with tempfile.TemporaryDirectory() as folder:
        return once(folder), once(folder)


def command_times(experiments: list[str]) -> dict:
    """Wall seconds of ``fxsmc reproduce`` (the selected experiments): cold, cold in one process, warm."""
    def once(cache, warmup):
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "FXSMC_WARMUP": warmup}
        with tempfile.TemporaryDirectory() as out:
            t = time.perf_counter()
            run = subprocess.run([sys.executable, "-c", "from fxsmc.cli import app; app()", "reproduce", *experiments,
                                  "--out", str(Path(out) / "out")], env=env, capture_output=True, text=True)
            if run.returncode != 0:
                raise SystemExit(f"fxsmc reproduce failed ({run.returncode}):\n{run.stdout[-2000:]}{run.stderr[-2000:]}")
            return time.perf_counter() - t

    times = {}
    with tempfile.TemporaryDirectory() as cache:
        times["cold, one process"] = once(cache, "0")
    with tempfile.TemporaryDirectory() as cache:
        times["cold"] = once(cache, "1")
        times["warm"] = once(cache, "1")
    return times


def report(scenario: str, cold: dict, warm: dict, top: int) -> None:
    kernels = cold["kernels"]
    total_cpu = sum(k["cpu"] for k in kernels.values())
    total_wall = sum(k["wall"] for k in kernels.values())
    print(f"\n== {scenario}: cold {cold['wall']:.1f} s wall (Numba compiling {total_wall:.1f} s wall, "
          f"{total_cpu:.1f} s CPU, {sum(len(k['signatures']) for k in kernels.values())} compiles of "
          f"{len(kernels)} kernels); warm {warm['wall']:.2f} s: cold / warm {cold['wall'] / warm['wall']:.1f}")
    if cold["phases"]:
        print(f"   {'experiment':<20} {'cold s':>8} {'warm s':>8} {'compile CPU s':>14}")
        for name, wall in cold["phases"].items():
            cpu = sum(k["cpu"] for k in kernels.values() if k["phase"] == name)
            print(f"   {name:<20} {wall:8.1f} {warm['phases'][name]:8.2f} {cpu:14.1f}")
    print(f"   {'kernel (own time)':<58} {'CPU s':>7} {'wall s':>7} {'n':>3}  first needed by")
    ranked = sorted(kernels.items(), key=lambda kv: -kv[1]["cpu"])
    for key, k in ranked[:top]:
        print(f"   {key[:58]:<58} {k['cpu']:7.2f} {k['wall']:7.2f} {len(k['signatures']):3d}  {k['phase']}")
    rest = ranked[top:]
    if rest:
        print(f"   {f'({len(rest)} more)':<58} {sum(k['cpu'] for _, k in rest):7.2f} "
              f"{sum(k['wall'] for _, k in rest):7.2f}")
    several = [(key, k) for key, k in ranked if len(set(k["signatures"])) > 1]
    if several:
        print("   kernels compiled for more than one signature:")
        for key, k in several:
            print(f"     {key}: " + "; ".join(sorted(set(k["signatures"])))[:400])


def main() -> None:
    from fxsmc.experiments import EXPERIMENTS

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenarios", nargs="*", help=f"of {', '.join(SCENARIOS)} (default: all)")
    parser.add_argument("--experiments", nargs="*", default=list(EXPERIMENTS),
                        help="experiments of the reproduce scenario (default: all, in the command's order)")
    parser.add_argument("--top", type=int, default=25, help="kernels listed per scenario")
    parser.add_argument("--json", type=Path, help="also write every record here")
    parser.add_argument("--child", choices=SCENARIOS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.experiments)
        return
    unknown = [s for s in args.scenarios if s not in SCENARIOS]
    if unknown:
        parser.error(f"unknown scenario(s) {', '.join(unknown)}; valid: {', '.join(SCENARIOS)}")
    print(f"load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cores")
    records = {}
    for scenario in args.scenarios or SCENARIOS:
        if scenario == "cli":
            times = records[scenario] = command_times(args.experiments if args.experiments != list(EXPERIMENTS) else [])
            print("\n== fxsmc reproduce (wall s): " + ", ".join(f"{k} {v:.1f}" for k, v in times.items())
                  + f"; cold / warm {times['cold'] / times['warm']:.1f}, "
                  f"one process / with the second {times['cold, one process'] / times['cold']:.2f}")
            continue
        cold, warm = measure(scenario, args.experiments)
        records[scenario] = {"cold": cold, "warm": warm}
        report(scenario, cold, warm, args.top)
    if args.json:
        args.json.write_text(json.dumps(records, indent=1))


if __name__ == "__main__":
    main()

"""What report.html and replay.html add to a command, against the command's own write step,
measured in the same run: ``fxsmc simulate``'s write step (metrics.json, trajectory.csv and its
two figures: ``cli.simulate.write_run``) against ``fxsmc.report.write_report`` on the same run,
for the paper's two-link scenario (examples/fcfsmc_paper.toml, 50,001 samples kept) and the
Panda (examples/panda_fcfsmc.toml, 7 joints: the replay loads and decimates its 11 URDF meshes).
Also each figure alone (make + save), the part of the write step that plotting.py owns.

    python benchmarks/bench_report.py            # about 1 min on 2 cores (simulations included)
    python benchmarks/bench_report.py panda      # one of them: two-link, panda

Best of 3 for each timing, and the first call alone with a cold mesh cache (a robot's
decimated meshes are cached per URDF: :mod:`fxsmc.report.arm`); the simulations run once,
before any clock starts.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

from fxsmc import plotting  # noqa: E402
from fxsmc._io import save_figure  # noqa: E402
from fxsmc.cli.simulate import write_run  # noqa: E402
from fxsmc.report import write_report  # noqa: E402
from fxsmc.scenario import load  # noqa: E402

SCENARIOS = {"two-link": ROOT / "examples" / "fcfsmc_paper.toml", "panda": ROOT / "examples" / "panda_fcfsmc.toml"}
BEST_OF = 3


def best(fn) -> float:
    times = []
    for _ in range(BEST_OF):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bench(name: str, path: Path) -> None:
    sc = load(path)
    result = sc.run()
    results = {sc.controller.name: result}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        write_run(result, out)
        t_run = best(lambda: write_run(result, out))
        os.environ["FXSMC_CACHE_DIR"] = str(out / "cache")  # a cold mesh cache for the first call
        start = time.perf_counter()
        write_report(out, scenario=path, results=results)
        t_cold = time.perf_counter() - start
        t_report = best(lambda: write_report(out, scenario=path, results=results))
        sizes = {f: (out / f).stat().st_size / 1e6 for f in ("report.html", "replay.html") if (out / f).is_file()}
        figs = {}
        for fig_name, make in (("tracking", plotting.tracking_figure), ("torque", plotting.torque_figure)):
            def one(make=make, fig_name=fig_name):
                fig = make(result)
                save_figure(fig, out / f"{fig_name}.png")
                plotting.close(fig)
            figs[fig_name] = best(one)
    print(f"{name}: {len(result.t)} samples, {result.n} joints")
    print(f"  write step of fxsmc simulate (JSON, CSV, 2 figures)   {t_run:7.3f} s")
    print(f"  write_report (report.html{', replay.html' if 'replay.html' in sizes else ''})"
          f"{'':>{26 - (13 if 'replay.html' in sizes else 0)}}{t_report:7.3f} s   ratio {t_report / t_run:.2f}")
    print(f"  write_report, first call (cold mesh cache)            {t_cold:7.3f} s   ratio {t_cold / t_run:.2f}")
    print("  " + ", ".join(f"{k} {v:.2f} MB" for k, v in sizes.items()))
    print("  figures alone: " + ", ".join(f"{k} {v:.3f} s" for k, v in figs.items()))


if __name__ == "__main__":
    for name in sys.argv[1:] or list(SCENARIOS):
        bench(name, SCENARIOS[name])

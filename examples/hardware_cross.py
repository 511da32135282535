"""Gain sets tuned with and without the hardware blocks, each checked in each tuning loop
(docs/hardware.md): the robustness and held-out starts of every `fxsmc tune` scenario given, the
scenario's own gains (Table 1's) and those of each --gains file, every objective and constraint.

    python examples/hardware_cross.py examples/tune_experiment.toml examples/tune_hardware.toml \
        --gains examples/tuned_ideal.toml examples/tuned_hardware.toml
"""

from __future__ import annotations

import argparse
import tomllib

from fxsmc.tune import plan


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenarios", nargs="+", help="fxsmc tune scenarios (the loops and starts)")
    ap.add_argument("--gains", nargs="+", default=(), metavar="FILE", help="scenarios whose [controller] to check")
    args = ap.parse_args()
    print("| gains | tuning loop | starts | settling, worst (s) | chattering, mean (N m/period) | peak abs(tau) (N m) "
          "| saturated (fraction of periods) | unsettled (fraction of runs) | feasible |")
    print("|---|---|---|---|---|---|---|---|---|")
    for scenario in args.scenarios:
        p = plan(scenario, "unused")  # the study's loop and starts; nothing is written
        law = next(iter(p.problems))
        problem, space = p.problems[law], p.spaces[law]
        sets = [("Table 1", problem.own_params(space))]
        for path in args.gains:
            table = tomllib.load(open(path, "rb"))["controller"]
            sets.append((path.rsplit("/", 1)[-1].removesuffix(".toml"), {k: v for k, v in table.items() if k in space}))
        for label, params in sets:
            for which, starts in (("robustness", p.starts), ("held-out", p.held_out)):
                ev = problem.evaluate(params, starts)
                o, c = ev.objectives, ev.constraints
                big = lambda x, f: "-" if x >= 1e12 else f.format(x)
                print(f"| {label} | {scenario.rsplit('/', 1)[-1]} | {which} ({p.config.starts}) | "
                      f"{big(o['settling_time'], '{:.3f}')} | {big(o['chattering'], '{:.3g}')} | "
                      f"{big(o['peak_torque'], '{:.1f}')} | {c['saturated']:.3g} | {c['unsettled']:.3g} "
                      f"| {ev.feasible} |")


if __name__ == "__main__":
    main()

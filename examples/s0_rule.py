"""Check the boundary-layer rule s0* = T λ_max(M^-1) ū (docs/tuning.md) on a tuned scenario:
sweep s0 around s0* with every other gain as tuned, over the same 64 starts as the study.

    python examples/s0_rule.py runs/tune/best.toml examples/tune_experiment.toml
"""

import sys
import tomllib

from fxsmc.tune import plan
from fxsmc.tune.rule import boundary_layer_rule

best = tomllib.load(open(sys.argv[1], "rb"))["controller"]
p = plan(sys.argv[2], "unused")  # the study's loop and starts (nothing is written)
problem = p.problems["fcfsmc"]
gains = {k: v for k, v in best.items() if k in p.spaces["fcfsmc"]}
T = problem.run["control_period"]
rule = boundary_layer_rule(problem.controller(gains), problem.plant, problem.reference, T, problem.run["t_final"])
print(f"T = {T} s, lambda_max(M^-1) = {problem.plant.inverse_mass_eigenvalue_range()[1]:.3f}, s0* = {rule:.3f}")
print("| s0 / s0* | s0 | chattering (N m/period) | settling time, worst (s) | peak torque (N m) | feasible |")
print("|---|---|---|---|---|---|")
for ratio in (0.125, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 4.0, 8.0):
    ev = problem.evaluate({**gains, "s0": ratio * rule}, p.starts)
    o = ev.objectives
    settle = "never" if o["settling_time"] >= 1e12 else f"{o['settling_time']:.3f}"
    chat = "n/a" if o["chattering"] >= 1e12 else f"{o['chattering']:.3g}"
    peak = "n/a" if o["peak_torque"] >= 1e12 else f"{o['peak_torque']:.1f}"
    print(f"| {ratio:g} | {ratio * rule:.4g} | {chat} | {settle} | {peak} | {ev.feasible} |")

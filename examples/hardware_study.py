"""Delay and torque-loop bandwidth against settling and chattering (docs/hardware.md).

For a scenario (default: the Section 5 stand-in) at its control period, or at --period:

1. Table 1's gains (the scenario's, s0 of the scenario or --s0) under an actuator delay of 0-3
   control periods and a torque loop of 50-500 Hz or none: worst settling time, chattering
   (mean |Δτ| per period over the last quarter of the run, worst joint), peak |τ|, status.
2. Where the boundary layer loses stability: s0 swept as s0*/g for discrete gains g, against
   the rule of docs/hardware.md (g below 2 sin(π / (2 (2 d_eff + 1))), d_eff = d + 1/(2πfT)).

    python examples/hardware_study.py examples/experiment_fcfsmc.toml
    python examples/hardware_study.py examples/panda_fcfsmc.toml --period 1e-3 --s0 5e-3 --t-final 2
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from fxsmc import Actuator, simulate
from fxsmc.scenario import load
from fxsmc.tune.rule import boundary_layer_rule

DELAYS = (0, 1, 2, 3)
BANDWIDTHS = (50.0, 100.0, 200.0, 500.0, None)
GAINS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)


def effective_delay(delay: int, bandwidth_hz: float | None, period: float) -> float:
    """Control periods of delay, with a first-order lag counted as its time constant."""
    return delay + (0.0 if bandwidth_hz is None else 1.0 / (2.0 * math.pi * bandwidth_hz * period))


def stability_gain(d: float) -> float:
    """The largest discrete gain g for which s_{k+1} = s_k - g s_{k-d} is stable."""
    return 2.0 * math.sin(math.pi / (2.0 * (2.0 * d + 1.0)))


def monotone_gain(d: float) -> float:
    """The largest g for which it decays without sign changes: max of z^d (1 - z) on [0, 1]."""
    return d**d / (d + 1.0) ** (d + 1.0) if d > 0 else 1.0


def run(sc, controller, sim, actuator):
    result = simulate(sc.plant, controller, sc.reference, sc.disturbance, sensor=sc.sensor, actuator=actuator,
                      raise_on_divergence=False, **sim)
    every = int(round(sim.get("control_period", sim["dt"]) / sim["dt"]))
    tau = result.tau[::every]  # one row per control period (keep_every = 1 below)
    tail = tau[3 * len(tau) // 4:]
    chatter = float(np.abs(np.diff(tail, axis=0)).mean(axis=0).max()) if len(tail) > 1 else math.nan
    settle = result.metrics.settling_time
    worst = None if any(s is None for s in settle) else max(settle)
    return result.status, worst, chatter, float(np.abs(result.tau).max())


def fmt_settle(s):
    return "never" if s is None else f"{s:.3f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="examples/experiment_fcfsmc.toml")
    ap.add_argument("--period", type=float, default=None, help="control period (default: the scenario's)")
    ap.add_argument("--s0", type=float, default=None, help="boundary layer (default: the scenario's)")
    ap.add_argument("--t-final", type=float, default=None)
    args = ap.parse_args()
    sc = load(args.scenario)
    sim = dict(sc.simulation, keep_every=1)
    if args.period is not None:
        sim["control_period"] = args.period
    if args.t_final is not None:
        sim["t_final"] = args.t_final
    T = sim.get("control_period", sim["dt"])
    controller = sc.controller if args.s0 is None else dataclasses.replace(sc.controller, s0=args.s0)
    s0_star = boundary_layer_rule(controller, sc.plant, sc.reference, T, sim["t_final"])
    g = s0_star / controller.s0
    print(f"{args.scenario}: T = {T:g} s, dt = {sim['dt']:g} s, t_final = {sim['t_final']:g} s, "
          f"s0 = {controller.s0:g}, s0* = {s0_star:.4g}, discrete gain g = s0*/s0 = {g:.3g}\n")
    print("| delay (periods) | bandwidth (Hz) | d_eff | status | settling, worst joint (s) | chattering (N m/period) "
          "| peak abs(tau) (N m) |")
    print("|---|---|---|---|---|---|---|")
    for d in DELAYS:
        for f in BANDWIDTHS:
            status, settle, chatter, peak = run(sc, controller, sim, Actuator(delay=d, bandwidth_hz=f))
            print(f"| {d} | {'none' if f is None else f'{f:g}'} | {effective_delay(d, f, T):.2f} | {status} | "
                  f"{fmt_settle(settle)} | {chatter:.3g} | {peak:.3g} |")
    print("\nWhere the boundary layer loses stability: s0 = s0*/g; predicted stable while g < g_crit(d_eff),\n"
          "free of sign flips while g <= g_mono(d_eff)\n")
    print("| delay | bandwidth (Hz) | g_mono | g_crit | " + " | ".join(f"g = {x:g}" for x in GAINS) + " |")
    print("|---|---|---|---|" + "---|" * len(GAINS))
    for d in DELAYS:
        for f in (None, 200.0):
            de = effective_delay(d, f, T)
            cells = []
            for x in GAINS:
                status, _, chatter, _ = run(sc, dataclasses.replace(controller, s0=s0_star / x), sim,
                                            Actuator(delay=d, bandwidth_hz=f))
                cells.append(f"{chatter:.2g}" if status == "ok" else status)
            print(f"| {d} | {'none' if f is None else f'{f:g}'} | {monotone_gain(de):.3g} | {stability_gain(de):.3g} | "
                  + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

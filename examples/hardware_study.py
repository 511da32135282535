"""Delay and torque-loop bandwidth against settling and chattering (docs/hardware.md).

For a scenario (default: the Section 5 stand-in) at its control period, or at --period:

1. Table 1's gains (the scenario's, s0 of the scenario or --s0) under an actuator delay of 0-3
   control periods and a torque loop of 50-500 Hz or none: worst settling time, chattering
   (mean |Δτ| per period over the last quarter of the run, worst joint), peak |τ|, status.
2. Where the boundary layer loses stability: s0 swept as s0*/g for discrete gains g, against
   the rule of docs/hardware.md: the sampled sliding dynamics s_{j+1} = s_j - g ā_j with the
   command of instant j - d through the torque loop (ā_j its mean over period j) is stable while
   g < g_crit(d, f, T), which is 2 sin(π / (2 (2d + 1))) without a torque loop; and g_crit of the
   map with the surface's slope κ and the scenario's velocity estimate (fxsmc.tune.rule).

With ``--gains FILE ...`` (scenarios whose [controller] replaces the gains, e.g. the best.toml of
``fxsmc tune``), the same loop for the scenario's gains and each file's, side by side:

3. settling time, chattering and the steady error (largest |e| over the last quarter, worst joint)
   of each set under delay 0-3 and a torque loop of 50 Hz to none,
   with the rule's critical gain g_crit(d, f, T) next to each set's discrete gain g = s0*/s0;
4. where each set loses stability: the first delay (0 to 12 periods) whose chattering exceeds
   1 N m/period (the tuning target of docs/tuning.md), measured, against the first delay with
   g >= g_crit predicted by fxsmc.tune.rule, for a torque loop of 5 Hz to none.

    python examples/hardware_study.py examples/experiment_fcfsmc.toml
    python examples/hardware_study.py examples/panda_fcfsmc.toml --period 1e-3 --s0 5e-3 --t-final 2
    python examples/hardware_study.py examples/experiment_fcfsmc.toml --t-final 10 --settling-threshold 1e-2 \
        --gains examples/tuned_ideal.toml examples/tuned_hardware.toml
    python examples/hardware_study.py examples/panda_fcfsmc.toml --period 1e-3 --s0 5e-3 --t-final 2 \
        --gains examples/panda_tuned_ideal.toml examples/panda_tuned_hardware.toml
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from fxsmc import Actuator, simulate
from fxsmc.scenario import load
from fxsmc.tune.rule import (boundary_layer_rule, critical_gain, delay_margin, layer_stability, monotone_gain,
                             surface_slope)

DELAYS = (0, 1, 2, 3)
BANDWIDTHS = (50.0, 100.0, 200.0, 500.0, None)
GAINS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.75, 1.0, 1.25, 1.5, 2.0)
MARGIN_DELAYS = tuple(range(13))
MARGIN_BANDWIDTHS = (None, 200.0, 50.0, 20.0, 10.0, 5.0)
CHATTER_LIMIT = 1.0  # N m per control period: above it the layer is taken as lost (docs/tuning.md's target)


def effective_delay(delay: int, bandwidth_hz: float | None, period: float) -> float:
    """Control periods of delay, with a first-order lag counted as its time constant."""
    return delay + (0.0 if bandwidth_hz is None else 1.0 / (2.0 * math.pi * bandwidth_hz * period))


def run(sc, controller, sim, actuator, steady_error=False):
    """status, worst settling, chattering, peak |τ| (and with ``steady_error`` the largest |e| over the
    last quarter, worst joint, rad) of one run."""
    result = simulate(sc.plant, controller, sc.reference, sc.disturbance, sensor=sc.sensor, actuator=actuator,
                      raise_on_divergence=False, **sim)
    every = int(round(sim.get("control_period", sim["dt"]) / sim["dt"]))
    tau = result.tau[::every]  # one row per control period (keep_every = 1 below)
    tail = tau[3 * len(tau) // 4:]
    chatter = float(np.abs(np.diff(tail, axis=0)).mean(axis=0).max()) if len(tail) > 1 else math.nan
    settle = result.metrics.settling_time
    worst = None if any(s is None for s in settle) else max(settle)
    if steady_error:
        error = np.abs(result.q - result.q_d)
        return result.status, worst, chatter, float(error[3 * len(error) // 4:].max())
    return result.status, worst, chatter, float(np.abs(result.tau).max())


def fmt_settle(s):
    return "never" if s is None else f"{s:.3f}"


def fmt_f(f):
    return "none" if f is None else f"{f:g}"


def compare_gains(sc, sets, sim, T):
    """Parts 3 and 4: each gain set (label, controller) in the same loop. The rule's two forms:
    the s-only map (κ = 0, the true velocity: docs/hardware.md, round 1) and the map with the
    surface's slope κ and the scenario's velocity estimate (fxsmc.tune.rule.layer_stability)."""
    kappa, velocity, gains = {}, ("true" if sc.sensor is None else sc.sensor.velocity), {}
    for label, c in sets:
        rule = layer_stability(c, sc.plant, sc.reference, T, sim["t_final"], sensor=sc.sensor)
        kappa[label], gains[label] = rule.surface_slope, rule.gain
        print(f"- {label}: s0 = {c.s0:.4g}, s0* = {rule.s0_star:.4g}, g = s0*/s0 = {rule.gain:.3g}, "
              f"κ = {rule.surface_slope:.3g} 1/s (κT = {rule.surface_slope * T:.3g})")
    print(f"\ng/g_crit: the rule with κ and the {velocity} velocity, < 1 predicted stable\n")
    print("| delay (periods) | bandwidth (Hz) | "
          + " | ".join(f"{label}: g/g_crit | settling (s) | chattering (N m/period) | steady abs(e) (rad)"
                       for label, _ in sets) + " |")
    print("|---|---|" + "---|---|---|---|" * len(sets))
    for d in DELAYS:
        for f in BANDWIDTHS:
            act = Actuator(delay=d, bandwidth_hz=f)
            cells = []
            for label, c in sets:
                g_crit = critical_gain(act, T, kappa[label], velocity)
                cells.append(f"{gains[label] / g_crit:.3g}" if g_crit > 0 else "inf")
                status, settle, chatter, steady = run(sc, c, sim, act, steady_error=True)
                ok = status == "ok"
                cells += [fmt_settle(settle), f"{chatter:.3g}", f"{steady:.2g}"] if ok else [status, "-", "-"]
            print(f"| {d} | {fmt_f(f)} | " + " | ".join(cells) + " |")
    print(f"\nWhere each set loses stability: chattering (N m/period) against the delay; 'first unstable' is the\n"
          f"first delay above {CHATTER_LIMIT:g} N m/period (measured) or with g >= g_crit (predicted: by the s-only\n"
          f"map; by the map with κ and the {velocity} velocity)\n")
    print("| gains | bandwidth (Hz) | first unstable delay: s-only rule | rule with κ | measured | "
          + " | ".join(f"d = {d}" for d in MARGIN_DELAYS) + " |")
    print("|---|---|---|---|---|" + "---|" * len(MARGIN_DELAYS))
    fmt = lambda x: f"> {MARGIN_DELAYS[-1]}" if x is None or x > MARGIN_DELAYS[-1] else str(x)
    for label, c in sets:
        for f in MARGIN_BANDWIDTHS:
            cells, measured = [], None
            for d in MARGIN_DELAYS:
                status, _, chatter, _ = run(sc, c, sim, Actuator(delay=d, bandwidth_hz=f))
                if (status != "ok" or not chatter <= CHATTER_LIMIT) and measured is None:
                    measured = d
                cells.append(f"{chatter:.2g}" if status == "ok" else status)
            plain = delay_margin(gains[label], f, T, max_delay=MARGIN_DELAYS[-1]) + 1
            full = delay_margin(gains[label], f, T, kappa[label], velocity, max_delay=MARGIN_DELAYS[-1]) + 1
            print(f"| {label} | {fmt_f(f)} | {fmt(plain)} | {fmt(full)} | {fmt(measured)} | "
                  + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="examples/experiment_fcfsmc.toml")
    ap.add_argument("--period", type=float, default=None, help="control period (default: the scenario's)")
    ap.add_argument("--s0", type=float, default=None, help="boundary layer (default: the scenario's)")
    ap.add_argument("--t-final", type=float, default=None)
    ap.add_argument("--boundary-only", action="store_true", help="only part 2")
    ap.add_argument("--gains", nargs="+", default=None, metavar="FILE",
                    help="scenarios whose [controller] to compare with the scenario's (parts 3 and 4)")
    ap.add_argument("--settling-threshold", type=float, default=None, help="rad (default: the scenario's)")
    args = ap.parse_args()
    sc = load(args.scenario)
    sim = dict(sc.simulation, keep_every=1)
    if args.period is not None:
        sim["control_period"] = args.period
    if args.t_final is not None:
        sim["t_final"] = args.t_final
    if args.settling_threshold is not None:
        sim["settling_threshold"] = args.settling_threshold
    T = sim.get("control_period", sim["dt"])
    controller = sc.controller if args.s0 is None else dataclasses.replace(sc.controller, s0=args.s0)
    s0_star = boundary_layer_rule(controller, sc.plant, sc.reference, T, sim["t_final"])
    g = s0_star / controller.s0
    if args.gains:
        print(f"{args.scenario}: T = {T:g} s, dt = {sim['dt']:g} s, t_final = {sim['t_final']:g} s, settling "
              f"threshold {sim.get('settling_threshold', 1e-4):g} rad\n")
        sets = [("Table 1", controller)]
        for path in args.gains:
            c = load(path).controller
            if type(c) is not type(controller):
                raise SystemExit(f"{path}: a {type(c).__name__}, the scenario's law is {type(controller).__name__}")
            sets.append((path.rsplit("/", 1)[-1].removesuffix(".toml"), c))
        compare_gains(sc, sets, sim, T)
        return
    print(f"{args.scenario}: T = {T:g} s, dt = {sim['dt']:g} s, t_final = {sim['t_final']:g} s, "
          f"s0 = {controller.s0:g}, s0* = {s0_star:.4g}, discrete gain g = s0*/s0 = {g:.3g}\n")
    print("| delay (periods) | bandwidth (Hz) | d_eff | status | settling, worst joint (s) | chattering (N m/period) "
          "| peak abs(tau) (N m) |")
    print("|---|---|---|---|---|---|---|")
    for d in () if args.boundary_only else DELAYS:
        for f in BANDWIDTHS:
            status, settle, chatter, peak = run(sc, controller, sim, Actuator(delay=d, bandwidth_hz=f))
            print(f"| {d} | {'none' if f is None else f'{f:g}'} | {effective_delay(d, f, T):.2f} | {status} | "
                  f"{fmt_settle(settle)} | {chatter:.3g} | {peak:.3g} |")
    print("\nWhere the boundary layer loses stability: s0 = s0*/g, chattering (N m/period) measured; predicted\n"
          "stable while g < g_crit(d, f, T); without a torque loop, free of sign flips while g <= g_mono(d)\n")
    kappa, velocity = surface_slope(controller), ("true" if sc.sensor is None else sc.sensor.velocity)
    print(f"g_crit: the s-only map; with κ: the map with the surface's slope κ = {kappa:.3g} 1/s "
          f"(κT = {kappa * T:.3g}) and the {velocity} velocity\n")
    print("| delay | bandwidth (Hz) | g_mono | g_crit | g_crit with κ | "
          + " | ".join(f"g = {x:g}" for x in GAINS) + " |")
    print("|---|---|---|---|---|" + "---|" * len(GAINS))
    for d in DELAYS:
        for f in (None, 200.0):
            mono = f"{monotone_gain(d):.3g}" if f is None else "-"
            cells = []
            for x in GAINS:
                status, _, chatter, _ = run(sc, dataclasses.replace(controller, s0=s0_star / x), sim,
                                            Actuator(delay=d, bandwidth_hz=f))
                cells.append(f"{chatter:.2g}" if status == "ok" else status)
            act = Actuator(delay=d, bandwidth_hz=f)
            print(f"| {d} | {fmt_f(f)} | {mono} | {critical_gain(act, T):.3g} | "
                  f"{critical_gain(act, T, kappa, velocity):.3g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

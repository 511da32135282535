"""Delay and torque-loop bandwidth against settling and chattering (docs/hardware.md).

For a scenario (default: the Section 5 stand-in) at its control period, or at --period:

1. Table 1's gains (the scenario's, s0 of the scenario or --s0) under an actuator delay of 0-3
   control periods and a torque loop of 50-500 Hz or none: worst settling time, chattering
   (mean |Δτ| per period over the last quarter of the run, worst joint), peak |τ|, status.
2. Where the boundary layer loses stability: s0 swept as s0*/g for discrete gains g, against
   the rule of docs/hardware.md: the sampled sliding dynamics s_{j+1} = s_j - g ā_j with the
   command of instant j - d through the torque loop (ā_j its mean over period j) is stable while
   g < g_crit(d, f, T), which is 2 sin(π / (2 (2d + 1))) without a torque loop.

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
GAINS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.75, 1.0, 1.25, 1.5, 2.0)


def effective_delay(delay: int, bandwidth_hz: float | None, period: float) -> float:
    """Control periods of delay, with a first-order lag counted as its time constant."""
    return delay + (0.0 if bandwidth_hz is None else 1.0 / (2.0 * math.pi * bandwidth_hz * period))


def loop_matrix(g: float, d: int, bandwidth_hz: float | None, period: float) -> np.ndarray:
    """One control period of the sampled sliding dynamics inside the layer, state
    [s_j, a_j, c_{j-1}, ..., c_{j-d}]: the command c_j = s_j (scaled so that the plant's gain is
    g), applied from j + d through the torque loop a (exact over the period for a held input)."""
    n = 2 + d
    e = np.eye(n)
    c_now = e[0]
    w = c_now if d == 0 else e[1 + d]  # the input held over period j: c_{j-d}
    if bandwidth_hz is None:
        mean_a, next_a = w, np.zeros(n)
    else:
        wt = 2.0 * math.pi * bandwidth_hz * period
        beta = math.exp(-wt)
        m = (1.0 - beta) / wt  # a(t) = w + (a_j - w) exp(-2πf t): its mean over the period
        mean_a, next_a = (1.0 - m) * w + m * e[1], beta * e[1] + (1.0 - beta) * w
    M = np.zeros((n, n))
    M[0] = e[0] - g * mean_a
    M[1] = next_a
    for k in range(1, d + 1):
        M[1 + k] = c_now if k == 1 else e[k]
    return M


def stability_gain(d: int, bandwidth_hz: float | None, period: float) -> float:
    """The largest g for which :func:`loop_matrix` is stable (bisection on its spectral radius);
    2 sin(π / (2 (2d + 1))) without a torque loop."""
    lo, hi = 0.0, 8.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        stable = np.abs(np.linalg.eigvals(loop_matrix(mid, d, bandwidth_hz, period))).max() < 1.0
        lo, hi = (mid, hi) if stable else (lo, mid)
    return lo


def monotone_gain(d: float) -> float:
    """Without a torque loop, the largest g for which s decays without sign changes: the max of
    z^d (1 - z) on [0, 1]."""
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
    ap.add_argument("--boundary-only", action="store_true", help="only part 2")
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
    for d in () if args.boundary_only else DELAYS:
        for f in BANDWIDTHS:
            status, settle, chatter, peak = run(sc, controller, sim, Actuator(delay=d, bandwidth_hz=f))
            print(f"| {d} | {'none' if f is None else f'{f:g}'} | {effective_delay(d, f, T):.2f} | {status} | "
                  f"{fmt_settle(settle)} | {chatter:.3g} | {peak:.3g} |")
    print("\nWhere the boundary layer loses stability: s0 = s0*/g, chattering (N m/period) measured; predicted\n"
          "stable while g < g_crit(d, f, T); without a torque loop, free of sign flips while g <= g_mono(d)\n")
    print("| delay | bandwidth (Hz) | g_mono | g_crit | " + " | ".join(f"g = {x:g}" for x in GAINS) + " |")
    print("|---|---|---|---|" + "---|" * len(GAINS))
    for d in DELAYS:
        for f in (None, 200.0):
            mono = f"{monotone_gain(d):.3g}" if f is None else "-"
            cells = []
            for x in GAINS:
                status, _, chatter, _ = run(sc, dataclasses.replace(controller, s0=s0_star / x), sim,
                                            Actuator(delay=d, bandwidth_hz=f))
                cells.append(f"{chatter:.2g}" if status == "ok" else status)
            print(f"| {d} | {'none' if f is None else f'{f:g}'} | {mono} | {stability_gain(d, f, T):.3g} | "
                  + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

"""Section 5 in simulation: the cobot's joints 2 and 3 under FCFSMC, Fixed TSMC, SFSMC (boundary
layer) and PD + gravity in a real control loop (Figs. 13-14).

The loop: control at 5 ms with zero-order hold while the plant is integrated with RK4 at
0.1 ms; positions from a 17-bit encoder (quantised), velocity by differencing them at the
control period; torque saturated at [157, 54] Nm; q_d = [π/4 sin(0.5 t + 0.1), 1.2 - e^{-0.1 t}],
zero initial state; the gains of Section 5.

Convergence time under quantisation: the first time after which |e_i| stays below
``threshold`` (default 1e-2 rad, about 200 counts of the 17-bit encoder) until the end of the
run; null if the error is above it at the end. Settling to Table 3's 1e-4 is below what the
quantised, sampled loop can hold.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import plotting
from ..controllers import FCFSMC, SFSMC, Controller, FixedTSMC, PDGravity
from ..metrics import metrics_from_samples
from ..paper import EXPERIMENT, S0
from ..plants import TwoLinkArm
from ..references import experiment_reference
from ..simulation import Sensor, SimulationResult, simulate
from ._common import dump, run_all, save

CONTROLLERS = ("fcfsmc", "fixed-tsmc", "sfsmc", "pd-gravity")


@dataclass(frozen=True)
class LoopSettings:
    """The real loop of Section 5 (every field settable; defaults are the paper's)."""

    control_period: float = EXPERIMENT["control_period"]
    dt: float = 1e-4
    encoder_bits: int | None = EXPERIMENT["encoder_bits"]
    velocity: str = "difference"
    velocity_cutoff_hz: float | None = None
    torque_limit: tuple = EXPERIMENT["torque_limit"]
    t_final: float = 20.0
    threshold: float = 1e-2
    s0: float = S0  # Table 1's boundary layer, which Section 5 keeps ("other parameters as Table 1")
    M0: str = "nominal"  # the M0 reading of the SMC laws (paper-notes item 7)
    plant: TwoLinkArm = field(default_factory=TwoLinkArm.cobot_true)
    model: TwoLinkArm = field(default_factory=TwoLinkArm.cobot_nominal)

    def sensor(self) -> Sensor:
        return Sensor(encoder_bits=self.encoder_bits, velocity=self.velocity, velocity_cutoff_hz=self.velocity_cutoff_hz)


def section5_controller(name: str, model: TwoLinkArm, s0: float = S0, M0: str = "nominal") -> Controller:
    """Section 5's gains: b0 = 18, b1 = 5, b2 = 8, m1 = 1.3, m2 = 2.1; K0 = K1 = K2 = 1.2 I and
    k = 1 for FCFSMC and Fixed TSMC; SFSMC with K3 = K4 = 2 I, v1 = 2.5, v2 = 0.5, β = 1.9, its
    other parameters from Table 1 and a boundary layer (Remark 12); PD k_p = diag(200, 200),
    k_d = diag(100, 80)."""
    x = EXPERIMENT
    bounds = dict(b0=x["b0"], b1=x["b1"], m1=x["m1"], m2=x["m2"], M0=M0, model=model)
    fixed_time = dict(b2=x["b2"], K0=x["K"], K1=x["K"], K2=x["K"], k=x["k"], s0=s0, **bounds)
    if name == "fcfsmc":
        return FCFSMC(**fixed_time)
    if name == "fixed-tsmc":
        return FixedTSMC(**fixed_time)
    if name == "sfsmc":
        return SFSMC(K3=x["sfsmc_K3"], K4=x["sfsmc_K4"], v1=2.5, v2=0.5, beta=1.9, switching="boundary-layer", s0=s0,
                     **bounds)
    if name == "pd-gravity":
        return PDGravity(kp=x["pd_kp"], kd=x["pd_kd"], model=model)
    raise ValueError(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}")


def run_loop(name: str, settings: LoopSettings = LoopSettings(), *, control_period: float | None = None,
             sensor: Sensor | None = None) -> SimulationResult:
    """One Section 5 run; ``control_period``/``sensor`` override the settings (sampling study)."""
    period = settings.control_period if control_period is None else control_period
    return simulate(settings.plant, section5_controller(name, settings.model, settings.s0, settings.M0), experiment_reference(),
                    q0=[0.0, 0.0], dq0=[0.0, 0.0], t_final=settings.t_final, dt=settings.dt, integrator="rk4",
                    control_period=period, sensor=settings.sensor() if sensor is None else sensor,
                    torque_limit=list(settings.torque_limit), keep_every=max(1, int(round(period / settings.dt))))


def convergence_time(result: SimulationResult, threshold: float) -> list:
    """First time after which |e_i| < threshold to the end (None if not below it at the end)."""
    return metrics_from_samples(result.t, result.e, result.tau, threshold=threshold).settling_time


def summary(result: SimulationResult, threshold: float) -> dict:
    m = result.metrics
    return dict(
        convergence_time=convergence_time(result, threshold),
        torque_min=m.torque_min, torque_max=m.torque_max, max_torque_jump=m.max_torque_jump,
        total_variation=m.total_variation, saturated_fraction=m.saturated_fraction,
        max_abs_error_after_10s=np.abs(result.e[result.t >= 10.0]).max(axis=0).tolist(),
        status=result.status,
    )


def run(out: Path, settings: LoopSettings | None = None, M0: str = "nominal", progress=None) -> dict:
    settings = LoopSettings(M0=M0) if settings is None else settings
    # the runs, and the boundary-layer study (Table 1's s0 against wider ones, for the three SMC
    # laws), all independent: one thread per core
    layers = (5e-3, 0.05, 0.2, 0.5)
    cases = [(name, settings) for name in CONTROLLERS] + [(name, dataclasses.replace(settings, s0=s0))
                                                          for s0 in layers for name in CONTROLLERS[:3]]
    results = run_all(lambda case: run_loop(*case), cases, progress, share=len(CONTROLLERS) / (len(CONTROLLERS) + 1))
    runs = dict(zip(CONTROLLERS, results))
    data = {name: summary(r, settings.threshold) for name, r in runs.items()}
    study = {}
    rest = iter(results[len(CONTROLLERS):])
    for s0 in layers:
        study[f"{s0:g}"] = {name: summary(next(rest), settings.threshold) for name in CONTROLLERS[:3]}
    data["boundary_layer_study"] = study
    data["settings"] = dict(control_period=settings.control_period, dt=settings.dt, encoder_bits=settings.encoder_bits,
                            velocity=settings.velocity, velocity_cutoff_hz=settings.velocity_cutoff_hz,
                            torque_limit=list(settings.torque_limit), t_final=settings.t_final,
                            convergence_threshold=settings.threshold, s0=settings.s0, M0=settings.M0,
                            plant=settings.plant.__dict__, model=settings.model.__dict__,
                            inverse_mass_eigenvalues=list(settings.plant.inverse_mass_eigenvalue_range()))
    files = [save(plotting.tracking_figure(runs, "Fig. 13 (simulated): tracking of joints 2 and 3, 5 ms loop", error_ylim=0.05), out, "fig13_experiment_tracking.png"),
             save(plotting.torque_figure(runs, "Fig. 14 (simulated): control torque, 5 ms loop, 17-bit encoder"), out, "fig14_experiment_torque.png"),
             dump(out, "experiment.json", data)]
    if progress:
        progress(1.0)
    return dict(files=files, data=data)

"""The paper's tables and figures, one module each, and the registry of their names."""

from __future__ import annotations

from . import disturbance_figs, experiment, fixed_time, fixed_tsmc_figs, functions_figs, initial_conditions, sampling, surfaces_fig, table3

#: name used by ``fxsmc reproduce NAME`` -> (module, what it reproduces)
EXPERIMENTS = {
    "functions": (functions_figs, "Figs. 1, 2, 3, 5: s^p, its derivatives, s^q, the three functions"),
    "surfaces": (surfaces_fig, "Fig. 4: convergence on the three surfaces from e(0) = 5"),
    "fixed-tsmc": (fixed_tsmc_figs, "Figs. 7-8: FCFSMC vs Fixed TSMC at p = 0.2, torque jumps"),
    "initial-conditions": (initial_conditions, "Table 2, Fig. 9: initial states I2-I8"),
    "disturbance": (disturbance_figs, "Figs. 10-11: four SMC laws under the disturbance"),
    "table3": (table3, "Table 3: all eight rows beside the paper"),
    "experiment": (experiment, "Section 5 in simulation, Figs. 13-14: 5 ms loop, 17-bit encoder"),
    "sampling": (sampling, "control period x encoder resolution study, FCFSMC vs Fixed TSMC"),
    "fixed-time": (fixed_time, "settling time vs ||e(0)|| from 1e-3 to 1e3 rad, fixed- vs finite-time laws, T_max"),
}

__all__ = ["EXPERIMENTS"]

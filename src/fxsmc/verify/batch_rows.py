"""One chunk of a sweep: build the scenario from its raw mapping, run the compiled batch on the
chunk's sampled inputs, and return its rows as columns (what a dask worker sends back)."""

from __future__ import annotations

import numpy as np

from ..plants import TwoLinkArm
from ..scenario import build
from ..simulation import simulate_batch
from .config import VerifyError
from .sampling import starts_of

#: scenario settings that are per run in a sweep (the sampled starts replace them)
PER_RUN = ("q0", "dq0")


def plant_parameters(plant, columns: dict[str, np.ndarray], runs: int) -> np.ndarray | None:
    """Per-run true-plant parameter vectors for the varied mass scale and payload, or None.

    ``mass_scale`` multiplies every mass and inertia (``plant.scaled``; for a robot, its
    ``mass_scale``); ``payload_mass`` is a point mass at the end of link 2 of the two-link arm,
    where eq. (68) already puts m2, so it adds to m2; for a robot it is the true plant's payload
    (at the scenario's ``payload_com``), in place of the scenario's own.
    """
    scale = columns.get("mass_scale")
    payload = columns.get("payload_mass")
    if scale is None and payload is None:
        return None
    robot = hasattr(plant, "payload_mass")
    if scale is not None and not (hasattr(plant, "scaled") or robot):
        raise VerifyError(f"[verify] mass_scale: the plant {type(plant).__name__} cannot be scaled")
    if payload is not None and not (isinstance(plant, TwoLinkArm) or robot):
        raise VerifyError(f"[verify] payload_mass: the plant {type(plant).__name__} does not take a payload")
    pars = []
    if robot:
        import dataclasses

        for r in range(runs):
            changes = {}
            if scale is not None:
                changes["mass_scale"] = plant.mass_scale * float(scale[r])
            if payload is not None:
                changes["payload_mass"] = float(payload[r])
            pars.append(dataclasses.replace(plant, **changes).params())
        return np.stack(pars)
    for r in range(runs):
        p = plant.scaled(float(scale[r])) if scale is not None else plant
        if payload is not None:
            p = p.replace(m2=p.m2 + float(payload[r]))
        pars.append(p.params())
    return np.stack(pars)


def run_chunk(scenario_data: dict, columns: dict[str, np.ndarray], first: int, threads: int | None = None,
              extra: dict | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """Run the sampled inputs ``columns`` (runs numbered from ``first``); return the rows (by
    column) and the batch's counts (trajectory steps, wall time).

    ``extra`` overrides simulation settings (the search passes none; tests shorten t_final).
    """
    sc = build(scenario_data)
    n = sc.plant.n
    q0s, dq0s = starts_of(columns, n)
    runs = q0s.shape[0]
    settings = {k: v for k, v in sc.simulation.items() if k not in PER_RUN}
    settings.update(extra or {})
    b = simulate_batch(sc.plant, sc.controller, sc.reference, sc.disturbance, q0s=q0s, dq0s=dq0s,
                       plant_params=plant_parameters(sc.plant, columns, runs),
                       disturbance_scale=columns.get("disturbance_scale"), sensor=sc.sensor, actuator=sc.actuator,
                       threads=threads,
                       **settings)
    qd0, dqd0 = sc.reference.evaluate(float(settings.get("t0", 0.0)))[:2]
    rows = {"run": np.arange(first, first + runs)}
    rows.update(columns)
    rows["initial_error_norm"] = np.linalg.norm(q0s - qd0, axis=1)  # ‖e(0)‖, rad
    rows["initial_rate_error_norm"] = np.linalg.norm(dq0s - dqd0, axis=1)  # ‖ė(0)‖, rad/s
    for i in range(n):
        rows[f"settling_time_{i + 1}"] = b.settling_time[:, i]
    settled = b.settled
    rows["settling_time"] = np.where(settled, np.max(np.nan_to_num(b.settling_time, nan=np.inf), axis=1), np.nan)
    rows["peak_torque"] = b.peak_torque
    for i in range(n):
        rows[f"max_torque_jump_{i + 1}"] = b.max_torque_jump[:, i]
    rows["total_variation"] = b.total_variation
    rows["mae"] = b.mae
    rows["status"] = np.where((b.status == "ok") & ~settled, "not-settled", b.status)
    rows["message"] = b.message
    return rows, {"steps": int(b.info["trajectory_steps"]), "wall_time_s": float(b.info["wall_time_s"])}

"""``fxsmc identify`` on a 20,000-sample, 7-joint log of the Panda (the issue's goal: under 10 s).

The log: the Panda with a 1.5 kg payload and joint friction tracking a sum of sines for 20 s at
1 kHz, torques by the plant's RNEA, written as CSV (t, q, dq, tau). Measured in this run:

1. the whole identification from the CSV file (read, filter, differentiate, regressor, base
   parameters, weighted least squares, consistent fit), all parameters and ``--payload``;
2. its stages: reading, filtering, the stacked regressor (Pinocchio, 20,000 calls);
3. baselines in the same run: one plain least-squares fit (``numpy.linalg.lstsq``) of the full
   inertial + friction regressor, and the regressor built from Pinocchio's RNEA column by column
   (the slow way: one RNEA per parameter), on 2,000 samples, scaled.

    python benchmarks/bench_identify.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from fxsmc.identify.log import read_log
from fxsmc.identify.options import IdentifyOptions
from fxsmc.identify.preprocess import prepare
from fxsmc.identify.regressor import full_regressor, inertial_regressor
from fxsmc.identify.run import identify
from fxsmc.plants.robot import RobotArm

SAMPLES, DT = 20_000, 1e-3


def make_log(path: Path) -> None:
    plant = RobotArm.example("panda", payload_mass=1.5, payload_com=[0, 0, 0.1], friction_viscous=0.3,
                             friction_coulomb=0.5)
    t = np.arange(SAMPLES) * DT
    rng = np.random.default_rng(0)
    w, a = rng.uniform(0.5, 2.5, (3, 7)), rng.uniform(0.1, 0.3, (3, 7))
    off = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    q = off + sum(a[k] * np.sin(np.outer(t, w[k])) for k in range(3))
    dq = sum(a[k] * w[k] * np.cos(np.outer(t, w[k])) for k in range(3))
    ddq = sum(-a[k] * w[k] ** 2 * np.sin(np.outer(t, w[k])) for k in range(3))
    model, data = plant.pinocchio_model(), plant.pinocchio_model().createData()
    tau = np.array([pin.rnea(model, data, q[k], dq[k], ddq[k]) for k in range(SAMPLES)])
    tau += 0.3 * dq + 0.5 * np.tanh(dq / 1e-2) + rng.normal(0, 0.05, tau.shape)
    head = ",".join(["t"] + [f"q{i}" for i in range(1, 8)] + [f"dq{i}" for i in range(1, 8)] + [f"tau{i}" for i in range(1, 8)])
    np.savetxt(path, np.c_[t, q, dq, tau], delimiter=",", header=head, comments="", fmt="%.10g")


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def main() -> None:
    arm = RobotArm.example("panda")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "panda.csv"
        make_log(path)
        identify(path, arm, IdentifyOptions(payload=True))  # warm: imports, first calls
        t_full, res = timed(lambda: identify(path, arm, IdentifyOptions()))
        t_pay, res_p = timed(lambda: identify(path, arm, IdentifyOptions(payload=True)))
        t_read, log = timed(lambda: read_log(path, 7))
        t_filter, s = timed(lambda: prepare(log))
        t_reg, W = timed(lambda: full_regressor(arm.model, s.q, s.dq, s.ddq, 1e-2))
        t_ols, _ = timed(lambda: np.linalg.lstsq(W, s.tau.reshape(-1), rcond=None))
        model, data = arm.model, arm.model.createData()

        n_slow = 200
        t_slow = time.perf_counter()
        base_model = pin.Model(model)
        for k in range(n_slow):
            for j in range(1, model.njoints):
                for p in range(10):
                    e = np.zeros(10)
                    e[p] = 1.0
                    base_model.inertias[j] = pin.Inertia.FromDynamicParameters(e)
                    pin.rnea(base_model, data, s.q[k], s.dq[k], s.ddq[k])
                base_model.inertias[j] = model.inertias[j]
        t_slow = (time.perf_counter() - t_slow) * len(s) / n_slow
        t_fast = timed(lambda: inertial_regressor(arm.model, s.q[:n_slow], s.dq[:n_slow], s.ddq[:n_slow]))[0] * len(s) / n_slow
    ident = res.identification
    print(f"log: {SAMPLES} samples x 7 joints ({len(s)} after trimming the filter transient)")
    print(f"identify, all parameters ({ident.base.count} base): {t_full:7.2f} s   (goal < 10 s)")
    print(f"identify --payload:                     {t_pay:7.2f} s")
    print(f"  read CSV {t_read:.2f} s, filter + differentiate {t_filter:.2f} s, stacked regressor {t_reg:.2f} s")
    print(f"  baseline: one plain lstsq of the full regressor {t_ols:.2f} s -> identify is {t_full / t_ols:.1f}x it")
    print(f"regressor from Pinocchio's computeJointTorqueRegressor: {t_fast:.2f} s; by one RNEA per parameter "
          f"(estimated from {n_slow} samples): {t_slow:.2f} s -> {t_slow / t_fast:.1f}x faster")
    print(f"held-out RMS (N m): URDF {np.round(res.rms['urdf']['test'], 3).tolist()}")
    print(f"                  identified {np.round(res.rms['identified']['test'], 3).tolist()}")
    from fxsmc.identify.solve import body_properties

    m, c, _ = body_properties(res_p.identification.payload)
    print(f"payload: {m:.4f} kg at {np.round(c, 4).tolist()} m (true 1.5 kg at [0, 0, 0.1])")


if __name__ == "__main__":
    main()

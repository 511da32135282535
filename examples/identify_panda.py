"""The Panda walk-through of docs/identify.md: excite, log, identify, bound, tune.

The "real" Panda (examples/identify_panda_true.toml) carries a 1.5 kg payload at (0, 0, 0.1) m
and joint friction that the URDF lacks. This script runs, into OUT (default runs/identify-panda):

1. ``fxsmc excite --robot panda``: the exciting trajectory (excite.csv);
2. ``fxsmc simulate`` of the true plant tracking it at 1 kHz through a 17-bit encoder;
3. the log a user would record: positions quantised to the encoder's step, no velocities,
   measured torques with 0.05 N m white noise (log.csv);
4. ``fxsmc identify log.csv --robot panda --payload`` (and without ``--payload``);
5. ``fxsmc bounds`` on the tune scenario of examples/tune_panda.toml with the identified nominal
   model (tune_identified.toml), and on the original one for comparison;
6. with ``--tune``: ``fxsmc tune tune_identified.toml`` (long: 60 trials x 16 starts).

    python examples/identify_panda.py [OUT] [--tune]
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FXSMC = [str(Path(sys.executable).with_name("fxsmc"))]  # the venv's command
ENCODER_BITS, TORQUE_NOISE = 17, 0.05  # the encoder of the true scenario; N m, white, on every joint


def fxsmc(*args, capture=False):
    print("$ fxsmc", " ".join(map(str, args)), flush=True)
    res = subprocess.run([*FXSMC, *map(str, args)], check=True, text=True, capture_output=capture)
    if capture:
        print(res.stdout + res.stderr)
        return res.stdout + res.stderr
    return ""


def make_log(run: Path, path: Path) -> None:
    """trajectory.csv -> what the arm would log: quantised q, noisy τ, no q̇."""
    names = run.read_text().splitlines()[0].split(",")
    data = np.loadtxt(run, delimiter=",", skiprows=1)
    n = sum(1 for c in names if re.fullmatch(r"q\d+", c))
    t, q, tau = data[:, 0], data[:, 1 : 1 + n], data[:, names.index("tau1") : names.index("tau1") + n]
    step = 2 * np.pi / 2**ENCODER_BITS
    q = np.round(q / step) * step
    tau = tau + np.random.default_rng(0).normal(0.0, TORQUE_NOISE, tau.shape)
    head = ",".join(["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"tau{i}" for i in range(1, n + 1)])
    np.savetxt(path, np.c_[t, q, tau], delimiter=",", header=head, comments="", fmt="%.10g")


def tune_scenario(out: Path, bounds_text: str) -> Path:
    """examples/tune_panda.toml with the identified nominal model and the bounds from the data."""
    text = (HERE / "tune_panda.toml").read_text()
    text = text.replace('payload_com = [0.0, 0.0, 0.1]\n', 'payload_com = [0.0, 0.0, 0.1]\n'
                        'friction_viscous = [0.6, 0.6, 0.5, 0.5, 0.2, 0.2, 0.2]\n'
                        'friction_coulomb = [0.8, 0.8, 0.6, 0.6, 0.3, 0.3, 0.3]\n'
                        'nominal = { urdf = "identified/identified.urdf", identify = "identified/identify.json" }\n', 1)
    for key in ("b0", "b1", "b2", "m1", "m2"):
        value = re.search(rf"^{key} = (\S+)$", bounds_text, re.M).group(1)
        text = re.sub(rf"^{key} = \S+$", f"{key} = {value}", text, count=1, flags=re.M)
    path = out / "tune_identified.toml"
    path.write_text(text)
    return path


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    out = Path(args[0] if args else "runs/identify-panda").resolve()
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy(HERE / "identify_panda_true.toml", out / "true.toml")
    if not (out / "excite" / "excite.csv").exists():
        fxsmc("excite", "--robot", "panda", "--out", out / "excite")
    if not (out / "true_run" / "trajectory.csv").exists():
        fxsmc("simulate", out / "true.toml", "--out", out / "true_run")
    make_log(out / "true_run" / "trajectory.csv", out / "log.csv")
    (out / "identify.toml").write_text("[identify]\narmature = 0.1\n")  # the rotors are known
    fxsmc("identify", out / "log.csv", "--robot", "panda", "--payload", "--config", out / "identify.toml",
          "--out", out / "identified")
    fxsmc("identify", out / "log.csv", "--robot", "panda", "--config", out / "identify.toml", "--out", out / "identified_all")
    before = fxsmc("bounds", HERE / "tune_panda.toml", capture=True)
    draft = tune_scenario(out, before)  # bounds of the URDF first, to build the scenario
    after = fxsmc("bounds", draft, capture=True)
    tune_scenario(out, after)
    if "--tune" in sys.argv:
        fxsmc("tune", out / "tune_identified.toml", "--out", out / "tune")


if __name__ == "__main__":
    main()

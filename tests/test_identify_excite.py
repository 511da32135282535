"""fxsmc excite: a Fourier trajectory within the limits, at rest at the start, better conditioned."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from typer.testing import CliRunner  # noqa: E402

from fxsmc.cli import app  # noqa: E402
from fxsmc.plants.robot import RobotArm  # noqa: E402
from fxsmc.references import table_reference  # noqa: E402

from _identify_cases import write_arm3  # noqa: E402


def test_excite_writes_a_table_reference_within_the_limits(tmp_path):
    urdf = write_arm3(tmp_path)
    res = CliRunner().invoke(app, ["excite", "--urdf", str(urdf), "--out", str(tmp_path / "ex"), "--period", "5",
                                   "--harmonics", "3", "--iterations", "15"])
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "ex" / "excite.json").read_text())
    assert data["condition_number"]["after"] < data["condition_number"]["before"]
    table = np.loadtxt(tmp_path / "ex" / "excite.csv", delimiter=",", skiprows=1)
    arm = RobotArm.from_urdf(urdf)
    lo, hi = arm.position_limits
    q = table[:, 1:]
    assert q.shape[1] == 3 and table[-1, 0] == pytest.approx(10.0 - 1 / 500)
    assert np.all(q >= lo + 0.1 - 1e-3) and np.all(q <= hi - 0.1 + 1e-3)  # the margin, up to the grid
    dq = np.gradient(q, table[:, 0], axis=0)
    assert np.all(np.abs(dq[1:-1]) <= arm.velocity_limits * 0.8 * 1.01)
    assert np.allclose(dq[1], 0.0, atol=1e-2)  # at rest at t = 0
    # periodic, so repeating it averages the noise; and fxsmc simulate reads it as a table reference
    assert np.allclose(q[0], q[2500], atol=1e-9)
    ref = table_reference(tmp_path / "ex" / "excite.csv", 3)
    assert np.allclose(ref.evaluate(1.234)[0], np.array([np.interp(1.234, table[:, 0], q[:, j]) for j in range(3)]), atol=1e-4)


def test_excite_refuses_bad_options(tmp_path):
    urdf = write_arm3(tmp_path)
    res = CliRunner().invoke(app, ["excite", "--urdf", str(urdf), "--out", str(tmp_path / "ex"), "--margin", "3"])
    assert res.exit_code == 2 and "margin" in res.output and not (tmp_path / "ex").exists()
    res = CliRunner().invoke(app, ["excite", "--urdf", str(urdf), "--out", str(tmp_path / "ex"), "--period", "-1"])
    assert res.exit_code == 2 and "period" in res.output

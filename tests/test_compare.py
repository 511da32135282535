"""fxsmc compare: every law on one scenario, with shared and per-law gains."""

import json

import pytest
from typer.testing import CliRunner

from fxsmc.cli import app
from fxsmc.compare import law_scenarios
from fxsmc.scenario import ScenarioError, build, load

DOC = {"controller": {"type": "fcfsmc", "b0": 10.0, "K1": 3.0}, "simulation": {"t_final": 0.3, "dt": 1e-4},
       "controllers": {"nftsmc": {"s0": 0.01}}}


def test_shared_gains_reach_every_law_that_has_them_and_overrides_apply():
    scs = law_scenarios(build(DOC), ["fcfsmc", "sfsmc", "nftsmc", "pd-gravity"])
    assert scs["fcfsmc"].controller.b0 == 10.0 and scs["sfsmc"].controller.b0 == 10.0
    assert scs["sfsmc"].controller.K1 == 3.0 and scs["nftsmc"].controller.s0 == 0.01
    assert not hasattr(scs["pd-gravity"].controller, "b0")


def test_bad_law_names_are_listed():
    with pytest.raises(ScenarioError, match="unknown law"):
        law_scenarios(build(DOC), ["fcfsmc", "lqr"])
    with pytest.raises(ScenarioError, match=r"\[controllers.lqr\] is not a law"):
        law_scenarios(build({**DOC, "controllers": {"lqr": {}}}), ["fcfsmc"])


def test_compare_writes_the_table_for_every_law(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text('[controller]\ntype = "fcfsmc"\n[simulation]\nt_final = 1.2\ndt = 1e-4\n'
                        '[controllers.nftsmc]\ns0 = 0.01\n')
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["compare", str(scenario), "--controllers", "fcfsmc,fixed-tsmc,nftsmc", "--out", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads((out / "compare.json").read_text())
    assert list(data["controllers"]) == ["fcfsmc", "fixed-tsmc", "nftsmc"]
    single = load(scenario).run()
    assert data["controllers"]["fcfsmc"]["total_variation"] == pytest.approx(single.metrics.total_variation)
    assert data["controllers"]["fcfsmc"]["settling_time"][0] == pytest.approx(single.metrics.settling_time[0])
    csv_rows = (out / "compare.csv").read_text().strip().splitlines()
    assert len(csv_rows) == 1 + 3 * 2
    assert {"tracking.png", "torque.png", "compare.md"} <= {p.name for p in out.iterdir()}


def test_compare_without_the_option_runs_the_five_laws_of_table3(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text('[controller]\ntype = "fcfsmc"\n[simulation]\nt_final = 0.05\ndt = 1e-4\n')
    res = CliRunner().invoke(app, ["compare", str(scenario), "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "out" / "compare.json").read_text())
    assert list(data["controllers"]) == ["fcfsmc", "fixed-tsmc", "sfsmc", "nftsmc", "pd-gravity"]

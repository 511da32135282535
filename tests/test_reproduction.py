"""Section 4's qualitative claims, checked on the reproduced numbers (not on typed-in values).

Claims that the reproduction does not support are asserted the way they come out, with the
reason in docs/reproduction.md, rather than forced.
"""

import pytest

from fxsmc.experiments import fixed_tsmc_figs, initial_conditions, table3


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("table3")
    res = table3.run(out)
    assert sorted(res["files"]) == ["table3.csv", "table3.json", "table3.md"]
    return {(r["disturbance"], r["p"], r["controller"]): r for r in res["rows"]}


def test_all_sixteen_settling_times_within_ten_percent(rows):
    assert len(rows) == 8
    for r in rows.values():
        for got, paper in zip(r["settling_time"], r["paper"]["settling_time"]):
            assert got == pytest.approx(paper, rel=0.10), (r["controller"], r["p"], r["disturbance"])


def test_fcfsmc_settles_faster_than_every_baseline(rows):
    for d, p in (("N", 0.2), ("N", 0.5), ("Y", 0.5)):
        f, x = rows[(d, p, "fcfsmc")], rows[(d, p, "fixed-tsmc")]
        assert all(a < b for a, b in zip(f["settling_time"], x["settling_time"]))
    f = rows[("Y", 0.5, "fcfsmc")]
    for other in ("sfsmc", "nftsmc"):
        assert all(a < b for a, b in zip(f["settling_time"], rows[("Y", None, other)]["settling_time"]))


def test_at_p02_fcfsmc_torque_range_is_narrower_on_both_joints(rows):
    f, x = rows[("N", 0.2, "fcfsmc")], rows[("N", 0.2, "fixed-tsmc")]
    for j in range(2):
        assert f["torque_range"][j][1] - f["torque_range"][j][0] < x["torque_range"][j][1] - x["torque_range"][j][0]


def test_total_variation_claims(rows):
    # without disturbance FCFSMC's TV is below Fixed TSMC's at both p
    for p in (0.2, 0.5):
        assert rows[("N", p, "fcfsmc")]["total_variation"] < rows[("N", p, "fixed-tsmc")]["total_variation"]
    # in every row orders of magnitude (here: > 1e4 x) below the sign-switching SFSMC and NFTSMC
    worst = max(r["total_variation"] for r in rows.values() if r["controller"] == "fcfsmc")
    for other in ("sfsmc", "nftsmc"):
        assert rows[("Y", None, other)]["total_variation"] > 1e4 * worst
    # not reproduced: under disturbance the paper has FCFSMC below Fixed TSMC (1.16e3 < 1.30e3);
    # here the order is reversed (docs/reproduction.md)
    assert rows[("Y", 0.5, "fcfsmc")]["total_variation"] > rows[("Y", 0.5, "fixed-tsmc")]["total_variation"]


def test_nftsmc_has_the_largest_mae(rows):
    nft = rows[("Y", None, "nftsmc")]["mae"]
    assert all(r["mae"] < nft for k, r in rows.items() if k[2] != "nftsmc")


def test_fixed_tsmc_p02_torque_jumps_and_fcfsmc_smoothness(tmp_path):
    res = fixed_tsmc_figs.run(tmp_path, t_final=1.2)
    big = [j for j in res["numbers"]["jumps_over_10Nm"]["fixed-tsmc"] if abs(j["size"]) > 100.0]
    times = sorted({round(j["t"], 5) for j in big})
    assert len(times) == 2 and all(0.5 < t < 0.9 for t in times)
    assert res["numbers"]["jumps_over_10Nm"]["fcfsmc"] == []
    assert max(res["numbers"]["max_step_change"]["fcfsmc"]) < 1.0


def test_initial_conditions_fcfsmc_extremes_below_fixed_tsmc(tmp_path):
    res = initial_conditions.run(tmp_path, t_final=1.5)
    for row in res["table"].values():
        for j in range(2):
            assert row["fcfsmc"]["max_abs"][j] < row["fixed-tsmc"]["max_abs"][j]
    pct = res["percentages"]
    assert pct["max_abs_tau1_ratio"] < 100 and pct["max_abs_tau2_ratio"] < 100
    assert pct["spread_tau2"]["fcfsmc"] < pct["spread_tau2"]["fixed-tsmc"]

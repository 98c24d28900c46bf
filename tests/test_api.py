"""The Python entry points: sizeeffect.fit, FitReport, LawFit, Parameter, simulate,
SampleResult and open_store."""

import json

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import sizeeffect
from sizeeffect.errors import InputError
from sizeeffect.scaling import SizeData
from sizeeffect.scaling.synthetic import PAPER_SIZES, TABLE_S1, draw, table_s1_specimens


@pytest.fixture(scope="module")
def hc():
    """Table S1 HC specimens (60 per size) and their fit with 40 bootstrap replicates."""
    frame = draw("depinning", TABLE_S1["HC"], PAPER_SIZES, 60, seed=21)
    return frame, sizeeffect.fit(frame, laws="depinning,weibull,carpinteri", bootstrap=40, seed=3)


def test_fit_takes_a_frame_a_path_or_sizedata_and_gives_the_same_fit(hc, tmp_path):
    frame, report = hc
    renamed = frame.rename(columns={"size": "L", "strength": "sigma"})
    csv = tmp_path / "data.csv"
    renamed.to_csv(csv, index=False)
    pq = tmp_path / "data.parquet"
    renamed.to_parquet(pq)
    kw = dict(laws="depinning,weibull,carpinteri", bootstrap=40, seed=3)
    for data, cols in ((csv, dict(size="L", strength="sigma")), (pq, dict(size="L", strength="sigma")),
                       (SizeData.from_frame(frame), {})):
        other = sizeeffect.fit(data, **cols, **kw)
        for name, law in report.laws.items():
            np.testing.assert_allclose(other.laws[name].values, law.values, rtol=1e-12)
            np.testing.assert_array_equal(other.laws[name].bootstrap, law.bootstrap)


def test_fit_with_group_gives_one_report_per_group():
    frame = table_s1_specimens(seed=4, n_per_size=30, n_largest=10)
    reports = sizeeffect.fit(frame, group="protocol", laws="depinning")
    assert sorted(reports) == ["HC", "LC1", "LC2"]
    # Table S1: sigma_inf of HC > LC1 > LC2 (2.17, 1.65, 0.96)
    s = {g: r.laws["depinning"].params["sigma_inf"].value for g, r in reports.items()}
    assert s["HC"] > s["LC1"] > s["LC2"]
    assert s["LC2"] == pytest.approx(0.96, abs=0.1)


def test_library_errors_name_the_python_parameter(hc):
    frame, _ = hc
    with pytest.raises(InputError, match=r"^bootstrap must be an integer >= 0, got -1$"):
        sizeeffect.fit(frame, bootstrap=-1)
    with pytest.raises(InputError, match=r"^laws unknown law 'gauss'"):
        sizeeffect.fit(frame, laws="gauss")
    with pytest.raises(InputError, match=r"^method unknown method 'ls'"):
        sizeeffect.fit(frame, method="ls")
    with pytest.raises(InputError, match=r"^data: no column 'L'"):
        sizeeffect.fit(frame, size="L")
    with pytest.raises(InputError, match=r"^data expected a DataFrame"):
        sizeeffect.fit([1, 2, 3])


def test_parameter_holds_value_stderr_interval_and_bound(hc):
    _, report = hc
    law = report.laws["depinning"]
    nu = law.params["nu"]
    assert nu.value == law.estimates["nu"] == float(nu)
    assert nu.stderr == law.stderr["nu"] and list(nu.ci95) == law.ci95["nu"]
    assert nu.ci95[0] < nu.value < nu.ci95[1] and not nu.at_bound and not nu.derived
    assert law.params["L_A"].derived
    text = repr(nu)
    assert text == f"<Parameter nu = {nu.value:.3g} ± {nu.stderr:.2g} [{nu.ci95[0]:.3g}, {nu.ci95[1]:.3g}]>"


def test_parameter_at_a_bound_says_so():
    rng = np.random.default_rng(np.random.SeedSequence(4))
    rows = [(L, v) for L in PAPER_SIZES for v in 2.0 + 0.1 * rng.standard_normal(60)]
    report = sizeeffect.fit(pd.DataFrame(rows, columns=["size", "strength"]), laws="depinning")
    nu = report.laws["depinning"].params["nu"]
    assert nu.at_bound and nu.stderr is None
    assert repr(nu) == "<Parameter nu = 10 (at a bound of its range)>"


def test_report_text_lists_every_law_and_parameter(hc):
    _, report = hc
    text = report.report()
    assert text.startswith("[[Data]] data: 600 specimens at 10 sizes (10 to 212)")
    assert "[[Preferred]] depinning" in text and "bootstrap-bc, 40 replicates, seed 3" in text
    for name, law in report.laws.items():
        assert f"[[Law {name}]]" in text
        for p in law.params.values():
            assert repr(p)[len("<Parameter "):-1] in text
    assert "L0 = 10  (fixed)" in text
    assert repr(report).startswith("<FitReport data: 600 specimens, 10 sizes; preferred depinning")
    assert "nu_FS" in report.table() and report.table("csv").count("\n") > 3


def test_json_round_trip_is_the_cli_schema(hc):
    _, report = hc
    obj = report.to_json()
    back = sizeeffect.FitReport.from_json(json.loads(json.dumps(obj))).to_json()
    assert back.keys() == obj.keys()
    for key in obj:
        if key == "std":  # rebuilt from (n - 1) s^2 / (n - 1): equal to the last bits
            np.testing.assert_allclose(back[key], obj[key], rtol=1e-14)
        else:
            assert back[key] == obj[key], key
    assert set(obj["laws"]["depinning"]["params"]) == {"sigma_inf", "A", "B", "nu", "L_A", "L_B"}


def test_predict_frame_rows_and_bands(hc):
    _, report = hc
    pred = report.predict([100, 1000], quantiles=(0.05, 0.01, 0.1))
    assert list(pred["law"]) == ["depinning"] * 2 + ["weibull"] * 2 + ["carpinteri"] * 2
    for key in ("mean", "std", "q05", "q01", "q10"):
        assert {f"{key}_lo", f"{key}_hi"} <= set(pred.columns)
        assert (pred[f"{key}_lo"] <= pred[key]).all() and (pred[key] <= pred[f"{key}_hi"]).all()
    dep = pred[pred.law == "depinning"].set_index("size")
    fit = report.laws["depinning"]
    # the depinning law is Gaussian: q05 = mean - 1.6449 std (independent constant)
    assert dep.loc[1000, "q05"] == pytest.approx(dep.loc[1000, "mean"] - 1.6448536 * dep.loc[1000, "std"])
    assert dep.loc[1000, "mean"] == pytest.approx(fit.estimates["sigma_inf"] + fit.estimates["A"] * 1000 ** (-1 / fit.estimates["nu"]))
    assert (pred["q01"] < pred["q05"]).all() and (pred["q05"] < pred["q10"]).all()
    with pytest.raises(InputError, match=r"^sizes must be finite and > 0, got -1"):
        report.predict([-1])
    with pytest.raises(InputError, match=r"^quantiles must be probabilities"):
        report.predict([10], quantiles=[1.5])


def test_plot_returns_the_figure_and_draws_into_a_given_axes(hc):
    _, report = hc
    fig = report.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 6
    own = Figure()
    ax = own.subplots()
    assert report.plot(ax=ax) is own
    assert len(ax.lines) >= len(report.laws) and ax.get_xscale() == "log"


def test_simulate_a_lattice_sample_and_its_result():
    r = sizeeffect.simulate("damage", 8, seed=2, friction_angle=30)
    assert isinstance(r, sizeeffect.SampleResult) and r.model == "damage"
    direct = __import__("sizeeffect.lattice.damage", fromlist=["simulate"]).simulate(8, 2, friction_angle=30)
    assert r.strength == direct.strength and r.scalars["events"] == direct.scalars["events"]
    assert repr(r).startswith(f"<SampleResult damage: strength {r.strength:.6g}, events {r.scalars['events']}")
    summary = r.summary().splitlines()
    assert summary[0] == "damage sample" and summary[1].split() == ["strength", f"{r.strength:.6g}"]
    fig = r.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 3  # curve, damage field, colour bar
    with pytest.raises(InputError, match="frobnicate"):
        sizeeffect.simulate("damage", 8, seed=2, frobnicate=1)
    with pytest.raises(InputError, match="granite"):
        sizeeffect.simulate("granite", 8)
    with pytest.raises(InputError, match=r"^checkpoint is not taken by model 'damage'"):
        sizeeffect.simulate("damage", 8, seed=2, checkpoint="x.h5")


def test_open_store_frame_and_fit_per_group(tmp_path):
    from sizeeffect.campaign import parse_config, run_campaign

    config = parse_config({"model": "campaign_models:weakest_link", "sizes": [4, 8, 16, 32],
                           "samples": 30, "seed": 5, "params": {"dim": 2},
                           "sweep": {"m": [4.0, 8.0]}})
    run_campaign(config, tmp_path / "s", workers=1, progress=False)
    with sizeeffect.open_store(tmp_path / "s") as store:
        frame = store.frame()
        reports = store.fit(laws="weibull")
    assert len(frame) == 2 * 4 * 30 and set(frame["group"]) == {"m=4.0", "m=8.0"}
    assert sorted(reports) == ["m=4.0", "m=8.0"]
    # the weakest of L^2 Weibull(m) links: Weibull with modulus m, scale ~ L^(-2/m)
    for label, rep in reports.items():
        assert isinstance(rep, sizeeffect.FitReport)
        m = rep.laws["weibull"].params["m"]
        assert abs(m.value - float(label[2:])) < 3 * m.stderr, label
    with pytest.raises(Exception):  # closed by the with block
        store.groups()

"""Fits recover known parameters; the comparison recognises the law that made the data."""

import numpy as np
import pandas as pd
import pytest

from sizeeffect.errors import InputError
from sizeeffect.scaling import SizeData, fit_law, fit_laws
from sizeeffect.scaling.synthetic import PAPER_SIZES, TABLE_S1, draw, table_s1_specimens

SIZES = [10, 14, 20, 28, 40, 56, 80, 113, 160, 212]


def _within(result, truth, names):
    for k in names:
        lo, hi = result.ci95[k]
        assert lo <= truth[k] <= hi, f"{k}: {truth[k]} outside [{lo}, {hi}]"


@pytest.fixture(scope="module")
def table_s1_fits():
    df = table_s1_specimens(seed=7)
    out = {}
    for prot in TABLE_S1:
        data = SizeData.from_frame(df[df.protocol == prot], source=prot)
        out[prot] = fit_laws(data, "depinning,weibull", bootstrap=100, seed=1)
    return out


def test_table_s1_parameters_recovered(table_s1_fits):
    """Table S1 specimens (sizes 10-212, 100 per size, 20 at 212) give back nu, sigma_inf,
    L_A and L_B within their 95 % bootstrap intervals.

    Twelve intervals (4 parameters x 3 protocols) are checked at once: with calibrated
    intervals at most 2 misses happen with probability 0.98 (binomial, p = 0.05), so
    the test asserts that, and that no estimate is more than 3 interval half-widths off.
    The calibration itself is measured by validation/scaling_coverage.py."""
    misses = []
    for protocol, rep in table_s1_fits.items():
        p = TABLE_S1[protocol]
        law = rep.laws["depinning"]
        truth = {**p, **law.law.derived([p["sigma_inf"], p["A"], p["B"], p["nu"]])}
        for k in ("nu", "sigma_inf", "L_A", "L_B"):
            lo, hi = law.ci95[k]
            if not lo <= truth[k] <= hi:
                misses.append(f"{protocol} {k}: {truth[k]:.3g} outside [{lo:.3g}, {hi:.3g}]")
            assert abs(law.estimates[k] - truth[k]) < 3 * (hi - lo) / 2, (protocol, k)
    assert len(misses) <= 2, misses


@pytest.mark.parametrize("protocol", ["HC", "LC1", "LC2"])
def test_table_s1_depinning_beats_weakest_link(table_s1_fits, protocol):
    rep = table_s1_fits[protocol]
    assert rep.preferred == "depinning"
    assert rep.delta_aic()["weibull"] > 100


LAW_CASES = [
    ("depinning", {"sigma_inf": 1.5, "A": 3.0, "B": 2.5, "nu": 1.2}, 80),
    ("weibull", {"m": 6.0, "sigma0": 10.0}, 60),
    ("carpinteri", {"f_t": 2.0, "l_ch": 30.0, "cv": 0.08}, 60),
    ("bazant", {"sigma_N0": 5.0, "L0": 40.0, "cv": 0.07}, 60),
    ("hoek-brown", {"sigma_50": 3.0, "cv": 0.1}, 40),
    ("hoek-brown-free", {"sigma_50": 3.0, "k": 0.3, "cv": 0.1}, 60),
]


def test_each_law_recovers_its_parameters():
    """Data drawn from each law give back its parameters within the 95 % bootstrap
    intervals: 17 intervals in all, so at most 3 misses (probability 0.99 when
    calibrated), none beyond 3 half-widths; Wald and bootstrap widths agree."""
    misses = []
    for law, params, n in LAW_CASES:
        df = draw(law, params, SIZES, n, seed=[11, len(law)])
        res = fit_law(law, SizeData.from_frame(df), bootstrap=100, rng=np.random.default_rng(3))
        for k, v in params.items():
            lo, hi = res.ci95[k]
            if not lo <= v <= hi:
                misses.append(f"{law} {k}: {v} outside [{lo:.4g}, {hi:.4g}]")
            assert abs(res.estimates[k] - v) < 3 * (hi - lo) / 2, (law, k)
            assert res.stderr[k] == pytest.approx((hi - lo) / 3.92, rel=0.35), (law, k)
    assert len(misses) <= 3, misses


def test_weakest_link_data_are_recognised():
    """Weibull data: constant CV, m recovered, weibull preferred over depinning."""
    df = draw("weibull", {"m": 12.0, "sigma0": 5.0}, SIZES, 100, seed=5)
    rep = fit_laws(SizeData.from_frame(df), "all")
    cv = rep.data.std / rep.data.mean
    assert np.ptp(cv) / cv.mean() < 0.35
    assert rep.preferred == "weibull"
    m = rep.laws["weibull"]
    assert abs(m.estimates["m"] - 12.0) < 2.5 * m.stderr["m"]
    assert rep.delta_aic()["depinning"] > 2


def test_mle_and_wls_agree_on_depinning_data():
    p = TABLE_S1["HC"]
    data = SizeData.from_frame(draw("depinning", p, PAPER_SIZES, 100, seed=9))
    mle = fit_law("depinning", data, method="mle")
    wls = fit_law("depinning", data, method="wls")
    for k in ("sigma_inf", "nu"):
        assert wls.estimates[k] == pytest.approx(mle.estimates[k], abs=2 * mle.stderr[k])


def test_aggregated_rows_give_the_specimen_fit():
    """Gaussian likelihoods depend on (n, mean, std) only: aggregated input is exact."""
    df = draw("depinning", TABLE_S1["LC1"], SIZES, 50, seed=2)
    g = df.groupby("size")["strength"]
    agg = pd.DataFrame({"size": g.mean().index, "mean": g.mean().values, "std": g.std().values, "n": g.size().values})
    a = fit_law("depinning", SizeData.from_frame(df))
    b = fit_law("depinning", SizeData.from_frame(agg))
    for k in ("sigma_inf", "A", "B", "nu"):
        assert b.estimates[k] == pytest.approx(a.estimates[k], rel=1e-4)
    assert b.loglik == pytest.approx(a.loglik, rel=1e-9)


def test_parameter_at_bound_is_flagged_not_reported_as_fitted():
    """Data with no size effect at all in the scatter push nu to its upper bound."""
    rng = np.random.default_rng(np.random.SeedSequence(4))
    rows = [(L, v) for L in SIZES for v in 2.0 + 0.1 * rng.standard_normal(60)]
    data = SizeData.from_frame(pd.DataFrame(rows, columns=["size", "strength"]))
    res = fit_law("depinning", data)
    assert "nu" in res.at_bound
    assert res.stderr["nu"] is None
    assert any("bound" in n for n in res.notes)


def test_bootstrap_is_reproducible_with_a_seed():
    data = SizeData.from_frame(draw("depinning", TABLE_S1["LC2"], SIZES, 30, seed=1))
    a = fit_laws(data, "depinning", bootstrap=20, seed=42).laws["depinning"]
    b = fit_laws(data, "depinning", bootstrap=20, seed=42).laws["depinning"]
    c = fit_laws(data, "depinning", bootstrap=20, seed=43).laws["depinning"]
    np.testing.assert_array_equal(a.bootstrap, b.bootstrap)
    assert not np.array_equal(a.bootstrap, c.bootstrap)


def test_explicit_law_with_too_few_sizes_is_an_error_but_all_skips_it():
    df = draw("depinning", TABLE_S1["HC"], [10, 20, 40], 20, seed=1)
    data = SizeData.from_frame(df)
    with pytest.raises(InputError, match="needs at least 4 distinct sizes"):
        fit_laws(data, "depinning")
    rep = fit_laws(data, "all")
    assert "depinning" in rep.skipped and "weibull" in rep.laws


def _coverage_study(**kw):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
    from scaling_coverage import study

    out = study("HC", **kw)
    ratio = {k: out["width"]["bc", k] / (2 * 1.96 * out["spread"][k]) for k in out["spread"]}
    return {k: c for (kind, k), c in out["coverage"].items() if kind == "bc"}, ratio


def test_bootstrap_intervals_are_neither_too_narrow_nor_too_wide():
    """20 synthetic HC campaigns (Table S1 parameters, 30 replicates each): every BC
    interval covers the truth in at least 16 of 20 (true coverage 0.95: fewer has
    probability 1.6 %), and its mean width is 2 x 1.96 x the spread of the 20 estimates
    within [0.55, 1.45] (20 trials estimate that spread to about 17 %): an interval too wide
    would over-cover, which a lower bound on coverage alone does not see."""
    cov, ratio = _coverage_study(trials=20, bootstrap=30, seed=5)
    assert all(c >= 0.8 for c in cov.values()), cov
    assert all(0.55 < r < 1.45 for r in ratio.values()), ratio


@pytest.mark.slow
def test_bootstrap_intervals_cover_the_truth_about_95_percent():
    """60 synthetic HC campaigns (Table S1 parameters): each parameter's 95 % BC
    interval covers the truth in at least 85 % of them (the full study, 200 trials,
    gave 91-96 %; with a true coverage of 0.93, fewer than 51/60 has probability < 3 %);
    pooled over the six parameters at most 98.5 % (360 intervals, too wide ones would cover
    nearly all); and each mean width is 2 x 1.96 x the spread of the 60 estimates within
    [0.75, 1.3] (the spread known to about 9 %)."""
    cov, ratio = _coverage_study(trials=60, bootstrap=100, seed=5)
    low = {k: c for k, c in cov.items() if c < 0.85}
    assert not low, low
    assert np.mean(list(cov.values())) <= 0.985, cov
    assert all(0.75 < r < 1.3 for r in ratio.values()), ratio


def test_wls_is_not_captured_by_a_small_size_whose_specimens_agree():
    """Two specimens at the largest size that happen to agree (sample s.d. 1e-4 of the
    mean) must not take the WLS over: its weights come from the law's own scatter, so the
    estimate stays with the MLE, as on the same data without that size's accident."""
    p = TABLE_S1["HC"]
    df = draw("depinning", p, [10, 14, 20, 28, 40, 56], 20, seed=4)
    # the law's mean at L = 113, two specimens 2e-4 apart (the law's scatter there is ~0.04)
    mean_113 = p["sigma_inf"] + p["A"] * 113 ** (-1 / p["nu"])
    extra = pd.DataFrame({"size": [113, 113], "strength": [mean_113 - 1e-4, mean_113 + 1e-4]})
    data = SizeData.from_frame(pd.concat([df, extra], ignore_index=True))
    mle = fit_law("depinning", data, method="mle")
    wls = fit_law("depinning", data, method="wls")
    for k in ("sigma_inf", "nu", "A"):
        assert wls.estimates[k] == pytest.approx(mle.estimates[k], abs=2 * mle.stderr[k]), k
    # and the weights are the law's: the WLS standard error of sigma_inf is of the MLE's order
    assert 0.3 < wls.stderr["sigma_inf"] / mle.stderr["sigma_inf"] < 3

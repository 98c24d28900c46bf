"""Amorphous-plasticity lattice model: mechanics of one event, driving, statistics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sizeeffect.errors import InputError
from sizeeffect.lattice import plasticity as pl
from sizeeffect.lattice.plasticity import analysis as pa
from sizeeffect.lattice.plasticity import loop as core


# --------------------------------------------------------------------- one event
def test_propagator_onsite_minus_one_and_zero_sum():
    g = pl.eshelby_propagator(32)
    assert g[0, 0] == pytest.approx(-1.0, abs=1e-12)
    assert abs(g.sum()) < 1e-10
    # a slip loads the diagonals (bands at +-45 deg) and unloads the axes
    assert g[5, 5] > 0 and g[5, -5] > 0 and g[0, 5] < 0 and g[5, 0] < 0


def test_order2_propagator_is_the_nearest_neighbour_symbol():
    n = 16
    q = 2 * np.pi * np.fft.fftfreq(n)
    a, b = (2 - 2 * np.cos(q))[None, :], (2 - 2 * np.cos(q))[:, None]
    s = a + b
    s[0, 0] = 1
    m = -((a - b) ** 2) / s**2
    m[0, 0] = 0
    g = np.fft.ifft2(m).real
    np.testing.assert_allclose(pl.eshelby_propagator(n, order=2), g / -g[0, 0], atol=1e-14)
    r = pl.run(n, 1, max_strain=2.5, kernel_order=2)
    assert np.abs(r.tau_el - pl.internal_stress(r.eps_p, order=2)).max() < 1e-10


def test_apply_event_adds_shifted_propagator_and_finds_minimum():
    n, d = 24, 0.37
    rng = np.random.default_rng(4)
    x = rng.uniform(0.5, 1.5, (n, n))
    g = pl.eshelby_propagator(n)
    g2 = np.ascontiguousarray(np.concatenate([g, g], axis=1))
    jy, jx = 7, 19
    expected = x - d * np.roll(np.roll(g, jy, axis=0), jx, axis=1)
    k, m = core.apply_event(x, g2, jy * n + jx, d)
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-14)
    assert k == int(np.argmin(expected)) and m == expected.min()


@pytest.mark.parametrize("n", [23, 24])
def test_apply_event_takes_the_first_of_equal_minima(n):
    x = np.ones((n, n))
    x[3, n - 2] = x[3, 5] = x[10, 1] = 0.25  # row-major order: (3, 5) comes first
    g = pl.eshelby_propagator(n)
    g2 = np.ascontiguousarray(np.concatenate([g, g], axis=1))
    assert core.apply_event(x, g2, 0, 0.0) == (3 * n + 5, 0.25)


# --------------------------------------------------------------------- driving
@pytest.fixture(scope="module")
def run32():
    return pl.run(32, 11, max_strain=3.0)


def test_incremental_internal_stress_equals_fft_convolution(run32):
    exact = pl.internal_stress(run32.eps_p)
    assert np.abs(run32.tau_el - exact).max() < 1e-9
    assert abs(run32.tau_el.sum()) < 1e-8  # the propagator sums to zero


def test_stress_drops_equal_elastic_unloading_of_the_increment(run32):
    av, n = run32.avalanches, 32 * 32
    drop = av["stress_start"] - av["stress_end"]
    np.testing.assert_allclose(drop, av["slip"] / n, rtol=0, atol=1e-12)
    # fixed increment: each event slips by exactly 0.1
    np.testing.assert_allclose(av["slip"], 0.1 * av["size"], rtol=1e-12)
    # between avalanches the load rises elastically with slope mu = 1
    reload = av["stress_start"].to_numpy()[1:] - av["stress_end"].to_numpy()[:-1]
    np.testing.assert_allclose(reload, np.diff(av["strain"]), atol=1e-12)
    # tau_ext = mu (eps - <eps_p>) everywhere along the curve and at the end
    np.testing.assert_allclose(av["strain"] - av["plastic_strain"], av["stress_end"], atol=1e-12)
    assert run32.final_strain == 3.0
    assert run32.final_stress == pytest.approx(3.0 - run32.eps_p.mean(), abs=1e-12)
    assert run32.events == av["size"].sum() == round(run32.eps_p.sum() / 0.1)
    assert (run32.eps_p.ravel()[av["site"]] > 0).all()  # every trigger site has slipped


def test_random_increments_keep_drops_consistent():
    r = pl.run(16, 3, max_strain=2.5, increment=0.2, increment_law="exponential")
    av = r.avalanches
    np.testing.assert_allclose(av["stress_start"] - av["stress_end"], av["slip"] / 256, atol=1e-12)
    assert av["slip"].sum() == pytest.approx(r.eps_p.sum(), rel=1e-12)
    assert not np.allclose(av["slip"], 0.2 * av["size"])  # really random


def test_final_state_is_stable_and_thresholds_positive(run32):
    tau = run32.final_stress + run32.tau_el
    assert (tau < run32.tau_c).all()
    assert (run32.tau_c > 0).all()


def test_first_avalanche_starts_at_weakest_threshold():
    p = pl.validate(16)
    tau_c = pl.RandomDraws(p, np.random.default_rng(np.random.SeedSequence(5))).thresholds(256)
    av = pl.run(16, 5, max_strain=1.0).avalanches
    assert av["stress_start"].iloc[0] == pytest.approx(tau_c.min(), abs=1e-14)
    assert av["strain"].iloc[0] == pytest.approx(tau_c.min(), abs=1e-14)
    assert av["site"].iloc[0] == int(np.argmin(tau_c))
    # homogeneous thresholds: elastic up to tau_c = 1
    h = pl.run(16, 5, max_strain=1.5, disorder=0.0).avalanches
    assert h["stress_start"].iloc[0] == pytest.approx(1.0, abs=1e-14)


def test_no_event_below_the_weakest_threshold():
    r = pl.simulate(16, 2, max_strain=0.2)  # thresholds >= 1 - sqrt(3) 0.3 = 0.48
    assert r.scalars["events"] == 0 and r.scalars["avalanches"] == 0
    assert np.all(r.fields["eps_p"] == 0)


def test_chunking_of_draws_and_avalanche_buffer_does_not_change_the_run(monkeypatch):
    ref = pl.run(16, 8, max_strain=3.0)
    from sizeeffect.lattice.plasticity import model

    monkeypatch.setattr(model, "_BATCH", 37)  # fixed increments: the thresholds are one stream
    monkeypatch.setattr(model, "_AVALANCHE_BUFFER", 5)
    small = pl.run(16, 8, max_strain=3.0)
    assert small.avalanches.equals(ref.avalanches)
    np.testing.assert_array_equal(small.eps_p, ref.eps_p)


def test_max_events_stops_at_end_of_avalanche():
    r = pl.run(16, 1, max_events=50)
    assert r.stop == "max_events"
    assert r.events >= 50 and r.events - r.avalanches["size"].iloc[-1] < 50


def test_periodic_extent_is_the_radius_of_gyration_and_ignores_the_boundary():
    n = 64
    ys, xs = np.mgrid[0:5, 0:3]  # a 3 x 5 block: R_g^2 = (3^2 - 1)/12 + (5^2 - 1)/12
    exact = np.sqrt((9 - 1) / 12 + (25 - 1) / 12)

    def extent(x, y):
        t = 2 * np.pi / n
        return core.periodic_extent(np.cos(t * x).sum(), np.sin(t * x).sum(),
                                    np.cos(t * y).sum(), np.sin(t * y).sum(), x.size, n)

    inside = extent(xs.ravel() + 30, ys.ravel() + 20)
    assert inside == pytest.approx(exact, rel=2e-3)  # small against n: the plain R_g
    across = extent((xs.ravel() + 62) % n, (ys.ravel() + 61) % n)  # wraps both edges
    assert across == pytest.approx(inside, rel=1e-12)
    assert core.periodic_extent(1.0, 0.0, 1.0, 0.0, 1, n) == 0.0


def test_avalanche_extent_is_that_of_its_plastic_strain_increment():
    """The extent of avalanche k equals the radius of gyration of the events it adds to eps_p
    (fixed increments: event counts = d eps_p / increment), from two runs that stop at the
    ends of avalanches k - 1 and k."""
    kw = dict(increment_law="fixed", increment=0.1)
    full = pl.run(48, 3, max_events=4000, **kw)
    av = full.avalanches
    k = int(av["size"].iloc[:-1].to_numpy().argmax())  # a large one, not the last
    assert av["size"].iloc[k] > 20
    before = pl.run(48, 3, max_events=int(av["size"].iloc[:k].sum()), **kw)
    after = pl.run(48, 3, max_events=int(av["size"].iloc[:k + 1].sum()), **kw)
    assert len(before.avalanches) == k and len(after.avalanches) == k + 1
    counts = np.rint((after.eps_p - before.eps_p) / 0.1).astype(int)
    y, x = np.nonzero(counts)
    w = counts[y, x]
    t = 2 * np.pi / 48
    ref = core.periodic_extent((w * np.cos(t * x)).sum(), (w * np.sin(t * x)).sum(),
                               (w * np.cos(t * y)).sum(), (w * np.sin(t * y)).sum(), w.sum(), 48)
    assert w.sum() == av["size"].iloc[k]
    assert av["extent"].iloc[k] == pytest.approx(ref, rel=1e-9) and ref > 1.0
    assert (av["extent"][av["size"] == 1] == 0).all()


# --------------------------------------------------------------------- randomness
def test_same_seed_same_result_and_seedsequence():
    a = pl.simulate(24, 9, max_strain=2.0)
    b = pl.simulate(24, 9, max_strain=2.0)
    c = pl.simulate(24, np.random.SeedSequence(9), max_strain=2.0)
    d = pl.simulate(24, 10, max_strain=2.0)
    assert a.scalars == b.scalars == c.scalars
    np.testing.assert_array_equal(a.fields["eps_p"], b.fields["eps_p"])
    assert a.curves.equals(b.curves)
    assert not np.array_equal(a.fields["eps_p"], d.fields["eps_p"])


@pytest.mark.parametrize("dist", pl.DISTRIBUTIONS)
@pytest.mark.parametrize("disorder", [0.1, 0.4])
def test_threshold_distribution_mean_one_and_relative_scatter(dist, disorder):
    p = pl.validate(8, distribution=dist, disorder=disorder)
    t = pl.RandomDraws(p, np.random.default_rng(0)).thresholds(400_000)
    assert (t > 0).all()
    assert t.mean() == pytest.approx(1.0, abs=4 * disorder / np.sqrt(t.size))
    assert t.std() / t.mean() == pytest.approx(disorder, rel=0.01)


def test_increment_laws_have_the_requested_mean():
    for law in pl.INCREMENT_LAWS:
        p = pl.validate(8, increment=0.3, increment_law=law)
        d = pl.RandomDraws(p, np.random.default_rng(1)).increments(200_000)
        assert d.mean() == pytest.approx(0.3, rel=0.01) and (d >= 0).all()


# --------------------------------------------------------------------- input errors
@pytest.mark.parametrize(
    "size, params, word",
    [
        (2, {}, "size"),
        (16.5, {}, "size"),
        (16, {"disorder": -0.1}, "disorder"),
        (16, {"disorder": 0.7}, "disorder"),
        (16, {"disorder": float("nan")}, "disorder"),
        (16, {"distribution": "cauchy"}, "distribution"),
        (16, {"increment": 0}, "increment"),
        (16, {"increment_law": "gamma"}, "increment_law"),
        (16, {"max_strain": -1}, "max_strain"),
        (16, {"max_events": -3}, "max_events"),
        (16, {"strength_definition": "mean"}, "strength_definition"),
        (16, {"flow_window": 0}, "flow_window"),
        (16, {"kernel_order": 3}, "kernel_order"),
        (16, {"friction_angle": 30}, "friction_angle"),
    ],
)
def test_bad_parameters_raise_input_error_naming_them(size, params, word):
    with pytest.raises(InputError, match=word):
        pl.simulate(size, 1, **params)


def test_bad_seed_raises_input_error():
    with pytest.raises(InputError, match="seed"):
        pl.simulate(16, -1)


# --------------------------------------------------------------------- strength
def test_flow_stress_of_a_hand_made_curve():
    import pandas as pd
    # elastic to 1 at strain 1, drop to 0.5, reload to 1 at strain 1.5 (drop to 0.5), then to 2
    av = pd.DataFrame({"strain": [1.0, 1.5], "stress_start": [1.0, 1.0],
                       "stress_end": [0.5, 0.5], "size": [1, 1], "slip": [0.5, 0.5],
                       "plastic_strain": [0.5, 1.0]})
    mean, std = pl.flow_stress(av, 2.0, 0.5)  # window [1, 2]: two ramps 0.5 -> 1
    assert mean == pytest.approx(0.75)
    assert std == pytest.approx(0.5 / np.sqrt(12))


def test_strength_is_peak_shear_stress_or_flow_stress():
    a = pl.simulate(32, 4, max_strain=3.0)
    s = a.scalars
    assert s["strength"] == s["peak_stress"] == a.curves["stress_start"].max()
    assert s["flow_stress"] < s["peak_stress"]
    b = pl.simulate(32, 4, max_strain=3.0, strength_definition="flow")
    assert b.strength == pytest.approx(s["flow_stress"])
    assert a.fields["eps_p"].shape == (32, 32)


# --------------------------------------------------------------------- analysis
def test_band_orientation_of_synthetic_stripes():
    n = 64
    y, x = np.mgrid[0:n, 0:n]
    for angle, field in ((45.0, np.cos(2 * np.pi * (x - y) / 16)),
                         (135.0, np.cos(2 * np.pi * (x + y) / 16))):
        b = pa.band_orientation(field)
        assert abs(b.peak_angle - angle) <= 2.5


def test_power_law_estimators_recover_known_exponent():
    rng = np.random.default_rng(3)
    s = np.arange(1, 200_001, dtype=float)
    p = s**-1.3 * np.exp(-s / 500.0)
    cdf = np.cumsum(p) / p.sum()
    sample = np.searchsorted(cdf, rng.random(20_000)) + 1
    f = pa.fit_power_law_cutoff(sample, s_min=2)
    assert abs(f.tau - 1.3) < 3 * f.tau_err + 0.01 and 250 < f.s_c < 1000
    # the truncated law on a pure power-law sample restricted to [2, 200]
    q = s[:200] ** -1.3
    pure = np.searchsorted(np.cumsum(q) / q.sum(), rng.random(20_000)) + 1
    g = pa.fit_truncated_power_law(pure, s_min=2, s_max=200)
    assert abs(g.tau - 1.3) < 3 * g.tau_err


# --------------------------------------------------------------------- physics
@pytest.fixture(scope="module")
def run128():
    return pl.run(128, 2024)


def test_plastic_strain_localises_in_bands_at_45_degrees(run128):
    b = pa.band_orientation(run128.eps_p)
    assert min(abs(b.peak_angle - 45), abs(b.peak_angle - 135)) <= 5
    assert b.diagonal > 2 * abs(b.axis)  # 2.9-7.4 over seeds 2020-2025


def test_avalanche_exponent_at_L128(run128):
    av = run128.avalanches
    steady = av.loc[av["strain"] > 2.0, "size"].to_numpy()  # past the hardening transient
    f = pa.fit_power_law_cutoff(steady, s_min=2)
    assert 1.1 <= f.tau <= 1.45
    g = pa.fit_truncated_power_law(steady, s_min=2, s_max=128 * 128 // 20)
    assert 1.1 <= g.tau <= 1.45


@pytest.mark.slow
def test_avalanche_exponent_several_samples_L128():
    sizes = [pl.run(128, s).avalanches.query("strain > 2.0")["size"].to_numpy() for s in range(4)]
    f = pa.fit_power_law_cutoff(np.concatenate(sizes), s_min=2)
    assert 1.1 <= f.tau <= 1.45 and f.tau_err < 0.01


# --------------------------------------------------------------------- CLI
def _cli(argv, capsys):
    from sizeeffect.cli import main
    with pytest.raises(SystemExit) as e:
        main(["lattice", "plasticity", *argv])
    out = capsys.readouterr()
    return e.value.code, out.out, out.err


def test_cli_json_fields_and_plot(tmp_path, capsys):
    j, f, p, a = (tmp_path / n for n in ("r.json", "f.npz", "p.png", "a.csv"))
    code, _, err = _cli(["--size", "16", "--seed", "3", "--max-strain", "2", "--json", str(j),
                         "--fields", str(f), "--plot", str(p), "--avalanches", str(a)], capsys)
    assert code == 0, err
    data = json.loads(j.read_text())
    ref = pl.simulate(16, 3, max_strain=2.0)
    assert data["strength"] == ref.strength and data["events"] == ref.scalars["events"]
    np.testing.assert_array_equal(np.load(f)["eps_p"], ref.fields["eps_p"])
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import pandas as pd
    cat = pd.read_csv(a)
    assert len(cat) == data["avalanches"] and cat["size"].sum() == data["events"]
    np.testing.assert_allclose(cat["stress_start"], ref.curves["stress_start"], rtol=1e-12)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.csv", "f.npz", "p.png", "r.json"]


@pytest.mark.parametrize("argv, word", [
    (["--size", "0", "--seed", "1"], "size"),
    (["--size", "16", "--seed", "1", "--disorder", "-1"], "disorder"),
    (["--size", "16", "--seed", "-2"], "seed"),
    (["--size", "16", "--seed", "1", "--fields", "out.txt"], "--fields"),
])
def test_cli_bad_values_one_error_line_nothing_written(argv, word, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli([*argv, "--json", "r.json"], capsys)
    assert code == 2
    assert err.startswith("error:") and word in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []

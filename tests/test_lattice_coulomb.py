"""Coulomb-plasticity lattice model (the SI's granular medium): propagator, homogeneous limit,
the plasticity limit phi = 0, band orientation, size effect, command line and registry."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import sizeeffect
from sizeeffect.campaign.models import load_model
from sizeeffect.cli import main
from sizeeffect.errors import InputError
from sizeeffect.lattice import coulomb as co
from sizeeffect.lattice import plasticity as pl
from sizeeffect.lattice.orientation import band_angle
from sizeeffect.lattice.propagators import biaxial_trace_multiplier, real_space


def _unstable_mode_angle(phi):
    """Band angle from the axial direction of the most self-loading slip mode: the maximum of
    -cos 2t (cos 2t - sin phi) at cos 2t = sin(phi)/2."""
    return math.degrees(0.5 * math.acos(math.sin(math.radians(phi)) / 2))


# ------------------------------------------------------------------------ propagators
def test_trace_kernel_far_field_is_the_airy_solution():
    L = 128
    t = real_space(biaxial_trace_multiplier(L))
    g = pl.eshelby_propagator(L)
    assert abs(t[0, 0]) < 1e-12 and abs(t.sum()) < 1e-9
    # deviator -(c/pi) cos 4theta / r^2 and trace -(c/pi) cos 2theta / r^2, the same c:
    # on the x axis both are -(c/pi)/r^2, on the y axis the trace changes sign
    r = 10
    assert t[0, r] == pytest.approx(g[0, r], rel=0.03)
    assert t[r, 0] == pytest.approx(-g[r, 0], rel=0.03)
    assert t[0, r] < 0  # compressive where the slip extends the cell (x)


def test_coulomb_propagator_onsite_and_phi_zero():
    k = co.coulomb_propagator(32, 30.0)
    assert k[0, 0] == pytest.approx(-1.0, abs=1e-12) and abs(k.sum()) < 1e-10
    np.testing.assert_array_equal(co.coulomb_propagator(32, 0.0), pl.eshelby_propagator(32))
    eps = np.random.default_rng(0).random((16, 16))
    direct = np.zeros_like(eps)
    k16 = co.coulomb_propagator(16, 30.0)
    for j in range(16 * 16):
        iy, ix = divmod(j, 16)
        direct += eps[iy, ix] * np.roll(k16, (iy, ix), axis=(0, 1))
    np.testing.assert_allclose(co.internal_coulomb_stress(eps, 30.0), direct, atol=1e-12)


# ---------------------------------------------------------------------- limits
@pytest.mark.parametrize("control", ["strain", "stress"])
@pytest.mark.parametrize("phi", [0.0, 30.0, 40.0])
def test_homogeneous_limit_is_the_coulomb_strength(phi, control):
    s, c = math.sin(math.radians(phi)), math.cos(math.radians(phi))
    ucs = 2 * c / (1 - s)
    r = co.simulate(16, 0, disorder=0, friction_angle=phi, control=control, max_strain=12)
    assert r.strength == pytest.approx(ucs, rel=1e-12)
    rc = co.simulate(16, 0, disorder=0, friction_angle=phi, confinement=0.5, control=control,
                     max_strain=12)
    assert rc.strength == pytest.approx(ucs + 0.5 * (1 + s) / (1 - s), rel=1e-12)
    assert rc.scalars["homogeneous_strength"] == pytest.approx(rc.strength, rel=1e-12)


def test_phi_zero_is_the_plasticity_model_at_twice_the_stress():
    """phi = 0, p = 0: threshold 2 tau_C, kernel G, drive s = eps - <eps_p>: the plasticity model
    with every stress and strain doubled (exact in floating point: a factor 2)."""
    p = pl.simulate(16, 5, max_strain=2.0)
    c = co.simulate(16, 5, friction_angle=0.0, increment=0.2, max_strain=4.0,
                    failure_size=10**9)
    assert c.strength == 2 * p.scalars["peak_stress"]
    assert c.scalars["events"] == p.scalars["events"]
    np.testing.assert_array_equal(c.fields["eps_p"], 2 * p.fields["eps_p"])


def test_quenched_cohesion_is_weaker_and_stops_by_failure():
    ren = co.simulate(32, 1)
    que = co.simulate(32, 1, renewal=False)
    hom = ren.scalars["homogeneous_strength"]
    # renewal hardens above the intact value (as plasticity flows above <tau_c>); quenched
    # weak cells fail first, below it
    assert que.strength < hom < ren.strength
    assert ren.scalars["failed"] and que.scalars["failed"]
    assert ren.scalars["max_avalanche"] == 32 * 32


def test_bad_parameters_name_the_culprit():
    with pytest.raises(InputError, match="friction_angle"):
        co.simulate(16, 0, friction_angle=90)
    with pytest.raises(InputError, match="disorder"):
        co.simulate(16, 0, disorder=0.7)
    with pytest.raises(InputError, match="unknown coulomb parameter"):
        co.simulate(16, 0, damage_step=0.1)


# ------------------------------------------------------------------ band orientation
def test_band_tilts_with_friction_to_the_self_loading_mode():
    a0 = band_angle([co.simulate(64, s, friction_angle=0.0, max_strain=3.0).fields["eps_p"]
                     for s in range(2)])
    a30 = band_angle([co.simulate(64, s, control="stress").fields["eps_p"] for s in range(2)])
    assert a0 == pytest.approx(45.0, abs=2.0)
    assert a30 == pytest.approx(_unstable_mode_angle(30.0), abs=1.5)
    assert a30 > 45 - 30 / 2 + 5  # not the Mohr-Coulomb plane


@pytest.mark.slow
@pytest.mark.parametrize("phi", [30.0, 45.0])
def test_band_orientation_study_L128(phi):
    """The study of docs/VALIDATION.md: 4 seeds at L = 128 (37.75 deg at 30, 33.15 at 45)."""
    a = band_angle([co.simulate(128, s, friction_angle=phi, control="stress").fields["eps_p"]
                    for s in range(4)])
    assert a == pytest.approx(_unstable_mode_angle(phi), abs=2.0)
    assert a > 45 - phi / 2 + 5


# ------------------------------------------------------------------------ size effect
def test_size_effect_mean_falls_and_scatter_shrinks():
    stats = []
    for L in (16, 32, 64):
        st = np.array([co.simulate(L, s, control="stress").strength for s in range(24)])
        stats.append((st.mean(), st.std(ddof=1)))
    (m16, s16), (m32, s32), (m64, s64) = stats
    assert m16 > m32 > m64
    assert s16 > 1.4 * s32 and s32 > 1.2 * s64


# ---------------------------------------------------------------- CLI, API, campaign
def test_cli_writes_json_fields_plot_and_table(tmp_path, capsys):
    out = tmp_path / "c.json"
    with pytest.raises(SystemExit) as e:
        main(["lattice", "coulomb", "--size", "16", "--seed", "3", "--disorder", "0",
              "--confinement", "1", "--json", str(out), "--fields", str(tmp_path / "f.npz"),
              "--plot", str(tmp_path / "p.png"), "--avalanches", str(tmp_path / "a.csv")])
    assert e.value.code == 0
    s = json.loads(out.read_text())
    assert s["strength"] == pytest.approx(2 * math.sqrt(3) + 3.0, rel=1e-12)
    assert np.load(tmp_path / "f.npz")["eps_p"].shape == (16, 16)
    assert (tmp_path / "p.png").stat().st_size > 1000 and (tmp_path / "a.csv").exists()
    capsys.readouterr()
    bad = tmp_path / "never.json"
    with pytest.raises(SystemExit) as e:
        main(["lattice", "coulomb", "--size", "16", "--disorder", "0.7", "--json", str(bad)])
    err = capsys.readouterr().err
    assert e.value.code != 0 and not bad.exists()
    assert "disorder" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_registered_for_campaigns_and_python():
    m = load_model("coulomb")
    assert m.defaults == co.DEFAULTS
    assert m.validate(16, friction_angle=20).friction_angle == 20
    r = sizeeffect.simulate("coulomb", 16, seed=1, disorder=0)
    assert r.model == "coulomb" and r.strength == pytest.approx(2 * math.sqrt(3), rel=1e-12)


# ------------------------------------------------------------- approach to threshold
def test_below_threshold_the_sample_arrests_with_more_slip_closer_to_it():
    full = co.simulate(32, 4, control="stress")
    sc = full.strength
    runs = {eps: co.simulate(32, 4, control="stress", max_stress=sc * (1 - eps))
            for eps in (0.3, 0.1, 0.01)}
    for eps, r in runs.items():
        assert r.scalars["stop"] == "max_stress" and not r.scalars["failed"]
        assert r.scalars["final_stress"] == pytest.approx(sc * (1 - eps), rel=1e-12)
        assert r.scalars["events"] < full.scalars["events"]
    slip = [runs[e].scalars["mean_plastic_strain"] for e in (0.3, 0.1, 0.01)]
    biggest = [runs[e].scalars["max_avalanche"] for e in (0.3, 0.1, 0.01)]
    assert slip[0] < slip[1] < slip[2] and biggest[0] < biggest[1] < biggest[2]
    # above the sample's failure stress the cap changes nothing
    over = co.simulate(32, 4, control="stress", max_stress=sc * 1.01)
    assert over.strength == sc and over.scalars["failed"]


def test_threshold_study_collapse_recovers_known_exponents():
    """validation/coulomb_threshold.py's collapse S* = L^d_f g(eps L^(1/nu)) recovers the
    exponents of synthetic cutoffs built with nu = 1.3, d_f = 1.6 (g(x) = x^-1.2 (1 + x)^-0.5,
    5 % noise), and the avalanche-extent estimator gives the radius of gyration weighted by
    size."""
    import sys
    from pathlib import Path

    import pandas as pd

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
    from coulomb_threshold import collapse_exponents, xi_per_bin

    rng = np.random.default_rng(3)
    rows = []
    for L in (32, 64, 128, 256):
        for eps in np.geomspace(0.002, 0.5, 8):
            x = eps * L ** (1 / 1.3)
            s = L ** 1.6 * x ** -1.2 * (1 + x) ** -0.5 * np.exp(0.05 * rng.standard_normal())
            rows.append(dict(L=L, eps=eps, avalanches=100, size_cutoff=s))
    nu, d_f, _ = collapse_exponents(pd.DataFrame(rows))
    assert nu == pytest.approx(1.3, rel=0.08) and d_f == pytest.approx(1.6, rel=0.05)
    av = pd.DataFrame(dict(eps=[0.2, 0.25, 0.02], size=[1, 3, 2], extent=[0.0, 2.0, 5.0]))
    c, xi, count, largest, cutoff = xi_per_bin(av, edges=np.array([0.01, 0.1, 1.0]))
    assert list(count) == [1, 2] and xi[1] == pytest.approx(np.sqrt(3 * 4 / 4))
    assert xi[0] == 5.0 and cutoff[1] == pytest.approx((1 + 9) / 4) and largest[1] == 2.0

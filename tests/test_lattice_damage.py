"""Compressive-damage model: effective matrix, S5/S8 stresses, Coulomb strength, driving, CLI."""

import json
import math

import numpy as np
import pytest

from sizeeffect.errors import InputError
from sizeeffect.lattice import effective_modulus
from sizeeffect.lattice.damage import DamageModel, homogeneous_strength, simulate
from sizeeffect.lattice.damage.fields import (InternalStress, f_coefficient, g_coefficient,
                                              kappa_of)
from sizeeffect.lattice.elasticity import ElasticitySolver, circular_inclusion_field


# -- effective matrix ---------------------------------------------------------------------------

def test_effective_modulus_check_value_and_uniform():
    """D uniform on [0, 0.6], nu = 1/4: E_bar/E0 = 0.670340 in plane strain (kappa = 3 - 4 nu;
    plane stress, kappa = (3 - nu)/(1 + nu), would give 0.669381: the tolerance tells them
    apart), also the root of the continuous condition int (D_bar - D)/(1 - D_bar + kappa (1 - D))
    dD = 0 solved here by quadrature."""
    from scipy import integrate, optimize

    D = (np.arange(200_000) + 0.5) / 200_000 * 0.6  # uniform on [0, 0.6] (midpoints)
    assert effective_modulus(D, 0.25) == pytest.approx(0.670340, abs=1e-6)
    cond = lambda db: integrate.quad(lambda d: (db - d) / (1 - db + 2.0 * (1 - d)), 0, 0.6,
                                     epsabs=1e-14, epsrel=1e-14)[0]
    assert effective_modulus(D, 0.25) == pytest.approx(1 - optimize.brentq(cond, 0, 0.6, xtol=1e-15),
                                                       abs=1e-9)
    rng = np.random.default_rng(np.random.SeedSequence(5))
    # 400 000 random draws: a sampling error of about 2e-4 on E_bar
    assert effective_modulus(rng.uniform(0, 0.6, 400_000), 0.25) == pytest.approx(0.670340, abs=1e-3)
    for d in (0.0, 0.3, 0.9):
        assert effective_modulus(np.full((8, 8), d), 0.3) == pytest.approx(1 - d, abs=1e-12)
    # self-consistency: <f(D^fluc)> = 0
    Db = 1 - effective_modulus(D, 0.25)
    assert np.mean(f_coefficient((D - Db) / (1 - Db), kappa_of(0.25))) == pytest.approx(0, abs=1e-10)
    # between the Reuss and Voigt bounds of the modulus
    assert 1 / np.mean(1 / (1 - D)) < effective_modulus(D, 0.25) < np.mean(1 - D)
    with pytest.raises(InputError):
        effective_modulus([0.2, 1.0])


def test_coefficients_verified_vs_si():
    k = kappa_of(0.25)
    D = np.array([0.0, 0.1, 0.5])
    assert np.allclose(f_coefficient(D, k), -2 * D / (1 + k * (1 - D)))
    gv = g_coefficient(D, k)
    assert np.allclose(gv, -D / (1 + 2 * (1 - D) / (k - 1)))
    assert np.allclose(g_coefficient(D, k, "si"), -0.5 * gv)


# -- S5: one inhomogeneity ----------------------------------------------------------------------

def _grid(L, centred=False):
    x = np.arange(L) - L // 2 if centred else np.fft.fftfreq(L, 1 / L)
    X, Y = np.meshgrid(x, x)
    return X, Y


def test_exact_solver_confirms_verified_g_not_si():
    """Remote pressure on a soft disk: sxx - syy = g (sx + sy) R^2 cos 2theta / r^2 with the
    verified g; the SI's printed coefficient has the opposite sign and half the size."""
    L, R0, D, nu = 256, 8, 0.3, 0.25
    X, Y = _grid(L, centred=True)
    inside = X**2 + Y**2 <= R0**2
    R2 = inside.sum() / np.pi
    sol = ElasticitySolver(L, nu).solve(np.where(inside, 1 - D, 1.0), (-1.0, -1.0, 0.0))
    r2 = X**2 + Y**2
    w = (r2 >= (3 * R0) ** 2) & (r2 <= (6 * R0) ** 2)
    pattern = (-2.0) * R2 * (X**2 - Y**2) / np.maximum(r2, 1) ** 2  # (sx + sy) R^2 cos 2theta / r^2
    A = np.vstack([pattern[w], np.ones(w.sum())]).T
    g_fit = np.linalg.lstsq(A, (sol.sxx - sol.syy)[w], rcond=None)[0][0]
    k = kappa_of(nu)
    assert g_fit == pytest.approx(g_coefficient(D, k), rel=0.03)
    assert g_coefficient(D, k, "si") * g_fit < 0


def test_single_damaged_cell_radiates_s5_far_field():
    L, nu, D = 128, 0.25, 0.02
    Dm = np.zeros((L, L))
    Dm[0, 0] = D
    X, Y = _grid(L)
    R = np.hypot(X, Y)
    w = (R >= 4) & (R <= 12)
    for sx, sy in [(-0.3, -1.0), (1.0, -1.0), (-1.0, -1.0)]:
        sup = InternalStress(L, nu).stress(Dm, sx, sy)
        an = circular_inclusion_field(X, Y, 1 / np.sqrt(np.pi), D, nu, sx, sy)
        an = (an[0] - sx, an[1] - sy, an[2])
        for comb in (lambda a: a[0] - a[1], lambda a: a[2], lambda a: a[0] + a[1]):
            u, v = comb(sup), comb(an)
            if np.abs(v[w]).max() < 1e-12:  # trace radiates nothing under pure pressure
                # (only the matrix's own tiny contrast D^fluc = -D_bar/(1-D_bar) ~ 1e-6 shows)
                assert np.abs(u[w]).max() < 1e-5
                continue
            assert np.linalg.norm((u - v)[w]) / np.linalg.norm(v[w]) < 0.05
    # the on-site (Eshelby interior) term of a soft cell under uniaxial compression
    sup = InternalStress(L, nu).stress(Dm, 0.0, -1.0)
    k = kappa_of(nu)
    assert (sup[0] - sup[1])[0, 0] == pytest.approx(0.5 * f_coefficient(D, k) * 1.0, rel=1e-2)


# -- strength of a homogeneous material ---------------------------------------------------------

@pytest.mark.parametrize("phi", [0.0, 15.0, 30.0, 45.0])
@pytest.mark.parametrize("p", [0.0, 0.7])
def test_homogeneous_fails_at_coulomb_strength(phi, p):
    s, c = math.sin(math.radians(phi)), math.cos(math.radians(phi))
    ucs = 2 * 1.3 * c / (1 - s)
    expected = ucs + p * (1 + s) / (1 - s)
    assert homogeneous_strength(1.3, phi, p) == pytest.approx(expected)
    r = simulate(16, 0, disorder=0.0, cohesion=1.3, friction_angle=phi, confinement=p)
    assert r.scalars["failed"] and r.scalars["stop_reason"] == "failure"
    assert r.strength * 1.3 == pytest.approx(expected, rel=1e-10)
    assert r.scalars["peak_deviator"] == pytest.approx(r.strength - p / 1.3)


@pytest.mark.parametrize("kw", [dict(criterion="exact"), dict(stress="exact"),
                                dict(criterion="exact", stress="exact", confinement=0.5),
                                dict(self_stress="none"), dict(coefficients="si"),
                                dict(control="strain"), dict(control="strain", confinement=1.0)])
def test_homogeneous_strength_all_modes(kw):
    r = simulate(8, 0, disorder=0.0, **kw)
    assert r.strength == pytest.approx(homogeneous_strength(1.0, 30.0, kw.get("confinement", 0.0)),
                                       rel=1e-8)


# -- driving ------------------------------------------------------------------------------------

def test_deterministic_and_seed_dependent():
    a = simulate(16, 7, disorder=0.3)
    b = simulate(16, np.random.SeedSequence(7), disorder=0.3)
    c = simulate(16, 8, disorder=0.3)
    assert a.scalars["strength"] == b.scalars["strength"]
    assert np.array_equal(a.fields["damage"], b.fields["damage"])
    assert a.scalars["strength"] != c.scalars["strength"]
    assert a.fields["damage"].shape == (16, 16)
    cv = a.curves
    assert list(cv.columns[:4]) == ["event", "avalanche", "site", "load"]
    assert cv["load"].is_monotonic_increasing  # stress control: the load never falls
    assert a.scalars["events"] == len(cv)


def test_strain_control_load_falls_during_avalanches():
    r = simulate(16, 2, disorder=0.3, control="strain")
    c = r.curves
    assert (c["stress_after"] < c["load"]).all()  # E_bar falls at every event
    assert r.strength == pytest.approx(c["load"].max())
    assert r.scalars["stop_reason"] in ("stop_dbar", "softened", "failure")


def test_fast_path_matches_general_path_and_incremental_fields_are_exact():
    rng = np.random.default_rng(np.random.SeedSequence(11))
    kw = dict(disorder=0.3, confinement=0.4, friction_angle=20.0)
    fast = DamageModel(16, 1, refresh_tol=1.0, **kw)  # no refresh: incremental updates only
    gen = DamageModel(16, 1, criterion="exact", **kw)
    D = rng.uniform(0, 0.5, (16, 16))
    for m in (fast, gen):
        m.log_modulus[:] = np.log1p(-D)
        m._refresh()
    a = gen._coefficients()
    from sizeeffect.lattice.damage.search import scan_affine
    stable_seen = False
    for load in (0.45, 0.6, 1.0, 2.5):
        r1 = fast.scan(load)
        r2 = scan_affine(*a, gen.active.ravel(), load, False)
        assert r1[0] == r2[0] and r1[1] == pytest.approx(r2[1])
        if r1[1] <= 0:  # no unstable site: the next trigger is searched
            stable_seen = True
            assert r1[2] == r2[2] and r1[3] == pytest.approx(r2[3])
    assert stable_seen
    # incremental O(N) updates reproduce the FFT fields (same reference D_bar)
    for i in rng.integers(0, 256, 40):
        pend = fast.damage_site(i)
        fast.scan(2.0, pend)
    X, Y = (fast.fields[k].copy() for k in "XY")
    from sizeeffect.lattice.propagators import convolve
    _, Ff, Fg = fast.internal.source_fields(fast.D, -np.expm1(fast.log_ebar_ref))
    m = fast.internal.multipliers
    sx, sy = fast._self_terms()  # on-site Eshelby parts
    assert np.allclose(X, convolve(Ff, m["B4"] + fast.sinphi * m["A2"]) + sx, atol=1e-12)
    assert np.allclose(Y, convolve(Fg, m["B2"]) + sy, atol=1e-12)


def test_exact_criterion_trigger_load_is_a_root():
    """At the returned trigger load, the eigenvalue Coulomb function of the site is zero."""
    m = DamageModel(16, 4, disorder=0.3, criterion="exact", confinement=0.6)
    rng = np.random.default_rng(np.random.SeedSequence(2))
    m.log_modulus[:] = np.log1p(-rng.uniform(0, 0.4, (16, 16)))
    m._refresh()
    imax, fmax, imin, tmin = m.scan(0.6)
    assert fmax < 0 and np.isfinite(tmin)
    sx, sy = -0.6, -tmin
    exx, eyy, exy = m.internal.stress(m.D, sx, sy, m.dbar)
    iy, ix = divmod(imin, 16)
    txx, tyy, txy = sx + exx[iy, ix], sy + eyy[iy, ix], exy[iy, ix]
    d = math.hypot(txx - tyy, 2 * txy)
    F = d + (txx + tyy) * m.sinphi - 2 * m.cosphi * m.tau[iy, ix]
    assert F == pytest.approx(0.0, abs=1e-9)


def test_bad_parameters_name_themselves():
    with pytest.raises(InputError, match="frobnicate"):
        simulate(8, 0, frobnicate=1)
    with pytest.raises(InputError, match="damage_step"):
        simulate(8, 0, damage_step=0.0)
    with pytest.raises(InputError, match="friction_angle"):
        simulate(8, 0, friction_angle=90)
    with pytest.raises(InputError, match="control"):
        simulate(8, 0, control="displacement")
    with pytest.raises(InputError, match="disorder"):
        simulate(8, 0, disorder=0.7)  # uniform cohesions would go negative
    with pytest.raises(InputError, match="size"):
        simulate(2, 0)
    with pytest.raises(InputError, match="seed"):
        simulate(8, -1)


@pytest.mark.parametrize("dist", ["normal", "weibull"])
def test_cohesion_distributions_have_requested_scatter(dist):
    m = DamageModel(64, 3, disorder=0.25, distribution=dist)
    t = m.tau.ravel()
    assert t.min() > 0
    assert t.mean() == pytest.approx(1.0, abs=0.02)
    assert t.std() / t.mean() == pytest.approx(0.25, abs=0.02)


# -- CLI ----------------------------------------------------------------------------------------

def test_cli_outputs_and_errors(tmp_path):
    from sizeeffect.cli import main

    js, npz, png = tmp_path / "o.json", tmp_path / "f.npz", tmp_path / "p.png"
    with pytest.raises(SystemExit) as e:
        main(["lattice", "damage", "--size", "8", "--seed", "1", "--json", str(js),
              "--fields", str(npz), "--plot", str(png), "--friction-angle", "20"])
    assert e.value.code == 0
    d = json.loads(js.read_text())
    assert {"strength", "peak_deviator", "events", "avalanches"} <= set(d)
    assert np.load(npz)["damage"].shape == (8, 8)
    assert png.stat().st_size > 1000
    bad = tmp_path / "never.json"
    with pytest.raises(SystemExit) as e:
        main(["lattice", "damage", "--size", "8", "--damage-step", "1.5", "--json", str(bad)])
    assert e.value.code == 2 and not bad.exists()


@pytest.mark.parametrize("kw", [dict(), dict(control="strain", confinement=0.3),
                                dict(renewal=False, friction_angle=10.0, snapshot_every=97),
                                dict(coefficients="si", self_stress="none", refresh_tol=1e-4)])
def test_numba_loop_reproduces_python_loop(kw):
    a = simulate(16, 5, engine="numba", **kw)
    b = simulate(16, 5, engine="python", **kw)
    for k in ("strength", "events", "avalanches", "max_avalanche", "stop_reason", "dbar_final",
              "refreshes"):
        assert a.scalars[k] == b.scalars[k], k
    assert np.array_equal(a.curves.to_numpy(), b.curves.to_numpy())
    for k in a.fields:
        assert np.array_equal(a.fields[k], b.fields[k]), k


def test_pixel_kernels_make_superposition_exact_to_first_order():
    """kernels='pixel' (exact first-order response of a square cell, incl. the trace radiated
    under pressure that S8 lacks): one weak cell to 1e-3, a random weak field (D <= 0.05) to 2 %."""
    from sizeeffect.lattice.elasticity import CellSolver

    L, nu = 32, 0.25
    cs = CellSolver(L, nu, 2)
    ist = InternalStress(L, nu, kernels="pixel", self_stress="lattice")
    point = InternalStress(L, nu)
    Dm = np.zeros((L, L))
    Dm[5, 7] = 0.01
    for sx, sy in [(0.0, -1.0), (-1.0, -1.0)]:
        a = ist.stress(Dm, sx, sy)
        ex = cs.solve(1 - Dm, (sx, sy, 0.0), tol=1e-12)
        for u, v in zip(a, (ex[0] - sx, ex[1] - sy, ex[2])):
            assert np.linalg.norm(u - v) / np.linalg.norm(v) < 2e-3
    rng = np.random.default_rng(np.random.SeedSequence(9))
    Dm = rng.uniform(0, 0.05, (L, L))
    ex = cs.solve(1 - Dm, (0.0, -1.0, 0.0), tol=1e-11)
    s = 0.5  # sin 30 deg: sigma_s^el = deviator + trace sin(phi)
    b = (ex[0] - ex[1] - 1.0) + (ex[0] + ex[1] + 1.0) * s
    errs = []
    for m in (ist, point):
        a = m.stress(Dm, 0.0, -1.0)
        errs.append(np.linalg.norm((a[0] - a[1]) + (a[0] + a[1]) * s - b) / np.linalg.norm(b))
    assert errs[0] < 0.02 < 0.2 < errs[1]  # the point kernels' near field is ~28 % off


def test_pixel_kernels_paths_agree():
    kw = dict(kernels="pixel", self_stress="lattice", confinement=0.3, disorder=0.3)
    a = simulate(12, 2, engine="numba", **kw)
    b = simulate(12, 2, engine="python", **kw)
    assert a.scalars["strength"] == b.scalars["strength"]
    assert a.scalars["events"] == b.scalars["events"]
    fast = DamageModel(12, 1, **kw)
    gen = DamageModel(12, 1, criterion="exact", **kw)
    D = np.random.default_rng(np.random.SeedSequence(4)).uniform(0, 0.4, (12, 12))
    for m in (fast, gen):
        m.log_modulus[:] = np.log1p(-D)
        m._refresh()
    from sizeeffect.lattice.damage.search import scan_affine
    for load in (0.5, 1.0, 2.0):
        r1 = fast.scan(load)
        r2 = scan_affine(*gen._coefficients(), gen.active.ravel(), load, False)
        assert r1[0] == r2[0] and r1[1] == pytest.approx(r2[1])


# -- the unbounded state: no inert cap ----------------------------------------------------------

def test_uniform_shift_of_the_log_modulus_changes_nothing():
    """E = E0 (1 - d0)^n enters only through E_i/E_bar: shifting every n by the same amount gives
    the same internal stress, the same next event and (stress control) the same whole run."""
    rng = np.random.default_rng(np.random.SeedSequence(21))
    n = rng.integers(0, 60, (16, 16)).astype(float)  # event counts, beyond any D <= 0.99 cap
    models = []
    for shift in (0.0, 250.0):  # 250 more events everywhere: E/E0 ~ 4e-12
        m = DamageModel(16, 3, disorder=0.3, friction_angle=30.0, confinement=0.2)
        m.log_modulus[:] = (n + shift) * m.log_step
        m._refresh()
        models.append(m)
    a, b = models
    assert b.log_ebar - a.log_ebar == pytest.approx(250.0 * a.log_step, rel=1e-12)
    for k in "XY":
        assert np.allclose(a.fields[k], b.fields[k], rtol=0, atol=1e-12)
    for load in (0.5, 1.5, 3.0):
        ra, rb = a.scan(load), b.scan(load)
        assert ra[0] == rb[0] and ra[2] == rb[2]
        assert ra[1] == pytest.approx(rb[1], abs=1e-12)
        assert ra[3] == pytest.approx(rb[3], rel=1e-12)
    # the whole run from a uniformly pre-damaged lattice
    ra, rb = a.run(), b.run()
    assert ra.scalars["events"] == rb.scalars["events"] > 0
    assert np.array_equal(ra.curves["site"], rb.curves["site"])
    assert np.allclose(ra.curves["load"], rb.curves["load"], rtol=1e-9)
    assert ra.strength == pytest.approx(rb.strength, rel=1e-9)


def _nth_event_of_its_cell(sites):
    """For each event of a catalogue, the number of events its cell has had (1 for the first)."""
    seen, out = {}, np.empty(len(sites), dtype=int)
    for j, i in enumerate(sites):
        seen[i] = out[j] = seen.get(i, 0) + 1
    return out


@pytest.mark.parametrize("seed", [1, 4, 5])
def test_default_is_uncapped_and_equals_a_cap_of_one_minus_1e12_event_for_event(seed):
    """No cell is frozen by default.  A cap of 1 - 1e-12 (262 events at d0 = 0.1) gives the same
    run event for event until a cell would take its 263rd event -- which happens only inside
    the final, runaway avalanche (one cell takes almost all of its N events) -- and the same
    strength.  The old cap 0.99 (44 events) binds earlier: at L = 64, phi = 45, disorder 0.2 it
    stops the runaway of seeds 4 and 5 and raises their strength."""
    kw = dict(disorder=0.2, friction_angle=45.0)
    m = DamageModel(64, seed, **kw)
    free = m.run()
    assert m.active.all()
    capped = simulate(64, seed, damage_cap=1 - 1e-12, **kw)
    sites = free.curves["site"].to_numpy()
    blocked = int(np.argmax(_nth_event_of_its_cell(sites) > 262))
    assert blocked > 0
    final = free.curves["avalanche"].to_numpy() == free.curves["avalanche"].iloc[-1]
    assert final[blocked]  # inside the last avalanche
    assert np.array_equal(free.curves.to_numpy()[:blocked], capped.curves.to_numpy()[:blocked])
    for k in ("strength", "events", "avalanches", "stop_reason"):
        assert free.scalars[k] == capped.scalars[k], k
    assert np.bincount(sites[final]).max() > 0.9 * final.sum()  # one cell runs away
    old = simulate(64, seed, damage_cap=0.99, **kw)
    if seed == 1:
        assert old.strength == free.strength
    else:
        assert old.strength > free.strength + 0.1


def test_cap_freezes_cells_at_the_cap():
    r = simulate(32, 2, disorder=0.2, friction_angle=45.0, damage_cap=0.5)
    assert r.fields["damage"].max() == pytest.approx(0.5, abs=1e-12)
    with pytest.raises(InputError, match="damage_cap"):
        simulate(8, 0, damage_cap=1.5)


def test_the_capped_campaign_store_refuses_samples_of_the_uncapped_model(tmp_path):
    """results/damage_fss.store was made with the cap 0.99: continuing it with today's default
    would mix two models, so it is refused (and stays readable)."""
    import shutil
    from pathlib import Path

    from sizeeffect.campaign.config import load_config
    from sizeeffect.campaign.report import export_frame
    from sizeeffect.campaign.store import Store

    results = Path(__file__).resolve().parents[1] / "results"
    shutil.copytree(results / "damage_fss.store", tmp_path / "st")
    with pytest.raises(InputError, match="default damage_cap was 0.99 when its samples were made "
                                         "and is 1 now"):
        Store.for_run(tmp_path / "st", load_config(results / "damage_fss.toml"))
    assert len(export_frame(tmp_path / "st")) == 2810  # 4 groups at L = 16-256, 2 to L = 128 + 5


def test_damage_params_frozen_validated_and_equivalent_to_keywords():
    import dataclasses

    from sizeeffect.lattice.damage import DEFAULTS, DamageParams, validate

    p = DamageParams(disorder=0.2, friction_angle=45)
    assert p.friction_angle == 45.0 and isinstance(p.friction_angle, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.disorder = 0.3
    with pytest.raises(InputError, match="friction_angle"):
        DamageParams(friction_angle=95.0)
    with pytest.raises(InputError, match="damage_cap"):
        DamageParams(damage_cap=0.05)  # below one step
    assert set(DEFAULTS) == {f.name for f in dataclasses.fields(DamageParams)}
    assert DEFAULTS["damage_cap"] == 1.0  # no cap by default
    assert validate(16, disorder=0.2, friction_angle=45) == p
    a, b = simulate(16, 3, p), simulate(16, 3, disorder=0.2, friction_angle=45)
    assert a.strength == b.strength and a.scalars == {**b.scalars, "wall_s": a.scalars["wall_s"]}
    assert a.scalars["max_events"] == 50 * 256 and a.scalars["failure_size"] == 256
    with pytest.raises(InputError, match="params"):
        simulate(16, 3, p, disorder=0.3)


def test_runaway_cell_search_shortcut_gives_the_same_events(monkeypatch):
    """Inside the final avalanche one cell runs away; once its contrast terms stop changing in
    floating point its events change no field, and the numba loop searches the next event in
    O(1) against the kept best of the other cells.  The events are those of the O(N) search of
    the Python loop, and at L = 128 nearly all of the runaway is searched that way."""
    from sizeeffect.lattice.damage import loop
    from sizeeffect.lattice.damage.driver import run_numba, run_python

    fast, ref = DamageModel(32, 5), DamageModel(32, 5, engine="python")
    a, b = run_numba(fast), run_python(ref)
    assert a["quiet_searches"] > 0 and a["reason"] == b["reason"] == "failure"
    for k in ("n_ev", "n_av", "peak", "load"):
        assert a[k] == b[k], k
    for k in b["rec"]:
        assert np.array_equal(np.asarray(a["rec"][k]), np.asarray(b["rec"][k])), k
    assert np.array_equal(fast.log_modulus, ref.log_modulus)
    o = run_numba(DamageModel(128, 3, disorder=0.2, friction_angle=45.0))
    last = o["rec"]["avalanche"] == o["rec"]["avalanche"][-1]
    runaway = np.bincount(o["rec"]["site"][last]).max()
    assert runaway > 0.95 * 128 ** 2 and o["quiet_searches"] > 0.97 * runaway
    monkeypatch.setattr(loop, "QUIET_SHORTCUT", False)
    slow = run_numba(DamageModel(128, 3, disorder=0.2, friction_angle=45.0))
    assert slow["quiet_searches"] == 0 and slow["peak"] == o["peak"]
    for k in o["rec"]:
        assert np.array_equal(slow["rec"][k], o["rec"][k]), k

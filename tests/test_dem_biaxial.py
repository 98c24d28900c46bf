"""Biaxial test: imposed axial rate from I, lateral stress held, records, stopping rule,
checkpoint/resume, and the campaign entry point simulate()."""

import json
import math

import h5py

import numpy as np
import pytest

from sizeeffect.campaign.models import check_params
from sizeeffect.dem.biaxial import CURVE_COLUMNS, BiaxialParams, BiaxialTest, strain_rate
from sizeeffect.dem.model import DEFAULTS, simulate, validate
from sizeeffect.dem.prepare import prepare
from sizeeffect.errors import InputError
from sizeeffect.result import SampleResult

FAST = dict(inertial_number=1e-3, max_strain=0.01, softening_drop=0.0)


@pytest.fixture(scope="module")
def hc():
    sim, summ, _ = prepare("HC", 8, 2)
    return sim, summ


def fresh(hc):
    sim, summ = hc
    return sim.copy(), summ


@pytest.fixture(scope="module")
def unbroken(hc):
    sim, summ = fresh(hc)
    test = BiaxialTest.start(sim, BiaxialParams(**FAST), summ)
    test.run()
    return test


def test_axial_rate_follows_the_inertial_number(unbroken):
    t = unbroken
    st = t.sim.state
    m_mean = st.mass.mean()
    rate = strain_rate(1e-3, m_mean)
    assert rate == pytest.approx(1e-3 / math.sqrt(m_mean))
    assert t.ref["strain_rate"] == rate
    # L_y <- L_y (1 - rate dt) each step: exact geometric shortening
    n = t.rows["step"][-1]
    expected = 1.0 - (1.0 - rate * t.sim.dt) ** n
    assert t.rows["axial_strain"][-1] == pytest.approx(expected, rel=1e-10)
    assert t.sim.law.mu == 1.0


def test_lateral_stress_held_and_deviator_builds_up(unbroken):
    c = unbroken.curves()
    assert list(c.columns) == list(CURVE_COLUMNS)
    assert abs(c["q"].iloc[0]) < 5e-3                   # starts isotropic (sigma3 = 1)
    assert np.allclose(c["q"], c["sigma_yy"] - c["sigma_xx"], rtol=0, atol=1e-12)
    assert abs(c["sigma_xx"].iloc[1:].mean() - 1.0) < 0.01
    assert c["q"].max() > 0.5                          # a frictional packing resists
    assert unbroken.summary()["strength"] == pytest.approx(c["q"].max())
    # stop at max_strain, within one record window
    ea = c["axial_strain"].iloc[-1]
    assert 0.01 <= ea < 0.01 + 2 * unbroken.params.record_strain
    assert unbroken.summary()["stop_reason"] == "max_strain"


def test_lateral_stress_held_within_1_percent_at_the_test_rate(hc):
    """DESIGN §3: the servo holds sigma_xx at sigma3 within 1 % at I = 5e-5 (the test's rate),
    with the default time step.  (At 20x that rate, I = 1e-3, the record windows stray by 1.7 %
    at dt_fraction 0.1 and 0.6 % at 0.05, the mean by 0.15 %: docs/VALIDATION.md, "dem —
    time step".)"""
    sim, summ = fresh(hc)
    test = BiaxialTest.start(sim, BiaxialParams(max_strain=0.005, softening_drop=0.0), summ)
    test.run()
    c = test.curves()
    assert abs(c["sigma_xx"].iloc[1:].mean() - 1.0) < 0.01
    assert test.lateral_error(window=0.001) < 0.01
    assert c["q"].max() > 0.5


def test_restart_from_checkpoint_gives_the_same_bits(hc, unbroken, tmp_path):
    sim, summ = fresh(hc)
    test = BiaxialTest.start(sim, BiaxialParams(**FAST), summ)
    run = tmp_path / "run.h5"
    half = unbroken.summary()["steps"] // 2 + 7      # not on a record boundary
    assert test.run(run, max_steps=half) == "running"
    del test
    again = BiaxialTest.from_file(run)
    assert again.run(run) == "done"
    for c in CURVE_COLUMNS:
        assert np.array_equal(again.rows[c], unbroken.rows[c]), c
    assert again.summary()["strength"] == unbroken.summary()["strength"]
    assert np.array_equal(again.sim.state.s, unbroken.sim.state.s)
    assert np.array_equal(again.sim.state.contacts.spring, unbroken.sim.state.contacts.spring)


def test_softening_stop():
    sim, summ, _ = prepare("HC", 6, 1)
    test = BiaxialTest.start(sim, BiaxialParams(softening_drop=0.2, softening_strain=0.02))
    r = test.rows
    for k, (ea, q) in enumerate([(0.01, 2.0), (0.02, 1.7), (0.029, 1.5), (0.031, 1.7),
                                 (0.031, 1.5)]):
        r["axial_strain"].append(ea)
        r["q"].append(q)
        if q > test.ref["q_peak"]:
            test.ref.update(q_peak=q, strain_at_peak=ea, row_peak=len(r["q"]) - 1)
        reason = test._stop_reason()
        # stops only below 0.8 * peak AND 0.02 past the peak strain
        assert reason == ("softening" if k == 4 else None), k


def test_simulate_for_the_campaign():
    res = simulate(6, np.random.SeedSequence(4), protocol="LC1", inertial_number=1e-3,
                   max_strain=0.004, shaking_steps=2000)
    assert isinstance(res, SampleResult)
    s = res.scalars
    for key in ("strength", "strain_at_peak", "phi_ini", "z_star_ini", "rattler_fraction_ini",
                "n_grains", "steps", "wall_s"):
        assert key in s, key
    assert s["n_grains"] == 36 and s["protocol"] == "LC1"
    assert res.strength == pytest.approx(res.curves["q"].max())
    assert {"q", "axial_strain", "volumetric_strain", "z"} <= set(res.curves.columns)


def test_a_campaign_sample_resumes_from_its_checkpoint_with_the_unbroken_result(tmp_path,
                                                                               monkeypatch):
    from sizeeffect.dem import model

    params = dict(protocol="LC1", inertial_number=1e-3, max_strain=0.01, shaking_steps=2000)
    seed = lambda i: np.random.SeedSequence([3, 6, i])  # noqa: E731
    unbroken = simulate(6, seed(0), **params)
    ckpt = str(tmp_path / "ck" / "s0.h5")
    protocol, prep, biax = model.split_params(params)
    part, prep_wall, earlier = model._start_or_resume(protocol, 6, seed(0), prep, biax, "cpu",
                                                      ckpt)
    assert earlier == (0.0, 0.0) and unbroken.resumed_wall_s == unbroken.resumed_cpu_s == 0.0
    half = unbroken.scalars["steps"] // 2 + 7
    assert part.run(ckpt, max_steps=half) == "running"  # stopped part-way, saved
    with monkeypatch.context() as m:  # resumed: the preparation does not run again
        m.setattr(model, "_start", lambda *a: pytest.fail("prepared again"))
        resumed = simulate(6, seed(0), checkpoint=ckpt, **params)
    # what the saved part cost (preparation and the test's first half) comes back with it
    assert resumed.resumed_wall_s == prep_wall + part.wall_s
    assert 0.0 < part.cpu_s and 0.0 < resumed.resumed_cpu_s < math.inf
    assert resumed.scalars["wall_s"] > part.wall_s  # the test's wall time over both runs
    # a run file written before CPU times were kept: the saved part's CPU time is unknown
    part.run(ckpt, max_steps=0)  # the half-way state again
    with h5py.File(ckpt, "r+") as f:
        del f["user"].attrs["cpu_s"]
        sample = json.loads(f["user"].attrs["sample"])
        del sample["prep_cpu_s"]
        f["user"].attrs["sample"] = json.dumps(sample)
    old = simulate(6, seed(0), checkpoint=ckpt, **params)
    assert math.isnan(old.resumed_cpu_s) and old.resumed_wall_s == prep_wall + part.wall_s
    assert old.curves.equals(unbroken.curves)
    assert resumed.scalars["strength"] == unbroken.scalars["strength"]
    assert resumed.scalars["steps"] == unbroken.scalars["steps"]
    assert resumed.curves.equals(unbroken.curves)
    # a file that is not a test, another sample's, or other test parameters: not used
    with open(ckpt, "wb") as fh:
        fh.write(b"not a checkpoint")
    assert simulate(6, seed(0), checkpoint=ckpt, **params).curves.equals(unbroken.curves)
    with pytest.raises(InputError, match="^checkpoint needs a seed"):
        simulate(6, None, checkpoint=ckpt, **params)
    other = simulate(6, seed(1), checkpoint=ckpt, **params)
    assert other.curves.equals(simulate(6, seed(1), **params).curves)
    slower = dict(params, inertial_number=5e-4)
    assert simulate(6, seed(1), checkpoint=ckpt, **slower).curves.equals(
        simulate(6, seed(1), **slower).curves)


@pytest.mark.parametrize("bad", [dict(inertial_number=-1e-3), dict(protocol="XX"),
                                 dict(max_strain=2.0), dict(stiffnes=100.0),
                                 dict(damping=2.0), dict(shaking_steps=-1)])
def test_bad_simulate_parameters(bad):
    key = next(iter(bad))
    with pytest.raises(InputError, match=key if key != "protocol" else "protocol"):
        validate(10, **bad)
    with pytest.raises(InputError):
        simulate(6, 0, **bad)


def test_campaign_accepts_dem_parameters():
    check_params("dem", {"protocol": "LC2", "inertial_number": 2e-4}, sizes=[10, 20])
    with pytest.raises(InputError, match="friction_angle"):
        check_params("dem", {"friction_angle": 30}, sizes=[10])
    assert "shaking_steps" in DEFAULTS and "inertial_number" in DEFAULTS


def test_extending_the_cap_only_continues_a_test_stopped_at_it(hc):
    sim, summ = fresh(hc)
    test = BiaxialTest.start(sim, BiaxialParams(**FAST), summ)
    test.status, test.ref["stop_reason"] = "done", "max_strain"
    test.extend(0.02)
    assert test.status == "running" and test.params.max_strain == 0.02
    assert "stop_reason" not in test.ref and test._stop_reason() is None
    with pytest.raises(InputError, match="only be extended"):
        test.extend(0.015)
    test.status, test.ref["stop_reason"] = "done", "softening"
    with pytest.raises(InputError, match="softening"):
        test.extend(0.05)
    # a last row that already meets the softening rule ends the extended test there, as the
    # unbroken test would have ended (the cap is checked before the softening rule)
    r = test.rows
    for ea, q in [(0.005, 2.0), (0.03, 1.5)]:
        r["axial_strain"].append(ea)
        r["q"].append(q)
    test.ref.update(q_peak=2.0, strain_at_peak=0.005, row_peak=len(r["q"]) - 2)
    test.params = BiaxialParams(**{**FAST, "max_strain": 0.03, "softening_drop": 0.2})
    test.status, test.ref["stop_reason"] = "done", "max_strain"
    test.extend(0.1)
    assert test.status == "done" and test.ref["stop_reason"] == "softening"


def test_compiled_bookkeeping_gives_the_curves_of_the_python_loop_to_the_last_bit():
    """tests/data/dem_biaxial_reference.npz: HC and LC1, L = 10, seed 7 (shaking 2e4 steps),
    I = 1e-3 to 3 % strain, written by the engine of commit b9e35e6 whose test loop ran in
    Python (one 20-step run per stress sample).  The compiled loop must give the same bits."""
    from pathlib import Path

    from sizeeffect.dem.prepare import PrepParams
    ref = np.load(Path(__file__).parent / "data" / "dem_biaxial_reference.npz")
    for proto in ("HC", "LC1"):
        sim, summary, _ = prepare(proto, 10, 7, PrepParams(shaking_steps=20000,
                                                           dt_fraction=0.05))
        test = BiaxialTest.start(sim, BiaxialParams(inertial_number=1e-3, max_strain=0.03,
                                                    softening_drop=0.0, dt_fraction=None),
                                 summary)              # the sample's step, as then
        test.run()
        for c in CURVE_COLUMNS:
            assert np.array_equal(np.asarray(test.rows[c]), ref[f"{proto}_{c}"]), (proto, c)
        assert test.summary()["strength"] == ref[f"{proto}_strength"][0]
        assert np.array_equal(test.sim.state.s, ref[f"{proto}_s"])


def test_a_version_1_checkpoint_loads_and_continues():
    """A checkpoint written before the contact list had its own group (format version 1)."""
    from pathlib import Path

    from sizeeffect.dem.io import load_checkpoint
    sim = load_checkpoint(Path(__file__).parent / "data" / "dem_checkpoint_v1.h5")
    c = sim.state.contacts
    assert c.valid and c.i.size > 0 and c.spring.shape == c.i.shape
    assert c.row_start.shape == (sim.state.n + 1,)
    before = sim.state.stress.copy()
    sim.run(100)
    assert np.all(np.isfinite(sim.state.stress)) and abs(before[0, 0] - 1.0) < 1e-3

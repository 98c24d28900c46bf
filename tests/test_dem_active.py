"""The active sub-list of the one-thread pair kernel (dem.active): the pairs out of reach are
left out, and a run gives the same bits as one that evaluates every pair of the list."""

import numpy as np
import pytest

from sizeeffect import dem
from sizeeffect.dem.active import ACTIVE_MARGIN, make_active
from sizeeffect.dem.biaxial import BiaxialParams, BiaxialTest
from sizeeffect.dem.contacts import pack_particles
from sizeeffect.dem.prepare import prepare
from sizeeffect.errors import InputError


@pytest.fixture(scope="module")
def lc2():
    sim, summ, _ = prepare("LC2", 10, 3)
    sim.threads = 1
    return sim, summ


def _state_bytes(sim):
    st, c = sim.state, sim.state.contacts
    return [np.asarray(a).tobytes() for a in (st.s, st.v, st.omega, st.force, st.torque,
                                              st.stress, st.h, c.i, c.j, c.spring, c.f, c.fn,
                                              c.ft)]


def _gaps(st):
    c = st.contacts
    l = (st.s[c.j] - st.s[c.i] + c.shift) * np.diag(st.h)
    return np.hypot(l[:, 0], l[:, 1]) - st.radius[c.i] - st.radius[c.j]


def test_the_sub_list_leaves_out_only_pairs_out_of_reach(lc2):
    sim, _ = lc2
    sim = sim.copy()
    sim.evaluate()
    st, c = sim.state, sim.state.contacts
    g, pairs, cell, _, num, _, _ = sim.kernel_view()
    pk = pack_particles(st.s, st.v, st.v, st.radius, st.omega).reshape(-1)
    cut = 2.0 * st.radius.max() + sim.skin
    act = make_active(pk, st.s.reshape(-1), st.h[0, 0], st.h[1, 1], c.i, c.j,
                      c.shift.reshape(-1), c.sqrt_mass, c.spring, c.f.reshape(-1), c.fn, c.ft,
                      ACTIVE_MARGIN, cut)
    kept = np.zeros(c.i.size, bool)
    kept[act.idx] = True
    gap = _gaps(st)
    assert np.all(np.diff(act.idx) > 0)                      # the list's order is kept
    assert kept[c.fn > 0].all()                              # every contact is evaluated
    assert np.all(gap[~kept] > ACTIVE_MARGIN)                # only pairs out of reach are not
    assert 0.15 < (~kept).mean() < 0.6                       # a loose packing: many are
    # the chunk bounds split the sub-list where the full list's chunks split
    chunks = np.searchsorted(act.idx, np.arange(0, c.i.size + 1024, 1024)[:len(act.chunk_start)])
    assert np.array_equal(act.chunk_start, chunks)
    assert np.array_equal(act.i, c.i[act.idx]) and np.array_equal(act.spring, c.spring[act.idx])


@pytest.mark.parametrize("margin", [0.02, 0.0005])
def test_a_biaxial_test_gives_the_same_bits_with_and_without_the_sub_list(lc2, margin):
    sim, summ = lc2
    params = BiaxialParams(inertial_number=1e-3, max_strain=0.006, softening_drop=0.0)
    runs = []
    for m in (0.0, margin):
        s = sim.copy()
        s.active_margin = m
        test = BiaxialTest.start(s, params, summ)
        test.run()
        runs.append((_state_bytes(s), {k: np.asarray(v).tobytes() for k, v in
                                       test.rows.items()}, test.ref["q_peak"]))
    assert runs[0][0] == runs[1][0]
    assert runs[0][1] == runs[1][1] and runs[0][2] == runs[1][2]


def test_a_gas_in_short_runs_gives_the_same_bits_and_refreshes_often():
    """A dilute elastic gas: grains fly, the sub-list is refreshed again and again (and made
    anew at every call of run), and every trajectory equals the whole-list run's."""
    rng = np.random.default_rng(np.random.SeedSequence(5))
    side = 12
    d = dem.sample_diameters(side * side, rng)
    g = np.arange(side) * 1.4 + 0.7
    x, y = np.meshgrid(g, g)
    sims = []
    for m in (0.0, ACTIVE_MARGIN):
        st = dem.make_state(np.c_[x.ravel(), y.ravel()], d, (1.4 * side, 1.4 * side),
                            velocities=np.random.default_rng(7).normal(scale=0.3,
                                                                       size=(side * side, 2)))
        sim = dem.Simulation(st, dem.ContactLaw(zeta=0.0, mu=0.5), dem.CellControl.fixed(),
                             threads=1)
        sim.active_margin = m
        sims.append(sim)
    whole, active = sims
    whole.run(3000)
    refreshes = sum(active.run(7).refreshes for _ in range(3000 // 7))
    refreshes += active.run(3000 % 7).refreshes
    assert refreshes > 3000 // 7 + 50                       # and between the calls' starts
    assert _state_bytes(whole) == _state_bytes(active)
    assert whole.state.contacts.spring.any()                # frictional contacts were made


@pytest.mark.parametrize("bad", [-0.1, float("nan"), "0.01", None, True, 1e-12])
def test_bad_margin_is_an_input_error(lc2, bad):
    with pytest.raises(InputError, match="active_margin"):
        lc2[0].copy().active_margin = bad

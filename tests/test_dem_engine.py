"""DEM engine behaviour: bitwise restart from HDF5, determinism across thread counts,
blow-up detection, neighbour-list correctness, measurements, LAMMPS export, bad input."""

import math

import numba
import numpy as np
import pytest

from sizeeffect import dem
from sizeeffect.dem import neighbors
from sizeeffect.errors import InputError


def _packing(n_side=12, seed=11, mu=1.0, squeeze=True):
    """A polydisperse system on a lattice, squeezed frictionless at a strain rate to Phi ~ 0.75,
    quenched, then
    under isotropic stress sigma3 = 1 (bounded cell rate)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    d = dem.sample_diameters(n_side * n_side, rng)
    g = np.arange(n_side) + 0.5
    x, y = np.meshgrid(g, g)
    st = dem.make_state(np.c_[x.ravel(), y.ravel()], d, (n_side, n_side),
                        velocities=rng.normal(scale=0.05, size=(n_side * n_side, 2)))
    fast = dem.AxisControl.strain_rate(0.1)
    sim = dem.Simulation(st, dem.ContactLaw(mu=0.0), dem.CellControl(fast, fast))
    if squeeze:
        while dem.packing_fraction(st) < 0.75:
            sim.run(100)
        st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))   # quench the gas
    sim.law = dem.ContactLaw(mu=mu)
    sim.control = dem.CellControl.isotropic_stress(1.0, cell_mass=1.0, max_rate=0.02)
    return sim


def _same(a: dem.DemState, b: dem.DemState):
    for name in ("s", "v", "omega", "force", "torque", "h", "rate", "stress"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and np.array_equal(x, y), name
    for name in ("spring", "i", "j"):
        x, y = getattr(a.contacts, name), getattr(b.contacts, name)
        assert x.shape == y.shape and np.array_equal(x, y), name
    assert a.step == b.step and a.time == b.time


def test_restart_from_checkpoint_is_bitwise(tmp_path):
    ref = _packing()
    ref.run(3000)
    ref.control = dem.CellControl.biaxial(axial_strain_rate=0.01, lateral_stress=1.0)
    split = dem.load_checkpoint(_save(ref, tmp_path / "a.h5"))
    ref.run(4000)
    split.run(1500)
    split = dem.load_checkpoint(_save(split, tmp_path / "b.h5"))
    split.run(2500)
    assert ref.state.contacts.spring.any()                 # friction springs were carried
    _same(ref.state, split.state)


def _save(sim, path):
    dem.save_checkpoint(path, sim, extra={"note": "test", "curve": np.arange(3.0)})
    return path


def test_checkpoint_keeps_law_control_and_extra(tmp_path):
    sim = _packing()
    sim.law = dem.ContactLaw(k_n=500.0, zeta=0.3, mu=0.2)
    path = _save(sim, tmp_path / "c.h5")
    back, extra = dem.load_checkpoint(path, with_extra=True)
    assert back.law == sim.law and back.control == sim.control and back.dt == sim.dt
    assert extra["note"] == "test" and np.array_equal(extra["curve"], np.arange(3.0))


_THREADS_SCRIPT = """
import sys, numpy as np
sys.path.insert(0, {tests!r})
from test_dem_engine import _packing
out = []
for threads in (1, 2):
    sim = _packing(n_side=32)          # 1024 grains: several particle and pair chunks
    sim.threads = threads
    stats = sim.run(1500)
    assert (stats.refreshes > 0) == (threads == 1)   # one thread: the active sub-list
    st = sim.state
    out.append(np.concatenate([st.s.ravel(), st.v.ravel(), st.omega, st.contacts.spring, st.h.ravel()]))
    assert st.contacts.i.size > 2048 and st.n > 512
print("same" if np.array_equal(out[0], out[1]) else "differ")
"""


def test_same_result_for_any_thread_count():
    """One and two threads give the same bits (fixed chunks, fixed summation order; one
    thread evaluates the active sub-list, two the whole list)."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_NUM_THREADS="2")
    script = _THREADS_SCRIPT.format(tests=os.path.dirname(__file__))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "same"


def test_same_seed_same_result_different_seed_differs():
    a, b, c = _packing(seed=5), _packing(seed=5), _packing(seed=6)
    for sim in (a, b, c):
        sim.run(500)
    _same(a.state, b.state)
    assert not np.array_equal(a.state.s, c.state.s)


def test_neighbour_list_matches_brute_force_and_survives_compression():
    sim = _packing(n_side=16)
    sim.run(2000)
    st = sim.state
    s = st.s - np.floor(st.s)
    lx, ly = st.lengths
    pi, pj, sh = neighbors.build_pairs(s, st.radius, lx, ly, sim.skin)
    ds = s[None, :, :] - s[:, None, :]
    ds -= np.round(ds)
    dist = np.hypot(ds[..., 0] * lx, ds[..., 1] * ly)
    cut = st.radius[:, None] + st.radius[None, :] + sim.skin
    iu = np.triu_indices(st.n, 1)
    close = dist[iu] < cut[iu]
    assert set(zip(pi.tolist(), pj.tolist())) == set(zip(iu[0][close].tolist(),
                                                         iu[1][close].tolist()))
    # every overlapping pair is in the engine's (older) list
    over = dist[iu] < (st.radius[:, None] + st.radius[None, :])[iu]
    have = set(zip(st.contacts.i.tolist(), st.contacts.j.tolist()))
    assert set(zip(iu[0][over].tolist(), iu[1][over].tolist())) <= have


def test_blow_up_names_step_and_cause():
    sim = _packing()
    sim.dt = 0.5 * math.sqrt(sim.state.mass.min() / sim.law.k_n) * 20
    with pytest.raises(dem.BlowUpError) as info:
        sim.run(5000)
    msg = str(info.value)
    assert f"step {info.value.step}" in msg and "time step too large" in msg
    assert info.value.cause in ("nan", "overlap")
    assert isinstance(info.value, InputError)


def test_coincident_grains_are_a_blow_up_not_a_traceback():
    """Two grains at one position (|l| = 0, the contact normal undefined): the kernels give
    non-finite forces, which the engine reports as a NaN blow-up at that step (an InputError,
    one line in the CLI), not a ZeroDivisionError from inside the compiled loop."""
    st = dem.make_state([[3.0, 4.0], [3.0, 4.0], [6.0, 6.0]], [1.0, 1.0, 1.0], (8.0, 8.0))
    sim = dem.Simulation(st, dem.ContactLaw())
    with pytest.raises(dem.BlowUpError) as info:
        sim.run(10)
    assert info.value.cause == "nan" and info.value.step == 0


def test_large_quasi_static_overlaps_are_not_a_blow_up():
    """Strong but static compression: overlaps of ~7 % of D_min, set by f = k_n delta, are a
    valid state (a 100-grain LC1 sample reaches 5 % at its peak), not a blow-up."""
    sim = _packing(n_side=8, mu=0.0)
    pressure = 14.0
    sim.control = dem.CellControl.isotropic_stress(pressure, cell_mass=1.0, max_rate=0.02)
    st = sim.state
    for _ in range(60):
        sim.run(500)
    dmin = 2.0 * st.radius.min()
    overlap = st.contacts.fn.max() / sim.law.k_n / dmin
    assert 0.06 < overlap < dem.integrate.OVERLAP_LIMIT
    assert np.diag(st.stress) == pytest.approx([pressure, pressure], rel=1e-3)  # at rest


def test_overlap_guard_fires_beyond_its_limit():
    """The same packing pushed to 28 sigma3 would need overlaps of ~14 % of D_min: the guard
    stops it on the overlap (not on a NaN) before it gets there."""
    sim = _packing(n_side=8, mu=0.0)
    sim.control = dem.CellControl.isotropic_stress(28.0, cell_mass=1.0, max_rate=0.02)
    with pytest.raises(dem.BlowUpError) as info:
        for _ in range(60):
            sim.run(500)
    assert info.value.cause == "overlap"


def test_collapsing_cell_is_reported():
    sim = _packing(n_side=6)
    sim.control = dem.CellControl(dem.AxisControl.strain_rate(50.0),
                                  dem.AxisControl.strain_rate(0.0))
    with pytest.raises(dem.BlowUpError) as info:
        sim.run(20000)
    assert info.value.cause in ("cell", "overlap")


def test_measurements_on_a_packing():
    sim = _packing(n_side=16, mu=0.0)
    st = sim.state
    for _ in range(24):                 # compress, quenching the granular gas now and then
        sim.run(800)
        st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    sim.run(200)
    m = dem.measure(st, frictional=False)
    assert m["pressure"] == pytest.approx(1.0, rel=0.2)
    assert 0.8 < m["phi"] < 0.9
    assert m["phi"] == pytest.approx(dem.packing_fraction(st), rel=1e-12)
    cnt = dem.contact_counts(st)
    assert m["z"] == pytest.approx(cnt.mean())
    bb = dem.backbone(st, frictional=False)
    alive_min = 3
    # the backbone: every remaining grain has >= 3 contacts inside it
    assert bb["n_backbone"] > st.n // 2
    assert bb["z_star"] >= alive_min and bb["rattler_fraction"] < 0.5
    assert bb["z_star"] >= m["z"]


def test_packing_fraction_and_kinetic_energy_of_two_disks_by_hand():
    """Disks of diameter 1 and 2 (density 1) in a 10 x 8 cell: Phi = (pi/4 + pi)/80 = pi/64;
    the first moves at (3, 4): 1/2 (pi/4) 25 = 25 pi/8; the second spins at 2 rad/s with
    I = m R^2/2 = pi/2: 1/2 (pi/2) 4 = pi; in all 33 pi/8 = 12.959..."""
    st = dem.make_state([[1.0, 1.0], [5.0, 5.0]], [1.0, 2.0], (10.0, 8.0),
                        velocities=[[3.0, 4.0], [0.0, 0.0]], omega=[0.0, 2.0])
    assert dem.packing_fraction(st) == pytest.approx(0.04908738521234052, rel=1e-12)
    ke = dem.kinetic_energy(st)
    assert ke["translational"] == pytest.approx(9.817477042468104, rel=1e-12)
    assert ke["rotational"] == pytest.approx(3.141592653589793, rel=1e-12)
    assert ke["total"] == pytest.approx(12.959069696057897, rel=1e-12)


def test_backbone_removes_rattlers_iteratively():
    # chain 0-1-2-3 plus triangle 4-5-6 with a dangling 7 attached to 4
    st = dem.make_state(np.zeros((8, 2)) + np.arange(8)[:, None] * 0.1, np.ones(8), (20, 20))
    st.contacts.i = np.array([0, 1, 2, 4, 4, 5, 4], np.int32)
    st.contacts.j = np.array([1, 2, 3, 5, 6, 6, 7], np.int32)
    st.contacts.fn = np.ones(7)
    bb = dem.backbone(st, frictional=True)      # >= 2 contacts: chain unravels, 7 drops
    assert bb["n_backbone"] == 3 and bb["z_star"] == pytest.approx(2.0)
    assert bb["rattler_fraction"] == pytest.approx(5 / 8)


def test_lammps_export(tmp_path):
    sim = _packing(n_side=6)
    path = tmp_path / "p.data"
    dem.export_lammps(path, sim.state)
    lines = path.read_text().splitlines()
    assert "36 atoms" in lines and "Atoms # sphere" in lines
    rows = np.array([ln.split() for ln in lines[lines.index("Atoms # sphere") + 2:]], float)
    assert rows.shape == (36, 7)
    d, dens = rows[:, 2], rows[:, 3]
    assert np.allclose(dens * np.pi / 6 * d ** 3, sim.state.mass)     # LAMMPS' mass
    assert np.allclose(rows[:, 4:6], sim.state.positions) and np.all(rows[:, 6] == 0)


def test_bad_input_is_input_error(tmp_path):
    with pytest.raises(InputError):
        dem.ContactLaw(k_n=-1)
    with pytest.raises(InputError):
        dem.ContactLaw(zeta=1.5)
    with pytest.raises(InputError):
        dem.AxisControl("pressure", 1.0)
    with pytest.raises(InputError):
        dem.make_state(np.zeros((3, 2)), np.ones(2), (5, 5))
    with pytest.raises(InputError):
        dem.make_state(np.zeros((2, 2)), np.ones(2), (5, -5))
    with pytest.raises(InputError, match="too small"):
        dem.Simulation(dem.make_state(np.zeros((2, 2)), np.ones(2), (2, 2))).run(1)
    with pytest.raises(InputError, match="not a sizeeffect"):
        bad = tmp_path / "x.h5"
        import h5py
        with h5py.File(bad, "w") as f:
            f["a"] = 1
        dem.load_checkpoint(bad)
    with pytest.raises(InputError, match="cannot read"):
        (tmp_path / "y.h5").write_text("nope")
        dem.load_checkpoint(tmp_path / "y.h5")


def test_reordered_state_follows_the_same_trajectory():
    """Renumbering the grains (here a random order, then the strip order) carries pairs and
    springs: the run continues as before, up to the round-off of the summation order."""
    ref = _packing()
    ref.run(2000)
    st = ref.state
    rng = np.random.default_rng(np.random.SeedSequence(3))
    perm = rng.permutation(st.n)
    other = dem.Simulation(st.reordered(perm), ref.law, ref.control, dt=ref.dt)
    strip = neighbors.strip_order(other.state.positions, other.state.lengths, 4.0)
    other.state = other.state.reordered(strip)
    total = perm[strip]
    assert np.array_equal(other.state.radius, st.radius[total])
    ref.run(300)
    other.run(300)
    assert st.contacts.spring.any()
    assert np.allclose(other.state.positions, ref.state.positions[total], rtol=0, atol=1e-12)
    assert np.allclose(other.state.omega, ref.state.omega[total], rtol=0, atol=1e-11)
    with pytest.raises(InputError):
        st.reordered(np.zeros(st.n, int))


@pytest.mark.parametrize("side", [3.0, 4.0, 9.7])
def test_pair_search_small_cells_use_all_pairs_correctly(side):
    """Cells narrower than 3 search cells fall back to an all-pairs minimum-image search."""
    rng = np.random.default_rng(np.random.SeedSequence(int(side * 10)))
    n = 12
    s = rng.random((n, 2))
    radius = 0.5 * dem.sample_diameters(n, rng)
    pi, pj, sh = neighbors.build_pairs(s, radius, side, side * 0.9, 0.1)
    ds = s[None, :, :] - s[:, None, :]
    ds -= np.round(ds)
    dist = np.hypot(ds[..., 0] * side, ds[..., 1] * side * 0.9)
    cut = radius[:, None] + radius[None, :] + 0.1
    iu = np.triu_indices(n, 1)
    close = dist[iu] < cut[iu]
    assert list(zip(pi.tolist(), pj.tolist())) == list(zip(iu[0][close].tolist(),
                                                           iu[1][close].tolist()))
    l = (s[pj] - s[pi] + sh) * np.array([side, side * 0.9])
    assert np.allclose(np.hypot(*l.T), dist[pi, pj])


def test_tangential_springs_survive_a_rebuild():
    """A loaded, sticking contact keeps its spring through a neighbour-list rebuild."""
    def run(rebuild):
        st = dem.make_state([[3.0, 4.0], [3.99, 4.0]], [1.0, 1.0], (8.0, 8.0),
                            velocities=[[0.0, -0.01], [0.0, 0.01]])
        sim = dem.Simulation(st, dem.ContactLaw(zeta=0.5, mu=1.0), dt=1e-4)
        sim.run(100)
        spring = st.contacts.spring[0]
        if rebuild:
            st.contacts.valid = False              # forces stay valid: only the list is rebuilt
        r = sim.run(100)
        return st, spring, r.rebuilds
    a, sa, na = run(False)
    b, sb, nb_ = run(True)
    assert sa != 0.0 and na == 0 and nb_ == 1
    assert abs(a.contacts.ft[0]) < a.contacts.fn[0]          # sticking, not sliding
    assert np.array_equal(a.contacts.spring, b.contacts.spring) and np.array_equal(a.v, b.v)
    assert np.array_equal(a.omega, b.omega)

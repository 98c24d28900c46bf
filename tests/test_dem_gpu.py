"""The CUDA backend (dem.gpu) against the CPU engine, in numba-cuda's simulator.

NUMBA_ENABLE_CUDASIM=1 is set here, before numba.cuda is imported, so the kernels run on the
CPU (slowly: tiny systems, few steps; the 200-step comparison is marked slow).  Skipped only
when numba-cuda is not installed.
"""

import os

os.environ["NUMBA_ENABLE_CUDASIM"] = "1"

import numba  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

numba.config.reload_config()
pytest.importorskip("numba.cuda", reason="numba-cuda is not installed (pip install '.[gpu]')")

from sizeeffect import dem  # noqa: E402
from sizeeffect.dem import gpu  # noqa: E402
from sizeeffect.errors import InputError  # noqa: E402

#: threads per block in the simulator (each is a Python thread; the bits depend on it)
THREADS = 8


def _packing(n_side, seed):
    """A frictional packing under a biaxial control (lateral stress 1, axial strain rate):
    squeezed frictionless, compressed under isotropic stress, then sheared a little on the
    CPU so that sticking contacts carry springs."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    d = dem.sample_diameters(n_side * n_side, rng)
    g = np.arange(n_side) + 0.5
    x, y = np.meshgrid(g, g)
    st = dem.make_state(np.c_[x.ravel(), y.ravel()], d, (n_side, n_side),
                        velocities=rng.normal(scale=0.05, size=(n_side * n_side, 2)))
    fast = dem.AxisControl.strain_rate(0.1)
    sim = dem.Simulation(st, dem.ContactLaw(mu=0.0), dem.CellControl(fast, fast))
    while dem.packing_fraction(st) < 0.78:
        sim.run(100)
    st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    sim.law = dem.ContactLaw(mu=1.0)
    sim.control = dem.CellControl.isotropic_stress(1.0, max_rate=0.02)
    sim.run(3000)
    sim.control = dem.CellControl.biaxial(axial_strain_rate=0.01, lateral_stress=1.0)
    sim.run(300)
    return sim


def _on_gpu(sim):
    g = sim.copy()
    g.backend = "cuda"
    g.gpu_threads = THREADS
    return g


@pytest.fixture(scope="module")
def packing():
    return _packing(8, 3)                        # N = 64


@pytest.fixture(scope="module")
def small():
    """N = 36 at equilibrium under isotropic stress sigma3 = 1 (6000 steps of the default
    0.05 sqrt(m_min/k_n): ~26 time units)."""
    sim = _packing(6, 5)
    sim.control = dem.CellControl.isotropic_stress(1.0)
    sim.run(6000)
    return sim


def _contact_set(st):
    return list(zip(st.contacts.i.tolist(), st.contacts.j.tolist()))


def test_forces_match_the_cpu_engine(packing):
    cpu = packing.copy()
    cpu.state.forces_valid = False
    cpu.run(0)
    dev = _on_gpu(packing)
    dev.state.forces_valid = False
    dev.run(0)
    scale = cpu.state.contacts.fn.max()             # the contact force scale
    assert scale > 0.5 and cpu.state.contacts.spring.any()
    assert np.abs(dev.state.force - cpu.state.force).max() <= 1e-12 * scale
    assert np.abs(dev.state.torque - cpu.state.torque).max() <= 1e-12 * scale
    assert np.abs(dev.state.stress - cpu.state.stress).max() <= 1e-12
    assert _contact_set(dev.state) == _contact_set(cpu.state)
    c, d = cpu.state.contacts, dev.state.contacts
    assert np.abs(d.fn - c.fn).max() <= 1e-12 * scale
    assert np.abs(d.ft - c.ft).max() <= 1e-12 * scale


def _compare_run(packing, nsteps):
    cpu = packing.copy()
    dev = _on_gpu(packing)
    rc = cpu.run(nsteps)
    rd = dev.run(nsteps)
    assert rd.steps == rc.steps == nsteps and rd.rebuilds == rc.rebuilds
    scale = np.abs(cpu.state.positions).max()
    assert np.abs(dev.state.positions - cpu.state.positions).max() <= 1e-9 * scale
    assert np.allclose(dev.state.h, cpu.state.h, rtol=1e-12, atol=0)
    assert np.abs(dev.state.v - cpu.state.v).max() <= 1e-9 * np.abs(cpu.state.v).max()
    assert _contact_set(dev.state) == _contact_set(cpu.state)
    assert np.abs(dev.state.contacts.spring - cpu.state.contacts.spring).max() <= \
        1e-9 * np.abs(cpu.state.contacts.spring).max()
    assert dev.state.step == cpu.state.step and dev.state.time == cpu.state.time
    return rc, dev


def test_a_short_run_follows_the_cpu_engine_with_a_rebuild(packing):
    """40 steps at a strain rate high enough that the list is rebuilt (springs carried)."""
    fast = packing.copy()
    fast.control = dem.CellControl.biaxial(axial_strain_rate=0.5, lateral_stress=1.0)
    fast.state.contacts.valid = False            # rebuilt at the start: springs carried
    rc, dev = _compare_run(fast, 40)
    assert rc.rebuilds >= 1 and dev.state.contacts.spring.any()


@pytest.mark.slow
def test_200_steps_follow_the_cpu_engine(packing):
    _compare_run(packing, 200)


def test_a_stress_controlled_axis_holds_its_stress(small):
    """A 10 % step of the lateral target (1 -> 1.1 sigma3, cell mass W = 0.02, axial length
    fixed) is reached within 40 steps and held to 0.5 % on the device."""
    dev = _on_gpu(small)
    assert abs(dev.state.stress[0, 0] - 1.0) < 0.01
    dev.control = dem.CellControl(dem.AxisControl.stress(1.1, cell_mass=0.02),
                                  dem.AxisControl.strain_rate(0.0))
    ly = dev.state.h[1, 1]
    sxx = []
    for _ in range(5):
        dev.run(20)
        sxx.append(dev.state.stress[0, 0])
    assert np.abs(np.array(sxx[2:]) / 1.1 - 1.0).max() < 0.005
    assert dev.state.h[1, 1] == ly


def test_checkpoint_from_the_device_continues_on_the_cpu(packing, tmp_path):
    dev = _on_gpu(packing)
    dev.run(30)
    path = tmp_path / "gpu.h5"
    dem.save_checkpoint(path, dev)
    cont = dem.load_checkpoint(path)
    assert cont.backend == "cpu"
    cont.run(30)
    ref = packing.copy()
    ref.run(60)
    scale = np.abs(ref.state.positions).max()
    assert np.abs(cont.state.positions - ref.state.positions).max() <= 1e-9 * scale
    assert _contact_set(cont.state) == _contact_set(ref.state)


def test_the_same_run_twice_gives_the_same_bits(packing):
    a = _on_gpu(packing)
    b = _on_gpu(packing)
    a.run(25)
    b.run(25)
    for name in ("s", "v", "omega", "force", "torque", "h", "rate", "stress"):
        assert np.array_equal(getattr(a.state, name), getattr(b.state, name)), name
    assert np.array_equal(a.state.contacts.spring, b.state.contacts.spring)


def test_a_batch_gives_the_bits_of_separate_runs(packing, small):
    """Two samples of different N (the smaller padded) in one launch, each with its own
    control, equal the same samples run alone."""
    other = small.copy()
    other.control = dem.CellControl.biaxial(axial_strain_rate=0.05, lateral_stress=1.0)
    alone = [_on_gpu(packing), _on_gpu(other)]
    for s in alone:
        s.run(20)
    together = [_on_gpu(packing), _on_gpu(other)]
    steps, _, _ = gpu.run_batch(together, 20, threads=THREADS)
    assert steps == 20
    for a, b in zip(alone, together):
        for name in ("s", "v", "omega", "force", "h", "rate", "stress"):
            assert np.array_equal(getattr(a.state, name), getattr(b.state, name)), name
        assert np.array_equal(a.state.contacts.spring, b.state.contacts.spring)
        assert a.state.step == b.state.step


def test_blow_up_on_the_device_names_step_and_cause(packing):
    dev = _on_gpu(packing)
    dev.dt *= 40.0
    with pytest.raises(dem.BlowUpError) as err:
        dev.run(200)
    assert err.value.cause in ("nan", "overlap") and "step" in str(err.value)


def test_backend_errors_are_one_line(packing, monkeypatch):
    with pytest.raises(InputError, match="backend must be 'cpu' or 'cuda'"):
        dem.Simulation(packing.state, backend="opencl")
    from numba import cuda
    monkeypatch.setattr(cuda, "is_available", lambda: False)
    with pytest.raises(InputError, match="no CUDA device") as err:
        dem.Simulation(packing.state, backend="cuda")
    assert "\n" not in str(err.value)
    import sys
    monkeypatch.delattr(numba, "cuda")
    monkeypatch.setitem(sys.modules, "numba.cuda", None)
    with pytest.raises(InputError, match="needs numba-cuda: pip install"):
        dem.Simulation(packing.state, backend="cuda")


# ---- the biaxial test on the device ------------------------------------------------------
#: a short, fast test: 20 steps a row (I = 0.05, 7.2e-4 of strain), 6 rows to the cap 0.004
SHORT = dict(inertial_number=0.05, max_strain=0.004, record_strain=1e-3)


def _test_on(sim, backend, **over):
    s = sim.copy()
    if backend == "cuda":
        s.backend = "cuda"
        s.gpu_threads = THREADS
    from sizeeffect.dem.biaxial import BiaxialParams, BiaxialTest
    return BiaxialTest.start(s, BiaxialParams(**{**SHORT, **over}), {})


def _curves(test):
    return {c: np.asarray(v) for c, v in test.rows.items()}


def test_the_biaxial_test_runs_on_the_device_and_follows_the_cpu_test(small, monkeypatch):
    """Rows, peak and stop of the device test equal the CPU test's to round-off: strains,
    positions 1e-9 relative, stresses and q 1e-9 sigma3, z and Z* exactly; the CPU's
    compiled test loop is never entered."""
    from sizeeffect.dem import biaxial
    cpu = _test_on(small, "cpu")
    assert cpu.run() == "done"
    dev = _test_on(small, "cuda")

    def no_cpu_loop(*args):
        raise AssertionError("the CPU test loop ran")
    monkeypatch.setattr(biaxial, "_test_rows", no_cpu_loop)
    assert dev.run() == "done"
    a, b = _curves(cpu), _curves(dev)
    assert len(a["q"]) == len(b["q"]) == 7 and cpu.ref["steps_per_row"] == 20
    for c in ("step", "time", "z", "z_star"):
        assert np.array_equal(a[c], b[c]), c
    for c in ("axial_strain", "volumetric_strain"):
        assert np.abs(b[c] - a[c]).max() <= 1e-9 * np.abs(a[c]).max(), c
    for c in ("q", "sigma_xx", "sigma_yy"):
        assert np.abs(b[c] - a[c]).max() <= 1e-9, c
    assert a["q"].max() > 1.0 and a["z"].min() > 2.0        # a loaded, connected packing
    sc, sd = cpu.summary(), dev.summary()
    assert abs(sd["strength"] - sc["strength"]) <= 1e-9
    assert sd["strain_at_peak"] == sc["strain_at_peak"] and sd["stop_reason"] == "max_strain"
    assert sd["steps"] == sc["steps"] == 120
    scale = np.abs(cpu.sim.state.positions).max()
    assert np.abs(dev.sim.state.positions - cpu.sim.state.positions).max() <= 1e-9 * scale
    assert dev.sim.state.time == cpu.sim.state.time


def test_a_device_test_gives_the_same_bits_twice_and_when_split(small):
    """Two unbroken device tests, and one stopped in the middle of a record window by
    max_steps (its window sums carried on the host) then continued, give the same bits."""
    over = dict(max_strain=0.002, sample_steps=10)
    runs = [_test_on(small, "cuda", **over) for _ in range(3)]
    runs[0].run()
    runs[1].run()
    split = runs[2]
    assert split.run(max_steps=10) == "running"
    assert split.acc[2] == 1.0 and len(split.rows["q"]) == 1   # one stress sample, no row
    assert split.run() == "done"
    ref = _curves(runs[0])
    for other in runs[1:]:
        for c, v in _curves(other).items():
            assert np.array_equal(v, ref[c]), c
        for name in ("s", "v", "omega", "force", "h", "rate", "stress"):
            assert np.array_equal(getattr(other.sim.state, name),
                                  getattr(runs[0].sim.state, name)), name
        assert other.ref["q_peak"] == runs[0].ref["q_peak"]


def test_tests_in_one_batch_give_the_bits_of_single_tests_and_a_blow_up_ends_one(small):
    """Two tests of different strain rates (different record windows) and a third that blows
    up (time step x 40) advance together: the first two equal the same tests run alone, the
    third ends with its BlowUpError."""
    from sizeeffect.dem.gpu.biaxial import run_tests
    rates = (dict(inertial_number=0.05, max_strain=0.0007),     # one row of 20 steps
             dict(inertial_number=0.04, max_strain=0.0007))     # one row of 40 steps
    alone = [_test_on(small, "cuda", **r) for r in rates]
    for t in alone:
        t.run()
    together = [_test_on(small, "cuda", **r) for r in rates]
    bad = _test_on(small, "cuda", **rates[0])
    bad.sim.dt *= 40.0
    errors = run_tests([together[0], bad, together[1]], threads=THREADS)
    assert errors[0] is None and errors[2] is None
    assert isinstance(errors[1], dem.BlowUpError) and "sample 1 of the batch" in str(errors[1])
    assert alone[0].ref["steps_per_row"] != alone[1].ref["steps_per_row"]
    for a, b in zip(alone, together):
        assert b.status == "done"
        for c, v in _curves(b).items():
            assert np.array_equal(v, _curves(a)[c]), c
        assert np.array_equal(a.sim.state.s, b.sim.state.s)
        assert a.summary()["strength"] == b.summary()["strength"]


def test_dem_biaxial_backend_cuda_on_the_command_line(tmp_path, capsys, monkeypatch):
    """`dem biaxial --backend cuda` gives the CPU command's strength (to 1e-9 sigma3) and
    curve length; without a device: one line naming --backend."""
    import json

    from sizeeffect.cli import main

    def cli(*args):
        with pytest.raises(SystemExit) as exc:
            main([str(a) for a in args])
        cap = capsys.readouterr()
        return exc.value.code, cap.out, cap.err

    sample = tmp_path / "s.h5"
    assert cli("dem", "prepare", "--protocol", "HC", "--size", "6", "--seed", "2",
               "--out", sample)[0] == 0
    short = ["--inertial-number", "0.05", "--max-strain", "0.0015", "--record-strain", "1e-3"]
    out = {}
    for backend in ("cpu", "cuda"):
        code, stdout, err = cli("dem", "biaxial", sample, *short, "--backend", backend,
                                "--out", tmp_path / f"{backend}.h5", "--csv",
                                tmp_path / f"{backend}.csv")
        assert code == 0, err
        out[backend] = json.loads(stdout)
    assert abs(out["cuda"]["strength"] - out["cpu"]["strength"]) <= 1e-9
    assert out["cuda"]["steps"] == out["cpu"]["steps"] > 0
    assert (tmp_path / "cuda.csv").read_text().count("\n") == \
        (tmp_path / "cpu.csv").read_text().count("\n")
    from numba import cuda
    monkeypatch.setattr(cuda, "is_available", lambda: False)
    code, _, err = cli("dem", "biaxial", sample, "--backend", "cuda", "--out",
                       tmp_path / "x.h5")
    assert code != 0 and err.strip().startswith("error: --backend: backend 'cuda': no CUDA")
    assert "\n" not in err.strip()


# ---- one large sample on the whole device: a kernel per phase -----------------------------
def test_the_kernel_per_phase_step_follows_the_cpu_engine_and_repeats_its_bits(small,
                                                                               monkeypatch):
    """A lone sample at or above MULTI_BLOCK_N grains runs a kernel per phase over the grid
    (here N = 36 with the threshold lowered, blocks of 8 grains: 5 blocks): with a small skin
    the list is rebuilt inside the run (springs carried); positions, springs and stress agree
    with the CPU engine (1e-9 relative, 1e-12), the contact set is the same, and a second run
    gives the same bits."""
    from sizeeffect.dem.gpu import runner
    monkeypatch.setattr(runner, "MULTI_BLOCK_N", 32)
    base = small.copy()
    base.control = dem.CellControl.biaxial(axial_strain_rate=0.5, lateral_stress=1.0)
    base.skin = 0.004
    base.state.contacts.valid = False
    assert isinstance(runner.device_batch([_on_gpu(base)], THREADS), runner.DeviceSample)
    cpu = base.copy()
    rc = cpu.run(12)
    runs = [_on_gpu(base), _on_gpu(base)]
    stats = [r.run(12) for r in runs]
    assert rc.rebuilds >= 2 and all(s.rebuilds == rc.rebuilds for s in stats)  # one forced
    a, b = cpu.state, runs[0].state
    scale = np.abs(a.positions).max()
    assert np.abs(b.positions - a.positions).max() <= 1e-9 * scale
    assert _contact_set(b) == _contact_set(a) and a.contacts.spring.any()
    assert np.abs(b.contacts.spring - a.contacts.spring).max() <= \
        1e-9 * np.abs(a.contacts.spring).max()
    assert np.abs(b.stress - a.stress).max() <= 1e-12 and np.array_equal(b.h, a.h)
    assert b.step == a.step and b.time == a.time
    for name in ("s", "v", "omega", "force", "torque", "h", "rate", "stress"):
        assert np.array_equal(getattr(runs[1].state, name), getattr(b, name)), name
    assert np.array_equal(runs[1].state.contacts.spring, b.contacts.spring)


def test_a_biaxial_test_of_a_large_sample_runs_kernel_per_phase(small, monkeypatch):
    """The device test of a lone sample above MULTI_BLOCK_N (lowered here) samples its
    stress in the per-phase step: its row equals the CPU test's to round-off."""
    from sizeeffect.dem.gpu import runner
    monkeypatch.setattr(runner, "MULTI_BLOCK_N", 32)
    from sizeeffect.dem.gpu import grid
    launches = []
    real = grid.advance
    monkeypatch.setattr(grid, "advance", lambda *a: launches.append(a[4]) or real(*a))
    cpu = _test_on(small, "cpu", max_strain=0.0007)
    dev = _test_on(small, "cuda", max_strain=0.0007)
    assert cpu.run() == dev.run() == "done"
    assert sum(launches) == 20 and len(dev.rows["q"]) == len(cpu.rows["q"]) == 2
    for c in ("step", "time", "z", "z_star", "axial_strain"):
        assert dev.rows[c] == cpu.rows[c], c
    assert abs(dev.rows["q"][-1] - cpu.rows["q"][-1]) <= 1e-9
    assert dev.acc[2] == 0.0 and dev.summary()["strength"] == dev.rows["q"][-1]


def test_a_compression_stage_of_the_preparation_runs_on_the_device(small, monkeypatch):
    """prepare(..., backend="cuda") hands every run to the device: an isotropic compression
    stage (equilibrate, loose tolerances) on a device simulation meets its criteria with
    the CPU engine's loop disabled, and checks the state on the host between runs."""
    from sizeeffect.dem import integrate, prepare
    monkeypatch.setattr(integrate, "integrate", lambda *a: (_ for _ in ()).throw(
        AssertionError("the CPU engine ran")))
    sim = _on_gpu(small)
    params = prepare.PrepParams(check_every=10, stress_tol=0.05, kinetic_tol=1e-3,
                                force_tol=0.5, rate_tol=1e-2)
    log = []
    rep = prepare.equilibrate(sim, params, 1.0, log)
    assert log[-1]["stage"] == "compress" and log[-1]["steps"] >= 10
    assert rep["stress_error"] < 0.05 and sim.state.step == small.state.step + log[-1]["steps"]
    assert sim.backend == "cuda"
    seen = []
    monkeypatch.setattr(prepare, "mix", lambda sim, *a, **k: seen.append(sim.backend))
    monkeypatch.setattr(prepare, "equilibrate", lambda sim, *a, **k: seen.append(sim.backend))
    hc, _ = prepare.prepare_hc(6, 1, backend="cuda")
    assert seen == ["cuda", "cuda"] and hc.backend == "cuda"

"""The device check of the CUDA backend (issue 18): one script, JSON lines on stdout.

    PYTHONPATH=src python bench/dem_gpu.py [--tiny] [--budget-s 420]

1. agreement with the CPU engine: the standard dense packing (N = 4096, one thread block),
   1000 steps of a biaxial-like run (mu = 1, axial strain rate, lateral stress held) on
   both, and N = 44 944 (kernel per phase, :mod:`sizeeffect.dem.gpu.grid`) over 500 steps;
   max position difference relative to the cell, the same contact set, stress difference;
2. particle-steps/s at N = 4096, 44 944 (53^2 packing tiled 4 x 4) and 179 776 (tiled
   8 x 8) on the device (N >= 16 384: kernel per phase) and with the CPU engine on all the
   machine's cores, same script;
3. a batched run of 64 samples at L = 20 (N = 400 each, 64 packings prepared in parallel on
   the CPU), particle-steps/s over the batch;
4. biaxial tests on the device: 64 HC samples at L = 20 (prepared in parallel on the CPU),
   their tests (I = 5e-5, to 0.2 % axial strain) run together (``dem.gpu.biaxial.run_tests``,
   as ``campaign run --gpu`` runs them), sample 0's test also on the CPU: largest q and
   strain differences of its rows, the same steps and rows, particle-steps/s of the batch;
5. the HC L = 212 biaxial test to 3 % strain at I = 5e-5 (N = 44 944, kernel per phase),
   prepared on the device too (``prepare(..., backend="cuda")``: every run of the stages on
   the GPU, the equilibrium checks on the host), within ``--hc212-s`` seconds (default 150;
   0 skips it): prints how far it got (stage and steps of the preparation, or the axial
   strain and peak q of the test) when the budget ends first.

Each device measurement runs whole launches until ``--measure-s`` seconds have passed
(after a warm-up launch that compiles the kernel).  ``--tiny``: numba-cuda's simulator
(NUMBA_ENABLE_CUDASIM=1, set before numba is imported), N = 36 / 64, a few steps: checks the
script end to end on a machine without a GPU; its figures mean nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

TINY = "--tiny" in sys.argv
if TINY:
    os.environ["NUMBA_ENABLE_CUDASIM"] = "1"

import numba  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dem_throughput import ERATE, KN, MU, SKIN, ZETA, dense_packing, tiled  # noqa: E402

from sizeeffect import dem  # noqa: E402
from sizeeffect.dem import gpu  # noqa: E402

#: threads per block of the single-sample device runs (256: the step then keeps its ~250
#: registers a thread within the register file; 512 would spill, ptxas sm_90)
BIG_THREADS = 256


def emit(**kw):
    print(json.dumps(kw), flush=True)


def biaxial_run(sim: dem.Simulation, backend: str, threads: int | None = None) -> dem.Simulation:
    """A copy of the packing from rest under a biaxial control (y at ERATE, x held at 1)."""
    st = sim.state.copy()
    st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    st.contacts.spring[:] = 0.0
    st.rate[:] = 0.0
    run = dem.Simulation(st, dem.ContactLaw(k_n=KN, zeta=ZETA, mu=MU),
                         dem.CellControl.biaxial(ERATE, 1.0), dt=sim.dt, skin=SKIN,
                         threads=threads, backend=backend)
    run.gpu_threads = BIG_THREADS if not TINY else 8
    return run


def timed(run: dem.Simulation, chunk: int, seconds: float) -> tuple[float, int]:
    """particle-steps/s of ``run`` over whole calls of ``chunk`` steps until ``seconds``
    (on the device the state stays resident between calls: one launch a call)."""
    if run.backend == "cuda":
        from sizeeffect.dem.gpu.runner import device_batch
        batch = device_batch([run], threads=run.gpu_threads)
        advance = lambda k: batch.run(k)[0]        # noqa: E731
    else:
        advance = lambda k: run.run(k).steps       # noqa: E731
    advance(min(chunk, 10))                        # compile / warm up
    t0 = time.perf_counter()
    steps = 0
    while True:
        steps += advance(chunk)
        wall = time.perf_counter() - t0
        if wall >= seconds:
            return run.state.n * steps / wall, steps


def _path(n: int) -> str:
    from sizeeffect.dem.gpu import runner
    return "kernel per phase" if n >= runner.MULTI_BLOCK_N else "one block"


def agreement(pack: dem.Simulation, steps: int):
    cpu = biaxial_run(pack, "cpu")
    dev = biaxial_run(pack, "cuda")
    t0 = time.perf_counter()
    rc = cpu.run(steps)
    rd = dev.run(steps)
    a, b = cpu.state, dev.state
    dpos = float(np.abs(a.positions - b.positions).max() / a.lengths.max())
    same = (np.array_equal(a.contacts.i, b.contacts.i)
            and np.array_equal(a.contacts.j, b.contacts.j))
    dstress = float(np.abs(a.stress - b.stress).max())
    emit(check="agreement", n=a.n, path=_path(a.n), steps=steps, max_rel_position=dpos,
         same_contacts=same,
         max_stress_diff=dstress, rebuilds_cpu=rc.rebuilds, rebuilds_gpu=rd.rebuilds,
         ok=bool(same and dpos < 1e-9), wall_s=round(time.perf_counter() - t0, 2))


def throughput(packs, chunk: int, seconds: float, cores: int):
    for pack in packs:
        cpu = biaxial_run(pack, "cpu", threads=cores)
        dev = biaxial_run(pack, "cuda")
        cpu_ps, cpu_steps = timed(cpu, chunk, seconds)
        gpu_ps, gpu_steps = timed(dev, chunk, seconds)
        emit(check="throughput", n=pack.state.n, path=_path(pack.state.n),
             gpu_particle_steps_per_s=gpu_ps,
             cpu_particle_steps_per_s=cpu_ps, cpu_threads=cores, ratio=gpu_ps / cpu_ps,
             gpu_steps=gpu_steps, cpu_steps=cpu_steps)


def _prepare(args):
    n, seed = args
    return dense_packing(n, seed=seed)


def batched(n: int, count: int, chunk: int, seconds: float, cores: int):
    from concurrent.futures import ProcessPoolExecutor
    t0 = time.perf_counter()
    jobs = [(n, 100 + k) for k in range(count)]
    if TINY:
        packs = [_prepare(j) for j in jobs]
    else:
        with ProcessPoolExecutor(cores) as pool:
            packs = list(pool.map(_prepare, jobs))
    prep = time.perf_counter() - t0
    sims = [biaxial_run(p, "cuda") for p in packs]
    from sizeeffect.dem.gpu.runner import DeviceBatch
    batch = DeviceBatch(sims, threads=8 if TINY else 128)
    batch.run(min(chunk, 10))                      # compile / warm up
    t0 = time.perf_counter()
    steps = 0
    while True:
        steps += batch.run(chunk)[0]
        wall = time.perf_counter() - t0
        if wall >= seconds:
            break
    total = sum(s.state.n for s in sims) * steps / wall
    emit(check="batched", samples=count, n_each=n, steps=steps,
         gpu_particle_steps_per_s=total, prepare_s=round(prep, 1))


def _prepare_hc(args):
    from sizeeffect.dem.prepare import PrepParams, prepare
    size, seed = args
    sim, summary, _ = prepare("HC", size, seed, PrepParams())
    return sim, summary


def biaxial_tests(size: int, count: int, params: dict, cores: int):
    """``count`` HC samples at ``size``, their tests together on the device; sample 0's on
    the CPU too (the rows compared)."""
    from concurrent.futures import ProcessPoolExecutor

    from sizeeffect.dem.biaxial import BiaxialParams, BiaxialTest
    from sizeeffect.dem.gpu.biaxial import run_tests
    t0 = time.perf_counter()
    jobs = [(size, 200 + k) for k in range(count)]
    if TINY:
        prepared = [_prepare_hc(j) for j in jobs]
    else:
        with ProcessPoolExecutor(cores) as pool:
            prepared = list(pool.map(_prepare_hc, jobs))
    prep = time.perf_counter() - t0
    bp = BiaxialParams(**params)
    cpu = BiaxialTest.start(prepared[0][0].copy(), bp, prepared[0][1])
    t0 = time.perf_counter()
    cpu.run()
    cpu_wall = time.perf_counter() - t0
    tests = []
    for sim, summary in prepared:
        test = BiaxialTest.start(sim, bp, summary)
        sim.backend = "cuda"
        tests.append(test)
    t0 = time.perf_counter()
    errors = run_tests(tests)
    wall = time.perf_counter() - t0
    a, b = cpu.rows, tests[0].rows
    same = len(a["q"]) == len(b["q"]) and a["step"] == b["step"]
    dq = float(np.abs(np.subtract(a["q"], b["q"])).max()) if same else None
    dea = float(np.abs(np.subtract(a["axial_strain"], b["axial_strain"])).max()) \
        if same else None
    steps = sum(t.summary()["steps"] * t.sim.state.n for t in tests)
    emit(check="biaxial_tests", samples=count, size=size, params=params, rows=len(b["q"]),
         same_steps_and_rows=same, max_q_diff_sample0=dq, max_axial_strain_diff_sample0=dea,
         strength_cpu_sample0=cpu.summary()["strength"],
         strength_gpu_sample0=tests[0].summary()["strength"],
         failed=sum(e is not None for e in errors), gpu_wall_s=round(wall, 2),
         gpu_particle_steps_per_s=steps / wall,
         cpu_particle_steps_per_s_sample0=cpu.summary()["steps"] * cpu.sim.state.n / cpu_wall,
         prepare_s=round(prep, 1), ok=bool(same and dq is not None and dq < 1e-6))


class _OutOfTime(Exception):
    pass


def hc_test(size: int, budget_s: float, prep, biax: dict, chunk: int):
    """An HC sample at ``size`` prepared on the device, then its test, within ``budget_s``."""
    from sizeeffect.dem.biaxial import BiaxialParams, BiaxialTest
    from sizeeffect.dem.prepare import prepare
    t0 = time.perf_counter()
    where = {}

    def watch(stage, steps, report):
        where.update(stage=stage, steps=steps)
        if time.perf_counter() - t0 > budget_s:
            raise _OutOfTime

    base = dict(check="hc212_biaxial", size=size, n=size * size, budget_s=budget_s,
                test_params=biax)
    try:
        sim, summary, log = prepare("HC", size, 1, prep, progress=watch, backend="cuda")
    except _OutOfTime:
        emit(**base, finished=False, stopped_in="preparation on the device", **where,
             wall_s=round(time.perf_counter() - t0, 1))
        return
    prep_s = time.perf_counter() - t0
    test = BiaxialTest.start(sim, BiaxialParams(**biax), summary)
    t1 = time.perf_counter()
    while test.status == "running" and time.perf_counter() - t0 < budget_s:
        test.run(max_steps=chunk)
    s = test.summary()
    test_s = time.perf_counter() - t1
    emit(**base, finished=test.status == "done", prep_steps=summary["steps"],
         prep_s=round(prep_s, 1), phi=summary["phi"], z_star=summary["z_star"],
         test_steps=s["steps"], axial_strain=s["final_axial_strain"], strength=s["strength"],
         strain_at_peak=s["strain_at_peak"], stop_reason=s["stop_reason"],
         test_s=round(test_s, 1),
         test_particle_steps_per_s=s["steps"] * s["n_grains"] / max(test_s, 1e-9))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="simulator, tiny sizes")
    ap.add_argument("--measure-s", type=float, default=None,
                    help="seconds per throughput measurement (default 8, tiny 0)")
    ap.add_argument("--hc212-s", type=float, default=None,
                    help="seconds for the HC L = 212 preparation and test on the device "
                         "(default 150, tiny 20: L = 6 with loose tolerances; 0: skip)")
    args = ap.parse_args(argv)
    from numba import cuda
    gpu.require()
    device = "cuda simulator" if TINY else cuda.get_current_device().name
    if isinstance(device, bytes):
        device = device.decode()
    cores = os.cpu_count() or 1
    emit(check="device", device=device, cpu_cores=cores, numba=numba.__version__)
    seconds = args.measure_s if args.measure_s is not None else (0.0 if TINY else 8.0)
    t0 = time.perf_counter()
    if TINY:
        from sizeeffect.dem.gpu import runner
        runner.MULTI_BLOCK_N = 100          # N = 144 takes the kernel-per-phase path here
        pack = dense_packing(36)
        agreement(pack, 10)
        agreement(tiled(pack, 2), 5)
        throughput([pack, tiled(pack, 2)], 5, seconds, cores)
        batched(36, 3, 5, seconds, cores)
        biaxial_tests(6, 2, dict(inertial_number=0.05, max_strain=0.0015,
                                 record_strain=1e-3), cores)
    else:
        pack = dense_packing(4096)
        agreement(pack, 1000)
        small = dense_packing(2809)
        agreement(tiled(small, 4), 500)
        throughput([pack, tiled(small, 4), tiled(small, 8)], 200, seconds, cores)
        batched(400, 64, 1000, seconds, cores)
        biaxial_tests(20, 64, dict(inertial_number=5e-5, max_strain=0.002), cores)
    budget = args.hc212_s if args.hc212_s is not None else (20.0 if TINY else 150.0)
    if budget <= 0:
        emit(check="hc212_biaxial", skipped=True, reason="--hc212-s 0")
    elif TINY:
        from sizeeffect.dem.prepare import PrepParams
        loose = PrepParams(dt_fraction=0.2, gas_speed=0.3, check_every=100, stress_tol=0.02,
                           kinetic_tol=1e-4, force_tol=0.05, rate_tol=1e-3,
                           compression_rate=0.05)
        hc_test(6, budget, loose, dict(inertial_number=0.05, max_strain=0.0015), 20)
    else:
        from sizeeffect.dem.prepare import PrepParams
        hc_test(212, budget, PrepParams(), dict(inertial_number=5e-5, max_strain=0.03,
                                                softening_drop=0.0), 20000)
    emit(check="total", wall_s=round(time.perf_counter() - t0, 1))


if __name__ == "__main__":
    main()

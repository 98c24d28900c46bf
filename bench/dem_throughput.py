"""DEM throughput: sizeeffect against LAMMPS gran/hooke/history on the same packing.

Builds the standard dense packing (N = 4096 by default, areas uniform, D_max = 3 D_min) by a
frictionless isotropic compression to sigma3 = 1 (Phi ~ 0.85) with this engine, exports it as
a LAMMPS data file, then runs both codes from rest under a slow axial compression (fix deform
erate on y) with mu = 1, the same k_n, damping, dt and skin, both on all cores.
Prints one figure per line, then ``ratio_vs_lammps: X`` (N = 4096) and
``ratio_vs_lammps_45k: Y`` (N = 44944 = 212^2, the paper's largest sample: a 53 x 53 packing
tiled 4 x 4, ``--steps-45k`` steps), both measured in the same run.

    .venv/bin/python bench/dem_throughput.py [--n 4096] [--steps 20000] [--steps-45k 3000]
        [--no-45k] [--scaling] [--single] [--packing FILE]

``--scaling`` adds the cost per particle-step of sizeeffect for N = 1024 ... 65536 (16384 and
65536: the 4096 packing tiled 2 x 2 and 4 x 4); ``--single`` adds 1 thread against 1 rank,
also per CPU second (less sensitive to other load on a shared machine); ``--packing`` reuses
(or writes) the packing checkpoint.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

from sizeeffect import dem

PEER = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "bench", "lammps_peer.sh")
if not os.path.exists(PEER):
    PEER = "/work/shared/bench/lammps_peer.sh"

KN = 1000.0
ZETA = 0.98
MU = 1.0
ERATE = 1e-4
SKIN = 0.1


def dense_packing(n: int, seed: int = 2024) -> dem.Simulation:
    """Square lattice of spacing D_max with random diameters and a small random velocity,
    squeezed frictionless at a strain rate to Phi = 0.75, then brought to an isotropic stress
    sigma3 = 1 under stress control, quenching the granular gas every 1000 steps."""
    side = int(round(math.sqrt(n)))
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    d = dem.sample_diameters(side * side, rng)
    g = np.arange(side) + 0.5
    x, y = np.meshgrid(g, g)
    st = dem.make_state(np.c_[x.ravel(), y.ravel()], d, (side, side),
                        velocities=0.05 * rng.standard_normal((side * side, 2)))
    fast = dem.AxisControl.strain_rate(0.05)
    sim = dem.Simulation(st, dem.ContactLaw(k_n=KN, zeta=ZETA, mu=0.0),
                         dem.CellControl(fast, fast), skin=SKIN)
    while dem.packing_fraction(st) < 0.75:
        sim.run(1000)
    sim.control = dem.CellControl.isotropic_stress(1.0, cell_mass=1.0, max_rate=0.01)
    zero_v, zero_w = np.zeros((st.n, 2)), np.zeros(st.n)
    for _ in range(60):
        st.set_velocities(v=zero_v, omega=zero_w)
        sim.run(1000)
        if dem.packing_fraction(st) > 0.835 and abs(st.stress[0, 0] + st.stress[1, 1] - 2) < 0.1:
            break
    return sim


def cached_packing(path: str | None, n: int = 4096) -> dem.Simulation:
    """The packing checkpoint at ``path`` if it exists, else :func:`dense_packing` of ``n``
    grains (saved to ``path`` when one is given)."""
    if path and os.path.exists(path):
        return dem.load_checkpoint(path)
    sim = dense_packing(n)
    if path:
        dem.save_checkpoint(path, sim)
    return sim


def tiled(sim: dem.Simulation, k: int) -> dem.Simulation:
    """The packing repeated k x k times (a periodic packing of k^2 N grains with the same
    local structure; grains numbered tile by tile)."""
    st = sim.state
    lx, ly = st.lengths
    x = st.positions
    tiles = [x + np.array([a * lx, b * ly]) for b in range(k) for a in range(k)]
    big = dem.make_state(np.concatenate(tiles), np.tile(st.diameters, k * k), (k * lx, k * ly))
    return dem.Simulation(big, sim.law, sim.control, dt=sim.dt, skin=sim.skin)


def bench_sizeeffect(sim: dem.Simulation, steps: int, threads: int | None = None,
                     cpu: bool = False):
    """particle-steps/s (wall clock, or CPU time of this process when ``cpu``) of a
    biaxial-like run (y at ERATE, x fixed) with mu = 1, from rest; and the rebuild count."""
    st = sim.state.copy()
    st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    st.contacts.spring[:] = 0.0
    st.rate[:] = 0.0
    run = dem.Simulation(st, dem.ContactLaw(k_n=KN, zeta=ZETA, mu=MU),
                         dem.CellControl(dem.AxisControl.strain_rate(0.0),
                                         dem.AxisControl.strain_rate(ERATE)),
                         dt=sim.dt, skin=SKIN, threads=threads)
    run.run(10)                                   # compile / warm up
    clock = time.process_time if cpu else time.perf_counter
    t0 = clock()
    r = run.run(steps)
    return st.n * r.steps / (clock() - t0), r.rebuilds


def lammps_gamma(sim: dem.Simulation) -> float:
    """LAMMPS' gamma_n (per unit mass) giving the damping of ``sim``'s law for the mean
    reduced mass (m_mean / 2): m_eff gamma_L = 2 zeta sqrt(m_eff k_n)  ->
    gamma_L = 2 zeta sqrt(k_n / m_eff)."""
    m_eff = 0.5 * float(np.mean(sim.state.mass))
    return 2.0 * sim.law.zeta * math.sqrt(sim.law.k_n / m_eff)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--ranks", type=int, default=os.cpu_count())
    ap.add_argument("--scaling", action="store_true")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--single", action="store_true",
                    help="also compare 1 thread with 1 rank (wall clock and CPU time)")
    ap.add_argument("--packing", help="reuse a packing checkpoint (written if missing)")
    ap.add_argument("--steps-45k", type=int, default=3000)
    ap.add_argument("--no-45k", action="store_true", help="leave out the N = 44944 figure")
    args = ap.parse_args(argv)
    print(f"load_average: {os.getloadavg()[0]:.2f}")
    print(f"threads: {numba.get_num_threads()}")
    t0 = time.perf_counter()
    sim = cached_packing(args.packing, args.n)
    m = dem.measure(sim.state, frictional=False)
    print(f"packing_n: {sim.state.n}")
    print(f"packing_phi: {m['phi']:.4f}")
    print(f"packing_build_s: {time.perf_counter() - t0:.1f}")
    print(f"dt: {sim.dt:.6g}")
    # LAMMPS first: OpenMP threads of ours that spin (OMP_WAIT_POLICY=ACTIVE) while LAMMPS
    # runs would steal its cores (seen: 8e6 instead of 1.8e7 particle-steps/s at 2 ranks)
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "packing.data")
        dem.export_lammps(data, sim.state)

        def lammps(ranks, on=sim, steps=args.steps, path=data):
            cmd = ["bash", PEER, path, str(steps), repr(on.dt), repr(KN),
                   repr(lammps_gamma(on)), repr(MU), repr(SKIN), str(ranks), repr(ERATE)]
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            # LAMMPS keeps its own OpenMP defaults: our OMP_WAIT_POLICY is not passed on
            peer_env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
            out = subprocess.run(cmd, capture_output=True, text=True, env=peer_env)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            if out.returncode != 0:
                print(out.stdout + out.stderr, file=sys.stderr)
                raise SystemExit("LAMMPS peer failed")
            line = [ln for ln in out.stdout.splitlines()
                    if ln.startswith("lammps_particle_steps_per_s")][-1]
            cpu_s = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
            return float(line.split(":")[1]), on.state.n * steps / cpu_s, cmd

        lam = lam45 = None
        if not args.no_lammps:
            lam, _, cmd = lammps(args.ranks)
            print("lammps_command: " + " ".join(cmd[:2]) + " DATA " + " ".join(cmd[3:]))
        if not args.no_45k:
            big = tiled(dense_packing(53 * 53), 4)
            data45 = os.path.join(tmp, "packing45k.data")
            dem.export_lammps(data45, big.state)
            print(f"packing_45k_n: {big.state.n}")
            if not args.no_lammps:
                lam45 = lammps(args.ranks, big, args.steps_45k, data45)[0]
            ours45, _ = bench_sizeeffect(big, args.steps_45k)
            print(f"sizeeffect_45k_particle_steps_per_s: {ours45:.4g}")
        ours, rebuilds = bench_sizeeffect(sim, args.steps)
        print(f"sizeeffect_rebuilds: {rebuilds}")
        print(f"sizeeffect_particle_steps_per_s: {ours:.4g}")
        if args.scaling:
            small = dense_packing(1024)
            for n, s in ((1024, small), (4096, sim), (16384, tiled(sim, 2)), (65536, tiled(sim, 4))):
                steps = max(500, int(4e7 / n))
                ps, _ = bench_sizeeffect(s, steps)
                cpu1, _ = bench_sizeeffect(s, steps, threads=1, cpu=True)
                print(f"scaling_n_{s.state.n}_ns_per_particle_step: {1e9 / ps:.2f}  "
                      f"(1 thread, per CPU second: {1e9 / cpu1:.2f})")
        if args.single and not args.no_lammps:
            ours1 = bench_sizeeffect(sim, args.steps, threads=1)[0]
            ours1_cpu = bench_sizeeffect(sim, args.steps, threads=1, cpu=True)[0]
            l1, l1_cpu, _ = lammps(1)
            print(f"sizeeffect_1_thread_particle_steps_per_s: {ours1:.4g}")
            print(f"lammps_1_rank_particle_steps_per_s: {l1:.4g}")
            print(f"ratio_1_thread_vs_1_rank: {ours1 / l1:.3f}")
            print(f"sizeeffect_1_thread_particle_steps_per_cpu_s: {ours1_cpu:.4g}")
            print(f"lammps_1_rank_particle_steps_per_cpu_s: {l1_cpu:.4g}  (setup included)")
            print(f"ratio_per_cpu_s_1_thread_vs_1_rank: {ours1_cpu / l1_cpu:.3f}")
    print(f"load_average_end: {os.getloadavg()[0]:.2f}")
    if lam is not None:
        print(f"lammps_particle_steps_per_s: {lam:.4g}")
        print(f"ratio_vs_lammps: {ours / lam:.3f}")
    if lam45 is not None:
        print(f"lammps_45k_particle_steps_per_s: {lam45:.4g}")
        print(f"ratio_vs_lammps_45k: {ours45 / lam45:.3f}")


if __name__ == "__main__":
    main()

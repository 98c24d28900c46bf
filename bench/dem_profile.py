"""Where a DEM step's time goes: the phases of one step timed apart, per particle-step.

On the standard dense packing of ``bench/dem_throughput.py`` (N = 4096, or ``--tile k`` for
k^2 N grains) under the throughput run's slow axial compression with mu = 1: the whole step
(``Simulation.run``), the pair kernel (:func:`.contacts.pair_forces`; on the whole list and on
the active sub-list a one-thread run evaluates, :mod:`.active`), the per-grain gather
fused with the next drift (``integrate._gather``), the cell update, and the pieces of a
neighbour-list rebuild (cell-list search, spring transfer, per-grain index) with how often
the run rebuilt.  One thread, CPU time of this process (robust to other load), the fastest
of ``--repeat`` rounds.  ``--orders`` adds the cost of the grain numbering: the step with the
lattice-born order, a random renumbering and the random one re-sorted by ``dem.strip_order``.
Prints one figure per line.

    NUMBA_NUM_THREADS=1 .venv/bin/python bench/dem_profile.py [--packing FILE] [--tile 2]
        [--orders]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import dem_throughput as tp  # noqa: E402

from sizeeffect import dem  # noqa: E402
from sizeeffect.dem import active, contacts, integrate, neighbors  # noqa: E402


def per_particle(fn, n, reps, rounds):
    """Fastest CPU time per call of ``fn`` over ``rounds`` rounds of ``reps`` calls, in ns
    per grain."""
    fn()
    best = float("inf")
    for _ in range(rounds):
        t0 = time.process_time()
        for _ in range(reps):
            fn()
        best = min(best, (time.process_time() - t0) / reps)
    return best / n * 1e9


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--packing", help="packing checkpoint (written if missing)")
    ap.add_argument("--tile", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--orders", action="store_true")
    a = ap.parse_args(argv)
    base = tp.cached_packing(a.packing)
    if a.tile > 1:
        base = tp.tiled(base, a.tile)
    st = base.state.copy()
    st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    st.contacts.spring[:] = 0.0
    st.rate[:] = 0.0
    sim = dem.Simulation(st, dem.ContactLaw(k_n=tp.KN, zeta=tp.ZETA, mu=tp.MU),
                         dem.CellControl(dem.AxisControl.strain_rate(0.0),
                                         dem.AxisControl.strain_rate(tp.ERATE)),
                         dt=base.dt, skin=tp.SKIN, threads=1)
    sim.run(2000)
    n = st.n
    steps = max(200, int(4e6 / n))
    best, rebuilds = float("inf"), 0
    for _ in range(a.repeat):
        t0 = time.process_time()
        r = sim.run(steps)
        best = min(best, time.process_time() - t0)
        rebuilds += r.rebuilds
    c = st.contacts
    print(f"n_grains: {n}")
    print(f"pairs_per_grain: {c.size / n:.3f}")
    print(f"contacts_per_grain: {np.count_nonzero(c.fn > 0) / n:.3f}")
    print(f"step_ns_per_particle: {best / steps / n * 1e9:.2f}")
    print(f"rebuilds_per_1000_steps: {1000 * rebuilds / (a.repeat * steps):.3f}")
    g, pairs, cell, ctrl, num, _, _ = sim.kernel_view()
    integrate._pack_static(g.s, g.v, g.omega, g.radius, g.packed, g.omega_half)
    csum = np.zeros(4)
    sums = np.zeros(6)
    s_copy = g.s.copy()

    fl = integrate.flat_views(g, pairs)
    work = integrate.new_work(n)
    fl_copy = fl._replace(s=s_copy.reshape(-1))

    def pair_kernel():
        integrate._forces(g, fl, pairs, cell, num, num.dt, csum, work)

    # the active sub-list of the state as it is (what a one-thread run evaluates)
    sub = integrate._with_active(pairs, active.make_active(
        fl.packed, fl.s, cell.lengths[0], cell.lengths[1], pairs.i, pairs.j, fl.shift,
        pairs.sqrt_mass, pairs.spring.copy(), fl.f.copy(), pairs.fn.copy(), pairs.ft.copy(),
        sim.active_margin, 2.0 * g.radius.max() + num.skin))

    def pair_kernel_active():
        integrate._forces(g, fl, sub, cell, num, num.dt, csum, work)

    def gather_drift():
        integrate._gather(g, fl_copy, pairs, 0.0, True, cell.lengths[0], cell.lengths[1], 0.0,
                          sums, True, work)

    rate = np.zeros(2)
    lengths = cell.lengths.copy()

    def cell_update():
        integrate._cell_update(lengths, rate, cell.stress, ctrl.kind, ctrl.value, ctrl.mass,
                               ctrl.max_rate, 0.0, 1.0)

    def search():
        neighbors.build_pairs(s_copy, g.radius, cell.lengths[0], cell.lengths[1], num.skin)

    def transfer():
        neighbors.transfer_springs(c.i, c.j, c.spring, c.i, c.j, n)

    def index():
        neighbors.build_csr(c.i, c.j, n)

    reps = steps
    print(f"pair_kernel_ns_per_particle: {per_particle(pair_kernel, n, reps, a.repeat):.2f}"
          "  (the whole list)")
    print(f"active_pairs_per_grain: {sub.active.i.size / n:.3f}")
    print(f"pair_kernel_active_ns_per_particle: "
          f"{per_particle(pair_kernel_active, n, reps, a.repeat):.2f}")
    print(f"gather_drift_ns_per_particle: {per_particle(gather_drift, n, reps, a.repeat):.2f}")
    print(f"cell_update_ns_per_particle: {per_particle(cell_update, n, reps, a.repeat):.3f}")
    print(f"rebuild_search_ns_per_particle: {per_particle(search, n, 20, a.repeat):.1f}")
    print(f"rebuild_transfer_ns_per_particle: {per_particle(transfer, n, 20, a.repeat):.1f}")
    print(f"rebuild_index_ns_per_particle: {per_particle(index, n, 20, a.repeat):.1f}")
    if a.orders:
        orders(base, a.repeat)


def orders(base, repeat):
    """ns per particle-step (one thread, CPU time) of the same packing numbered three ways."""
    st = base.state
    rng = np.random.default_rng(np.random.SeedSequence(0))
    shuffled = st.reordered(rng.permutation(st.n))
    variants = {"lattice": st, "random": shuffled,
                "strip": shuffled.reordered(dem.strip_order(shuffled.positions,
                                                            shuffled.lengths))}
    best = {}
    for _ in range(repeat):
        for name, s0 in variants.items():
            s = s0.copy()
            s.set_velocities(v=np.zeros((s.n, 2)), omega=np.zeros(s.n))
            sim = dem.Simulation(s, dem.ContactLaw(k_n=tp.KN, zeta=tp.ZETA, mu=tp.MU),
                                 dem.CellControl(dem.AxisControl.strain_rate(0.0),
                                                 dem.AxisControl.strain_rate(tp.ERATE)),
                                 dt=base.dt, skin=tp.SKIN, threads=1)
            sim.run(10)
            steps = max(100, int(2e7 / s.n))
            t0 = time.process_time()
            sim.run(steps)
            ns = (time.process_time() - t0) / steps / s.n * 1e9
            best[name] = min(best.get(name, ns), ns)
    for name, ns in best.items():
        print(f"order_{name}_ns_per_particle_step: {ns:.2f}")


if __name__ == "__main__":
    main()

"""A/B of the DEM engine against another commit of this package, in one process.

The package of ``--baseline COMMIT`` (``git archive``) is unpacked once under
``--cache-dir`` as the package ``sizeeffect_baseline`` (its modules import each other
relatively; numba's cache stays there between runs).  Both engines start from the same state
— the throughput packing of ``bench/dem_throughput.py`` (``--packing``, optionally tiled
``--tile k``) or a prepared sample (``--sample``), velocities and springs zeroed — under the
throughput run's slow axial compression with mu = 1, run a warm-up, then alternate timed
runs for ``--rounds`` rounds.  Prints whether the state arrays (s, v, omega, force, torque,
stress, springs) are the same bits after the warm-up and at the end, the CPU time per
particle-step of each (fastest round; CPU time of this process, robust to other load) and
``ratio_baseline_vs_this``.  ``--test`` (with ``--sample``) runs the biaxial test itself instead
(``BiaxialTest`` with its default parameters, the compiled test loop of each package, the
state as prepared), so that the figure is the test's per particle-step.

    NUMBA_NUM_THREADS=1 .venv/bin/python bench/dem_ab.py --baseline 9e6dd9e \\
        --packing /tmp/pack4096.h5 [--tile 3] [--sample FILE [--test]] [--threads 1]
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import subprocess
import sys
import tarfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import dem_throughput as tp  # noqa: E402

from sizeeffect import dem  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
FIELDS = ("s", "v", "omega", "force", "torque", "stress")


def baseline_package(commit: str, cache_dir: str):
    """``sizeeffect_baseline.dem`` of ``commit`` (unpacked under ``cache_dir`` once)."""
    sha = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", commit], check=True,
                         capture_output=True, text=True).stdout.strip()
    base = os.path.join(cache_dir, sha)
    pkg = os.path.join(base, "sizeeffect_baseline")
    if not os.path.isdir(pkg):
        tar = subprocess.run(["git", "-C", ROOT, "archive", sha, "src/sizeeffect"], check=True,
                             capture_output=True).stdout
        os.makedirs(base, exist_ok=True)
        with tarfile.open(fileobj=io.BytesIO(tar)) as t:
            t.extractall(base, filter="data")
        os.rename(os.path.join(base, "src", "sizeeffect"), pkg)
    sys.path.insert(0, base)
    return importlib.import_module("sizeeffect_baseline.dem"), sha


def simulation(mod, path: str, threads: int):
    """The state of checkpoint ``path`` at rest under the throughput run's control (mu = 1)."""
    base = mod.load_checkpoint(path)
    st = base.state.copy()
    st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    st.contacts.spring[:] = 0.0
    st.rate[:] = 0.0
    return mod.Simulation(st, mod.ContactLaw(k_n=tp.KN, zeta=tp.ZETA, mu=tp.MU),
                          mod.CellControl(mod.AxisControl.strain_rate(0.0),
                                          mod.AxisControl.strain_rate(tp.ERATE)),
                          dt=base.dt, skin=tp.SKIN, threads=threads)


class _Test:
    """The biaxial test of a prepared sample, run like a :class:`Simulation` (``run(steps)``)."""

    def __init__(self, mod, path: str, threads: int):
        biaxial = importlib.import_module(mod.__name__ + ".biaxial")
        sim, sample, _ = biaxial.load_sample(path)
        sim.threads = threads
        self.test = biaxial.BiaxialTest.start(sim, biaxial.BiaxialParams(), sample)
        self.state = sim.state

    def run(self, steps: int):
        self.test.run(max_steps=steps)


def same_bits(a, b) -> bool:
    return (all(np.asarray(getattr(a, k)).tobytes() == np.asarray(getattr(b, k)).tobytes()
                for k in FIELDS)
            and a.contacts.spring.tobytes() == b.contacts.spring.tobytes())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="commit to compare with (e.g. main)")
    ap.add_argument("--packing", help="throughput packing checkpoint (written if missing)")
    ap.add_argument("--tile", type=int, default=1)
    ap.add_argument("--sample", help="a prepared sample instead of the throughput packing")
    ap.add_argument("--test", action="store_true",
                    help="time the biaxial test of --sample (its compiled loop)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--work", type=float, default=8e6, help="particle-steps per timed run")
    ap.add_argument("--cache-dir", default="/tmp/sizeeffect_ab")
    a = ap.parse_args(argv)
    old, sha = baseline_package(a.baseline, a.cache_dir)
    if a.sample:
        path = a.sample
    else:
        packing = tp.cached_packing(a.packing)
        path = os.path.join(a.cache_dir, f"packing_tile{a.tile}.h5")
        dem.save_checkpoint(path, tp.tiled(packing, a.tile) if a.tile > 1 else packing)
    make = _Test if (a.test and a.sample) else simulation
    sims = {"baseline": make(old, path, a.threads), "this": make(dem, path, a.threads)}
    for sim in sims.values():
        sim.run(300)
    print(f"baseline: {sha}")
    print(f"load_average: {os.getloadavg()[0]:.2f}")
    n = sims["this"].state.n
    print(f"n_grains: {n}")
    print(f"same_bits_after_warm_up: {same_bits(sims['baseline'].state, sims['this'].state)}")
    steps = max(100, int(a.work / n))
    best = dict.fromkeys(sims, float("inf"))
    for _ in range(a.rounds):
        for name, sim in sims.items():
            t0 = time.process_time()
            sim.run(steps)
            best[name] = min(best[name], time.process_time() - t0)
    print(f"same_bits_at_end: {same_bits(sims['baseline'].state, sims['this'].state)} "
          f"(step {sims['this'].state.step})")
    for name, t in best.items():
        print(f"{name}_ns_per_particle_step: {t / steps / n * 1e9:.2f}")
    print(f"ratio_baseline_vs_this: {best['baseline'] / best['this']:.3f}")
    print(f"load_average_end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

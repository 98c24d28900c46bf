"""The active sub-list of the one-thread pair kernel (``dem.active``): margins side by side.

Runs the biaxial test of a prepared sample (``BiaxialTest`` with its defaults, one thread)
once per margin and round, the margins alternating in one process, margin 0 (every pair
evaluated: the engine without the sub-list) first in each round.  ``--steps N``: the first N
steps of the test; default: the whole test (softening stop).  Prints per margin the CPU time
(fastest round), ns per particle-step, the ratio against margin 0, whether the state and the
curves are the same bits as margin 0's, and q_peak.

    NUMBA_NUM_THREADS=1 .venv/bin/python bench/dem_active.py --sample FILE \\
        [--margins 0 0.001 0.0025 0.005 0.01] [--rounds 2] [--steps 100000]
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sizeeffect.dem.biaxial import BiaxialParams, BiaxialTest, load_sample  # noqa: E402


def one_test(path: str, margin: float, steps: int | None):
    sim, sample, _ = load_sample(path)
    sim.threads = 1
    sim.active_margin = margin
    test = BiaxialTest.start(sim, BiaxialParams(), sample)
    step0 = sim.state.step
    t = time.process_time()
    test.run(max_steps=steps)
    cpu = time.process_time() - t
    st, c = sim.state, sim.state.contacts
    bits = b"".join(np.asarray(a).tobytes() for a in (
        st.s, st.v, st.omega, st.force, st.torque, st.stress, c.spring, c.f, c.fn, c.ft,
        *(np.asarray(test.rows[k]) for k in sorted(test.rows))))
    return cpu, st.step - step0, st.n, bits, test.ref["q_peak"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", required=True, help="prepared sample (dem prepare --out)")
    ap.add_argument("--margins", type=float, nargs="+", default=[0.0, 0.0025])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=None, help="test steps (default: whole)")
    a = ap.parse_args(argv)
    margins = [0.0] + [m for m in a.margins if m != 0.0]
    best, ref_bits, same, peak, steps, n = {}, None, {}, {}, 0, 0
    one_test(a.sample, margins[-1], 2000)                    # compile / load the kernels
    print(f"load_average: {os.getloadavg()[0]:.2f}")
    for r in range(a.rounds):
        for m in margins:
            cpu, steps, n, bits, q = one_test(a.sample, m, a.steps)
            if m == 0.0 and ref_bits is None:
                ref_bits = bits
            same[m] = same.get(m, True) and bits == ref_bits
            best[m] = min(best.get(m, np.inf), cpu)
            peak[m] = q
            print(f"round {r} margin {m:g}: {cpu:.2f} CPU s", flush=True)
    print(f"test_steps: {steps}  n_grains: {n}")
    for m in margins:
        print(f"margin {m:g}: cpu_s {best[m]:.2f}  ns_per_particle_step "
              f"{best[m] / steps / n * 1e9:.2f}  ratio_vs_margin_0 {best[0.0] / best[m]:.3f}  "
              f"same_bits {same[m]}  q_peak {peak[m]!r}")
    print(f"load_average_end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

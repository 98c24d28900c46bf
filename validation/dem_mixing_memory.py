"""Does the mixed gas remember the initial square lattice? (issue 15, "the L = 10 excess")

    NUMBA_NUM_THREADS=1 .venv/bin/python validation/dem_mixing_memory.py structure \
        [--sizes 8 10 12 20 40] [--mix 1 3 10] [--seeds 1 2 3]
    NUMBA_NUM_THREADS=1 .venv/bin/python validation/dem_mixing_memory.py strength \
        [--size 12] [--seeds 1 ... 10] [--arms mix1 mix10 rsa]
    .venv/bin/python validation/dem_mixing_memory.py report
    .venv/bin/python validation/dem_mixing_memory.py figure

``structure``: stages 1-2 of the preparation (lattice, mixing gas) at each L and mixing
length ``mix_distance`` (D_max), then three measures of square-lattice memory, each ~1 for
positions without memory: N S (S = :func:`~sizeeffect.dem.prepare.lattice_order`, the
structure factor at the lattice's wave vectors 2 pi (1, 0), (0, 1)); the bond-orientational
order N_b |<exp(4 i theta)>|^2 over the bonds of length < 1.25 D_max (the square lattice's
first shell; N_b on the lattice itself); and g(r) at r = 1, sqrt 2, 2 D_max (the lattice's
shells); and S_low, the structure factor at wavelengths > 4 D_max (density fluctuations; 0 on
the lattice).  The reference without memory ("rsa"): random sequential addition of the same disks,
without overlap, in the same cell (Phi ~ 0.44).  Rows to docs/data/dem_mixing_memory.csv.

``strength``: HC samples at L = ``--size`` on paired seeds (the seed of ``dem prepare
--seed``), biaxial test at I = 5e-5 to 6 % axial strain without the softening stop; arms
``mixD`` (mixing length D D_max, the rest default) and ``rsa`` (the RSA configuration
compressed directly, no lattice, no mixing).  Rows to docs/data/dem_mixing_strength.csv.

``report``: the paired differences of each arm against ``mix1`` (mean ± s.e., paired t and
Wilcoxon p), from the rows at the current default time step (column ``dt_fraction``; seeds 1-4
were run while it was briefly 0.1).

``figure``: docs/figures/dem_mixing_memory.png from both files (strength: the same rows).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from sizeeffect.dem.biaxial import BiaxialParams, BiaxialTest
from sizeeffect.dem.cell import CellControl
from sizeeffect.dem.contacts import ContactLaw
from sizeeffect.dem.integrate import Simulation
from sizeeffect.dem.particles import make_state, sample_diameters
from sizeeffect.dem.prepare import (PrepParams, equilibrate, lattice_order, lattice_state, mix,
                                    seed_streams, summarize)

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"
SHELLS = (1.0, math.sqrt(2.0), 2.0)


def rsa_state(size: int, rng: np.random.Generator):
    """The lattice stage's disks (same diameter draw) placed by random sequential addition,
    largest first, without overlap, in the L x L periodic cell."""
    d = np.sort(sample_diameters(size * size, rng))[::-1]
    pos = np.empty((d.size, 2))
    for k in range(d.size):
        while True:
            p = rng.random(2) * size
            dx = pos[:k] - p
            dx -= size * np.round(dx / size)
            if not np.any(np.hypot(dx[:, 0], dx[:, 1]) < 0.5 * (d[:k] + d[k])):
                break
        pos[k] = p
    return make_state(pos, d, (float(size), float(size)))


def _pairs(x, lengths, rmax):
    """Minimum-image separations (i < j) shorter than rmax: (dx, dy, r)."""
    dx = x[:, None, :] - x[None, :, :]
    dx -= lengths * np.round(dx / lengths)
    r = np.hypot(dx[..., 0], dx[..., 1])
    i, j = np.triu_indices(len(x), 1)
    keep = r[i, j] < rmax
    return dx[i[keep], j[keep]], r[i[keep], j[keep]]


def low_q_structure(x, lengths, qmax: float = 1.6) -> float:
    """Mean structure factor S(q) = |sum exp(i q.x)|^2 / N over the cell's wave vectors with
    0 < |q| < qmax (wavelengths > 4 D_max): the density fluctuations at long wavelengths (0 on
    the lattice, ~0.1-0.2 for a disordered gas at Phi ~ 0.44)."""
    nmax = [int(qmax * lx / (2 * np.pi)) + 1 for lx in lengths]
    vals = []
    for i in range(-nmax[0], nmax[0] + 1):
        for j in range(0, nmax[1] + 1):
            if j == 0 and i <= 0:
                continue
            q = 2 * np.pi * np.array([i / lengths[0], j / lengths[1]])
            if np.hypot(*q) < qmax:
                vals.append(abs(np.exp(1j * x @ q).sum()) ** 2 / len(x))
    return float(np.mean(vals))


def memory(state) -> dict:
    """N S, the bond-orientational N_b |psi4|^2 and g at the lattice shells."""
    x, n, lengths = state.positions, state.n, state.lengths
    out = {"NS": n * lattice_order(state), "S_low": low_q_structure(x, lengths)}
    dx, r = _pairs(x, lengths, 2.2)
    bond = r < 1.25
    theta = np.arctan2(dx[bond, 1], dx[bond, 0])
    out["n_bonds"] = int(bond.sum())
    out["Npsi4"] = float(np.abs(np.exp(4j * theta).sum()) ** 2 / max(1, bond.sum()))
    density = n / float(np.prod(lengths))
    for r0, name in zip(SHELLS, ("g_1", "g_sqrt2", "g_2")):
        w = 0.1
        shell = np.pi * ((r0 + w / 2) ** 2 - (r0 - w / 2) ** 2)
        out[name] = float(2 * np.sum(np.abs(r - r0) < w / 2) / (n * density * shell))
    return out


def structure(a) -> None:
    path = DATA / "dem_mixing_memory.csv"
    new = not path.exists()
    with open(path, "a", newline="") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(["size", "seed", "arm", "mix_distance", "mix_steps", "NS", "S_low",
                        "Npsi4", "n_bonds", "g_1", "g_sqrt2", "g_2"])
        for size in a.sizes:
            for seed in a.seeds:
                r_lat, r_mix, _ = seed_streams(seed)
                rows = [("lattice", 0.0, 0, memory(lattice_state(size, r_lat)))]
                rows.append(("rsa", 0.0, 0, memory(rsa_state(size, seed_streams(seed)[0]))))
                for dist in a.mix:
                    params = PrepParams(mix_distance=dist)
                    sim = _lattice_sim(size, seed, params)
                    log = []
                    mix(sim, params, seed_streams(seed)[1], log)
                    rows.append(("mix", dist, log[-1]["steps"], memory(sim.state)))
                for arm, dist, steps, m in rows:
                    w.writerow([size, seed, arm, dist, steps, f"{m['NS']:.4g}",
                                f"{m['S_low']:.4g}", f"{m['Npsi4']:.4g}", m["n_bonds"], f"{m['g_1']:.4g}",
                                f"{m['g_sqrt2']:.4g}", f"{m['g_2']:.4g}"])
                    print(size, seed, arm, dist, steps, {k: round(v, 3) for k, v in m.items()},
                          flush=True)
                fh.flush()


def _lattice_sim(size, seed, params):
    st = lattice_state(size, seed_streams(seed)[0])
    dt = params.dt_fraction * math.sqrt(st.mass.min() / params.stiffness)
    return Simulation(st, ContactLaw(k_n=params.stiffness, zeta=0.0, mu=0.0),
                      CellControl.fixed(), dt=dt)


def hc_sample(size: int, seed: int, arm: str):
    """An HC sample of ``arm`` (``mixD`` or ``rsa``): (sim, summary, memory after stage 2)."""
    if arm == "rsa":
        params = PrepParams()
        st = rsa_state(size, seed_streams(seed)[0])
        dt = params.dt_fraction * math.sqrt(st.mass.min() / params.stiffness)
        sim = Simulation(st, ContactLaw(k_n=params.stiffness, zeta=0.0, mu=0.0),
                         CellControl.fixed(), dt=dt)
        log = []
    else:
        d = float(arm[3:])  # a longer mixing needs a longer step limit (a limit only)
        params = PrepParams(mix_distance=d, max_steps=int(PrepParams().max_steps * max(1.0, d)))
        sim = _lattice_sim(size, seed, params)
        log = []
        mix(sim, params, seed_streams(seed)[1], log)
    m = memory(sim.state)
    equilibrate(sim, params, 0.0, log)
    return sim, summarize(sim, "HC", size, log), m


def strength(a) -> None:
    path = DATA / "dem_mixing_strength.csv"
    new = not path.exists()
    biax = BiaxialParams(inertial_number=5e-5, max_strain=0.06, softening_drop=0.0)
    with open(path, "a", newline="") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(["size", "seed", "arm", "phi", "z_star", "NS_mixed", "Npsi4_mixed",
                        "Npsi4_hc", "strength", "strain_at_peak", "dt_fraction"])
        for seed in a.seeds:
            for arm in a.arms:
                sim, summary, m = hc_sample(a.size, seed, arm)
                hc = memory(sim.state)
                test = BiaxialTest.start(sim, biax, summary)
                test.run()
                s = test.summary()
                w.writerow([a.size, seed, arm, f"{summary['phi']:.5f}",
                            f"{summary['z_star']:.4f}", f"{m['NS']:.4g}", f"{m['Npsi4']:.4g}",
                            f"{hc['Npsi4']:.4g}", f"{s['strength']:.5f}",
                            f"{s['strain_at_peak']:.5f}", f"{biax.dt_fraction:g}"])
                fh.flush()
                print(seed, arm, summary["phi"], summary["z_star"], s["strength"], flush=True)


def current_rows(path: Path):
    """The strength rows made at the current default time step (the first four seeds were run
    while the default was briefly 0.1 sqrt(m_min/k_n), issue 14): a frame."""
    import pandas as pd

    st = pd.read_csv(path)
    return st[st.dt_fraction == BiaxialParams().dt_fraction]


def report(_a) -> None:
    """Paired differences of every arm against mix1 at the current time step."""
    from scipy import stats

    st = current_rows(DATA / "dem_mixing_strength.csv")
    wide = st.pivot(index="seed", columns="arm", values="strength")
    for arm in [a for a in wide.columns if a != "mix1"]:
        pair = wide[["mix1", arm]].dropna()
        d = pair[arm] - pair["mix1"]
        n = len(pair)
        print(f"L = {int(st['size'].iloc[0])}, {n} paired seeds: mix1 {pair.mix1.mean():.3f} ± "
              f"{pair.mix1.sem():.3f} (s.d. {pair.mix1.std():.3f}), {arm} {pair[arm].mean():.3f} ± "
              f"{pair[arm].sem():.3f} (s.d. {pair[arm].std():.3f}); {arm} − mix1 = "
              f"{d.mean():+.3f} ± {d.sem():.3f}, paired t p = "
              f"{stats.ttest_rel(pair[arm], pair.mix1).pvalue:.2f}, Wilcoxon p = "
              f"{stats.wilcoxon(pair[arm], pair.mix1).pvalue:.2f}; above 3.4: "
              f"{int((pair.mix1 > 3.4).sum())} / {int((pair[arm] > 3.4).sum())}")


def figure(_a) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from sizeeffect.outputs import save_figure

    mem = pd.read_csv(DATA / "dem_mixing_memory.csv").drop_duplicates(
        ["size", "seed", "arm", "mix_distance"])
    fig, axes = plt.subplots(1, 4, figsize=(18, 4))
    for k, col in enumerate(("NS", "Npsi4", "S_low")):
        ax = axes[k]
        for j, (key, g) in enumerate(mem[mem.arm != "lattice"].groupby(["arm", "mix_distance"])):
            s = g.groupby("size")[col].agg(["mean", "sem"])
            label = "RSA (no memory)" if key[0] == "rsa" else f"mixed {key[1]:g} D_max"
            ax.errorbar(s.index, s["mean"], s["sem"], fmt="o-", capsize=3, label=label,
                        color="k" if key[0] == "rsa" else f"C{j}")
        ax.set_xscale("log")
        ax.set_xlabel("L = sqrt(N)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("N S at the lattice's Bragg peaks (lattice: N)")
    axes[1].set_ylabel("N_b |psi4|^2, bonds < 1.25 D_max (lattice: N_b)")
    axes[2].set_ylabel("S(q), wavelengths > 4 D_max (lattice: 0)")
    path = DATA / "dem_mixing_strength.csv"
    ax = axes[3]
    if path.exists():
        st = current_rows(path)
        arms = sorted(st.arm.unique(), key=lambda a: (a == "rsa", a))
        wide = st.pivot(index="seed", columns="arm", values="strength")[arms]
        for seed, row in wide.iterrows():
            ax.plot(range(len(arms)), row.values, "-", color="0.8", lw=0.8)
        for i, arm in enumerate(arms):
            v = st[st.arm == arm].strength
            ax.errorbar(i, v.mean(), v.sem(), fmt="s", color="C3", capsize=4, zorder=3)
            ax.plot([i] * len(v), v, "o", color="C0", ms=4)
        ax.set_xticks(range(len(arms)), arms)
        ax.set_ylabel(f"HC strength at L = {int(st['size'].iloc[0])} (grey: same seed)")
        ax.grid(alpha=0.3)
    fig.suptitle("memory of the square lattice after the mixing gas (mean ± s.e. over seeds); "
                 "right: strength by preparation arm (red: mean ± s.e.)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, ROOT / "docs" / "figures" / "dem_mixing_memory.png")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("structure")
    p.add_argument("--sizes", type=int, nargs="+", default=[8, 10, 12, 20, 40])
    p.add_argument("--mix", type=float, nargs="+", default=[1.0, 3.0, 10.0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p = sub.add_parser("strength")
    p.add_argument("--size", type=int, default=12)
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 11)))
    p.add_argument("--arms", nargs="+", default=["mix1", "mix10", "rsa"])
    sub.add_parser("report")
    sub.add_parser("figure")
    a = ap.parse_args(argv)
    {"structure": structure, "strength": strength, "report": report, "figure": figure}[a.cmd](a)


if __name__ == "__main__":
    main()

"""The approach to threshold of the Coulomb lattice model (issue 19, SI: "the closer the external
stress is to threshold, the larger the extent of damage", "the divergence of a correlation
length"): under stress control at sigma = sigma_c (1 - eps), sigma_c the failure stress of the
same sample (the same seed gives the same history up to that load), the plastic strain
accumulated before arrest <eps_p>, the largest avalanche, and the correlation length xi of
the eps_p field from its structure factor (the second-moment length of the excess power at
the smallest wavevector over the white-noise level, cells).  Prints the means
over seeds and the log-log slopes against eps (the divergence exponents; negative = diverging).

    NUMBA_NUM_THREADS=1 nice -n 15 .venv/bin/python validation/coulomb_threshold.py [--sizes 32 64] [--seeds 8]

``extent``: the correlation length from the avalanches themselves.  One run to failure under
stress control per seed (the history below any sigma is that of a run stopped at sigma); each
avalanche k has its distance to threshold eps_k = 1 - s_k / sigma_c (s_k the load that
triggered it) and its extent R_k (radius of gyration of its events, the avalanche table's
``extent``).  Per bin of eps, xi = sqrt(sum S_k R_k^2 / sum S_k) (the size-weighted second
moment, the usual depinning estimator), pooled over seeds, with a bootstrap over seeds; the
slope of log xi against log eps where xi is independent of L gives nu, compared with nu_FS
fitted (``sizeeffect.fit``, depinning law) to the same runs' strengths sigma_c(L):

    NUMBA_NUM_THREADS=1 nice -n 15 .venv/bin/python validation/coulomb_threshold.py extent \
        --sizes 16 32 64 128 256 512 --seeds 48 48 32 16 16 8
"""

from __future__ import annotations

import argparse

import numpy as np

from sizeeffect.lattice.coulomb import simulate

EPS = (0.3, 0.1, 0.03, 0.01)


def correlation_length(field: np.ndarray) -> float:
    """xi (cells), the second-moment length of the structure factor S(q) = |FT[f - <f>]|^2
    against its short-wavelength (white-noise) level: xi = sqrt(S(q1)/S_bg - 1) / q1, q1 = 2 pi/L
    (S averaged over the shell |k| = 1), S_bg the mean of S over |q| > pi/2.  NaN where the long
    wavelengths carry no excess power."""
    f = field - field.mean()
    L = f.shape[0]
    s = np.abs(np.fft.fft2(f)) ** 2
    k = np.fft.fftfreq(L, 1.0 / L)
    kk = np.hypot(k[None, :], k[:, None])
    s1 = s[(kk > 0.5) & (kk < 1.5)].mean()
    bg = s[2 * np.pi * kk / L > np.pi / 2].mean()
    ratio = s1 / bg - 1.0 if bg > 0 else np.nan
    return float(np.sqrt(ratio) * L / (2 * np.pi)) if ratio > 0 else float("nan")


def measure(L: int, seeds: int):
    rows = []
    for seed in range(seeds):
        sc = simulate(L, seed, control="stress").strength
        for eps in EPS:
            r = simulate(L, seed, control="stress", max_stress=sc * (1 - eps))
            s = r.scalars
            rows.append((eps, s["mean_plastic_strain"], s["max_avalanche"],
                         correlation_length(r.fields["eps_p"]), s["stop"] == "max_stress"))
    return np.array(rows, float)


#: edges of the bins of the distance to threshold eps = 1 - s / sigma_c (decades in halves)
EPS_EDGES = 10.0 ** np.arange(-3.0, 0.01, 0.5)


def avalanche_rows(L: int, seeds: int):
    """(avalanches of every seed as one DataFrame with columns seed, eps, size, extent;
    strengths sigma_c per seed), from runs to failure under stress control."""
    import pandas as pd

    frames, strengths = [], []
    for seed in range(seeds):
        r = simulate(L, seed, control="stress")
        sc = r.strength
        av = r.curves.iloc[:-1]  # the failing avalanche (eps = 0) is not a precursor
        frames.append(pd.DataFrame({"seed": seed, "eps": 1.0 - av["stress_start"] / sc,
                                    "size": av["size"], "extent": av["extent"]}))
        strengths.append(sc)
    return pd.concat(frames, ignore_index=True), np.array(strengths)


def xi_per_bin(av, edges=EPS_EDGES):
    """(bin centres, xi, avalanches per bin, largest extent, S* = <S^2>/<S>) of one size's
    pooled avalanches."""
    centres, xi, count, largest, cutoff = [], [], [], [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        b = av[(av["eps"] >= lo) & (av["eps"] < hi)]
        centres.append(np.sqrt(lo * hi))
        count.append(len(b))
        if len(b) == 0:
            xi.append(np.nan)
            largest.append(np.nan)
            cutoff.append(np.nan)
            continue
        w = b["size"].to_numpy(float)
        xi.append(float(np.sqrt((w * b["extent"].to_numpy() ** 2).sum() / w.sum())))
        largest.append(float(b["extent"].max()))
        cutoff.append(float((w * w).sum() / w.sum()))
    return (np.array(centres), np.array(xi), np.array(count), np.array(largest),
            np.array(cutoff))


def collapse_exponents(tab):
    """(nu, d_f, quality) of the collapse S*(eps, L) = L^d_f g(eps L^(1/nu)): the mean squared
    difference of log S* / L^d_f between the sizes' curves, interpolated in log(eps L^(1/nu))
    where they overlap, minimised over (nu, d_f)."""
    from scipy import optimize

    curves = []
    for L, g in tab.groupby("L"):
        g = g[np.isfinite(g["size_cutoff"])].sort_values("eps")
        curves.append((float(L), np.log(g["eps"].to_numpy()), np.log(g["size_cutoff"].to_numpy())))

    def spread(p):
        inv_nu, d_f = p
        xs = [(lx + inv_nu * np.log(L), ly - d_f * np.log(L)) for L, lx, ly in curves]
        terms = []
        for i, (xi_, yi) in enumerate(xs):
            for j, (xj, yj) in enumerate(xs):
                if i == j:
                    continue
                ok = (xi_ >= xj[0]) & (xi_ <= xj[-1])
                if ok.any():
                    terms.append((yi[ok] - np.interp(xi_[ok], xj, yj)) ** 2)
        if not terms:
            return 1e9
        t = np.concatenate(terms)
        return float(t.mean()) if t.size >= 4 else 1e9

    best = min((optimize.minimize(spread, (a, b), method="Nelder-Mead")
                for a in (0.3, 0.6, 1.0) for b in (1.0, 1.5, 2.0)), key=lambda r: r.fun)
    inv_nu, d_f = best.x
    return 1.0 / inv_nu, d_f, best.fun


def _table(per_size):
    """The per-bin table of every size ({L: (avalanches, seeds)}) and the curves of the figure."""
    import pandas as pd

    table, curves = [], {}
    for L, (av, n) in per_size.items():
        c, xi, count, largest, cutoff = xi_per_bin(av)
        curves[L] = (c, xi, cutoff)
        for k in range(len(c)):
            table.append(dict(L=L, seeds=n, eps=c[k], avalanches=int(count[k]), xi=xi[k],
                              xi_over_L=xi[k] / L, largest_extent=largest[k],
                              size_cutoff=cutoff[k]))
    return pd.DataFrame(table), curves


def _resample(per_size, rng):
    """The same sizes with their seeds drawn with replacement (a bootstrap replicate)."""
    import pandas as pd

    out = {}
    for L, (av, n) in per_size.items():
        groups = [g for _, g in av.groupby("seed")]
        pick = rng.integers(0, len(groups), len(groups))
        out[L] = (pd.concat([groups[i] for i in pick], ignore_index=True), n)
    return out


def extent(argv):
    import pandas as pd

    import sizeeffect

    ap = argparse.ArgumentParser(description="correlation length from avalanche extents")
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 64, 128, 256, 512])
    ap.add_argument("--seeds", type=int, nargs="+", default=[48, 48, 32, 16, 16, 8])
    ap.add_argument("--bootstrap", type=int, default=200)
    ap.add_argument("--work", default="out/coulomb_extent",
                    help="avalanche tables per size (reused when present; not committed)")
    ap.add_argument("--csv", default="docs/data/coulomb_extent.csv")
    ap.add_argument("--figure", default="docs/figures/coulomb_extent.png")
    ap.add_argument("--strengths", default="docs/data/coulomb_extent_strengths.csv")
    a = ap.parse_args(argv)
    if len(a.seeds) != len(a.sizes):
        ap.error("--seeds: give one number per size")
    from pathlib import Path

    work = Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(np.random.SeedSequence(19))
    per_size, strength_rows = {}, []
    for L, n in zip(a.sizes, a.seeds):
        fa, fs = work / f"avalanches_L{L}_s{n}.parquet", work / f"strengths_L{L}_s{n}.npy"
        if fa.exists() and fs.exists():
            av, sc = pd.read_parquet(fa), np.load(fs)
        else:
            av, sc = avalanche_rows(L, n)
            av.to_parquet(fa)
            np.save(fs, sc)
        per_size[L] = (av, n)
        strength_rows += [(L, v) for v in sc]
        print(f"L = {L}: {n} seeds, sigma_c = {sc.mean():.4f} +- {sc.std(ddof=1):.4f}",
              flush=True)
    tab, curves = _table(per_size)
    boot_xi = {L: [] for L in per_size}
    boot_nu = {L0: [] for L0 in a.sizes[:max(len(a.sizes) - 2, 1)]}  # >= 3 sizes collapsed
    for _ in range(a.bootstrap):
        rep_tab, rep_curves = _table(_resample(per_size, rng))
        for L in per_size:
            boot_xi[L].append(rep_curves[L][1])
        if len(boot_nu[a.sizes[0]]) < a.bootstrap // 4:  # the collapse is the slow part
            for L0 in boot_nu:
                boot_nu[L0].append(collapse_exponents(rep_tab[rep_tab["L"] >= L0])[0])
    for L in per_size:
        lo, hi = np.nanpercentile(np.array(boot_xi[L]), [2.5, 97.5], axis=0)
        tab.loc[tab["L"] == L, "xi_lo"] = lo
        tab.loc[tab["L"] == L, "xi_hi"] = hi
        curves[L] = curves[L] + (lo, hi)
    tab.to_csv(a.csv, index=False)
    print()
    print("| L | seeds | eps (bin centre) | avalanches | xi (cells) [95 %] | xi / L | "
          "largest extent | S* = <S^2>/<S> |")
    print("|---|---|---|---|---|---|---|---|")
    for r in tab.itertuples():
        if r.avalanches:
            print(f"| {r.L} | {r.seeds} | {r.eps:.4f} | {r.avalanches} | {r.xi:.2f} "
                  f"[{r.xi_lo:.2f}, {r.xi_hi:.2f}] | {r.xi_over_L:.3f} | "
                  f"{r.largest_extent:.1f} | {r.size_cutoff:.1f} |")
    # nu from the largest size, over the bins where the next smaller size agrees (xi free of L)
    big, nxt = a.sizes[-1], a.sizes[-2]
    cb, xb, _, lob, hib = curves[big]
    xn = curves[nxt][1]
    free = np.isfinite(xb) & np.isfinite(xn) & (xn >= lob) & (xn <= hib)
    print()
    if free.sum() >= 2:
        slope = np.polyfit(np.log(cb[free]), np.log(xb[free]), 1)[0]
        print(f"xi free of L (L = {nxt} inside L = {big}'s interval) at eps = "
              f"{', '.join(f'{e:.3g}' for e in cb[free])}: xi ~ eps^{slope:.3f}, nu_xi = "
              f"{-slope:.3f}")
    else:
        slope = np.nan
        print("fewer than two bins where xi does not depend on L: no nu_xi")
    print()
    print("| sizes in the collapse of S* | nu_S [95 %, seed bootstrap] | d_f | "
          "mean squared log spread |")
    print("|---|---|---|---|")
    for L0 in boot_nu:
        nu_s, d_f, quality = collapse_exponents(tab[tab["L"] >= L0])
        lo_nu, hi_nu = np.percentile(boot_nu[L0], [2.5, 97.5])
        print(f"| L >= {L0} | {nu_s:.2f} [{lo_nu:.2f}, {hi_nu:.2f}] | {d_f:.2f} | "
              f"{quality:.4f} |")
    data = pd.DataFrame(strength_rows, columns=["size", "strength"])
    data.to_csv(a.strengths, index=False)
    print()
    rep = None
    for L0 in a.sizes[:max(len(a.sizes) - 3, 1)]:  # >= 4 sizes fitted
        sub = data[data["size"] >= L0]
        if sub["size"].nunique() >= 4:
            rep = sizeeffect.fit(sub, laws="depinning", bootstrap=a.bootstrap)
            print(f"strengths, L >= {L0}:")
            print(rep.report())
    figure(tab, a.figure)
    return tab, rep


def figure(tab, path):
    """xi / L against eps (a size-free correlation length would fan out as 1/L) and the
    avalanche size cutoff S* against eps, one line per L, from the per-bin table (the CSV of
    ``extent``; validation/reproduction.py redraws it from docs/data/coulomb_extent.csv)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for L, g in tab.groupby("L"):
        g = g[np.isfinite(g["xi"])]
        c, xi = g["eps"].to_numpy(), g["xi"].to_numpy()
        ax[0].errorbar(c, xi / L, yerr=[(xi - g["xi_lo"]) / L, (g["xi_hi"] - xi) / L],
                       marker="o", capsize=2, label=f"L = {L}")
        ax[1].plot(c, g["size_cutoff"], "o-", label=f"L = {L}")
    ax[0].axhline(1 / np.pi, color="grey", ls=":", label="events spread uniformly (L/pi)")
    ax[0].set(xscale="log", xlabel="distance to threshold eps = 1 - s/sigma_c",
              ylabel="xi / L", title="avalanche extent (size-weighted radius of gyration)")
    ax[1].set(xscale="log", yscale="log", xlabel="eps", ylabel="S* = <S^2>/<S> (events)",
              title="avalanche size cutoff")
    for x in ax:
        x.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    import sys

    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "extent":
        extent(argv[1:])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64])
    ap.add_argument("--seeds", type=int, default=8)
    a = ap.parse_args(argv)
    print("| L | eps | <eps_p> before arrest | largest avalanche | xi (cells) | arrested |")
    print("|---|---|---|---|---|---|")
    slopes = {}
    for L in a.sizes:
        rows = measure(L, a.seeds)
        means = []
        for eps in EPS:
            r = rows[rows[:, 0] == eps]
            m = [r[:, 1].mean(), r[:, 2].mean(), np.nanmean(r[:, 3])]
            means.append(m)
            print(f"| {L} | {eps} | {m[0]:.4f} | {m[1]:.1f} | {m[2]:.2f} | "
                  f"{int(r[:, 4].sum())}/{len(r)} |")
        means = np.array(means)
        slopes[L] = [np.polyfit(np.log(EPS), np.log(means[:, i]), 1)[0] for i in range(3)]
    print()
    print("| L | slope of <eps_p> | slope of largest avalanche | slope of xi |")
    print("|---|---|---|---|")
    for L, (a1, a2, a3) in slopes.items():
        print(f"| {L} | {a1:.3f} | {a2:.3f} | {a3:.3f} |")


if __name__ == "__main__":
    main()

"""Figures of a fit: mean vs L with the fitted laws, scatter vs L (log-log), CV vs L,
the two collapses and the model comparison; and the prediction figure."""

from __future__ import annotations

import numpy as np

from .collapse import depinning_scaled, ecdf_curves, standardised

LAW_STYLE = {
    "depinning": ("C3", "-"),
    "weibull": ("C0", "--"),
    "carpinteri": ("C2", "-."),
    "bazant": ("C1", ":"),
    "hoek-brown": ("C4", (0, (5, 2, 1, 2))),
    "hoek-brown-free": ("C5", (0, (1, 1))),
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _grid(sizes, extra=None):
    lo, hi = sizes.min(), sizes.max()
    if extra is not None and len(extra):
        lo, hi = min(lo, np.min(extra)), max(hi, np.max(extra))
    return np.geomspace(lo / 1.3, hi * 1.3, 200)


def _size_axis(ax, sizes, max_labels: int = 8) -> None:
    """Log x axis labelled at the measured sizes (at most ``max_labels`` of them, as plain
    numbers), with unlabelled minor ticks: a range of about a decade otherwise gets crowded
    minor labels such as 2x10^1 3x10^1."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    ax.set_xscale("log")
    sizes = np.unique(np.asarray(sizes, dtype=float))
    shown = sizes[:: int(np.ceil(len(sizes) / max_labels))]
    ax.xaxis.set_major_locator(FixedLocator(shown))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _plot_row(axes, rep, group, predict_sizes=None):
    d = rep.data
    Lg = _grid(d.sizes, predict_sizes)
    a_mean, a_std, a_cv, a_c1, a_c2, a_aic = axes
    a_mean.errorbar(d.sizes, d.mean, yerr=d.mean_stderr, fmt="ko", ms=4, capsize=2, label="data", zorder=5)
    a_std.errorbar(d.sizes, d.std, yerr=d.std_stderr, fmt="ko", ms=4, capsize=2, zorder=5)
    a_cv.plot(d.sizes, d.std / d.mean, "ko", ms=4, zorder=5)
    for name, r in rep.results.items():
        color, ls = LAW_STYLE.get(name, ("k", "-"))
        label = name + (" (pref.)" if name == rep.preferred else "")
        with np.errstate(all="ignore"):
            m, s = r.mean(Lg), r.std(Lg)
        a_mean.plot(Lg, m, color=color, ls=ls, lw=1.5, label=label)
        a_std.plot(Lg, s, color=color, ls=ls, lw=1.5)
        a_cv.plot(Lg, s / m, color=color, ls=ls, lw=1.5)
    dep = rep.results.get("depinning")
    if dep is not None:
        a_mean.axhline(dep.params["sigma_inf"], color="C3", lw=0.8, alpha=0.5)
        a_mean.text(Lg[-1], dep.params["sigma_inf"], r" $\sigma_\infty$", color="C3", va="bottom", ha="right", fontsize=8)
    for a in (a_mean, a_std, a_cv):
        _size_axis(a, d.sizes)
        a.set_xlabel("size L")
    a_std.set_yscale("log")
    a_cv.set_yscale("log")
    a_mean.set_ylabel(r"mean strength $\langle\sigma_f\rangle$")
    a_std.set_ylabel(r"scatter $\delta\sigma_f$")
    a_cv.set_ylabel(r"CV = $\delta\sigma_f/\langle\sigma_f\rangle$")
    a_mean.set_title(f"{group}: mean" if group != "all" else "mean")
    a_std.set_title("scatter (log-log)")
    a_cv.set_title("coefficient of variation")
    a_mean.legend(fontsize=7, loc="upper right")

    cmap = _plt().get_cmap("viridis")
    colors = [cmap(i / max(len(d.sizes) - 1, 1)) for i in range(len(d.sizes))]
    if d.specimens is not None and rep.collapse.get("available"):
        for (x, F, _), L, c in zip(ecdf_curves(standardised(d)), d.sizes, colors):
            a_c1.plot(x, F, color=c, lw=1, label=f"L={L:g}")
        a_c1.set_title(f"collapse (σ−⟨σ⟩)/δσ, S = {rep.collapse['standardised']['S']:.2f}")
        a_c1.set_xlabel(r"$(\sigma-\langle\sigma\rangle)/\delta\sigma$")
        a_c1.set_ylabel("cumulative fraction")
        a_c1.legend(fontsize=6, ncol=2, loc="lower right")
        if dep is not None and "depinning" in rep.collapse:
            c = rep.collapse["depinning"]
            for (x, F, _), col in zip(ecdf_curves(depinning_scaled(d, c["sigma_inf"], c["nu"])), colors):
                a_c2.plot(x, F, color=col, lw=1)
            a_c2.set_title(f"collapse (σ−σ∞)L^(1/ν), S = {c['S']:.2f}")
            a_c2.set_xlabel(r"$(\sigma-\sigma_\infty)\,L^{1/\nu}$")
        else:
            a_c2.text(0.5, 0.5, "no depinning fit", ha="center", transform=a_c2.transAxes)
    else:
        for a in (a_c1, a_c2):
            a.text(0.5, 0.5, rep.collapse.get("reason", "no collapse"), ha="center", va="center",
                   transform=a.transAxes, fontsize=8, wrap=True)
    daic = rep.delta_aic()
    names = sorted(daic, key=daic.get)
    vals = [max(daic[n], 0.1) for n in names]
    a_aic.barh(names, vals, color=[LAW_STYLE.get(n, ("k",))[0] for n in names])
    a_aic.set_xscale("log")
    a_aic.invert_yaxis()
    a_aic.set_xlabel(r"$\Delta$AIC (0 = preferred; shown $\geq$ 0.1)")
    a_aic.set_title("model comparison")
    for i, n in enumerate(names):
        a_aic.text(vals[i], i, f" {daic[n]:.1f}", va="center", fontsize=7)


def plot_reports(reports: dict, path, predict_sizes=None) -> None:
    """One row of six panels per group, saved to ``path`` (PNG, PDF or SVG)."""
    plt = _plt()
    n = len(reports)
    fig, axes = plt.subplots(n, 6, figsize=(26, 4.4 * n), squeeze=False)
    for row, (group, rep) in zip(axes, reports.items()):
        _plot_row(row, rep, group, predict_sizes)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_prediction(fitted_by_group: dict, preds: dict, path, data_by_group: dict | None = None) -> None:
    """Mean and 5 % design quantile of each law extended to the predicted sizes,
    with the 95 % bootstrap band of the quantile; data means where available."""
    plt = _plt()
    n = len(preds)
    fig, axes = plt.subplots(1, n, figsize=(7 * n, 5), squeeze=False)
    for ax, (group, pred) in zip(axes[0], preds.items()):
        fitted = fitted_by_group[group]
        data = (data_by_group or {}).get(group)
        sizes = np.array(pred["sizes"])
        lo = min(sizes.min(), data["sizes"][0]) if data else sizes.min()
        hi = max(sizes.max(), data["sizes"][-1]) if data else sizes.max()
        Lg = np.geomspace(lo / 1.3, hi * 1.3, 200)
        for name, (law, x, samples) in fitted.items():
            color, ls = LAW_STYLE.get(name, ("k", "-"))
            with np.errstate(all="ignore"):
                ax.plot(Lg, law.mean(Lg, x), color=color, ls=ls, lw=1.2, alpha=0.6)
                ax.plot(Lg, law.quantile(0.05, Lg, x), color=color, ls=ls, lw=2.2, label=f"{name}: 5 % quantile")
                if samples is not None and len(samples):
                    q = np.array([law.quantile(0.05, Lg, s) for s in samples])
                    b_lo, b_hi = np.nanpercentile(q, [2.5, 97.5], axis=0)
                    ax.fill_between(Lg, b_lo, b_hi, color=color, alpha=0.15)
            e = pred["laws"][name]
            ax.plot(sizes, e["q05"], "s", color=color, ms=6, mec="k")
        if data:
            ax.plot(data["sizes"], data["mean"], "ko", ms=4, label="data: mean")
        for L in sizes:
            ax.axvline(L, color="0.6", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_ylim(bottom=0)
        ax.set_xlabel("size L")
        ax.set_ylabel("strength (thin: mean, thick: 5 % design value)")
        ax.set_title(f"prediction{': ' + group if group != 'all' else ''}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

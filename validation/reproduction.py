"""Tables and figures of docs/REPRODUCTION.md, regenerated from the campaign stores in results/.

    .venv/bin/python validation/reproduction.py [--bootstrap 200] [--method-bootstrap N]
        [--only dem damage plasticity]

For each store present (``results/dem_fss.store``, ``damage_uncapped_fss.store``,
``plasticity_fss.store``), every group's done samples are fitted with every law (maximum
likelihood on the specimens, stratified bootstrap with seed 0 for the 95 % intervals); of the
damage store only the complete indices (samples 0 ... k-1 done at every size of a group, so a
store still running gives a balanced set).  The closed store of the capped damage model
(``damage_fss.store``, before issue 16) is not refitted: its short comparison table is read from
its last fits, ``docs/data/repro_damage_fit.json``.

- ``docs/data/repro_<name>_fit.json``: the fits (the ``sizeeffect campaign fit --json`` document);
- ``docs/figures/repro_<name>_fit.png``: mean, scatter and CV against L with the fitted laws,
  both collapses and the AIC comparison, one row per group (``campaign fit --plot``);
- ``docs/data/repro_tables.md``: the Markdown tables quoted in docs/REPRODUCTION.md
  (also printed).

DEM extras: ``repro_dem_phi_zstar.png`` (Phi and Z* of the prepared samples against L, Table S1
bands), ``repro_dem_curves.png`` (the stress-strain curves of sample 0 at every size) and the
strength-reading check: the same fits with the strength read as the peak of q over the first
``--window`` of axial strain (default 3 %) from the stored curves, ``repro_dem_window_fit.json``
and ``repro_dem_window_fit.png``.
DEM at L = 20: the campaign's samples against the validation study's (docs/data/dem_biaxial.csv).
DEM fit method: the depinning law fitted by the specimen MLE and by the joint WLS of the per-size
means and standard deviations (``repro_dem_methods.json``; the SI does not say which the paper
used).  DEM size range: the depinning law over L >= 10, 14, 20 (``repro_dem_min_size.json``;
a range with fewer than 4 sizes is named, not fitted); which half of the depinning law sets
nu_FS: the scatter B L^(-1/nu) and the mean sigma_inf + A L^(-1/nu) each fitted alone, under
both strength readings (``repro_dem_nu_halves.json``); and the issue's goal (nu_FS within
0.15, sigma_inf within 5 % of Table S1) with the Table S1 values our intervals hold.  A size
with fewer than 2 samples done (a campaign still running) is left out of the DEM fits and named.  The DEM section's title says whether the store holds every planned sample.
Damage extra: the effective damage at the peak load and the events per site, per group and
size, and the skewness of the strength (the failure-route table).  Larger sizes of a few groups
live in their own stores (``EXTENSIONS``: issue 16's ``damage_uncapped_L512.store``, the same
parameters and seed): they join the per-size tables, and a drift table fits the depinning law
over each range of ``DRIFT_RANGES`` (``repro_<name>_drift.json``) while the fit over the main
store's sizes predicts their mean and scatter; the main fits stay those of the main store.
Disorder sweeps (issue 19, ``--only disorder``): the stores ``results/disorder_<model>_<law>.store``
of each model fitted together with one nu_FS shared across their disorders
(``sizeeffect.scaling.fit_shared_nu``, complete indices), the exponents of L_A, L_B and
B/sigma_inf against the disorder (``repro_disorder_fit.json``, ``repro_disorder_scaling.png``);
first a table of every group's mean strength, scatter and events per site per size, where a
group whose strength rises with L (no depinning size effect, so no L_A to scale) is named and
left out of the shared fit.
``--only`` regenerates the named stores' sections of ``docs/data/repro_tables.md`` and keeps the
others as they were.
Lattice extras: ``repro_lattice_lengths.png`` (L_A and L_B against the disorder, with the SI's
L ~ (disorder)^nu slope from the fitted nu).
Approach to threshold (issue 19): ``coulomb_extent.png`` redrawn from
``docs/data/coulomb_extent.csv``, the table that ``validation/coulomb_threshold.py extent``
measures (runs of the Coulomb model, not a campaign store).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.optimize import minimize_scalar  # noqa: E402

from sizeeffect.campaign.report import export_frame, fit_frame, fits_json  # noqa: E402
from sizeeffect.campaign.store import Store  # noqa: E402
from sizeeffect.errors import InputError  # noqa: E402
from sizeeffect.scaling import SizeData  # noqa: E402
from sizeeffect.scaling.laws import Depinning  # noqa: E402
from sizeeffect.outputs import save_figure  # noqa: E402
from sizeeffect.scaling.plots import plot_reports  # noqa: E402
from sizeeffect.scaling.tables import format_param, render  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
DATA = ROOT / "docs" / "data"
FIG = ROOT / "docs" / "figures"
S1_PATH = Path("/work/shared/reference/table_s1.csv")
STORES = ("dem", "damage_uncapped", "damage", "plasticity", "disorder")
#: the models of the disorder sweeps (issue 19): results/disorder_<model>_<law>.store
DISORDER_MODELS = ("plasticity", "damage", "coulomb")
DISORDER_LAWS = ("uniform", "weibull")
#: the label suffix of a model's shared fit over its uniform (weak) disorders alone
UNIFORM_ONLY = "uniform only"
LATTICE = ("damage_uncapped", "plasticity")  # the stores of the length-scale table
PARAMS = ("nu", "A", "B", "L_A", "L_B", "sigma_inf")
S1_COLUMNS = {"nu": "nu_FS", "A": "A", "B": "B", "L_A": "L_A", "L_B": "L_B",
              "sigma_inf": "sigma_inf_over_sigma3"}


def table_s1() -> pd.DataFrame | None:
    for path in (S1_PATH, DATA / "table_s1.csv"):
        if path.exists():
            return pd.read_csv(path).set_index("sample_type")
    return None


def md_table(header, rows) -> str:
    return render(header, [[str(c) for c in r] for r in rows], "markdown")


METHOD_NAMES = {"mle": "specimen MLE", "wls": "joint WLS of mean and s.d."}


def store_path(name: str) -> Path:
    """The store of section ``name``: results/<name>_fss.store."""
    return RESULTS / f"{name}_fss.store"


def source_label(store: Path) -> str:
    """A store's name in the fit JSONs: relative to the checkout when inside it, so that a
    regeneration elsewhere writes the same files."""
    return str(store.relative_to(ROOT)) if store.is_relative_to(ROOT) else str(store)


def fit_store(name: str, bootstrap: int, frame: pd.DataFrame | None = None) -> dict:
    """Fit every group of :func:`store_path` (or only the samples of ``frame``) and write
    docs/data/repro_<name>_fit.json."""
    store = store_path(name)
    if frame is None:
        frame = export_frame(store)
    with Store.open(store) as st:
        groups = st.groups()
    fits = fit_frame(frame, groups, source_label(store), laws="all", method="mle",
                     bootstrap=bootstrap, seed=0)
    if not fits:
        raise InputError(f"{store}: no group has two samples done at every size yet")
    write_fits(fits, f"repro_{name}_fit")
    return fits


def method_rows(store: Path, frame: pd.DataFrame, s1: pd.DataFrame | None,
                bootstrap: int) -> list[list]:
    """The depinning law of each protocol fitted both ways (specimen MLE, joint WLS), with
    Table S1 under them; writes docs/data/repro_dem_methods.json."""
    with Store.open(store) as st:
        groups = st.groups()
    fits = {m: fit_frame(frame, groups, source_label(store), "depinning", m, bootstrap, 0)
            for m in METHOD_NAMES}
    doc = {m: fits_json(f, include_bootstrap=False) for m, f in fits.items()}
    (DATA / "repro_dem_methods.json").write_text(json.dumps(doc, indent=1, default=float))
    rows = []
    for label in fits["mle"]:
        proto = group_value(label, "protocol")
        for m, name in METHOD_NAMES.items():
            rep = fits[m][label][0]
            dep = rep.laws.get("depinning")
            sizes = rep.data.sizes
            rows.append([proto, name, f"{sizes.min():g}-{sizes.max():g}"]
                        + [format_param(dep, p, "markdown") if dep else "—" for p in PARAMS])
        if s1 is not None and proto in s1.index:
            rows.append([proto, "Table S1 (method not stated)", "10-212"]
                        + [f"{s1.loc[proto, S1_COLUMNS[p]]:g}" for p in PARAMS])
    return rows


def complete_indices(frame: pd.DataFrame, plan: dict) -> pd.DataFrame:
    """The samples 0 ... k-1 of each group, k the largest count done at every planned size."""
    keep = []
    for _, g in frame.groupby("params_hash"):
        k = min((_run_length(g[g["size"] == size]["index"]) for size in plan), default=0)
        if k >= 2:
            keep.append(g[g["index"] < k])
    return pd.concat(keep) if keep else frame.iloc[:0]


def _run_length(indices) -> int:
    """How many of 0, 1, 2, ... are in ``indices`` before the first gap."""
    have, k = set(int(i) for i in indices), 0
    while k in have:
        k += 1
    return k


def capped_rows(path: Path) -> list[list]:
    """The capped damage model's fits (closed store), one row per group, from their JSON."""
    doc = json.loads(path.read_text())
    rows = []
    for label, g in doc["groups"].items():
        dep = g["laws"].get("depinning", {})
        ci = dep.get("ci95", {})
        cells = []
        for p in ("nu", "sigma_inf"):
            v, (lo, hi) = dep.get("params", {}).get(p), ci.get(p, [None, None])
            bound = " (at bound)" if p in dep.get("at_bound", []) else ""
            cells.append(f"{v:.3g} [{lo:.3g}, {hi:.3g}]{bound}" if None not in (v, lo, hi)
                         else "—")
        d = g.get("delta_aic", {})
        dw = d.get("weibull", np.nan) - d.get("depinning", np.nan)
        n = g.get("n_per_size", [])
        rows.append([label, f"{min(g['sizes']):g}-{max(g['sizes']):g}",
                     f"{min(n)}-{max(n)}" if n else "", *cells, g.get("preferred") or "—",
                     f"{dw:.1f}"])
    return rows


def falls_with_size(g: pd.DataFrame) -> bool:
    """Whether a group's mean strength at its largest size is below that at its smallest: the
    sign of a depinning size effect (sigma_inf + A L^(-1/nu), A > 0), which the disorder
    scaling of L_A = (A/sigma_inf)^nu presupposes."""
    means = g.groupby("size")["strength"].mean()
    return bool(means.iloc[-1] < means.iloc[0])


def disorder_fits(bootstrap: int) -> dict:
    """Per model, the shared-nu fit of every disorder of its sweeps whose strength falls with L
    (complete indices of each store; uniform and Weibull thresholds together): {model:
    (SharedNuFit, {label: (law, disorder, sizes, samples per size)})}; each store's groups
    fitted on their own with every law ({"<model> <law>": campaign fits}); and one row per
    group of every sweep with its mean strength and scatter per size and whether it entered
    the shared fit.  Writes docs/data/repro_disorder_fit.json."""
    from sizeeffect.scaling import SizeData, fit_shared_nu

    fits, own, trend = {}, {}, []
    for model in DISORDER_MODELS:
        groups, disorder, info = {}, {}, {}
        for law in DISORDER_LAWS:
            store = RESULTS / f"disorder_{model}_{law}.store"
            if not store.exists():
                continue
            with Store.open(store) as st:
                plan, store_groups = st.plan(), st.groups()
            frame = complete_indices(export_frame(store), plan)
            if frame["size"].nunique() >= 4:  # each on its own (depinning: 4 sizes or more)
                own[f"{model} {law}"] = fit_frame(frame, store_groups, source_label(store), laws="all",
                                                  method="mle", bootstrap=bootstrap, seed=0)
            for d, g in frame.groupby("disorder"):
                label = f"{law} {d:g}"
                moments = g.groupby("size")["strength"].agg(["mean", "std"])
                per_site = (g["events"] / g["size"] ** 2).groupby(g["size"]).mean() \
                    if "events" in g else None
                falls = falls_with_size(g)
                reason = next((c for c in ("stop_reason", "stop") if c in g), None)
                cut = int((g[reason] == "max_events").sum()) if reason else 0
                trend.append([model, law, f"{d:g}", f"{g['size'].min()}-{g['size'].max()}",
                              int(g.groupby("size").size().min()),
                              " → ".join(f"{v:.4g}" for v in moments["mean"]),
                              " → ".join(f"{v:.2g}" for v in moments["std"]),
                              "—" if per_site is None else
                              " → ".join(f"{v:.3g}" for v in per_site), cut,
                              "yes" if falls else "no: the strength rises with L"])
                if not falls:
                    continue
                groups[label] = SizeData.from_frame(g[["size", "strength"]].reset_index(drop=True))
                disorder[label] = float(d)
                n = g.groupby("size").size()
                info[label] = (law, float(d), sorted(n.index), int(n.min()))
        if len(groups) < 2:
            continue
        fits[model] = (fit_shared_nu(groups, disorder, bootstrap, seed=0), info)
        weak = [k for k in groups if info[k][0] == "uniform"]
        if 2 <= len(weak) < len(groups):  # the weak (uniform) disorders alone, beside
            fits[f"{model}, {UNIFORM_ONLY}"] = (
                fit_shared_nu({k: groups[k] for k in weak}, {k: disorder[k] for k in weak},
                              bootstrap, seed=0), {k: info[k] for k in weak})
    doc = {m: {**r.as_dict(), "groups_info": {k: {"law": v[0], "disorder": v[1],
                                                  "sizes": v[2], "samples_per_size": v[3]}
                                              for k, v in info.items()}}
           for m, (r, info) in fits.items()}
    doc["each_group"] = {k: fits_json(f, include_bootstrap=False) for k, f in own.items()}
    doc["strength_per_size"] = trend
    (DATA / "repro_disorder_fit.json").write_text(json.dumps(doc, indent=1, default=float))
    return fits, own, trend


def disorder_rows(fits: dict) -> tuple[list[list], list[list]]:
    """The summary (one row per model: nu_FS and the three exponents with intervals, beside
    the SI's predictions) and the per-disorder parameters."""
    def ci(v, lo_hi):
        return f"{v:.3g} [{lo_hi[0]:.3g}, {lo_hi[1]:.3g}]"

    summary, groups = [], []
    for model, (r, info) in fits.items():
        sizes = sorted({L for v in info.values() for L in v[2]})
        ns = [v[3] for v in info.values()]
        e = r.exponents
        summary.append([model, len(info), f"{min(sizes)}-{max(sizes)}", f"{min(ns)}-{max(ns)}",
                        ci(r.nu, r.nu_ci95), ci(*e["L_A"]), ci(*e["L_B"]),
                        ci(*e["B/sigma_inf"])])
        if UNIFORM_ONLY in model:  # its groups' parameters are in the model's own rows
            continue
        for label, (law, d, sz, n) in info.items():
            p = r.groups[label]
            groups.append([model, law, f"{d:g}", f"{min(sz)}-{max(sz)}", n]
                          + [f"{p[k]:.4g}" for k in ("sigma_inf", "A", "B", "L_A", "L_B",
                                                     "B/sigma_inf")])
    return summary, groups


def disorder_figure(fits: dict) -> None:
    """docs/figures/repro_disorder_scaling.png: L_A, L_B and B/sigma_inf against the disorder,
    one panel per model, with the SI's slopes (nu_FS for the lengths, 1 for B/sigma_inf) drawn
    through the geometric mean of the points."""
    fig, axes = plt.subplots(1, len(fits), figsize=(4.6 * len(fits), 4.0), squeeze=False)
    for ax, (model, (r, info)) in zip(axes[0], fits.items()):
        labels = sorted(info, key=lambda k: info[k][1])
        d = np.array([info[k][1] for k in labels])
        for name, marker, slope in (("L_A", "o", r.nu), ("L_B", "s", r.nu),
                                    ("B/sigma_inf", "^", 1.0)):
            y = np.array([r.groups[k][name] for k in labels], float)
            ok = np.isfinite(y) & (y > 0)
            if not ok.any():
                continue
            pts = ax.loglog(d[ok], y[ok], marker, label=f"{name}: slope {r.exponents[name][0]:.2f}")
            x0, y0 = np.exp(np.log(d[ok]).mean()), np.exp(np.log(y[ok]).mean())
            ax.loglog(d, y0 * (d / x0) ** slope, "--", color=pts[0].get_color(), lw=1)
        ax.set_title(f"{model}: shared nu_FS = {r.nu:.2f} (dashed: SI slopes nu, 1)", fontsize=9)
        ax.set_xlabel("disorder (relative scatter of the thresholds)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, FIG / "repro_disorder_scaling.png")


def merge_sections(old: str, new: str) -> str:
    """``new``'s top-level sections ('## name: ...') replace those of ``old``; the rest stay."""
    def split(text):
        out, key = {}, None
        for line in text.splitlines(keepends=True):
            if line.startswith("## "):
                key = line[3:].split(":")[0].split()[0]
                out[key] = ""
            if key is not None:
                out[key] += line
        return out
    merged = {**split(old), **split(new)}
    order = [*STORES, "lattice"]
    return "".join(merged[k] for k in sorted(merged, key=lambda k: order.index(k)
                                             if k in order else len(order)))


def write_fits(fits: dict, stem: str, **extra) -> None:
    """docs/data/<stem>.json (the ``campaign fit --json`` document without the bootstrap
    replicates, plus ``extra``) and docs/figures/<stem>.png."""
    doc = {**fits_json(fits, include_bootstrap=False), **extra}
    (DATA / f"{stem}.json").write_text(json.dumps(doc, indent=1, default=float))
    save_figure(plot_reports({label: rep for label, (rep, _) in fits.items()}), FIG / f"{stem}.png")


def group_value(label: str, key: str) -> str | None:
    for part in label.split(","):
        k, _, v = part.partition("=")
        if k == key:
            return v
    return None


def fit_rows(fits: dict, s1: pd.DataFrame | None, key: str | None = None) -> list[list]:
    """One row per group (and one Table S1 row under each DEM protocol)."""
    rows = []
    for label, (rep, _) in fits.items():
        dep = rep.laws.get("depinning")
        d = rep.delta_aic()
        dw = d.get("weibull", np.nan) - d.get("depinning", np.nan)
        sizes = rep.data.sizes
        n_per = f"{int(rep.data.n.min())}-{int(rep.data.n.max())}"
        rows.append([f"{label}", f"{sizes.min():g}-{sizes.max():g}", n_per]
                    + [format_param(dep, p, "markdown") if dep else "—" for p in PARAMS]
                    + [rep.preferred or "—", f"{dw:.1f}"])
        proto = group_value(label, key) if key else None
        if s1 is not None and proto in s1.index:
            rows.append([f"Table S1 {proto}", "10-212", "100 (20)"]
                        + [f"{s1.loc[proto, S1_COLUMNS[p]]:g}" for p in PARAMS] + ["", ""])
    return rows


def comparison_rows(fits: dict) -> list[list]:
    rows = []
    for label, (rep, _) in fits.items():
        d = rep.delta_aic()
        order = sorted(d, key=d.get)
        rows.append([label, rep.preferred or "—",
                     ", ".join(f"{n} {d[n]:.1f}" for n in order if n != rep.preferred)])
    return rows


# ---- DEM extras --------------------------------------------------------------------------
def dem_properties(frame: pd.DataFrame, s1: pd.DataFrame | None) -> list[list]:
    rows = []
    for proto, g in frame.groupby("protocol"):
        for size, h in g.groupby("size"):
            rows.append([proto, f"{size:g}", len(h), _mean_sd(h.phi_ini, 4), _mean_sd(h.z_star_ini, 3),
                         f"{h.rattler_fraction_ini.mean():.3f}",
                         f"{(h.stop_reason == 'max_strain').mean():.0%}",
                         f"{h.strain_at_peak.mean():.4f}"])
        if s1 is not None and proto in s1.index:
            r = s1.loc[proto]
            rows.append([f"Table S1 {proto}", "", "", f"{r.phi_ini:g} ± {r.phi_ini_err:g}",
                         f"{r.z_star_ini:g} ± {r.z_star_ini_err:g}", "", "", ""])
    return rows


def dem_strength_rows(frame: pd.DataFrame, s1: pd.DataFrame | None) -> list[list]:
    """Per protocol and size: the mean strength ± its s.e. and the s.d., next to Table S1's
    law (mean sigma_inf + A L^(-1/nu), s.d. B L^(-1/nu)) and the mean's distance from it in
    units of the law's standard error of a mean of n, B L^(-1/nu) / sqrt(n) (defined for one
    sample too, and not inflated where two samples happen to agree)."""
    rows = []
    for proto, g in frame.groupby("protocol"):
        law = None
        if s1 is not None and proto in s1.index:
            r = s1.loc[proto]
            law = (r.sigma_inf_over_sigma3, r.A, r.B, r.nu_FS)
        for size, h in g.groupby("size"):
            x = h.strength
            n, mean = len(x), x.mean()
            sd = x.std() if n > 1 else float("nan")
            se = sd / np.sqrt(n) if n > 1 else float("nan")
            cells = [proto, f"{size:g}", n,
                     f"{mean:.3f} ± {se:.3f}" if n > 1 else f"{mean:.3f} (one sample)",
                     f"{sd:.3f}" if n > 1 else "—"]
            if law is None:
                rows.append(cells + ["—", "—", "—"])
                continue
            m_law = float(Depinning().mean([size], law)[0])
            s_law = float(Depinning().std([size], law)[0])
            dist = f"{(mean - m_law) / (s_law / np.sqrt(n)):+.1f}"
            rows.append(cells + [f"{m_law:.3f}", f"{s_law:.3f}", dist])
    return rows


def _mean_sd(values: pd.Series, digits: int) -> str:
    """'mean ± s.d.', or the value alone when one sample is done."""
    if len(values) < 2:
        return f"{values.mean():.{digits}f} (one sample)"
    return f"{values.mean():.{digits}f} ± {values.std():.{digits}f}"


def dem_phi_zstar_figure(frame: pd.DataFrame, s1: pd.DataFrame | None) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for k, (proto, g) in enumerate(frame.groupby("protocol")):
        color = f"C{k}"
        for ax, col in zip(axes, ("phi_ini", "z_star_ini")):
            s = g.groupby("size")[col].agg(["mean", "std"])
            ax.errorbar(s.index, s["mean"], s["std"], fmt="o-", color=color, capsize=3,
                        label=proto)
            if s1 is not None and proto in s1.index:
                ref = "phi_ini" if col == "phi_ini" else "z_star_ini"
                ax.axhline(s1.loc[proto, ref], color=color, ls=":", lw=1)
    axes[0].set_ylabel("packing fraction Phi")
    axes[1].set_ylabel("backbone coordination Z* (K = 1000)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("L = sqrt(N)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("prepared DEM samples (mean ± s.d.; dotted: Table S1)", fontsize=10)
    fig.tight_layout()
    fig.savefig(FIG / "repro_dem_phi_zstar.png", dpi=120)
    plt.close(fig)


def dem_curves_figure(store_dir: Path, frame: pd.DataFrame) -> None:
    protos = sorted(frame.protocol.unique())
    sizes = sorted(frame["size"].unique())
    fig, axes = plt.subplots(1, len(protos), figsize=(5 * len(protos), 3.8), squeeze=False)
    store = Store.open(store_dir)
    try:
        for ax, proto in zip(axes[0], protos):
            g = frame[frame.protocol == proto]
            for k, size in enumerate(sizes):
                h = g[g["size"] == size].sort_values("index")
                if h.empty:
                    continue
                row = h.iloc[0]
                c = store.curves(row.params_hash, int(size), int(row["index"]))
                if c is None:
                    continue
                ax.plot(100 * c.axial_strain, c.q, lw=0.8,
                        color=plt.get_cmap("viridis")(k / max(1, len(sizes) - 1)),
                        label=f"L={size:g} (sample {int(row['index'])})")
            ax.set_title(proto)
            ax.set_xlabel("axial strain (%)")
            ax.set_ylabel("q = (sigma1 - sigma3)/sigma3")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    finally:
        store.close()
    fig.tight_layout()
    fig.savefig(FIG / "repro_dem_curves.png", dpi=120)
    plt.close(fig)


def windowed_strengths(store_dir: Path, frame: pd.DataFrame, window: float) -> pd.DataFrame:
    """The samples of ``frame`` with ``strength`` replaced by max q over axial strain <= window."""
    store = Store.open(store_dir)
    try:
        peaks = []
        for row in frame.itertuples():
            c = store.curves(row.params_hash, int(row.size), int(row.index))
            if c is None:
                raise InputError(f"{store_dir}: sample {row.group} L={row.size} #{row.index} "
                                 f"has no stored curve")
            early = c.q[c.axial_strain <= window + 1e-12]
            if early.empty:
                raise InputError(f"{store_dir}: sample {row.group} L={row.size} #{row.index} "
                                 f"has no curve point at axial strain <= {window:g}")
            peaks.append(float(early.max()))
    finally:
        store.close()
    out = frame.copy()
    out["strength"] = peaks
    return out


def dem_window_fits(store_dir: Path, early: pd.DataFrame, window: float, bootstrap: int) -> dict:
    """Fit every law to each protocol's strengths read over the first ``window`` (``early``:
    :func:`windowed_strengths` of the samples), as :func:`fit_store` does."""
    store = Store.open(store_dir)
    try:
        groups = store.groups()
    finally:
        store.close()
    fits = fit_frame(early, groups, f"{source_label(store_dir)} (peak over {window:.0%})",
                     "all", "mle", bootstrap, 0, 2.0)
    write_fits(fits, "repro_dem_window_fit", window=window)
    return fits


def mean_rows(fits: dict, fits_window: dict, s1: pd.DataFrame | None) -> list[list]:
    """Mean strength at the smallest and largest L: whole test, first window, and Table S1's
    law sigma_inf + A L^(-1/nu) at the same L."""
    rows = []
    for label, (rep, _) in fits.items():
        proto = group_value(label, "protocol")
        d, w = rep.data, fits_window[label][0].data
        lo, hi = d.sizes.min(), d.sizes.max()
        m, mw = dict(zip(d.sizes, d.mean)), dict(zip(w.sizes, w.mean))
        ref = "—"
        if s1 is not None and proto in s1.index:
            r = s1.loc[proto]
            law = Depinning().mean([lo, hi], (r.sigma_inf_over_sigma3, r.A, r.B, r.nu_FS))
            ref = f"{law[0]:.3f} / {law[1]:.3f}"
        rows.append([proto, f"{lo:g} / {hi:g}", f"{m[lo]:.3f} / {m[hi]:.3f}",
                     f"{mw[lo]:.3f} / {mw[hi]:.3f}", ref])
    return rows


def fittable(frame: pd.DataFrame, minimum: int = 2) -> tuple[pd.DataFrame, list[str]]:
    """The samples of the sizes with at least ``minimum`` done in their group (a scatter needs
    two), and a note per size left out (a campaign still running)."""
    keep, notes = [], []
    for (proto, size), g in frame.groupby(["protocol", "size"]):
        if len(g) >= minimum:
            keep.append(g)
        else:
            notes.append(f"{proto} L = {size:g} ({len(g)} done)")
    return (pd.concat(keep) if keep else frame.iloc[:0]), notes


#: smallest sizes of the size-range fits (corrections to scaling)
MIN_SIZES = (10, 14, 20)


def min_size_rows(store: Path, frame: pd.DataFrame, s1: pd.DataFrame | None,
                  bootstrap: int) -> list[list]:
    """The depinning law of each protocol fitted over L >= L_min for each L_min of
    :data:`MIN_SIZES` (specimen MLE, bootstrap intervals); writes repro_dem_min_size.json."""
    with Store.open(store) as st:
        groups = st.groups()
    doc, rows, fits, unfitted = {}, [], {}, []
    for lmin in MIN_SIZES:
        sub = frame[frame["size"] >= lmin]
        nsizes = int(sub.groupby("protocol")["size"].nunique().min()) if len(sub) else 0
        if nsizes < 4:  # the law's four parameters need four sizes
            unfitted.append([f"L >= {lmin}", f"{nsizes} sizes with 2 or more samples: not "
                             f"fitted (the law's 4 parameters need 4)"] + [""] * (len(PARAMS) + 2))
            continue
        fits[lmin] = fit_frame(sub, groups, f"{source_label(store)} (L >= {lmin})",
                               "depinning", "mle", bootstrap, 0)
        doc[str(lmin)] = fits_json(fits[lmin], include_bootstrap=False)
    (DATA / "repro_dem_min_size.json").write_text(json.dumps(doc, indent=1, default=float))
    labels = next(iter(fits.values())).keys() if fits else []
    for label in labels:
        proto = group_value(label, "protocol")
        for lmin, f in fits.items():
            rep = f[label][0]
            dep = rep.laws.get("depinning")
            sizes = rep.data.sizes
            rows.append([proto, f"{sizes.min():g}-{sizes.max():g}", f"{len(rep.data.n)}",
                         f"{int(rep.data.n.sum())}"]
                        + [format_param(dep, q, "markdown") if dep else "—" for q in PARAMS])
        if s1 is not None and proto in s1.index:
            rows.append([f"Table S1 {proto}", "10-212", "", ""]
                        + [f"{s1.loc[proto, S1_COLUMNS[q]]:g}" for q in PARAMS])
    return rows + unfitted


#: the range of nu_FS searched by the half fits below
NU_RANGE = (0.2, 5.0)


def scatter_half(d: SizeData) -> tuple[float, float]:
    """(nu, B) of the scatter half of the depinning law alone, s(L) = B L^(-1/nu): the Gaussian
    likelihood of the specimens about their own per-size means (n - 1 degrees of freedom a
    size), B in closed form at each nu."""
    dof = d.n - 1

    def at(nu):
        x2 = d.sizes ** (-2.0 / nu)
        b2 = np.sum(d.m2 / x2) / np.sum(dof)
        return 0.5 * np.sum(dof * np.log(b2 * x2)) + 0.5 * np.sum(d.m2 / (b2 * x2)), b2

    nu = _minimise_nu(lambda v: at(v)[0])
    return nu, float(np.sqrt(at(nu)[1]))


def mean_half(d: SizeData, nu_s: float, b: float) -> tuple[float, float, float]:
    """(nu, sigma_inf, A) of the mean half alone, mean(L) = sigma_inf + A L^(-1/nu): weighted
    least squares of the per-size means, each with the standard error s(L)/sqrt(n) of the
    scatter half's s(L) = b L^(-1/nu_s) (a smooth weight, not a lucky sample s.d.), sigma_inf
    and A linear at each nu."""
    w = d.n / (b * d.sizes ** (-1.0 / nu_s)) ** 2

    def at(nu):
        X = np.column_stack([np.ones_like(d.sizes), d.sizes ** (-1.0 / nu)])
        coef = np.linalg.solve(X.T @ (w[:, None] * X), X.T @ (w * d.mean))
        return float(np.sum(w * (d.mean - X @ coef) ** 2)), coef

    nu = _minimise_nu(lambda v: at(v)[0])
    sig, amp = at(nu)[1]
    return nu, float(sig), float(amp)


def _minimise_nu(f) -> float:
    """The nu in NU_RANGE minimising f: the best of a log-spaced grid, then refined."""
    grid = np.geomspace(*NU_RANGE, 121)
    k = int(np.argmin([f(v) for v in grid]))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    return float(minimize_scalar(f, bounds=(lo, hi), method="bounded").x)


def nu_halves(d: SizeData, bootstrap: int) -> dict:
    """nu_FS of each half of the depinning law fitted alone (:func:`scatter_half`,
    :func:`mean_half`), with 95 % percentile intervals from ``bootstrap`` stratified replicates
    (seed 0)."""
    def both(data):
        nu_s, b = scatter_half(data)
        return nu_s, mean_half(data, nu_s, b)[0]

    est = both(d)
    rng = np.random.default_rng(np.random.SeedSequence(0))
    reps = np.array([both(d.resample(rng)) for _ in range(bootstrap)]) if bootstrap else None
    out = {}
    for k, name in enumerate(("scatter", "mean")):
        ci = (np.percentile(reps[:, k], [2.5, 97.5]).tolist() if reps is not None
              else [float("nan")] * 2)
        out[name] = {"nu": est[k], "ci95": ci,
                     "at_bound": bool(min(abs(est[k] - v) for v in NU_RANGE) < 1e-3)}
    return out


def halves_rows(frames: dict, s1: pd.DataFrame | None, bootstrap: int) -> list[list]:
    """Per protocol, strength reading (``frames``: reading -> export frame) and smallest size
    of :data:`HALVES_MIN_SIZES`: nu_FS of the scatter half and of the mean half of the law, each
    fitted alone; writes docs/data/repro_dem_nu_halves.json."""
    def fmt(h):
        lo, hi = h["ci95"]
        return (f"{h['nu']:.3g} [{lo:.3g}, {hi:.3g}]"
                + (" (at the search's bound)" if h["at_bound"] else ""))

    rows, doc = [], {}
    protocols = sorted(next(iter(frames.values()))["protocol"].unique())
    for proto in protocols:
        for reading, frame in frames.items():
            for lmin in HALVES_MIN_SIZES:
                sub = frame[(frame["protocol"] == proto) & (frame["size"] >= lmin)]
                d = SizeData.from_frame(sub.reset_index(drop=True), "size", "strength",
                                        f"{proto} ({reading}, L >= {lmin})")
                h = nu_halves(d, bootstrap)
                doc[f"{proto} | {reading} | L >= {lmin}"] = h
                ref = (f"{s1.loc[proto, 'nu_FS']:g}" if s1 is not None and proto in s1.index
                       else "—")
                rows.append([proto, reading, f"{d.sizes.min():g}-{d.sizes.max():g}",
                             f"{int(d.n.sum())}", fmt(h["scatter"]), fmt(h["mean"]), ref])
    (DATA / "repro_dem_nu_halves.json").write_text(json.dumps(doc, indent=1, default=float))
    return rows


#: smallest sizes of the half fits
HALVES_MIN_SIZES = (10, 20)


#: the issue's goal: nu_FS within this of Table S1's, sigma_inf within this fraction
GOAL_NU, GOAL_SIGMA = 0.15, 0.05


def verdict_rows(fits: dict, s1: pd.DataFrame | None) -> list[list]:
    """Per protocol: our nu_FS and sigma_inf against the goal (Table S1 +- 0.15, +- 5 %), and
    which Table S1 values our 95 % intervals hold."""
    rows = []
    if s1 is None:
        return rows
    for label, (rep, _) in fits.items():
        proto = group_value(label, "protocol")
        dep = rep.laws.get("depinning")
        if dep is None or proto not in s1.index:
            continue
        r = s1.loc[proto]
        nu, sig = dep.estimates["nu"], dep.estimates["sigma_inf"]
        held, missed = [], []
        for q in PARAMS:
            ref = float(r[S1_COLUMNS[q]])
            lo, hi = _interval(dep, q)
            (held if lo <= ref <= hi else missed).append(q)
        dnu, dsig = nu - r.nu_FS, sig / r.sigma_inf_over_sigma3 - 1
        rows.append([proto, f"{nu:.3g} − {r.nu_FS:g} = {dnu:+.2f}",
                     "yes" if abs(dnu) <= GOAL_NU else "no",
                     f"{sig:.3g} / {r.sigma_inf_over_sigma3:g} − 1 = {dsig:+.1%}",
                     "yes" if abs(dsig) <= GOAL_SIGMA else "no",
                     ", ".join(held) or "none", ", ".join(missed) or "none"])
    return rows


def _interval(law, name: str) -> tuple[float, float]:
    """The 95 % interval of a parameter or derived length of a fitted law (NaN if none)."""
    lo, hi = law.ci95.get(name, [None, None])
    return (np.nan if lo is None else float(lo)), (np.nan if hi is None else float(hi))


def family_rows(frame: pd.DataFrame, size: int = 20, inertial: float = 5e-5) -> list[list]:
    """The campaign's samples at L = ``size`` against the validation study's (other seeds,
    ``docs/data/dem_biaxial.csv``, docs/VALIDATION.md item 4), per protocol: strength, Phi,
    Z* and strain at the peak (mean ± s.e.), and the p-values of Welch's t-test and of the
    Mann-Whitney test on the strengths."""
    from scipy import stats

    study = pd.read_csv(DATA / "dem_biaxial.csv")
    study = study[(study["size"] == size) & np.isclose(study.inertial_number, inertial)]
    rows = []
    for proto, ours in frame[frame["size"] == size].groupby("protocol", sort=True):
        theirs = study[study.protocol == proto]
        if theirs.empty:
            continue
        for name, d in (("campaign", ours), ("validation study", theirs)):
            cells = [f"{d[k].mean():.{n}f} ± {d[k].std(ddof=1) / np.sqrt(len(d)):.{n}f}"
                     for k, n in (("strength", 3), ("phi_ini", 4), ("z_star_ini", 3),
                                  ("strain_at_peak", 4))]
            rows.append([proto, name, len(d), *cells, "", ""])
        rows[-1][-2] = f"{stats.ttest_ind(ours.strength, theirs.strength, equal_var=False).pvalue:.3f}"
        rows[-1][-1] = f"{stats.mannwhitneyu(ours.strength, theirs.strength).pvalue:.3f}"
    return rows


# ---- lattice extras ----------------------------------------------------------------------
def damage_state_rows(frame: pd.DataFrame) -> list[list]:
    """How damaged the samples are when they fail: effective damage D_bar at the peak load
    and events per site, per group and size (the damage state is unbounded since issue 16;
    under stress control, the campaign's mode, a run ends on the failure avalanche)."""
    rows = []
    for label, g in frame.groupby("group", sort=True):
        for size, h in g.groupby("size"):
            d = h.dbar_at_peak
            rows.append([label, f"{size:g}", len(h),
                         f"{h.strength.mean():.4f} ± {h.strength.std():.4f}",
                         f"{d.mean():.3f} [{d.min():.3f}, {d.max():.3f}]",
                         f"{(h.events / size ** 2).mean():.1f}"])
    return rows


def damage_route_rows(frame: pd.DataFrame) -> list[list]:
    """Two failure routes, per group and size: skewness of the strength, its correlation with
    D_bar at the peak, and D_bar at the peak and events per site of the weaker half of the
    samples against the strongest tenth."""
    from scipy import stats

    rows = []
    for label, g in frame.groupby("group", sort=True):
        for size, h in g.groupby("size"):
            if len(h) < MIN_SPREAD:  # a skewness or correlation of fewer says nothing
                continue
            h = h.sort_values("strength")
            weak, strong = h.iloc[:len(h) // 2], h.iloc[-max(len(h) // 10, 1):]
            cells = [f"{part.dbar_at_peak.mean():.3f} / {(part.events / size ** 2).mean():.2f}"
                     for part in (weak, strong)]
            rows.append([label, f"{size:g}", len(h), f"{stats.skew(h.strength):.2f}",
                         f"{np.corrcoef(h.strength, h.dbar_at_peak)[0, 1]:.2f}", *cells])
    return rows


#: stores that add sizes to the groups of a section (same model, parameters and seed, so the
#: same samples the section's campaign would have made): issue 16's L = 512
EXTENSIONS = {"damage_uncapped": ("damage_uncapped_L512",)}
#: fewest samples at a size for its skewness, correlation or the error of its s.d.
MIN_SPREAD = 5
#: the size ranges of the drift table (issue 16: does nu_FS stop drifting once L = 512 is in?)
DRIFT_RANGES = ((16, 128), (32, 256), (16, 256), (64, 512), (32, 512), (16, 512))


def extension_frame(name: str, frame: pd.DataFrame) -> pd.DataFrame:
    """The done samples of the stores extending section ``name`` (:data:`EXTENSIONS`),
    complete indices at each of their sizes, labelled as the section's groups of ``frame``
    (matched by params hash; a group the section does not have is refused)."""
    labels = dict(zip(frame.params_hash, frame.group))
    parts = []
    for ext in EXTENSIONS.get(name, ()):
        path = RESULTS / f"{ext}.store"
        if not path.exists():
            continue
        with Store.open(path) as st:
            plan = st.plan()
        part = complete_indices(export_frame(path), plan)
        unknown = sorted(set(part.params_hash) - set(labels))
        if unknown:
            raise InputError(f"{path}: groups {unknown} are not groups of {store_path(name)}")
        parts.append(part.assign(group=part.params_hash.map(labels)))
    return pd.concat(parts, ignore_index=True) if parts else frame.iloc[:0]


def drift_rows(name: str, frame: pd.DataFrame, extra: pd.DataFrame, fits: dict,
               bootstrap: int) -> tuple[list[list], list[list]]:
    """For every group: the depinning law over each size range of :data:`DRIFT_RANGES` whose
    two ends are sizes the group has (specimen MLE, bootstrap intervals); and for each group
    that ``extra`` extends, the section's fit (``fits``, over the section's sizes) predicting
    the mean and scatter at the extra sizes, against what the samples there give.  Writes
    docs/data/repro_<name>_drift.json."""
    with Store.open(store_path(name)) as st:
        groups = st.groups()
    both = pd.concat([frame, extra], ignore_index=True)
    rows, checks, doc = [], [], {}
    for label in sorted(set(both.group)):
        sub = both[both.group == label]
        for lo, hi in DRIFT_RANGES:
            part = sub[(sub["size"] >= lo) & (sub["size"] <= hi)]
            if part["size"].nunique() < 4 or {lo, hi} - set(part["size"]):
                continue
            rep = fit_frame(part, groups, f"{source_label(store_path(name))} and extensions "
                            f"(L = {lo}-{hi})", "depinning", "mle", bootstrap, 0)[label][0]
            dep = rep.laws["depinning"]
            doc.setdefault(label, {})[f"{lo}-{hi}"] = rep.to_json(include_bootstrap=False)
            rows.append([label, f"{lo}-{hi}", f"{int(rep.data.n.min())}-{int(rep.data.n.max())}"]
                        + [format_param(dep, p, "markdown") for p in ("nu", "sigma_inf", "A",
                                                                       "B")])
    for label in sorted(set(extra.group)):
        rep = fits[label][0]
        for size, h in extra[extra.group == label].groupby("size"):
            pred = rep.predict([size]).set_index("law").loc["depinning"]
            n, mean, sd = len(h), h.strength.mean(), h.strength.std()
            se_mean, se_sd = sd / np.sqrt(n), sd / np.sqrt(2 * (n - 1))

            def z_cell(obs, se, key):
                if n < MIN_SPREAD:  # errors estimated from so few samples are no errors
                    return f"— (n < {MIN_SPREAD})"
                band = (pred[f"{key}_hi"] - pred[f"{key}_lo"]) / 3.92  # 95 % band -> s.e.
                z = (obs - pred[key]) / np.hypot(se, band)
                return f"{z:+.1f}" if np.isfinite(z) else "— (no bootstrap band)"

            checks.append([label, f"{size:g}", n, f"{mean:.4f} ± {se_mean:.4f}",
                           f"{pred['mean']:.4f} [{pred['mean_lo']:.4f}, {pred['mean_hi']:.4f}]",
                           z_cell(mean, se_mean, "mean"), f"{sd:.4f} ± {se_sd:.4f}",
                           f"{pred['std']:.4f} [{pred['std_lo']:.4f}, {pred['std_hi']:.4f}]",
                           z_cell(sd, se_sd, "std")])
    (DATA / f"repro_{name}_drift.json").write_text(json.dumps(doc, indent=1, default=float))
    return rows, checks


def _finite(v) -> float:
    return float(v) if v is not None and np.isfinite(v) else float("nan")


def lattice_lengths(fits_by_model: dict) -> list[list]:
    """L_A, L_B per group and the ratio between the two disorders at fixed other params."""
    rows, points = [], []
    for model, fits in fits_by_model.items():
        for label, (rep, _) in fits.items():
            dep = rep.laws.get("depinning")
            if dep is None:
                continue
            disorder = float(group_value(label, "disorder"))
            rest = ",".join(p for p in label.split(",") if not p.startswith("disorder="))
            points.append((model, rest, disorder, dep))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    series = {}
    for model, rest, disorder, dep in points:
        series.setdefault((model, rest), []).append((disorder, dep))
    for k, ((model, rest), pts) in enumerate(sorted(series.items())):
        pts.sort(key=lambda t: t[0])
        name = f"{model} {rest}".strip()
        for ax, p in zip(axes, ("L_A", "L_B")):
            x = [t[0] for t in pts]
            y = [t[1].estimates[p] for t in pts]
            lo = [_finite(t[1].ci95.get(p, [None, None])[0]) for t in pts]
            hi = [_finite(t[1].ci95.get(p, [None, None])[1]) for t in pts]
            err = np.array([[max(0, yy - ll) if np.isfinite(ll) else 0 for yy, ll in zip(y, lo)],
                            [max(0, hh - yy) if np.isfinite(hh) else 0 for yy, hh in zip(y, hi)]])
            ax.errorbar(x, y, err, fmt="o-", color=f"C{k}", capsize=3, label=name)
        if len(pts) == 2:
            (d1, r1), (d2, r2) = pts
            bound = [f"nu at its bound for disorder {d:g}" for d, r in pts if "nu" in r.at_bound]
            nu = 0.5 * (r1.estimates["nu"] + r2.estimates["nu"])
            for p in ("L_A", "L_B"):
                a, b = _finite(r1.estimates[p]), _finite(r2.estimates[p])
                if not (np.isfinite(a) and np.isfinite(b)):
                    rows.append([name, p, "— (A < 0: strength grows with L)", "—", "—"])
                    continue
                rows.append([name, p, f"{a:.3g} → {b:.3g}", f"{b / a:.3g}",
                             f"{(d2 / d1) ** nu:.3g} (mean nu = {nu:.2f})"
                             + (f"; {', '.join(bound)}" if bound else "")])
    for ax, p in zip(axes, ("L_A", "L_B")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("disorder (relative scatter of the thresholds)")
        ax.set_ylabel(p + " (lattice cells)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("depinning length scales against the disorder (95 % bootstrap intervals)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(FIG / "repro_lattice_lengths.png", dpi=120)
    plt.close(fig)
    return rows


def main(argv=None):
    global RESULTS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bootstrap", type=int, default=200)
    ap.add_argument("--only", nargs="+", choices=STORES, default=list(STORES))
    ap.add_argument("--results", type=Path, default=None,
                    help="directory of the stores (default results/; e.g. a copy of a store "
                         "taken while its campaign runs)")
    ap.add_argument("--method-bootstrap", type=int, default=None,
                    help="bootstrap replicates of the DEM fit-method table (default: --bootstrap; "
                         "0: Wald standard errors)")
    ap.add_argument("--window", type=float, default=0.03,
                    help="axial strain of the DEM strength-reading check (default 0.03)")
    a = ap.parse_args(argv)
    if a.results is not None:
        RESULTS = a.results
    s1 = table_s1()
    out = []
    header = ["group", "L", "samples/size", "nu_FS", "A", "B", "L_A", "L_B", "sigma_inf",
              "preferred", "ΔAIC weibull − depinning"]
    lattice = {}
    for name in a.only:
        if name == "disorder":  # issue 19: the disorder sweeps, several stores per model
            fits, own, trend = disorder_fits(a.bootstrap)
            if not fits:
                continue
            summary, groups = disorder_rows(fits)
            out.append("## disorder: the sweeps of results/disorder_<model>_<law>.store, one "
                       "nu_FS shared across the disorders of each model\n")
            out.append(md_table(["model", "thresholds", "disorder", "L", "samples/size",
                                 "mean strength per size", "s.d. per size",
                                 "events per site per size", "cut at the event limit",
                                 "in the shared fit"], trend) + "\n")
            out.append(md_table(["model", "disorders", "L", "samples/size", "nu_FS (shared)",
                                 "exponent of L_A (SI: nu_FS)", "exponent of L_B (SI: nu_FS)",
                                 "exponent of B/sigma_inf (SI: 1)"], summary) + "\n")
            out.append(md_table(["model", "thresholds", "disorder", "L", "samples/size",
                                 "sigma_inf", "A", "B", "L_A", "L_B", "B/sigma_inf"],
                                groups) + "\n")
            for name, f in own.items():
                out.append(f"### disorder: {name}, each disorder on its own (free nu_FS, every "
                           f"law)\n")
                out.append(md_table(header, fit_rows(f, None)) + "\n")
                out.append(md_table(["group", "preferred", "ΔAIC of the others"],
                                    comparison_rows(f)) + "\n")
            disorder_figure({k: v for k, v in fits.items() if UNIFORM_ONLY not in k})
            continue
        store = store_path(name)
        if not store.exists():
            continue
        frame = export_frame(store)
        if name == "damage":  # closed (capped) store: its last fits, not refitted
            out.append(f"## {name}: {len(frame)} done samples (the capped model, closed store; "
                       f"fits of docs/data/repro_damage_fit.json)\n")
            out.append(md_table(["group", "L", "samples/size", "nu_FS", "sigma_inf",
                                 "preferred", "ΔAIC weibull − depinning"],
                                capped_rows(DATA / "repro_damage_fit.json")) + "\n")
            continue
        subset = None
        if name == "damage_uncapped":
            with Store.open(store) as st:
                plan = st.plan()
            subset = frame = complete_indices(frame, plan)
        extra = extension_frame(name, frame)  # empty unless the section has EXTENSIONS
        if name == "dem":
            with Store.open(store) as st:
                planned = sum(st.plan().values()) * len(st.groups())
            state = ("complete" if len(frame) >= planned else
                     f"partial: the campaign is still running, {planned} planned")
            out.append(f"## {name}: {len(frame)} done samples of results/{store.name} "
                       f"({state})\n")
        elif not extra.empty:
            out.append(f"## {name}: {len(frame)} done samples, and {len(extra)} at "
                       f"L = {', '.join(f'{x:g}' for x in sorted(set(extra['size'])))} in "
                       f"{', '.join(f'results/{e}.store' for e in EXTENSIONS[name])}\n")
        else:
            out.append(f"## {name}: {len(frame)} done samples\n")
        if name == "dem":
            out.append(md_table(["protocol", "L", "samples", "Phi", "Z*", "rattlers",
                                 "at 10 % cap", "mean strain at peak"],
                                dem_properties(frame, s1)) + "\n")
            out.append("### DEM: the strength per size next to Table S1's law\n")
            out.append(md_table(["protocol", "L", "samples", "mean ± s.e.", "s.d.",
                                 "Table S1 law: mean", "Table S1 law: s.d.",
                                 "(mean − law) / (law s.d. / √n)"],
                                dem_strength_rows(frame, s1)) + "\n")
            out.append("### DEM at L = 20: the campaign's samples and the validation study's\n")
            out.append(md_table(["protocol", "samples", "n", "strength", "Phi", "Z*",
                                 "strain at peak", "Welch p", "Mann-Whitney p"],
                                family_rows(frame)) + "\n")
            dem_phi_zstar_figure(frame, s1)
            dem_curves_figure(store, frame)
        if name == "damage_uncapped":
            per_size = pd.concat([frame, extra])
            out.append(md_table(["group", "L", "samples", "mean strength ± s.d.",
                                 "D_bar at peak: mean [min, max]", "events per site"],
                                damage_state_rows(per_size)) + "\n")
            out.append("### damage: two failure routes (weaker half against strongest tenth)\n")
            out.append(md_table(["group", "L", "samples", "skewness of the strength",
                                 "corr(strength, D_bar at peak)",
                                 "weaker half: D_bar at peak / events per site",
                                 "strongest tenth: D_bar at peak / events per site"],
                                damage_route_rows(per_size)) + "\n")
        if name == "dem":
            subset, left_out = fittable(frame)
            if left_out:
                out.append("Left out of the fits (fewer than 2 samples done so far): "
                           + ", ".join(left_out) + ".\n")
        try:
            fits = fit_store(name, a.bootstrap, subset)
        except InputError as exc:   # e.g. a size with one sample so far
            out.append(f"not fitted yet: {exc}\n")
            continue
        key = "protocol" if name == "dem" else None
        out.append(md_table(header, fit_rows(fits, s1, key)) + "\n")
        out.append(md_table(["group", "preferred", "ΔAIC of the others"],
                            comparison_rows(fits)) + "\n")
        if name == "dem":
            try:
                early_frame = windowed_strengths(store, subset, a.window)
            except InputError as exc:
                out.append(f"strength-reading check not done: {exc}\n")
                continue
            early = dem_window_fits(store, early_frame, a.window, a.bootstrap)
            out.append(f"### DEM, strength read as the peak of q over the first {a.window:.0%}\n")
            out.append(md_table(header, fit_rows(early, s1, key)) + "\n")
            out.append(md_table(["group", "preferred", "ΔAIC of the others"],
                                comparison_rows(early)) + "\n")
            out.append(md_table(["protocol", "L", "mean strength, whole test",
                                 f"mean strength, first {a.window:.0%}", "Table S1 law"],
                                mean_rows(fits, early, s1)) + "\n")
            out.append("### DEM: the fit method (depinning law; the SI does not say how Table S1 "
                       "was fitted)\n")
            nboot = a.bootstrap if a.method_bootstrap is None else a.method_bootstrap
            out.append(md_table(["protocol", "method", "L", "nu_FS", "A", "B", "L_A", "L_B",
                                 "sigma_inf"], method_rows(store, subset, s1, nboot)) + "\n")
            out.append("### DEM: the fits over L >= 14 and L >= 20 (do the parameters drift "
                       "with the smallest size?)\n")
            out.append(md_table(["protocol", "L", "sizes", "samples", "nu_FS", "A", "B", "L_A",
                                 "L_B", "sigma_inf"],
                                min_size_rows(store, subset, s1, a.bootstrap)) + "\n")
            out.append("### DEM: which half of the law sets nu_FS (the scatter B L^(-1/nu) "
                       "and the mean sigma_inf + A L^(-1/nu), each fitted alone)\n")
            readings = {"whole test": subset, f"first {a.window:.0%}": early_frame}
            out.append(md_table(["protocol", "strength reading", "L", "samples",
                                 "nu_FS of the scatter alone", "nu_FS of the mean alone",
                                 "Table S1 nu_FS"],
                                halves_rows(readings, s1, a.bootstrap)) + "\n")
            out.append(f"### DEM: the goal (nu_FS within ±{GOAL_NU} and sigma_inf within "
                       f"{GOAL_SIGMA:.0%} of Table S1) and which Table S1 values our 95 % "
                       f"intervals hold (all sizes)\n")
            out.append(md_table(["protocol", "nu_FS: ours − Table S1", "within ±0.15",
                                 "sigma_inf: ours / Table S1 − 1", "within 5 %",
                                 "Table S1 inside our interval", "outside"],
                                verdict_rows(fits, s1)) + "\n")
        elif name in LATTICE:
            lattice[name] = fits
        if name in EXTENSIONS:
            exts = ", ".join(f"results/{e}.store" for e in EXTENSIONS[name])
            if extra.empty:
                out.append(f"Larger sizes ({exts}): no group has 2 samples done yet.\n")
                continue
            drift, checks = drift_rows(name, frame, extra, fits, a.bootstrap)
            out.append(f"### {name}: the depinning law over each size range, with the larger "
                       f"sizes of {exts} where a group has them (does nu_FS stop drifting?)\n")
            out.append(md_table(["group", "L", "samples/size", "nu_FS", "sigma_inf", "A", "B"],
                                drift) + "\n")
            out.append(f"### {name}: the fit over the campaign's sizes predicting the larger "
                       f"ones (95 % bootstrap bands; z: difference over the combined error)\n")
            out.append(md_table(["group", "L", "samples", "mean ± s.e.", "predicted mean",
                                 "z", "s.d. ± s.e.", "predicted s.d.", "z"], checks) + "\n")
    if set(LATTICE) <= set(lattice):
        out.append("## lattice length scales against the disorder\n")
        out.append(md_table(["model", "scale", "disorder 0.2 → 0.5", "ratio",
                             "SI: (0.5/0.2)^nu"], lattice_lengths(lattice)) + "\n")
    threshold = DATA / "coulomb_extent.csv"  # issue 19, approach to threshold
    if threshold.exists():
        from coulomb_threshold import figure as threshold_figure

        threshold_figure(pd.read_csv(threshold), FIG / "coulomb_extent.png")
    text = "\n".join(out)
    path = DATA / "repro_tables.md"
    if set(a.only) != set(STORES) and path.exists():
        text = merge_sections(path.read_text(), text)
    path.write_text(text)
    print(text)


if __name__ == "__main__":
    main()

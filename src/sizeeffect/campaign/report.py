"""Reading a store back: the export table, the fits per group, the HTML report.

A *group* is one parameter set (one params hash). Its label is the model
name for a single-group store, else the swept parameters (``protocol=LC1``).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import InputError
from ..result import loading_columns
from .store import Store

_FRONT = ["model", "group", "params_hash", "size", "index", "seed", "strength"]


def group_labels(groups: dict) -> dict[str, str]:
    """params hash -> readable label (the parameters that differ between groups)."""
    if len(groups) == 1:
        (h, info), = groups.items()
        return {h: info["model"]}
    keys = sorted({k for g in groups.values() for k in g["params"]})
    varying = [k for k in keys
               if len({json.dumps(g["params"].get(k)) for g in groups.values()}) > 1]
    models = {g["model"] for g in groups.values()}
    labels = {}
    for h, info in groups.items():
        parts = ([info["model"]] if len(models) > 1 else []) + [
            f"{k}={info['params'].get(k)}" for k in varying]
        labels[h] = ",".join(parts) or h
    return labels


def _frame(store: Store, include_failed: bool) -> pd.DataFrame:
    frame = store.samples(status=None if include_failed else "done")
    labels = group_labels(store.groups())
    frame.insert(0, "group", frame["params_hash"].map(labels))
    if not include_failed:
        frame = frame.drop(columns=["status", "error"])
    rest = [c for c in frame.columns if c not in _FRONT]
    return frame[[c for c in _FRONT if c in frame.columns] + rest]


def export_frame(store_dir, include_failed: bool = False) -> pd.DataFrame:
    """One row per sample: model, group, params_hash, size, index, seed ``[S, L, i]``,
    strength, the other scalars, attempts, wall_s (s), version."""
    store = Store.open(store_dir)
    try:
        return _frame(store, include_failed)
    finally:
        store.close()


def fit_groups(store_dir, laws: str = "all", method: str = "mle", bootstrap: int = 0,
               seed: int | None = None, dim: float = 2.0) -> dict:
    """Fit the laws to every group of the store: label -> (FitReport, group info)."""
    store = Store.open(store_dir)
    try:
        frame = _frame(store, include_failed=False)
        groups = store.groups()
    finally:
        store.close()
    if frame.empty:
        raise InputError(f"{store_dir}: no done samples to fit yet")
    return fit_frame(frame, groups, str(store_dir), laws, method, bootstrap, seed, dim)


def fit_frame(frame: pd.DataFrame, groups: dict, source: str, laws: str = "all",
              method: str = "mle", bootstrap: int = 0, seed: int | None = None,
              dim: float = 2.0) -> dict:
    """Fit the laws to each group of an export frame (its ``strength`` column, which a caller
    may have replaced, e.g. by another reading of the stored curves): label -> (FitReport,
    group info).  ``groups``: the store's params hash -> info (:meth:`Store.groups`)."""
    from ..scaling import SizeData, fit_laws

    out = {}
    labels = group_labels(groups)
    for h, info in groups.items():
        sub = frame[frame.params_hash == h]
        if sub.empty:
            continue
        data = SizeData.from_frame(sub.reset_index(drop=True), "size", "strength",
                                   f"{source} [group {labels[h]}]")
        out[labels[h]] = (fit_laws(data, laws, method, bootstrap, seed, dim),
                          {"params_hash": h, **info})
    return out


def fits_json(fits: dict, include_bootstrap: bool = True) -> dict:
    """The ``--json`` document: as ``sizeeffect fit --group-col group``, plus each group's
    model, params and params_hash (``include_bootstrap=False`` leaves out the replicates)."""
    return {"group_col": "group",
            "groups": {label: {**rep.to_json(include_bootstrap=include_bootstrap), **info}
                       for label, (rep, info) in fits.items()}}


#: per-sample scalars summarised next to the fits when a model gives them (Table S1 columns)
SAMPLE_PROPERTIES = ("phi_ini", "z_star_ini", "phi", "z_star", "rattler_fraction")


def property_rows(store_dir, columns=SAMPLE_PROPERTIES) -> tuple[list, list]:
    """Per group: mean +- standard deviation over all done samples of the ``columns`` present."""
    frame = export_frame(store_dir)
    present = [c for c in columns if c in frame.columns
               and pd.api.types.is_numeric_dtype(frame[c])]
    rows = []
    for label, sub in frame.groupby("group", sort=False):
        rows.append([label, str(len(sub))] + [f"{sub[c].mean():.4g} ± {sub[c].std(ddof=1):.2g}"
                                              if sub[c].notna().any() else "—" for c in present])
    return (["group", "n", *present] if present else []), (rows if present else [])


# ---------------------------------------------------------------------- HTML report
def _png(fig, dpi: int = 90) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return base64.b64encode(buf.getvalue()).decode()


def _figure(figsize):
    from matplotlib.figure import Figure  # outside pyplot: nothing to close, no backend forced

    return Figure(figsize=figsize)


def _img(b64: str, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{b64}">'


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(
        f"<td>{html.escape(str(c))}</td>" if _is_number(str(c)) else
        f"<td class='t'>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _curves_figure(store: Store, h: str, done: pd.DataFrame, n_curves: int):
    from matplotlib import colormaps

    sizes = sorted(done["size"].unique())
    picks = [sizes[round(k)] for k in np.linspace(0, len(sizes) - 1, min(n_curves, len(sizes)))]
    per_size = max(1, n_curves // max(1, len(set(picks))))
    fig = _figure((6.5, 4.2))
    ax = fig.subplots()
    cmap = colormaps["viridis"]
    drawn = 0
    for size in dict.fromkeys(picks):
        idx = done[done["size"] == size]["index"].to_numpy()[:per_size]
        for k, i in enumerate(idx):
            curves = store.curves(h, int(size), int(i))
            cols = None if curves is None else loading_columns(curves)
            if cols is None:
                continue
            x, y = cols
            ax.plot(curves[x], curves[y], color=cmap(sizes.index(size) / max(1, len(sizes) - 1)),
                    lw=1, label=f"L={size}" if k == 0 else None)
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            drawn += 1
    if not drawn:
        return None
    ax.set_title("loading curves (compression positive)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


def _fields_figure(store: Store, h: str, done: pd.DataFrame):
    sizes = sorted(done["size"].unique())
    shown = []
    for size in dict.fromkeys([sizes[0], sizes[-1]]):
        i = int(done[done["size"] == size]["index"].min())
        fields = store.fields(h, int(size), i)
        name = next((k for k, v in fields.items() if np.ndim(v) == 2), None)
        if name is not None:
            shown.append((size, i, name, fields[name]))
    if not shown:
        return None
    fig = _figure((4.2 * len(shown), 3.8))
    axes = fig.subplots(1, len(shown), squeeze=False)
    for ax, (size, i, name, arr) in zip(axes[0], shown):
        im = ax.imshow(arr, origin="lower", cmap="magma", interpolation="nearest")
        ax.set_title(f"{name}, L={size}, sample {i}")
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    return _png(fig)


def _strength_figure(done: pd.DataFrame):
    from matplotlib import colormaps

    fig = _figure((6.5, 4.2))
    ax = fig.subplots()
    sizes = sorted(done["size"].unique())
    cmap = colormaps["viridis"]
    for k, size in enumerate(sizes):
        s = np.sort(done[done["size"] == size]["strength"].to_numpy())
        ax.step(s, (np.arange(s.size) + 0.5) / s.size, where="mid",
                color=cmap(k / max(1, len(sizes) - 1)), label=f"L={size} (n={s.size})")
    ax.set_xlabel("strength")
    ax.set_ylabel("cumulative fraction")
    ax.set_title("strength distributions per size")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


_CSS = """body{font-family:sans-serif;max-width:1180px;margin:1em auto;color:#222}
table{border-collapse:collapse;margin:.5em 0 1em;font-size:13px}
td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}th{background:#eee}
td.t{text-align:left}
img{max-width:100%;display:block;margin:.5em 0}h2{border-bottom:2px solid #446}
code{background:#f3f3f3}.fig{display:flex;flex-wrap:wrap;gap:8px}.fig img{max-width:49%}"""


def html_report(store_dir, bootstrap: int = 0, seed: int | None = None, n_curves: int = 6,
                dim: float = 2.0) -> str:
    """One self-contained HTML page (images base64-embedded) describing the store."""
    from ..scaling.plots import plot_reports
    from ..scaling.tables import comparison_rows, s1_rows

    store = Store.open(store_dir)
    try:
        meta, groups, counts = store.meta(), store.groups(), store.counts()
        frame = _frame(store, include_failed=False)
        labels = group_labels(groups)
        fits = {}
        fit_note = ""
        try:
            fits = fit_groups(store_dir, bootstrap=bootstrap, seed=seed, dim=dim)
        except InputError as exc:
            fit_note = f"<p><b>No fit:</b> {html.escape(str(exc))}</p>"
        parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>campaign "
                 f"{html.escape(str(store_dir))}</title><style>{_CSS}</style></head><body>",
                 f"<h1>Campaign report: <code>{html.escape(str(store_dir))}</code></h1>",
                 f"<p>{len(frame)} done samples in {len(groups)} group(s); store created "
                 f"{html.escape(meta.get('created', '?'))} with sizeeffect "
                 f"{html.escape(meta.get('created_version', '?'))}; report by sizeeffect "
                 f"{__version__}. Campaign: <code>{html.escape(meta.get('identity', ''))}</code>"
                 f"</p>", "<h2>Samples</h2>"]
        rows = [[labels[r.group], r.size, r.wanted, r.done, r.failed, r.pending,
                 "" if math.isnan(r.mean_strength) else f"{r.mean_strength:.4g}"]
                for r in counts.itertuples()]
        parts.append(_table(["group", "L", "wanted", "done", "failed", "pending",
                             "mean strength"], rows))
        parts.append("<h2>Size-effect fits</h2>" + fit_note)
        if fits:
            reports = {label: rep for label, (rep, _) in fits.items()}
            h1, r1 = s1_rows(reports, "markdown")
            h2, r2 = comparison_rows(reports, "markdown")
            parts += ["<h3>Finite-size scaling (depinning law, Eq. 1-2)</h3>", _table(h1, r1),
                      "<h3>Model comparison (same specimens, AIC/BIC)</h3>", _table(h2, r2)]
            ph, pr = property_rows(store_dir)
            if ph:
                parts += ["<h3>Initial state of the samples (mean ± sd)</h3>", _table(ph, pr)]
            parts.append(_img(_png(plot_reports(reports), dpi=110), "scaling figure"))
        for h, label in labels.items():
            done = frame[frame.params_hash == h]
            parts.append(f"<h2>Group {html.escape(label)}</h2><p>params: <code>"
                         f"{html.escape(json.dumps(groups[h]['params']))}</code> (hash {h})</p>")
            if done.empty:
                parts.append("<p>no done samples yet</p>")
                continue
            stats = done.groupby("size")["strength"].agg(["count", "mean", "std"])
            parts.append(_table(["L", "n", "mean strength", "std", "CV"], [
                [size, int(r["count"]), f"{r['mean']:.5g}", f"{r['std']:.3g}",
                 f"{r['std'] / r['mean']:.3g}"] for size, r in stats.iterrows()]))
            figs = [_strength_figure(done), _curves_figure(store, h, done, n_curves),
                    _fields_figure(store, h, done)]
            parts.append("<div class='fig'>" + "".join(
                _img(f, f"group {label}") for f in figs if f) + "</div>")
        errors = store.last_errors(5)
        if errors:
            parts.append("<h2>Last errors</h2>" + _table(
                ["group", "L", "index", "attempts", "error"],
                [[labels.get(e["group"], e["group"]), e["size"], e["index"], e["attempts"],
                  (e["error"] or "").strip().splitlines()[0]] for e in errors]))
        parts.append("</body></html>\n")
    finally:
        store.close()
    return "".join(parts)

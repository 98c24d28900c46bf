"""``sizeeffect fit`` and ``sizeeffect predict``."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .._clitools import flags
from ..errors import InputError
from ..outputs import output_path, save_figure, write_json
from .data import load_groups
from .fit import METHODS
from .laws import LAW_NAMES
from .predict import QUANTILES, check_sizes, format_prediction, prediction_json, predictions
from .report import FitReport, fit_laws
from .tables import TABLE_FORMATS, format_tables

#: library parameter -> the flag that sets it
_FLAGS = {"laws": "--law", "method": "--method", "bootstrap": "--bootstrap", "dim": "--dim",
          "fmt": "--table"}


def _predict(report, sizes, average):
    return prediction_json(predictions(report, sizes, tuple(QUANTILES.values()), average))


def _parse_sizes(values, extra, option):
    """Sizes from repeated ``--size``/``--predict`` values (commas allowed) and the
    trailing arguments that follow them (``--size 100 1000``)."""
    if extra and not values:
        raise InputError(f"unexpected argument '{extra[0]}'")
    out = []
    for text in [*values, *extra]:
        for part in str(text).replace(",", " ").split():
            try:
                out.append(float(part))
            except ValueError:
                raise InputError(f"{option}: '{part}' is not a number") from None
    with flags(sizes=option):
        return check_sizes(out) if out else None


def _shared_nu(groups, group_col, bootstrap, seed, json_path):
    """``fit --shared-nu``: the joint fit of :func:`.joint.fit_shared_nu`, printed and as JSON."""
    from .joint import fit_shared_nu

    if group_col is None:
        raise InputError("option '--shared-nu': needs --group-col (the groups that share nu)")
    try:
        disorder = {g: float(g) for g in groups}
    except ValueError:
        disorder = None
    with flags(bootstrap="--bootstrap", groups="--group-col", disorder="--group-col"):
        r = fit_shared_nu(groups, disorder, bootstrap, seed)
    lines = [f"shared nu_FS = {r.nu:.4g}  95% [{r.nu_ci95[0]:.4g}, {r.nu_ci95[1]:.4g}]"
             f"  (lnL {r.loglik:.2f}, {r.n_params} parameters)",
             f"{group_col:>12} {'sigma_inf':>10} {'A':>10} {'B':>10} {'L_A':>10} {'L_B':>10}"
             f" {'B/sigma_inf':>11}"]
    for g, p in r.groups.items():
        lines.append(f"{g:>12} " + " ".join(f"{p[k]:10.4g}" for k in
                                             ("sigma_inf", "A", "B", "L_A", "L_B"))
                     + f" {p['B/sigma_inf']:11.4g}")
    for k, (v, (lo, hi)) in r.exponents.items():
        lines.append(f"exponent of {k} against {group_col}: {v:.4g}  95% [{lo:.4g}, {hi:.4g}]")
    if json_path is not None:
        write_json(json_path, {"group_col": group_col, "shared_nu": r.as_dict()})
    click.echo("\n".join(lines))


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("data", type=click.Path(dir_okay=True, path_type=Path))
@click.argument("extra", nargs=-1, required=False)
@click.option("--law", default="all", show_default=True,
              help=f"Law(s) to fit: {', '.join(n for n in LAW_NAMES if n != 'hoek-brown-free')}, "
                   "or all; comma-separated for several (hoek-brown fits both the fixed 0.18 and the free exponent).")
@click.option("--size-col", default="size", show_default=True, help="Column of specimen sizes L (> 0).")
@click.option("--strength-col", default="strength", show_default=True,
              help="Column of strengths (compression positive). Without it, aggregated columns mean, std, n are read.")
@click.option("--group-col", default=None, help="Fit each group of this column separately.")
@click.option("--dim", default=2.0, show_default=True, type=float, help="Dimension d of the weakest-link law.")
@click.option("--method", type=click.Choice(METHODS), default="mle", show_default=True,
              help="mle: maximum likelihood on the specimens; wls: joint weighted least squares of mean and scatter.")
@click.option("--bootstrap", default=0, show_default=True, type=int,
              help="Stratified bootstrap replicates for 95 % intervals (0: Wald intervals from the stderr).")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the bootstrap.")
@click.option("--table", "table_fmt", type=click.Choice(TABLE_FORMATS), default="text", show_default=True,
              help="Format of the tables printed on the terminal.")
@click.option("--json", "json_out", default=None, help="Write the fit as JSON (DESIGN section 6 schema).")
@click.option("--plot", "plot_out", default=None, help="Write the figure (PNG).")
@click.option("--predict", "predict_at", multiple=True,
              help="Also predict at these sizes (e.g. --predict 100 1000).")
@click.option("--average", is_flag=True,
              help="With --predict: add the model average of the laws (Akaike weights).")
@click.option("--shared-nu", is_flag=True,
              help="With --group-col: one depinning fit of every group with a shared nu_FS; "
                   "numeric group values (disorders) also give the exponents of L_A, L_B and "
                   "B/sigma_inf against them (--bootstrap replicates for their intervals).")
def fit(data, extra, law, size_col, strength_col, group_col, dim, method, bootstrap, seed,
        table_fmt, json_out, plot_out, predict_at, average, shared_nu):
    """Fit size-effect laws to strength-versus-size DATA (CSV or Parquet).

    One row per specimen (size, strength[, group]) or one row per size
    (size, mean, std, n).  Prints a Table S1-like table and the comparison of
    the laws (AIC/BIC on the same specimens).
    """
    sizes = _parse_sizes(predict_at, extra, "--predict")
    json_path = output_path(json_out, "--json")
    plot_path = output_path(plot_out, "--plot")
    groups = load_groups(data, size_col, strength_col, group_col)
    if shared_nu:
        _shared_nu(groups, group_col, bootstrap, seed, json_path)
        return
    with flags(**_FLAGS):
        reports = {g: fit_laws(d, law, method, bootstrap, seed, dim) for g, d in groups.items()}
    text = format_tables(reports, table_fmt)
    preds = {}
    if sizes is not None:
        for g, rep in reports.items():
            preds[g] = _predict(rep, sizes, average)
            if table_fmt == "text":
                text += "\n" + format_prediction(preds[g], None if g == "all" else g)
    if json_path is not None:
        obj = {g: rep.to_json() for g, rep in reports.items()}
        for g, p in preds.items():
            obj[g]["prediction"] = p
        write_json(json_path, obj["all"] if group_col is None else {"group_col": group_col, "groups": obj})
    if plot_path is not None:
        from .plots import plot_reports

        save_figure(plot_reports(reports, sizes), plot_path)
    click.echo(text, nl=False)


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("fit_json", type=click.Path(path_type=Path))
@click.argument("extra", nargs=-1, required=False)
@click.option("--size", "size_values", multiple=True, required=True,
              help="Size(s) to predict at: --size 100 1000 (or commas).")
@click.option("--json", "json_out", default=None, help="Write the prediction as JSON.")
@click.option("--plot", "plot_out", default=None, help="Write a figure extending the fits to these sizes (PNG).")
@click.option("--average", is_flag=True,
              help="Add the model average: the laws' predictions weighted by their Akaike "
                   "weights, its band from the bootstrap replicates.")
def predict(fit_json, extra, size_values, json_out, plot_out, average):
    """Mean, scatter and design quantiles (5 %, 1 %) at new sizes from a saved FIT_JSON
    (written by ``sizeeffect fit --json``; bands need ``--bootstrap``)."""
    sizes = _parse_sizes(size_values, extra, "--size")
    json_path = output_path(json_out, "--json")
    plot_path = output_path(plot_out, "--plot")
    if not fit_json.exists():
        raise InputError(f"{fit_json}: no such file")
    try:
        obj = json.loads(fit_json.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{fit_json}: not a readable JSON fit file ({exc})") from None
    if not isinstance(obj, dict):
        raise InputError(f"{fit_json}: not a fit file (expected a JSON object)")
    grouped = "groups" in obj
    fits = obj["groups"] if grouped else {"all": obj}
    fitted = {g: FitReport.from_json(f) for g, f in fits.items()}
    preds = {g: _predict(fitted[g], sizes, average) for g in fitted}
    text = "".join(format_prediction(p, g if grouped else None) + "\n" for g, p in preds.items())
    if json_path is not None:
        write_json(json_path, {"groups": preds} if grouped else preds["all"])
    if plot_path is not None:
        from .plots import plot_prediction

        save_figure(plot_prediction(fitted, preds), plot_path)
    click.echo(text, nl=False)

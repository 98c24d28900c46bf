"""``sizeeffect campaign run|status|export|fit|report``."""

from __future__ import annotations

import json
import math
import signal
import socket

import click

from ..errors import InputError


@click.group()
def campaign():
    """Ensembles of samples over sizes and seeds, stored crash-safe, resumable.

    A campaign file (TOML) names the model, its [params], the sizes, the
    samples per size and a seed; sample i at size L uses
    SeedSequence([seed, L, i]). `run` fills a store directory and resumes
    where it stopped; `fit` prints the Table S1-like fits per group.
    """


@campaign.command()
@click.argument("campaign_file", metavar="CAMPAIGN.toml", type=click.Path(dir_okay=False))
@click.option("--store", "store_dir", required=True, type=click.Path(file_okay=False),
              help="Store directory (created if missing; an existing one is resumed).")
@click.option("--workers", type=int, default=None,
              help="Local worker processes (default: all cores; with --gpu: the processes "
                   "that prepare the samples).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on a Dask distributed scheduler, e.g. tcp://127.0.0.1:8786.")
@click.option("--progress/--no-progress", default=True, show_default=True,
              help="Show a progress bar (samples done, rate, ETA) on stderr.")
@click.option("--only", "only", multiple=True, metavar="KEY=VALUE",
              help="Run only the groups with this [sweep] value (repeatable), e.g. "
                   "--only friction_angle=30; a later run without it does the rest.")
@click.option("--gpu", is_flag=True,
              help="Run on this machine's NVIDIA GPU (model dem, numba-cuda): the pending "
                   "samples of a size are prepared on the CPU (--workers processes), then "
                   "their biaxial tests run together on the GPU.")
def run(campaign_file, store_dir, workers, scheduler, progress, only, gpu):
    """Run the missing samples of CAMPAIGN.toml into the store (resumes a stopped run).

    An existing store accepts the campaign only if it differs by added sizes,
    samples or sweep values (every group holding samples must still be in the
    file). Failed samples are recorded with their error and retried up to
    max_attempts; Ctrl-C (or SIGTERM) stops and keeps what is done. On local
    workers a DEM sample in flight is also kept part-way (STORE/checkpoints/) and
    the next run goes on from there.

    \b
    CAMPAIGN.toml keys:
      model = "damage"        damage | plasticity | dem | "package.module:function"
      sizes = [8, 16, 32]     L (lattice side, or sqrt(N) grains)
      samples = 40            per size, or a table: samples = {8 = 80, 16 = 40, 32 = 20}
      seed = 2014             sample i at size L uses SeedSequence([seed, L, i])
      max_attempts = 2        tries per sample (optional)
      store_curves = true     keep per-sample curves (Parquet) / fields (HDF5) (optional)
      store_fields = true
      [params]                the model's CLI options with underscores: disorder = 0.3
      [sweep]                 optional: one group per value, e.g. protocol = ["HC", "LC1"]
    """
    from .config import load_config
    from .runner import Interrupted, run_campaign

    if workers and scheduler:
        raise InputError("--workers and --scheduler exclude each other (Dask workers are "
                         "started with the cluster)")
    config = load_config(campaign_file)
    selection = {}
    for item in only:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise InputError(f"--only {item}: expected KEY=VALUE, e.g. --only friction_angle=30")
        selection[key.strip()] = value.strip()

    def _terminate(signum, frame):  # a batch system's SIGTERM stops like Ctrl-C
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, _terminate)
        # a driver started in the background by a non-interactive shell (`... &`) inherits an
        # ignored SIGINT; `kill -INT` must still stop it like Ctrl-C
        signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:  # not the main thread (embedded use): leave the signals alone
        pass
    try:
        summary = run_campaign(config, store_dir, workers=workers, scheduler=scheduler,
                               progress=progress, source=str(campaign_file),
                               only=selection or None, gpu=gpu)
    except Interrupted as exc:
        s = exc.args[0]
        click.echo(f"interrupted: {s.done} samples done in this run are kept, {s.remaining} "
                   f"not finished; run again to resume", err=True)
        raise click.exceptions.Abort() from None  # the top level prints "aborted", exits 130
    click.echo(f"{store_dir}: {summary.line()}; see `sizeeffect campaign status {store_dir}`, "
               f"`sizeeffect campaign fit {store_dir}`", err=True)


@campaign.command()
@click.argument("store_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--errors", "n_errors", type=int, default=5, show_default=True,
              help="How many of the last errors to print.")
def status(store_dir, n_errors):
    """Per-size counts (done, failed, pending) and the last errors; works during a run."""
    from .eta import estimate, workers_of
    from .store import Store, run_is_alive

    store = Store.open(store_dir)
    groups = store.groups()
    counts = store.counts()
    runs = store.runs()
    workers = None  # of a running local run; otherwise the time left is given as sample time
    click.echo(f"store {store_dir}: {len(groups)} group(s), model {_models(groups)}")
    if runs:
        last = runs[-1]
        if last["finished"]:
            state = f"last run {last['outcome']} at {last['finished']}"
        elif run_is_alive(last):
            state = f"running now (pid {last['pid']}, {last['executor']}, since {last['started']})"
            state += _rate_text(store, last["started"], last["planned"])
            workers = workers_of(last["executor"])
        elif last["host"] != socket.gethostname():
            state = (f"a run started {last['started']} on host {last['host']} (pid {last['pid']}) "
                     f"has not finished: running there, or stopped abruptly")
        else:
            state = f"last run stopped abruptly (started {last['started']}); run again to resume"
        click.echo(state)
    if int(counts.pending.sum()):
        click.echo("time left: " + estimate(store.costs(), counts).text(workers))
    resumable = store.resumable()
    if resumable:
        click.echo(f"{resumable} unfinished sample(s) saved part-way (checkpoints/): running "
                   f"now, or the next local run goes on from there")
    for grp, info in groups.items():
        click.echo(f"group {grp}: {_params_text(info['params'])}")
        sub = counts[counts.group == grp]
        click.echo(f"  {'size':>6} {'wanted':>7} {'done':>6} {'failed':>7} {'pending':>8} "
                   f"{'mean strength':>14}")
        for row in sub.itertuples():
            mean = "" if math.isnan(row.mean_strength) else f"{row.mean_strength:.5g}"
            click.echo(f"  {row.size:>6} {row.wanted:>7} {row.done:>6} {row.failed:>7} "
                       f"{row.pending:>8} {mean:>14}")
        click.echo(f"  {'total':>6} {sub.wanted.sum():>7} {sub.done.sum():>6} "
                   f"{sub.failed.sum():>7} {sub.pending.sum():>8}")
    versions = store.versions()
    if versions:
        click.echo("samples by package version: "
                   + ", ".join(f"{v} ({n})" for v, n in versions.items()))
    errors = store.last_errors(n_errors)
    if errors:
        click.echo("last errors:")
        for e in errors:
            first = (e["error"] or "").strip().splitlines()[0] if e["error"] else ""
            click.echo(f"  {e['finished']} group {e['group']} L={e['size']} #{e['index']} "
                       f"(attempt {e['attempts']}): {first}")
    store.close()


@campaign.command()
@click.argument("store_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--csv", "csv_out", required=True, type=click.Path(dir_okay=False),
              help="Output CSV: one row per done sample.")
@click.option("--failed/--no-failed", default=False, show_default=True,
              help="Also write failed samples (strength empty, with their error).")
def export(store_dir, csv_out, failed):
    """Write one row per sample (model, group, size, index, seed, strength, scalars...).

    The CSV is read as it is by `sizeeffect fit` (add `--group-col group` when
    the store holds several groups).
    """
    from ..outputs import output_path, write_text
    from .report import export_frame

    output_path(csv_out, "--csv")
    frame = export_frame(store_dir, include_failed=failed)
    write_text(csv_out, frame.to_csv(index=False))
    click.echo(f"{csv_out}: {len(frame)} samples", err=True)


@campaign.command()
@click.argument("store_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--law", default="all", show_default=True,
              help="depinning|weibull|carpinteri|bazant|hoek-brown|all (comma list allowed).")
@click.option("--method", type=click.Choice(["mle", "wls"]), default="mle", show_default=True,
              help="mle: likelihood of the specimens; wls: weighted least squares of mean and scatter.")
@click.option("--bootstrap", type=int, default=0, show_default=True,
              help="Stratified bootstrap replicates for the 95 % intervals.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the bootstrap.")
@click.option("--dim", type=float, default=2.0, show_default=True,
              help="Dimension d of the samples (weakest-link law).")
@click.option("--table", "fmt", type=click.Choice(["text", "csv", "markdown", "latex"]),
              default="text", show_default=True, help="Table format.")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), default=None,
              help="Write the fits as JSON, as `sizeeffect fit --group-col group` does.")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False), default=None,
              help="Write the scaling figure (PNG), one row per group.")
def fit(store_dir, law, method, bootstrap, seed, dim, fmt, json_out, plot_out):
    """Fit the size-effect laws to the done samples: a Table S1-like row per group."""
    from ..scaling.tables import format_tables
    from ..outputs import output_path, write_text
    from .report import fit_groups, fits_json

    output_path(json_out, "--json")
    output_path(plot_out, "--plot")
    fits = fit_groups(store_dir, laws=law, method=method, bootstrap=bootstrap, seed=seed,
                      dim=dim)
    reports = {label: rep for label, (rep, _) in fits.items()}
    if json_out:
        write_text(json_out, json.dumps(fits_json(fits), indent=1, allow_nan=False) + "\n")
    if plot_out:
        from ..outputs import save_figure
        from ..scaling.plots import plot_reports

        save_figure(plot_reports(reports), plot_out)
    for label, (_, info) in fits.items():
        click.echo(f"# group {label}: model {info['model']}, {_params_text(info['params'])} "
                   f"(params hash {info['params_hash']})")
    click.echo(format_tables(reports, fmt), nl=False)
    from ..scaling.tables import render
    from .report import property_rows

    header, rows = property_rows(store_dir)
    if header:
        click.echo("\n" + render(header, rows, fmt, "Initial state of the samples (mean ± sd)"),
                   nl=False)


@campaign.command()
@click.argument("store_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="The HTML page to write (self-contained: images embedded).")
@click.option("--bootstrap", type=int, default=0, show_default=True,
              help="Bootstrap resamples for the confidence intervals in the table.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the bootstrap.")
@click.option("--curves", "n_curves", type=int, default=6, show_default=True,
              help="How many stress-strain curves to draw per group.")
def report(store_dir, out, bootstrap, seed, n_curves):
    """One self-contained HTML page: fit tables, scaling figures, curves and fields."""
    from ..outputs import output_path, write_text
    from .report import html_report

    output_path(out, "--out")
    page = html_report(store_dir, bootstrap=bootstrap, seed=seed, n_curves=n_curves)
    write_text(out, page)
    click.echo(f"{out}: report written", err=True)


def _rate_text(store, started: str, planned: int | None, now=None) -> str:
    """Samples done by the running run (of what it planned, for stores that keep ``planned``)
    and its rate; ``now`` (an aware datetime) defaults to the clock.  The time left is not
    read from this rate (samples of different sizes cost very different times): see
    :mod:`.eta`."""
    from datetime import datetime, timezone

    n, _ = store.done_since(started)
    now = datetime.now(timezone.utc) if now is None else now
    elapsed = (now - datetime.fromisoformat(started)).total_seconds()
    of = f" of {planned}" if planned is not None else ""
    if n == 0 or elapsed <= 0:
        return f": 0{of} samples done in this run so far"
    return f": {n}{of} samples in this run, {n / elapsed * 60:.3g}/min"


def _models(groups: dict) -> str:
    return ", ".join(sorted({g["model"] for g in groups.values()})) or "-"


def _params_text(params: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in params.items()) or "defaults"

"""``sizeeffect lattice damage|plasticity|coulomb``: one mesoscopic sample from the command line."""

import click

from .._clitools import LazyGroup


@click.group(
    cls=LazyGroup,
    lazy_commands={
        "damage": "sizeeffect.lattice.damage.cli:damage",
        "plasticity": "sizeeffect.lattice.plasticity.cli:plasticity",
        "coulomb": "sizeeffect.lattice.coulomb.cli:coulomb",
    },
)
def lattice():
    """FFT-based lattice models: compressive damage, amorphous plasticity and Coulomb plasticity."""


def sample_inputs(command):
    """``--size`` and ``--seed`` of a lattice sample command, the same for every model; a
    negative seed ends in one error line naming ``--seed`` before the command runs."""
    import functools

    from ..errors import InputError

    @functools.wraps(command)
    def run(*args, seed, **kwargs):
        if seed < 0:
            raise InputError(f"option '--seed': expected a non-negative integer, got {seed}")
        return command(*args, seed=seed, **kwargs)

    run = click.option("--seed", default=0, show_default=True, type=int,
                       help="Random seed (non-negative integer).")(run)
    return click.option("--size", required=True, type=int,
                        help="Lattice side L (cells), >= 4.")(run)


def sample_outputs(*, scalars: str, field: str, table_flag: str, table: str, plot: str):
    """The output options of a lattice sample command: ``--json`` (the scalars), ``--fields``
    (.npz), a CSV table under ``table_flag`` (``--avalanches`` or ``--events``) and ``--plot``
    (.png); the help texts name what each holds.  Every path is checked before the command
    runs (one error line naming the flag); the command gets one argument ``write``:
    ``write(result, plot_run)`` writes the files asked for, and the scalars to stdout when
    ``--json`` is not given."""
    import functools

    from ..outputs import output_path, write_sample_outputs

    def decorate(command):
        @functools.wraps(command)
        def run(*args, json_out, fields_out, table_out, plot_out, **kwargs):
            paths = dict(json_path=output_path(json_out, "--json"),
                         fields_path=output_path(fields_out, "--fields", ".npz"),
                         table_path=output_path(table_out, table_flag),
                         plot_path=output_path(plot_out, "--plot", ".png"))

            def write(result, plot_run):
                write_sample_outputs(result, plot=plot_run, **paths)

            return command(*args, write=write, **kwargs)

        path = click.Path(dir_okay=False)
        for option in reversed((
                click.option("--json", "json_out", type=path, help=f"Write {scalars} as JSON."),
                click.option("--fields", "fields_out", type=path,
                             help=f"Write {field} in an .npz file."),
                click.option(table_flag, "table_out", type=path, help=f"Write {table} as CSV."),
                click.option("--plot", "plot_out", type=path, help=f"Write a PNG of {plot}."))):
            run = option(run)
        return run

    return decorate


def driving_options(defaults: dict, *, slip: str, strain: str, propagator: str):
    """The driving options shared by the two slip models (plasticity, Coulomb): ``--increment``,
    ``--increment-law``, ``--max-strain``, ``--max-events`` and ``--kernel-order``, with the
    model's ``defaults``; ``slip`` names the increment and its unit, ``strain`` the strain that
    ``--max-strain`` bounds, ``propagator`` the kernel(s) that ``--kernel-order`` sets."""
    from .plasticity.params import INCREMENT_LAWS

    def decorate(command):
        for option in reversed((
                click.option("--increment", default=defaults["increment"], show_default=True,
                             type=float, help=f"Mean {slip} per event."),
                click.option("--increment-law", default=defaults["increment_law"],
                             show_default=True, type=click.Choice(INCREMENT_LAWS),
                             help="fixed, uniform on [0, 2 increment], or exponential."),
                click.option("--max-strain", default=defaults["max_strain"], show_default=True,
                             type=float, help=f"Stop when the {strain} would exceed this."),
                click.option("--max-events", default=defaults["max_events"], show_default=True,
                             type=int, help="Stop at the end of the avalanche reaching this "
                                            "many events (0: no limit)."),
                click.option("--kernel-order", default=str(defaults["kernel_order"]),
                             show_default=True, type=click.Choice(["2", "4"]),
                             callback=lambda c, p, v: int(v),
                             help=f"Lattice symbols of the {propagator}: 2 (a = 2 - 2cos q) or "
                                  f"4 (fourth order)."))):
            command = option(command)
        return command

    return decorate

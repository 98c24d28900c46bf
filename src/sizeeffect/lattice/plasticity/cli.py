"""``sizeeffect lattice plasticity``: one sample of the amorphous-plasticity model."""

from __future__ import annotations

import click

from ..cli import sample_inputs, sample_outputs
from . import model

_D = model.DEFAULTS


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@sample_inputs
@click.option("--disorder", default=_D["disorder"], show_default=True, type=float,
              help="Relative threshold scatter delta tau_c / <tau_c> (0: homogeneous).")
@click.option("--distribution", default=_D["distribution"], show_default=True,
              type=click.Choice(model.DISTRIBUTIONS), help="Threshold distribution (mean 1).")
@click.option("--increment", default=_D["increment"], show_default=True, type=float,
              help="Mean plastic increment per event (units <tau_c>/mu).")
@click.option("--increment-law", default=_D["increment_law"], show_default=True,
              type=click.Choice(model.INCREMENT_LAWS),
              help="fixed, uniform on [0, 2 increment], or exponential.")
@click.option("--max-strain", default=_D["max_strain"], show_default=True, type=float,
              help="Stop when the imposed strain would exceed this (units <tau_c>/mu).")
@click.option("--max-events", default=_D["max_events"], show_default=True, type=int,
              help="Stop at the end of the avalanche reaching this many events (0: no limit).")
@click.option("--strength-definition", default=_D["strength_definition"], show_default=True,
              type=click.Choice(model.STRENGTH_DEFINITIONS),
              help="peak: max shear stress over [0, max-strain]; flow: mean over the last "
                   "flow-window fraction.")
@click.option("--flow-window", default=_D["flow_window"], show_default=True, type=float,
              help="Fraction of the strain window averaged for the flow stress.")
@click.option("--kernel-order", default=_D["kernel_order"], show_default=True,
              type=click.Choice(["2", "4"]), callback=lambda c, p, v: int(v),
              help="Lattice symbols of the propagator: 2 (a = 2 - 2cos q) or 4 (fourth order).")
@sample_outputs(scalars="the scalars (strength, events, avalanches, ...)",
                field="the final plastic strain as array 'eps_p' (L x L)",
                table_flag="--avalanches", table="the avalanche catalogue (one row per avalanche)",
                plot="the eps_p field and the stress-strain curve")
def plasticity(size, seed, write, **params):
    """Amorphous plasticity (SI Eq. S3-S4) under extremal strain-controlled driving.

    Stresses in units of the mean threshold, shear modulus 1; shear stress and
    strain positive in the loading sense.  Prints the JSON scalars when --json
    is not given.
    """
    model.validate(size, **params)
    res = model.simulate(size, seed, **params)
    from .plot import plot_run

    write(res, plot_run)

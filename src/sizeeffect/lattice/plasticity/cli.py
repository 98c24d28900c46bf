"""``sizeeffect lattice plasticity``: one sample of the amorphous-plasticity model."""

from __future__ import annotations

import click

from ..cli import driving_options, sample_inputs, sample_outputs
from . import model

_D = model.DEFAULTS


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@sample_inputs
@click.option("--disorder", default=_D["disorder"], show_default=True, type=float,
              help="Relative threshold scatter delta tau_c / <tau_c> (0: homogeneous).")
@click.option("--distribution", default=_D["distribution"], show_default=True,
              type=click.Choice(model.DISTRIBUTIONS), help="Threshold distribution (mean 1).")
@driving_options(_D, slip="plastic increment (units <tau_c>/mu)",
                 strain="imposed strain (units <tau_c>/mu)", propagator="propagator")
@click.option("--strength-definition", default=_D["strength_definition"], show_default=True,
              type=click.Choice(model.STRENGTH_DEFINITIONS),
              help="peak: max shear stress over [0, max-strain]; flow: mean over the last "
                   "flow-window fraction.")
@click.option("--flow-window", default=_D["flow_window"], show_default=True, type=float,
              help="Fraction of the strain window averaged for the flow stress.")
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

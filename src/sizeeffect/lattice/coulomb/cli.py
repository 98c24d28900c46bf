"""``sizeeffect lattice coulomb``: one sample of the Coulomb-plasticity (granular) model."""

from __future__ import annotations

import click

from ..cli import driving_options, sample_inputs, sample_outputs
from ..plasticity.params import DISTRIBUTIONS
from .params import CONTROLS, DEFAULTS as _D


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@sample_inputs
@click.option("--disorder", default=_D["disorder"], show_default=True, type=float,
              help="Cohesion scatter delta tau_C / tau_C (0: homogeneous).")
@click.option("--distribution", default=_D["distribution"], show_default=True,
              type=click.Choice(DISTRIBUTIONS), help="Cohesion distribution (mean 1).")
@click.option("--friction-angle", default=_D["friction_angle"], show_default=True, type=float,
              help="Internal friction angle phi (degrees).")
@click.option("--confinement", default=_D["confinement"], show_default=True, type=float,
              help="Confining stress p on x (compression positive, units tau_C).")
@driving_options(_D, slip="plastic slip (units tau_C / modulus)", strain="deviatoric strain",
                 propagator="propagators")
@click.option("--renewal/--no-renewal", default=_D["renewal"], show_default=True,
              help="Redraw a cell's cohesion after each of its events (else quenched).")
@click.option("--control", default=_D["control"], show_default=True,
              type=click.Choice(CONTROLS), help="Imposed deviatoric strain or axial stress.")
@click.option("--max-stress", default=None, type=float,
              help="Stop the ramp where the next avalanche would start above this axial "
                   "stress (units tau_C) [default: no limit].")
@click.option("--failure-size", default=None, type=int,
              help="Avalanche size (events) taken as one that does not stop [default: L^2].")
@sample_outputs(scalars="the scalars (strength, events, avalanches, ...)",
                field="the final plastic slip as array 'eps_p' (L x L)",
                table_flag="--avalanches", table="the avalanche catalogue (one row per avalanche)",
                plot="the eps_p field and the stress-strain curve")
def coulomb(size, seed, write, **params):
    """Coulomb plasticity (the SI's granular medium): Eshelby kernel of S2, Coulomb criterion.

    Axial load on y, confinement on x, compression positive; stresses in units of the mean
    cohesion; strength = peak axial stress.  Prints the JSON scalars when --json is not given.
    """
    from . import model

    model.validate(size, **params)
    res = model.simulate(size, seed, **params)
    from .plot import plot_run

    write(res, plot_run)

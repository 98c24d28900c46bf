"""``sizeeffect lattice damage``: one sample of the compressive-damage model."""

from __future__ import annotations


import click

from ..cli import sample_inputs, sample_outputs
from .params import CHOICES, DEFAULTS as _D


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@sample_inputs
@click.option("--disorder", default=_D["disorder"], show_default=True, type=float,
              help="Cohesion scatter delta tau_c / tau_c (coefficient of variation; 0: homogeneous).")
@click.option("--distribution", default=_D["distribution"], show_default=True,
              type=click.Choice(CHOICES["distribution"]), help="Cohesion distribution.")
@click.option("--cohesion", default=_D["cohesion"], show_default=True, type=float,
              help="Mean cohesion tau_c (the stress unit of the outputs).")
@click.option("--friction-angle", default=_D["friction_angle"], show_default=True, type=float,
              help="Internal friction angle phi (degrees).")
@click.option("--confinement", default=_D["confinement"], show_default=True, type=float,
              help="Confining stress p on x (compression positive, same stress unit as "
                   "--cohesion).")
@click.option("--poisson", default=_D["poisson"], show_default=True, type=float,
              help="Poisson ratio (fixed; plane strain).")
@click.option("--damage-step", default=_D["damage_step"], show_default=True, type=float,
              help="d0 of the damage rule E <- E (1 - d0).")
@click.option("--damage-cap", default=_D["damage_cap"], show_default=True, type=float,
              help="Maximum damage of a cell: one that reaches it is frozen (the old "
                   "behaviour, e.g. 0.99); 1 = no cap, the damage state ln E is unbounded.")
@click.option("--control", default=_D["control"], show_default=True,
              type=click.Choice(CHOICES["control"]), help="Imposed axial stress or strain.")
@click.option("--criterion", default=_D["criterion"], show_default=True,
              type=click.Choice(CHOICES["criterion"]),
              help="Coulomb criterion: linearised (S15-S16) or exact eigenvalues (S9).")
@click.option("--stress", default=_D["stress"], show_default=True,
              type=click.Choice(CHOICES["stress"]),
              help="Internal stress: S8 superposition or the exact FFT solver (slow, L <= 128).")
@click.option("--coefficients", default=_D["coefficients"], show_default=True,
              type=click.Choice(CHOICES["coefficients"]),
              help="g(D) of S5: verified (default) or as printed in the SI.")
@click.option("--self-stress", default=_D["self_stress"], show_default=True,
              type=click.Choice(CHOICES["self_stress"]),
              help="On-site stress of a damaged cell: Eshelby interior, raw lattice, none.")
@click.option("--kernels", default=_D["kernels"], show_default=True,
              type=click.Choice(CHOICES["kernels"]),
              help="S8 kernels: point inclusions (SI) or the exact first-order response of a "
                   "square cell (use with --self-stress lattice).")
@click.option("--renewal/--no-renewal", default=_D["renewal"], show_default=True,
              help="Redraw a cell's cohesion after each of its events.")
@click.option("--failure-size", default=None, type=int,
              help="Avalanche size (events) taken as one that does not stop [default: L^2].")
@click.option("--stop-dbar", default=_D["stop_dbar"], show_default=True, type=float,
              help="Strain control: stop when the effective damage reaches this.")
@click.option("--max-events", default=None, type=int, help="Event limit [default: 50 L^2].")
@click.option("--snapshot-every", default=0, show_default=True, type=int,
              help="Keep the damage field every n events (array 'damage_snapshots' in --fields).")
@sample_outputs(scalars="the scalars (strength, peak_deviator, events, avalanches, ...)",
                field="the final damage as array 'damage' (L x L)",
                table_flag="--events", table="the event catalogue (load, strain, site, avalanche, D_bar)",
                plot="the damage field and the stress-strain curve")
def damage(size, seed, write, **params):
    """Compressive damage (SI Eq. S5-S17): Coulomb damage with S8 elastic interactions.

    Axial load on y, confinement on x, compression positive; stresses in units of the
    cohesion, strains in units of cohesion / E0.  strength = peak axial stress,
    peak_deviator = strength - confinement.  Prints the JSON scalars when --json is not given.
    """
    from .model import DamageModel
    from .params import validate

    params = {k: v for k, v in params.items() if v is not None or k not in ("failure_size", "max_events")}
    checked = validate(size, **params)
    res = DamageModel(size, seed, checked).run()
    from .plot import plot_run

    write(res, plot_run)

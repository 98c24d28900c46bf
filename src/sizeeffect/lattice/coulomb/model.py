"""Coulomb-plasticity lattice model: the SI's granular medium, the case intermediate between
amorphous plasticity and compressive damage (SI, end of the damage section; DESIGN section 4).

"Eq. S17 ... replacing the damage variable D by the plastic strain variable eps_p and using for
the elastic stress the same strategy as above, starting from Eq. S2 (homogeneous Eshelby)": a
scalar plastic slip eps_p per cell of an L x L periodic lattice (a pure-shear eigenstrain in the
biaxial frame: lateral (x) extension, axial (y) shortening) radiates the Eshelby stress of S2 in
a homogeneous matrix, and a cell slips when the pressure-dependent Coulomb criterion of S9/S15 is
met.  In the SI's tension-positive algebra, with sigma_x^ext = -p, sigma_y^ext = -s (axial load
s and confinement p compression positive for the user):

    F = (1 - sin phi) s - (1 + sin phi) p + sigma_s^el(r) - 2 cos(phi) tau_C(r),
    sigma_s^el = (G + sin(phi) T) * eps_p,

G the plasticity model's deviator kernel (sigma_xx - sigma_yy per unit slip, on-site -1) and T
the trace kernel of the same eigenstrain (:mod:`.fields`).  The deviator enters linearised as
in S14-S15 (the shear stress sigma_xy of the slips is dropped, as in the plasticity model).

Units: stresses in units of the mean cohesion tau_C = 1, the modulus of the local drop 1 (a
slip d lowers the site's own F by d); strains (deviatoric, units tau_C / modulus) satisfy
s - p = eps - <eps_p> (imposed strain eps, elastic slope 1).  Driving: extremal and
quasi-static, with the plasticity model's numba loop (:func:`..plasticity.model.drive`): the
load rises to the next trigger exactly (F is affine in s), the avalanche relaxes at fixed strain
(``control="strain"``: s falls by d/N per event) or at fixed stress (``"stress"``).  Failure, under
either control, is an avalanche that does not stop, taken as one of ``failure_size`` events
(default N): the multiplier of the Coulomb stress, -c cos 2theta_q (cos 2theta_q - sin phi), is
positive for 0 < cos 2theta_q < sin phi, so at phi > 0 a band of slip along those directions
loads itself (strain softening by friction) and, once nucleated, runs away at fixed strain as
well; at phi = 0 the model is the plasticity model, marginally stable along +-45 deg.  Cohesions of mean 1
renewed after each event of a cell (``renewal``) or quenched.

Homogeneous limit: every cell reaches F = 0 at s = (2 cos phi + p(1 + sin phi))/(1 - sin phi),
the Coulomb strength of :func:`sizeeffect.lattice.damage.homogeneous_strength`.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...checks import check_seed
from ...result import SampleResult
from ..damage.model import homogeneous_strength
from ..plasticity import loop
from ..plasticity.model import drive
from ..plasticity.params import RandomDraws
from .fields import coulomb_propagator
from .params import CONTROLS, DEFAULTS, CoulombParams, validate  # noqa: F401 (re-exported)

_STOPS = {loop.STOP_STRAIN: "max_strain", loop.STOP_EVENTS: "max_events",
          loop.STOP_FAILURE: "failure"}


def simulate(size: int, seed, **params) -> SampleResult:
    """One sample of the Coulomb model for the campaign, the CLI and :func:`sizeeffect.simulate`.

    params (CLI options with underscores; defaults in :data:`DEFAULTS`): disorder,
    distribution, friction_angle (deg), confinement (compression positive), increment,
    increment_law, renewal, control (strain|stress), max_strain, max_events, max_stress,
    failure_size, kernel_order.

    scalars: ``strength`` -- the peak axial stress s (units tau_C): the largest load that
    triggered an avalanche (under stress control the load of the avalanche that does not stop);
    ``peak_deviator`` = strength - p, ``homogeneous_strength`` (the Coulomb value of the
    intact material), ``strain_at_peak``, ``failed`` (an avalanche of failure_size events),
    ``events``, ``avalanches``, ``max_avalanche``, ``final_strain``, ``final_stress``,
    ``mean_plastic_strain``, ``stop`` (max_strain|max_stress|max_events|failure), ``censored``
    (stopped at max_events: the strength is not measured, and a campaign refuses the sample),
    ``wall_s``.
    curves: one row per avalanche (``strain``: deviatoric strain at its start,
    ``stress_start``, ``stress_end``: axial stress before and after, ``size``, ``slip``,
    ``plastic_strain``, ``site``, ``extent``).  fields: ``eps_p`` (L x L).
    """
    t0 = time.perf_counter()
    prm = validate(size, **params)
    L = int(size)
    s, p = math.sin(math.radians(prm.friction_angle)), prm.confinement
    slope, offset = 1.0 - s, -2.0 * p * s  # u = (1 - sin) s - (1 + sin) p = offset + slope (s - p)
    rng = np.random.default_rng(check_seed(seed))
    draws = RandomDraws(prm, rng)
    scale = 2.0 * math.cos(math.radians(prm.friction_angle))  # threshold 2 cos(phi) tau_C

    def thresholds(n):
        return scale * draws.thresholds(n)

    tau_c = thresholds(L * L).reshape(L, L)
    eps_p = np.zeros((L, L))
    x = tau_c.copy()
    g = coulomb_propagator(L, prm.friction_angle, prm.kernel_order)
    status, av, fstate, istate = drive(
        x, eps_p, tau_c, g, thresholds, draws.increments, max_strain=prm.max_strain,
        max_events=prm.max_events, unload=slope if prm.control == "strain" else 0.0,
        slope=slope, offset=offset, failure_size=prm.failure_events(L), renew=prm.renewal,
        max_load=np.inf if prm.max_stress is None else offset + slope * (prm.max_stress - p))

    def axial(u):
        return p + (u - offset) / slope

    av["stress_start"] = axial(av["stress_start"].to_numpy())
    av["stress_end"] = axial(av["stress_end"].to_numpy())
    final_strain = float(fstate[loop.S_EPS])
    final_stress = float(axial(fstate[loop.S_TAU_EXT]))
    capped = (status == loop.STOP_STRAIN and prm.max_stress is not None
              and axial(fstate[loop.S_XMIN]) > prm.max_stress)
    if capped:  # stable at max_stress: the load rises elastically to it
        final_strain += prm.max_stress - final_stress
        final_stress = prm.max_stress
    elif status == loop.STOP_STRAIN:  # stable: the load rises elastically to max_strain
        final_stress += prm.max_strain - final_strain
        final_strain = prm.max_strain
    if len(av):
        k = int(np.argmax(av["stress_start"].to_numpy()))
        peak, at = float(av["stress_start"].iloc[k]), float(av["strain"].iloc[k])
        max_av = int(av["size"].max())
    else:  # elastic only: the load never reached a threshold
        peak, at, max_av = final_stress, final_strain, 0
    scalars = {
        "strength": peak,
        "peak_deviator": peak - p,
        "homogeneous_strength": homogeneous_strength(1.0, prm.friction_angle, p),
        "strain_at_peak": at,
        "failed": status == loop.STOP_FAILURE,
        "events": int(istate[loop.I_EVENTS]),
        "avalanches": int(len(av)),
        "max_avalanche": max_av,
        "final_strain": final_strain,
        "final_stress": final_stress,
        "mean_plastic_strain": float(eps_p.mean()),
        "stop": "max_stress" if capped else _STOPS[status],
        "censored": status == loop.STOP_EVENTS,  # cut by the event budget: strength unread
        "size": L,
        "wall_s": time.perf_counter() - t0,
        **prm.__dict__,
    }
    scalars["failure_size"] = prm.failure_events(L)
    return SampleResult(scalars=scalars, curves=av, fields={"eps_p": eps_p})

"""Amorphous-plasticity lattice model (SI Eq. S3-S4, DESIGN section 4).

A scalar plastic strain eps_p lives on an L x L periodic lattice (cell size 1).
The local shear stress is tau = tau_ext + tau_el with tau_el = G * eps_p, G the
biaxial Eshelby propagator (Fourier multiplier -(a-b)^2/(a+b)^2 with
a = 2-2cos q_x, b = 2-2cos q_y, q = 0 mode zero, real-space on-site value -1).

Units and signs: stresses are in units of the mean threshold <tau_c> = 1 and
the shear modulus is mu = 1, so strains are in units of <tau_c>/mu.  Shear
stress and strain are positive in the loading sense (the deviatoric part of a
biaxial compression), so everything the user sees is positive under loading.

Driving: extremal, quasi-static, under imposed strain eps.  The external
stress is tau_ext = mu (eps - <eps_p>).  The strain is raised until the
weakest site reaches its threshold (tau_ext + tau_el = tau_c), then the
avalanche is relaxed at fixed strain, one site at a time (always the most
overloaded one), until every site is stable.  Each event at site j adds the
increment d to eps_p[j], drops the local stress by d (on-site kernel -1),
redistributes +d in total to the other sites through G, lowers tau_ext by
d/N (elastic unloading), and renews the threshold of j.  Only forward slips
(tau >= tau_c) are considered, as in the depinning model S3.

Thresholds are drawn from a distribution of mean 1 and relative standard
deviation ``disorder`` = delta tau_c / <tau_c>: ``uniform`` (on
[1 - sqrt3 delta, 1 + sqrt3 delta]), ``normal`` (truncated to tau_c > 0, with
the parent law chosen so that mean and scatter are exactly 1 and delta) or
``weibull`` (shape set by the coefficient of variation, scale by the mean).
The plastic increment is ``increment`` (``fixed``) or random with that mean:
``uniform`` on [0, 2 increment] or ``exponential``.

Strength: see :func:`simulate` (peak stress over the strain window by default,
or the steady-flow stress).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import sqrt

import numpy as np
import pandas as pd

from ...checks import check_seed
from ...result import SampleResult
from . import loop
from .fields import eshelby_propagator
from .params import (DEFAULTS, DISTRIBUTIONS, INCREMENT_LAWS,  # noqa: F401 (re-exported)
                     STRENGTH_DEFINITIONS, PlasticityParams, RandomDraws, validate)

_BATCH = 1 << 14  # random draws handed to the numba loop at a time
_AVALANCHE_BUFFER = 1 << 14  # avalanches written by the numba loop between flushes


@dataclass
class PlasticityRun:
    """Everything one run produced.

    avalanches: one row per avalanche, in order: ``strain`` (imposed strain
    during the avalanche), ``stress_start`` (tau_ext that triggered it: the
    load before the drop), ``stress_end`` (tau_ext after relaxation),
    ``size`` (number of events), ``slip`` (summed increments; the stress drop
    is slip / N), ``plastic_strain`` (<eps_p> after), ``site`` (flat index
    iy * L + ix of the site that triggered it), ``extent`` (radius of gyration of its
    events, cells, periodic: :func:`.loop.periodic_extent`).
    eps_p, tau_el, tau_c: final fields (L x L).
    final_strain, final_stress: imposed strain and tau_ext at the end (a run
    stopped by max_strain is loaded elastically up to max_strain).
    """

    size: int
    params: PlasticityParams
    avalanches: pd.DataFrame
    eps_p: np.ndarray
    tau_el: np.ndarray
    tau_c: np.ndarray
    events: int
    final_strain: float
    final_stress: float
    stop: str


AVALANCHE_COLUMNS = ("strain", "stress_start", "stress_end", "size", "slip", "plastic_strain",
                     "site", "extent")


def drive(x, eps_p, tau_c, g, thresholds, increments, *, max_strain, max_events, unload=1.0,
          slope=1.0, offset=0.0, failure_size=0, renew=True, max_load=np.inf):
    """Extremal driving of a scalar-slip lattice to its stop (:func:`.loop.run_events`).

    x = tau_c - tau_el, eps_p, tau_c: the L x L state, updated in place; g: real-space
    propagator (on-site -1); thresholds(n), increments(n): the random draws, taken in batches
    in this order; the drive keywords are those of :func:`.loop.run_events` (defaults: this
    model, imposed strain).  Returns (status, avalanche table with
    :data:`AVALANCHE_COLUMNS`, float state, int state) in the loop's index conventions.
    """
    propagator_rows = np.ascontiguousarray(np.concatenate([g, g], axis=1))  # each row twice
    j0, x0 = loop.argmin_flat(x)
    fstate = np.zeros(loop.N_FSTATE)
    fstate[loop.S_XMIN] = x0
    istate = np.zeros(6, dtype=np.int64)
    istate[loop.I_JMIN] = j0
    cap = _AVALANCHE_BUFFER
    bufs = ([np.empty(cap) for _ in range(3)] + [np.empty(cap, np.int64)]
            + [np.empty(cap) for _ in range(2)] + [np.empty(cap, np.int64), np.empty(cap)])
    chunks = []
    new_tc = new_inc = np.empty(0)
    pos = 0
    while True:
        if pos >= new_tc.shape[0]:
            new_tc, new_inc, pos = thresholds(_BATCH), increments(_BATCH), 0
        status, used, written = loop.run_events(
            x, eps_p, tau_c, propagator_rows, new_tc[pos:], new_inc[pos:], fstate, istate,
            *bufs, max_strain, max_events, unload, slope, offset, failure_size, renew,
            max_load,
        )
        pos += used
        if written:
            chunks.append([b[:written].copy() for b in bufs])
        if status in (loop.STOP_STRAIN, loop.STOP_EVENTS, loop.STOP_FAILURE):
            break
    cols = AVALANCHE_COLUMNS
    if chunks:
        data = {c: np.concatenate([ch[i] for ch in chunks]) for i, c in enumerate(cols)}
    else:
        data = {c: np.empty(0, np.int64 if c in ("size", "site") else float) for c in cols}
    return status, pd.DataFrame(data), fstate, istate


def run(size: int, seed, **params) -> PlasticityRun:
    """Run the model once; see the module docstring. Returns a :class:`PlasticityRun`."""
    params = validate(size, **params)
    size = int(size)
    rng = np.random.default_rng(check_seed(seed))
    draws = RandomDraws(params, rng)
    g = eshelby_propagator(size, params.kernel_order)
    tau_c = draws.thresholds(size * size).reshape(size, size)
    eps_p = np.zeros((size, size))
    x = tau_c.copy()
    status, avalanches, fstate, istate = drive(
        x, eps_p, tau_c, g, draws.thresholds, draws.increments,
        max_strain=params.max_strain, max_events=params.max_events)
    final_strain, final_stress = float(fstate[loop.S_EPS]), float(fstate[loop.S_TAU_EXT])
    if status == loop.STOP_STRAIN:  # stable: the load rises elastically to max_strain
        final_stress += params.max_strain - final_strain
        final_strain = params.max_strain
    stop = "max_strain" if status == loop.STOP_STRAIN else "max_events"
    return PlasticityRun(
        size=size, params=params, avalanches=avalanches, eps_p=eps_p,
        tau_el=tau_c - x, tau_c=tau_c, events=int(istate[loop.I_EVENTS]),
        final_strain=final_strain, final_stress=final_stress, stop=stop,
    )


def stress_strain(avalanches: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The saw-tooth stress-strain curve (strain, stress) from the avalanche table.

    Starts at the origin; each avalanche contributes its start (load rises
    elastically with slope mu = 1) and its end (drop at fixed strain).
    """
    eps = np.repeat(avalanches["strain"].to_numpy(), 2)
    tau = np.column_stack([avalanches["stress_start"], avalanches["stress_end"]]).ravel()
    return np.concatenate([[0.0], eps]), np.concatenate([[0.0], tau])


def flow_stress(avalanches: pd.DataFrame, end_strain: float, window: float) -> tuple[float, float]:
    """Strain-weighted mean and standard deviation of tau_ext over the last
    ``window`` fraction of the strain range [0, end_strain] (steady flow); the
    load rises elastically from the last avalanche to ``end_strain``."""
    eps, tau = stress_strain(avalanches)
    end_strain = max(end_strain, eps[-1])
    eps = np.append(eps, end_strain)
    tau = np.append(tau, tau[-1] + (end_strain - eps[-2]))
    lo = (1 - window) * end_strain
    # between consecutive points the load is linear in strain (slope 1 or a drop)
    e0, e1, t0 = eps[:-1], eps[1:], tau[:-1]
    a, b = np.clip(e0, lo, None), np.clip(e1, lo, None)
    w = b - a
    if w.sum() <= 0:
        return float("nan"), float("nan")
    mid = t0 + (a + b) / 2 - e0  # mean of the linear segment over [a, b]
    mean = float((w * mid).sum() / w.sum())
    second = t0 - e0
    # E[t^2] over the segment t = second + e, e in [a, b]
    m2 = (second**2 * w + second * (b**2 - a**2) + (b**3 - a**3) / 3).sum() / w.sum()
    return mean, float(sqrt(max(m2 - mean**2, 0.0)))


def simulate(size: int, seed, **params) -> SampleResult:
    """One sample of the plasticity model for the campaign and the CLI.

    params (CLI options with underscores; defaults in :data:`DEFAULTS`):
    disorder (delta tau_c / <tau_c> >= 0), distribution (uniform|normal|weibull),
    increment (mean plastic increment, units <tau_c>/mu), increment_law
    (fixed|uniform|exponential), max_strain (imposed strain at which the run
    stops), max_events (0: no limit; else stop at the end of the avalanche
    that reaches it), strength_definition, flow_window, kernel_order (2: the
    nearest-neighbour symbols a = 2 - 2cos q of DESIGN section 4; 4, default:
    the fourth-order symbols of :mod:`sizeeffect.lattice.kernels`).

    scalars: ``strength`` -- with strength_definition="peak" (default) the peak
    shear stress max tau_ext over the strain window [0, max_strain]; with
    "flow" the steady-flow stress, the strain-averaged tau_ext over the last
    ``flow_window`` fraction of the window.  Both are always given as
    ``peak_stress`` and ``flow_stress`` (with ``flow_stress_std``), with
    ``strain_at_peak``, ``events``, ``avalanches``, ``final_strain``,
    ``mean_plastic_strain``, ``stop``, ``censored`` (stopped at max_events before the end of
    the window: the strength is not measured, and a campaign refuses the sample).
    Units: <tau_c> = 1, mu = 1.
    curves: the avalanche table of :class:`PlasticityRun` (one row per
    avalanche; the stress-strain curve is :func:`stress_strain` of it).
    fields: ``eps_p`` (L x L).
    """
    r = run(size, seed, **params)
    checked = r.params  # the validated PlasticityParams
    av = r.avalanches
    if len(av):
        k = int(np.argmax(av["stress_start"].to_numpy()))
        peak, at = float(av["stress_start"].iloc[k]), float(av["strain"].iloc[k])
    else:  # elastic only: the load never reached a threshold
        peak, at = float(checked.max_strain), float(checked.max_strain)
    fmean, fstd = flow_stress(av, r.final_strain, checked.flow_window)
    scalars = {
        "strength": peak if checked.strength_definition == "peak" else fmean,
        "strength_definition": checked.strength_definition,
        "peak_stress": peak,
        "strain_at_peak": at,
        "flow_stress": fmean,
        "flow_stress_std": fstd,
        "events": r.events,
        "avalanches": int(len(av)),
        "final_strain": r.final_strain,
        "final_stress": r.final_stress,
        "mean_plastic_strain": float(r.eps_p.mean()),
        "stop": r.stop,
        "censored": r.stop == "max_events",  # the window was cut: the strength is unread
        "size": r.size,
        **{k: v for k, v in checked.__dict__.items() if k != "strength_definition"},
    }
    return SampleResult(scalars=scalars, curves=av, fields={"eps_p": r.eps_p})

"""Driving one damage sample to its stop: the event loop in Python (every mode; the tested
reference) or in numba (fast path, :mod:`.loop`), and the run's result (scalars, event
catalogue, fields).  See :mod:`.model` for the physics and the stop rules."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pandas as pd

from ...result import SampleResult
from . import loop

_REC = ("event", "avalanche", "site", "load", "strain", "stress_after", "dbar")


def run(model) -> SampleResult:
    """Drive ``model`` (a :class:`~.model.DamageModel`) to its stop; the sample's result."""
    t0 = time.perf_counter()
    params = model.params
    if model.fast and params.engine == "numba":
        o = run_numba(model)
    else:
        o = run_python(model)
    return _result(model, o, time.perf_counter() - t0)

def run_python(model) -> dict:
    """The event loop in Python (all modes; the reference of loop.run_block)."""
    params = model.params
    stress_control = params.control == "stress"
    log_stop = math.log1p(-params.stop_dbar)
    load = model.confinement
    strain = model.strain_of(load)
    peak, strain_at_peak, lbar_at_peak = load, strain, 0.0
    logm_at_peak = model.log_modulus.copy()
    rec = {k: [] for k in _REC}
    snaps = []
    n_ev, n_av, av_size, max_av = 0, 0, 0, 0
    reason, pending, failed = "max_events", None, False
    tiny = model._tiny
    while n_ev < model.max_events:
        imax, fmax, imin, tmin = model.scan(load, pending)
        pending = None
        if imax >= 0 and fmax > tiny:
            site = imax
            av_size += 1
        else:
            if imin < 0 or not math.isfinite(tmin):
                reason = "exhausted"
                break
            max_av = max(max_av, av_size)
            load = max(load, tmin)
            strain = model.strain_of(load)
            if load > peak:
                peak, strain_at_peak, lbar_at_peak = load, strain, model.log_ebar
                logm_at_peak = model.log_modulus.copy()
            site, n_av, av_size = imin, n_av + 1, 1
        ev_load = load
        pending = model.damage_site(site)
        n_ev += 1
        if not stress_control:
            load = model.load_at(strain)
        if params.record:
            for k, v in zip(rec, (n_ev, n_av, site, ev_load, strain, load,
                                  -np.expm1(model.log_ebar))):
                rec[k].append(v)
        if params.snapshot_every and n_ev % params.snapshot_every == 0:
            snaps.append(model.log_modulus.copy())
        if av_size >= model.failure_size:
            reason, failed = "failure", True
            break
        if not stress_control and load < params.stop_fraction * peak:
            reason, failed = "softened", True
            break
        if not stress_control and model.log_ebar <= log_stop:
            reason = "stop_dbar"
            break
    return dict(n_ev=n_ev, n_av=n_av, av_size=av_size, max_av=max_av, reason=reason,
                failed=failed, load=load, peak=peak, strain_at_peak=strain_at_peak,
                log_ebar_at_peak=lbar_at_peak, rec=rec, snaps=snaps,
                log_modulus_at_peak=logm_at_peak)

def run_numba(model) -> dict:
    """The same loop in numba (fast path), resumed after each refresh / buffer flush."""
    params = model.params
    load = model.confinement
    strain = model.strain_of(load)
    fstate = np.zeros(loop.N_FSTATE)
    fstate[loop.F_LOAD] = fstate[loop.F_PEAK] = load
    fstate[loop.F_STRAIN] = fstate[loop.F_STRAIN_AT_PEAK] = strain
    fstate[loop.F_LOG_EBAR], fstate[loop.F_LOG_EBAR_REF] = model.log_ebar, model.log_ebar_ref
    fstate[loop.F_SLOPE_SUM] = model.slope_sum
    istate = np.zeros(loop.N_ISTATE, dtype=np.int64)
    istate[loop.I_PENDING_IY] = -1
    fpar = np.zeros(loop.N_FPAR)
    fpar[loop.P_LOG_STEP], fpar[loop.P_LOG_CAP] = model.log_step, model.log_cap
    fpar[loop.P_KAPPA], fpar[loop.P_NU] = model.kappa, model.nu
    fpar[loop.P_SINPHI], fpar[loop.P_COSPHI] = model.sinphi, model.cosphi
    fpar[loop.P_CONFINEMENT], fpar[loop.P_REFRESH_TOL] = model.confinement, params.refresh_tol
    fpar[loop.P_STOP_FRACTION] = params.stop_fraction
    fpar[loop.P_LOG_STOP] = math.log1p(-params.stop_dbar)
    fpar[loop.P_TINY] = model._tiny
    ipar = np.zeros(loop.N_IPAR, dtype=np.int64)
    ipar[loop.Q_MAX_EVENTS], ipar[loop.Q_FAILURE_SIZE] = model.max_events, model.failure_size
    ipar[loop.Q_STRESS_CONTROL] = params.control == "stress"
    ipar[loop.Q_ESHELBY], ipar[loop.Q_RENEWAL] = model.eshelby, params.renewal
    ipar[loop.Q_SI] = params.coefficients == "si"
    ipar[loop.Q_SNAPSHOT_EVERY], ipar[loop.Q_RECORD] = params.snapshot_every, params.record
    ipar[loop.Q_QUIET_SHORTCUT] = loop.QUIET_SHORTCUT
    taubuf = model.cohesion.draw(1024) if params.renewal else np.zeros(1)
    nbuf = 1 << 15
    rec_f, rec_i = np.empty((nbuf, 4)), np.empty((nbuf, 3), dtype=np.int64)
    logm_at_peak = model.log_modulus.copy()
    parts, snaps = [], []
    while True:
        code = loop.run_block(model.fields["X"], model.fields["Y"], model.propagators["X"],
                              model.propagators["Y"], model.threshold, model.log_modulus,
                              model.tau, model.active, model.source_f, model.source_g,
                              logm_at_peak, taubuf, fstate, istate, fpar, ipar, rec_f, rec_i)
        n_rec = istate[loop.I_N_REC]
        if n_rec:
            parts.append((rec_i[:n_rec].copy(), rec_f[:n_rec].copy()))
            istate[loop.I_N_REC] = 0
        if istate[loop.I_SNAPSHOT]:
            snaps.append(model.log_modulus.copy())
        if code != loop.YIELD:
            break
        if istate[loop.I_NEED_REFRESH]:
            model.log_ebar = fstate[loop.F_LOG_EBAR]
            model._refresh()
            fstate[loop.F_LOG_EBAR] = model.log_ebar
            fstate[loop.F_LOG_EBAR_REF] = model.log_ebar_ref
            fstate[loop.F_SLOPE_SUM] = model.slope_sum
            istate[loop.I_PENDING_IY] = -1
        if istate[loop.I_NEED_REFILL]:
            taubuf = model.cohesion.draw(1024)
            istate[loop.I_TAU_POS] = 0
        istate[loop.I_NEED_REFRESH:loop.I_SNAPSHOT + 1] = 0
    model.log_ebar = float(fstate[loop.F_LOG_EBAR])
    ri = np.concatenate([a for a, _ in parts]) if parts else np.zeros((0, 3), np.int64)
    rf = np.concatenate([b for _, b in parts]) if parts else np.zeros((0, 4))
    rec = {"event": ri[:, 0], "avalanche": ri[:, 1], "site": ri[:, 2], "load": rf[:, 0],
           "strain": rf[:, 1], "stress_after": rf[:, 2], "dbar": rf[:, 3]}
    return dict(n_ev=int(istate[loop.I_EVENTS]), n_av=int(istate[loop.I_AVALANCHES]),
                av_size=int(istate[loop.I_AV_SIZE]), max_av=int(istate[loop.I_MAX_AV]),
                reason=loop.REASONS[code], failed=code in (loop.FAILURE, loop.SOFTENED),
                load=float(fstate[loop.F_LOAD]), peak=float(fstate[loop.F_PEAK]),
                strain_at_peak=float(fstate[loop.F_STRAIN_AT_PEAK]),
                log_ebar_at_peak=float(fstate[loop.F_LOG_EBAR_AT_PEAK]), rec=rec,
                snaps=snaps, log_modulus_at_peak=logm_at_peak,
                quiet_searches=int(istate[loop.I_QUIET_SEARCHES]))


def _result(model, o: dict, wall_s: float) -> SampleResult:
    params, L = model.params, model.L
    max_av = max(o["max_av"], o["av_size"])
    strength = o["load"] if params.control == "stress" and o["failed"] else o["peak"]
    coh = params.cohesion
    scalars = {
        "strength": strength / coh,
        "peak_deviator": (strength - model.confinement) / coh,
        "events": o["n_ev"],
        "avalanches": o["n_av"],
        "max_avalanche": max_av,
        "failed": o["failed"],
        "stop_reason": o["reason"],
        # the event budget ran out (or no cell can break): the run ended before its failure
        "censored": o["reason"] in ("max_events", "exhausted"),
        "strain_at_peak": o["strain_at_peak"] / coh,  # axial strain, units tau_C / E0
        "dbar_at_peak": -math.expm1(o["log_ebar_at_peak"]),
        "dbar_final": model.dbar,
        "log_ebar_at_peak": o["log_ebar_at_peak"],  # ln(E_bar/E0): resolves D_bar -> 1
        "log_ebar_final": model.log_ebar,
        "homogeneous_strength": _homogeneous(params, model.confinement / coh),
        "refreshes": model.refreshes,
        "size": L,
        "wall_s": wall_s,
    }
    scalars.update(dataclasses.asdict(params))
    scalars["max_events"], scalars["failure_size"] = model.max_events, model.failure_size
    scalars = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in scalars.items()}
    curves = pd.DataFrame(o["rec"])
    fields = {"damage": model.D, "damage_at_peak": -np.expm1(o["log_modulus_at_peak"]),
              "log_modulus": model.log_modulus.copy()}
    if o["snaps"]:
        fields["damage_snapshots"] = -np.expm1(np.array(o["snaps"]))
    return SampleResult(scalars=scalars, curves=curves, fields=fields)


def _homogeneous(params, confinement):
    from .model import homogeneous_strength

    return homogeneous_strength(1.0, params.friction_angle, confinement)

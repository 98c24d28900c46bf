"""The damage model's event loop in numba (fast path: S8 superposition, linearised criterion).

Runs events until something only Python can do is due (an FFT refresh of the fields, new
cohesion draws, a full record buffer, a snapshot) or the run ends; it is the exact transcription
of ``DamageModel._run_python`` (a test checks that both give the same events).  The damage state
is the log modulus ln(E/E0) per cell, unbounded below (an event adds ln(1 - d0)); the fields
depend only on E/E_bar.  State travels in small arrays so that the loop can be resumed; their
entries have the named indices below (F_* of ``fstate``, I_* of ``istate``, P_* of ``fpar``,
Q_* of ``ipar``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .search import argmax_excluding, argmax_with, coulomb_at, trigger_min, update_argmax

YIELD, EXHAUSTED, MAX_EVENTS, FAILURE, SOFTENED, STOP_DBAR = 0, 1, 2, 3, 4, 5
REASONS = {EXHAUSTED: "exhausted", MAX_EVENTS: "max_events", FAILURE: "failure",
           SOFTENED: "softened", STOP_DBAR: "stop_dbar"}

# fstate (float64): running scalars
(F_LOAD, F_STRAIN, F_LOG_EBAR, F_LOG_EBAR_REF, F_SLOPE_SUM, F_PEAK, F_STRAIN_AT_PEAK,
 F_LOG_EBAR_AT_PEAK, F_PENDING_DX, F_PENDING_DY) = range(10)
N_FSTATE = 10
# istate (int64): counters, the pending field update, and the flags of a YIELD
(I_EVENTS, I_AVALANCHES, I_AV_SIZE, I_MAX_AV, I_PENDING_IY, I_PENDING_IX, I_TAU_POS, I_N_REC,
 I_NEED_REFRESH, I_NEED_REFILL, I_REC_FULL, I_SNAPSHOT, I_QUIET_SEARCHES) = range(13)
N_ISTATE = 13
# fpar (float64): model constants
(P_LOG_STEP, P_LOG_CAP, P_KAPPA, P_SINPHI, P_COSPHI, P_CONFINEMENT, P_NU, P_REFRESH_TOL,
 P_STOP_FRACTION, P_LOG_STOP, P_TINY) = range(11)
N_FPAR = 11
# ipar (int64): model switches
(Q_MAX_EVENTS, Q_FAILURE_SIZE, Q_STRESS_CONTROL, Q_ESHELBY, Q_RENEWAL, Q_SI, Q_SNAPSHOT_EVERY,
 Q_RECORD, Q_QUIET_SHORTCUT) = range(9)
N_IPAR = 9
#: search a runaway cell's next event in O(1) (see run_block; the same events either way,
#: switched off only by bench/lattice_damage.py's A/B and the test that compares the two)
QUIET_SHORTCUT = True
# record buffers: rec_i columns (event, avalanche, site), rec_f (load, strain, stress_after, dbar)


@njit(cache=True)
def compliance(log_ebar, nu):
    """(cu, cv): axial strain = cu sigma_a + cv p, units 1/E0, of the effective matrix."""
    inv_e = np.exp(-log_ebar)
    return (1.0 - nu * nu) * inv_e, -nu * (1.0 + nu) * inv_e


@njit(cache=True)
def contrast_terms(lm, lref, k):
    """(f, g_verified) of the contrast D^fluc = 1 - exp(lm - lref) (S5 coefficients)."""
    dfl = -np.expm1(lm - lref)
    return -2.0 * dfl / (1.0 + k * (1.0 - dfl)), -dfl / (1.0 + 2.0 * (1.0 - dfl) / (k - 1.0))


@njit(cache=True)
def damage_step(lold, log_step, log_cap, log_ebar, slope_sum, k):
    """One event on a cell of log modulus ``lold``: (lnew, frozen, log_ebar, slope_sum).

    lnew = max(lold + ln(1 - d0), ln(1 - cap)) (the cap: frozen when reached; cap = 1 gives
    ln 0 = -inf and never binds).  E_bar follows to first order: with r = E/E_bar the
    self-consistency sum (r - 1)/(1 + kappa r) changes by dh, and ln E_bar moves by dh / S with
    S = sum (1 + kappa) r/(1 + kappa r)^2 (its derivative), S updated at the cell."""
    lnew = max(lold + log_step, log_cap)
    frozen = lnew <= log_cap + 1e-12
    ro, rn = np.exp(lold - log_ebar), np.exp(lnew - log_ebar)
    dh = (rn - 1.0) / (1.0 + k * rn) - (ro - 1.0) / (1.0 + k * ro)
    slope_sum += (1.0 + k) * (rn / (1.0 + k * rn) ** 2 - ro / (1.0 + k * ro) ** 2)
    return lnew, frozen, log_ebar + dh / slope_sum, slope_sum


@njit(cache=True)
def run_block(X, Y, prop_x, prop_y, threshold, logm, tau, active, source_f, source_g, logm_peak,
              taubuf, fstate, istate, fpar, ipar, rec_f, rec_i):
    """Advance the run; returns YIELD (see the flags in ``istate``) or a terminal reason code.

    X, Y, prop_x, prop_y, threshold: the fields of :func:`.search.update_argmax`; logm: ln(E/E0)
    per cell; tau: cohesions; active: False at cells frozen by a cap; source_f, source_g: f and
    g of the contrasts against the reference E_bar; logm_peak: receives logm at each new peak
    load; taubuf: pre-drawn cohesions for the renewal."""
    L = X.shape[0]
    log_step, log_cap, k = fpar[P_LOG_STEP], fpar[P_LOG_CAP], fpar[P_KAPPA]
    s, c, pc, nu = fpar[P_SINPHI], fpar[P_COSPHI], fpar[P_CONFINEMENT], fpar[P_NU]
    rtol, stop_frac, log_stop, tiny = (fpar[P_REFRESH_TOL], fpar[P_STOP_FRACTION],
                                       fpar[P_LOG_STOP], fpar[P_TINY])
    max_events, failure_size = ipar[Q_MAX_EVENTS], ipar[Q_FAILURE_SIZE]
    stress_control, eshelby, renewal = ipar[Q_STRESS_CONTROL], ipar[Q_ESHELBY], ipar[Q_RENEWAL]
    si, snap_every, record = ipar[Q_SI], ipar[Q_SNAPSHOT_EVERY], ipar[Q_RECORD]
    shortcut = ipar[Q_QUIET_SHORTCUT]
    load, strain = fstate[F_LOAD], fstate[F_STRAIN]
    lbar, lref, slope_sum = fstate[F_LOG_EBAR], fstate[F_LOG_EBAR_REF], fstate[F_SLOPE_SUM]
    peak, strain_pk, lbar_pk = fstate[F_PEAK], fstate[F_STRAIN_AT_PEAK], fstate[F_LOG_EBAR_AT_PEAK]
    pdX, pdY = fstate[F_PENDING_DX], fstate[F_PENDING_DY]
    n_ev, n_av, av_size, max_av = (istate[I_EVENTS], istate[I_AVALANCHES], istate[I_AV_SIZE],
                                   istate[I_MAX_AV])
    piy, pix, tpos, nrec = istate[I_PENDING_IY], istate[I_PENDING_IX], istate[I_TAU_POS], istate[I_N_REC]
    code = YIELD
    # A cell that has run away (E -> 0 inside the final avalanche) reaches contrast terms that
    # no longer change in floating point: its events then change no field and, under stress
    # control, not the load, so every other cell's F stays what it was.  ``quiet`` is such a
    # cell right after such an event; the best of the other cells is then kept (rest_*, valid
    # for rest_site at rest_load) and the search is O(1) instead of O(N): the same events.
    quiet, rest_site, rest_load, rest_i, rest_f = -1, -1, 0.0, -1, -np.inf
    n_quiet = istate[I_QUIET_SEARCHES]
    while True:
        if n_ev >= max_events:
            code = MAX_EVENTS
            break
        if quiet >= 0:
            if rest_site != quiet or rest_load != load:
                rest_i, rest_f = argmax_excluding(X, Y, threshold, 1.0 - s, 1.0 + s, pc, load,
                                                  quiet)
                rest_site, rest_load = quiet, load
            f_quiet = coulomb_at(X, Y, threshold, 1.0 - s, 1.0 + s, pc, load, quiet // L,
                                 quiet % L)
            imax, fmax = argmax_with(rest_i, rest_f, quiet, f_quiet)
            n_quiet += 1
        else:
            imax, fmax = update_argmax(X, Y, prop_x, prop_y, piy, pix, pdX, pdY, threshold,
                                       1.0 - s, 1.0 + s, pc, load)
            rest_site = -1
        piy, pix, pdX, pdY = -1, 0, 0.0, 0.0
        quiet = -1
        if imax >= 0 and fmax > tiny:
            site = imax
            av_size += 1
        else:
            imin, tmin = trigger_min(X, Y, threshold, 1.0 - s, 1.0 + s, pc, load)
            if imin < 0 or not np.isfinite(tmin):
                code = EXHAUSTED
                break
            max_av = max(max_av, av_size)
            load = max(load, tmin)
            cu, cv = compliance(lbar, nu)
            strain = cu * load + cv * pc
            if load > peak:
                peak, strain_pk, lbar_pk = load, strain, lbar
                logm_peak[:, :] = logm
            site = imin
            n_av += 1
            av_size = 1
        ev_load = load
        # -- damage the site (DamageModel.damage_site) --
        iy, ix = site // L, site % L
        lold = logm[iy, ix]
        lnew, frozen, lbar, slope_sum = damage_step(lold, log_step, log_cap, lbar, slope_sum, k)
        if frozen:
            active[iy, ix] = False
        logm[iy, ix] = lnew
        if renewal:
            tau[iy, ix] = taubuf[tpos]
            tpos += 1
        need_refresh = abs(lbar - lref) > rtol
        if not need_refresh:
            fo, go = contrast_terms(lold, lref, k)
            fn, gn = contrast_terms(lnew, lref, k)
            if eshelby:
                X[iy, ix] += 0.5 * (fn - fo)
                Y[iy, ix] += (gn - go) * s
            threshold[iy, ix] = 2.0 * c * tau[iy, ix] if active[iy, ix] else np.inf
            if si:
                go, gn = -0.5 * go, -0.5 * gn
            source_f[iy, ix], source_g[iy, ix] = fn, gn
            piy, pix, pdX, pdY = iy, ix, fn - fo, gn - go
            if shortcut and fn - fo == 0.0 and gn - go == 0.0:
                quiet = site
        n_ev += 1
        if not stress_control:
            cu, cv = compliance(lbar, nu)
            load_new = (strain - cv * pc) / cu
            if load_new != load:
                quiet = -1
            load = load_new
        if record:
            rec_i[nrec, 0], rec_i[nrec, 1], rec_i[nrec, 2] = n_ev, n_av, site
            rec_f[nrec, 0], rec_f[nrec, 1], rec_f[nrec, 2] = ev_load, strain, load
            rec_f[nrec, 3] = -np.expm1(lbar)
            nrec += 1
        snapshot = snap_every > 0 and n_ev % snap_every == 0
        refill = renewal and tpos >= taubuf.size
        full = nrec >= rec_i.shape[0]
        if av_size >= failure_size:
            code = FAILURE
        elif not stress_control and load < stop_frac * peak:
            code = SOFTENED
        elif not stress_control and lbar <= log_stop:
            code = STOP_DBAR
        if code != YIELD or need_refresh or snapshot or refill or full:
            istate[I_NEED_REFRESH] = 1 if need_refresh else 0
            istate[I_NEED_REFILL] = 1 if refill else 0
            istate[I_REC_FULL] = 1 if full else 0
            istate[I_SNAPSHOT] = 1 if snapshot else 0
            break
    fstate[F_LOAD], fstate[F_STRAIN] = load, strain
    fstate[F_LOG_EBAR], fstate[F_LOG_EBAR_REF], fstate[F_SLOPE_SUM] = lbar, lref, slope_sum
    fstate[F_PEAK], fstate[F_STRAIN_AT_PEAK], fstate[F_LOG_EBAR_AT_PEAK] = peak, strain_pk, lbar_pk
    fstate[F_PENDING_DX], fstate[F_PENDING_DY] = pdX, pdY
    istate[I_EVENTS], istate[I_AVALANCHES], istate[I_AV_SIZE], istate[I_MAX_AV] = (
        n_ev, n_av, av_size, max_av)
    istate[I_PENDING_IY], istate[I_PENDING_IX] = piy, pix
    istate[I_TAU_POS], istate[I_N_REC] = tpos, nrec
    istate[I_QUIET_SEARCHES] = n_quiet
    return code

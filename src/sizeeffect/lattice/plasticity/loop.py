"""Numba hot loop of the amorphous-plasticity lattice model (extremal driving).

State kept per site (L x L arrays, C order, row = y, column = x):

- ``x = tau_c - tau_el``: the external shear stress at which the site yields
  (its "distance to threshold" measured in external load);
- ``eps_p``: plastic strain; ``tau_c``: current threshold.

Units: stresses in units of the mean threshold <tau_c> = 1, the shear modulus
mu = 1, so strains are in units of <tau_c>/mu.  Shear stress and strain are
positive in the loading sense.  The external stress under imposed strain is
``tau_ext = eps - <eps_p>``; a site yields forward when
``tau_ext + tau_el >= tau_c``, i.e. ``x <= tau_ext``.

One event at site j with increment d: ``eps_p[j] += d``, ``tau_el += d G(. - j)``
(G: real-space propagator, on-site value -1, zero sum), ``tau_ext -= d / N``, the
threshold of j is renewed.  The O(N) update of ``x`` is followed, row by row while the row
is in cache, by the search of the next site (the one with the smallest ``x``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: status codes returned by :func:`run_events`
NEED_RANDOM = 0  # the batch of random draws is used up: call again with a new one
STOP_STRAIN = 1  # the next avalanche would start beyond max_strain
STOP_EVENTS = 2  # max_events reached (at the end of an avalanche)
BUFFER_FULL = 3  # the avalanche buffer is full: flush and call again
STOP_FAILURE = 4  # an avalanche reached failure_size events (stress control: it does not stop)

# indices into the float state vector (S_AV_CX ... S_AV_SY: the running sums of cos and sin of
# 2 pi x / L and 2 pi y / L over the events of the avalanche in progress, for its extent)
(S_TAU_EXT, S_EPS, S_SUM_EP, S_AV_STRAIN, S_AV_START, S_AV_SLIP, S_XMIN, S_AV_CX, S_AV_SX,
 S_AV_CY, S_AV_SY) = range(11)
N_FSTATE = 11
# indices into the int state vector
I_JMIN, I_IN_AV, I_AV_SIZE, I_EVENTS, I_N_AV, I_AV_SITE = range(6)


@njit(cache=True, fastmath={"contract"})
def _slip_row(xrow, grow, off, d, n):
    """x_row[c] -= d * g_row[off + c]: a fused multiply-add per site (``contract``, as every
    stored campaign sample was computed), vectorised."""
    for c in range(n):
        xrow[c] = xrow[c] - d * grow[off + c]


@njit(cache=True)
def _row_min(v):
    """Smallest value of ``v`` (1e300 if none is smaller): four independent running minima, so
    the comparisons do not wait on each other; min is exact, so the order does not matter."""
    n = v.shape[0]
    m0 = m1 = m2 = m3 = 1e300
    c = 0
    while c + 4 <= n:
        if v[c] < m0:
            m0 = v[c]
        if v[c + 1] < m1:
            m1 = v[c + 1]
        if v[c + 2] < m2:
            m2 = v[c + 2]
        if v[c + 3] < m3:
            m3 = v[c + 3]
        c += 4
    while c < n:
        if v[c] < m0:
            m0 = v[c]
        c += 1
    if m1 < m0:
        m0 = m1
    if m3 < m2:
        m2 = m3
    if m2 < m0:
        m0 = m2
    return m0


@njit(cache=True)
def apply_event(x, g2, j, d):
    """Add the stress of a slip ``d`` at flat site ``j`` to ``x`` (in place).

    ``g2`` is the real-space propagator with each row repeated twice
    (shape L x 2L), so that the shifted row is one contiguous slice.  Returns
    (flat index, value) of the new minimum of ``x`` (the first in row-major order on ties).
    """
    n = x.shape[0]
    jy = j // n
    jx = j - jy * n
    off = n - jx
    best = 1e300
    brow = 0
    for r in range(n):
        dy = r - jy
        if dy < 0:
            dy += n
        _slip_row(x[r], g2[dy], off, d, n)
        m = _row_min(x[r])
        if m < best:
            best = m
            brow = r
    row = x[brow]
    bc = 0
    for c in range(n):
        if row[c] == best:
            bc = c
            break
    return brow * n + bc, best


@njit(cache=True)
def argmin_flat(x):
    """(flat index, value) of the minimum of the 2-D array ``x``."""
    n = x.shape[0]
    best = np.inf
    k = 0
    for r in range(n):
        for c in range(n):
            if x[r, c] < best:
                best = x[r, c]
                k = r * n + c
    return k, best


@njit(cache=True)
def periodic_extent(cx, sx, cy, sy, events, n):
    """Radius of gyration (cells) of ``events`` events on a periodic n x n lattice from the
    sums of cos and sin of their angles 2 pi x / n and 2 pi y / n: per axis, the circular
    variance 2 (1 - |mean of e^{i theta}|) times (n / 2 pi)^2, which is the ordinary variance
    of the coordinates for a cluster much smaller than n; 0 for one event (exactly: the
    round-off of 1 - |e^{i theta}| would give ~1e-7 cells)."""
    if events <= 1:
        return 0.0
    rx = min(np.hypot(cx, sx) / events, 1.0)
    ry = min(np.hypot(cy, sy) / events, 1.0)
    k = n / (2.0 * np.pi)
    return k * np.sqrt(2.0 * (1.0 - rx) + 2.0 * (1.0 - ry))


@njit(cache=True)
def run_events(x, eps_p, tau_c, g2, new_tc, new_inc, fstate, istate,
               av_strain, av_start, av_end, av_size, av_slip, av_ep, av_site, av_extent,
               max_strain, max_events, unload=1.0, slope=1.0, offset=0.0, failure_size=0,
               renew=True, max_load=np.inf):
    """Extremal quasi-static driving under imposed strain, until a stop.

    The drive (defaults: the plasticity model): the external stress is
    ``tau_ext = offset + slope (eps - <eps_p>)`` between avalanches, and each event lowers it
    by ``unload d / N`` (``unload = slope``: imposed strain, ``0``: imposed stress).
    ``failure_size`` > 0 stops the run inside an avalanche of that many events (the
    avalanche is written, status STOP_FAILURE); ``renew`` False keeps the thresholds
    (quenched; the draws ``new_tc`` are consumed all the same).  ``max_load``: the ramp
    also stops (STOP_STRAIN) where the next avalanche would start above this external stress.

    Consumes the pre-drawn thresholds ``new_tc`` and increments ``new_inc`` (one
    of each per event).  Completed avalanches are appended to the ``av_*``
    buffers (strain, start load, end load, number of events, summed slip,
    mean plastic strain after, flat index iy * L + ix of the triggering site, radius of
    gyration of its events in cells, :func:`periodic_extent`).  ``fstate``/``istate`` carry the scalar state
    between calls.  Returns (status, draws used, avalanches written).
    """
    n = x.shape[0]
    nsite = n * n
    xf = x.reshape(nsite)
    epf = eps_p.reshape(nsite)
    tcf = tau_c.reshape(nsite)
    tau_ext = fstate[S_TAU_EXT]
    eps = fstate[S_EPS]
    sum_ep = fstate[S_SUM_EP]
    av_eps = fstate[S_AV_STRAIN]
    av_s0 = fstate[S_AV_START]
    slip = fstate[S_AV_SLIP]
    xmin = fstate[S_XMIN]
    acx, asx, acy, asy = fstate[S_AV_CX], fstate[S_AV_SX], fstate[S_AV_CY], fstate[S_AV_SY]
    cos_t = np.cos(2.0 * np.pi * np.arange(n) / n)
    sin_t = np.sin(2.0 * np.pi * np.arange(n) / n)
    jmin = istate[I_JMIN]
    in_av = istate[I_IN_AV]
    size = istate[I_AV_SIZE]
    events = istate[I_EVENTS]
    n_av = istate[I_N_AV]
    site = istate[I_AV_SITE]
    used = 0
    written = 0
    cap = av_size.shape[0]
    status = NEED_RANDOM
    while True:
        failing = failure_size > 0 and in_av == 1 and size >= failure_size
        if xmin > tau_ext or failing:
            if in_av == 1:
                if written >= cap:
                    status = BUFFER_FULL
                    break
                av_strain[written] = av_eps
                av_start[written] = av_s0
                av_end[written] = tau_ext
                av_size[written] = size
                av_slip[written] = slip
                av_ep[written] = sum_ep / nsite
                av_site[written] = site
                av_extent[written] = periodic_extent(acx, asx, acy, asy, size, n)
                written += 1
                n_av += 1
                in_av = 0
                if failing:
                    status = STOP_FAILURE
                    break
                if max_events > 0 and events >= max_events:
                    status = STOP_EVENTS
                    break
            new_eps = (xmin - offset) / slope + sum_ep / nsite
            if new_eps > max_strain or xmin > max_load:
                status = STOP_STRAIN
                break
            eps = new_eps
            tau_ext = xmin
            in_av = 1
            av_eps = eps
            av_s0 = tau_ext
            site = jmin
            size = 0
            slip = 0.0
            acx = asx = acy = asy = 0.0
        if used >= new_tc.shape[0]:
            status = NEED_RANDOM
            break
        d = new_inc[used]
        tc = new_tc[used]
        used += 1
        j = jmin
        epf[j] += d
        sum_ep += d
        tau_ext -= unload * d / nsite
        if renew:
            xf[j] += tc - tcf[j]
            tcf[j] = tc
        jmin, xmin = apply_event(x, g2, j, d)
        jy = j // n
        jx = j - jy * n
        acx += cos_t[jx]
        asx += sin_t[jx]
        acy += cos_t[jy]
        asy += sin_t[jy]
        size += 1
        slip += d
        events += 1
    fstate[S_TAU_EXT] = tau_ext
    fstate[S_EPS] = eps
    fstate[S_SUM_EP] = sum_ep
    fstate[S_AV_STRAIN] = av_eps
    fstate[S_AV_START] = av_s0
    fstate[S_AV_SLIP] = slip
    fstate[S_XMIN] = xmin
    fstate[S_AV_CX], fstate[S_AV_SX], fstate[S_AV_CY], fstate[S_AV_SY] = acx, asx, acy, asy
    istate[I_JMIN] = jmin
    istate[I_IN_AV] = in_av
    istate[I_AV_SIZE] = size
    istate[I_EVENTS] = events
    istate[I_N_AV] = n_av
    istate[I_AV_SITE] = site
    return status, used, written

"""The active sub-list: the pairs of the Verlet list that can touch before its next refresh.

A pair of the neighbour list whose gap |l| - R_i - R_j exceeds :data:`ACTIVE_MARGIN` when the
sub-list is made cannot touch before the grains have moved, relative to each other, by that
much.  Until then its evaluation would write exact zeros (spring, f_n, f_t, f: +0.0, as the
contact law writes for any pair out of contact) and add exact zeros to the force, torque and
stress sums (a sum that starts at +0 is unchanged by adding +-0), so the pair kernel skips it:
the same bits as evaluating the whole list, at the cost of the pairs that may touch.  In the
biaxial test at L = 40 (the default margin) 38 % of the list is out of reach for an LC2 sample
(20 % rattlers) and 19 % for an HC one; the sub-list is made anew every ~85 and ~340 steps.

The sub-list is refreshed, as the Verlet list is rebuilt, when a bound on the relative motion
since it was made exceeds half the margin:

    2 max_i |h (s_i - s_i^a)|  +  max_a |L_a / L_a^a - 1| cut,   cut = 2 R_max + skin,

(non-affine plus affine part, as :mod:`.neighbors`; the pairs kept out are within ``cut``
when it is made), so a skipped pair's gap stays above half the margin, far from round-off.
A pair whose stored spring or forces are not all +0.0 is kept in, so the full list's
arrays after :func:`sync_active` are bitwise those of a run without the sub-list.

Only the one-thread path uses it (the parallel gather reads every pair of the full list).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba as nb
import numpy as np

from .contacts import PAIR_CHUNK, PK_R
from .neighbors import INDEX

#: default gap (in D_max) beyond which a pair is left out when the sub-list is made
#: (:attr:`.integrate.Simulation.active_margin`; 0 turns the sub-list off); it is refreshed
#: when the relative-motion bound reaches half of it.  Larger: fewer refreshes, more pairs
#: evaluated; 0.001-0.005 are equally fast (docs/PERFORMANCE.md, issue 14, "active sub-list")
ACTIVE_MARGIN = 0.0025
#: smallest margin accepted: half of it must stay far above the round-off of the gaps and
#: displacements (~1e-14 D_max in a cell of a few hundred D_max)
MIN_ACTIVE_MARGIN = 1e-9

#: the compacted list: ``valid`` (1: in use), ``idx`` its pairs' indices in the full list
#: (increasing), ``chunk_start`` the bounds of the full list's chunks in it (see
#: :func:`.contacts.pair_forces_flat`), the pairs' arrays (``shift`` and ``f`` flat), and the
#: grains' reduced positions (flat) and cell lengths when it was made
Active = namedtuple("Active", ["valid", "idx", "chunk_start", "i", "j", "shift", "sqrt_mass",
                               "spring", "f", "fn", "ft", "ref_s", "ref_lengths"])


@nb.njit(cache=True)
def no_active(n):
    """An unused sub-list for ``n`` grains (the first check of a run makes one)."""
    return Active(np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(1, np.int64),
                  np.zeros(0, INDEX), np.zeros(0, INDEX), np.zeros(0), np.zeros(0),
                  np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(2 * n),
                  np.zeros(2))


@nb.njit(cache=True)
def _is_plus_zero(x):
    return x == 0.0 and math.copysign(1.0, x) > 0.0


@nb.njit(cache=True)
def make_active(pk, s, h00, h11, pair_i, pair_j, shift, sqrt_mass, spring, f, fn, ft, margin,
                cut):
    """The sub-list of the full list's pairs at the current positions (``pk`` packed grains,
    ``s`` reduced positions, ``shift`` and ``f`` flat): every pair except those whose gap
    exceeds ``margin``, whose |l| is below ``cut`` and whose stored spring and forces are
    +0.0.  The same branch vector as the pair kernel's."""
    npair = pair_i.shape[0]
    nchunk = (npair + PAIR_CHUNK - 1) // PAIR_CHUNK
    keep = np.empty(npair, np.bool_)
    count = 0
    for p in range(npair):
        i8 = pair_i[p] * 8
        j8 = pair_j[p] * 8
        lx = h00 * (pk[j8] - pk[i8] + shift[2 * p])
        ly = h11 * (pk[j8 + 1] - pk[i8 + 1] + shift[2 * p + 1])
        r = math.sqrt(lx * lx + ly * ly)
        gap = r - (pk[i8 + PK_R] + pk[j8 + PK_R])
        out = (gap > margin and r < cut and _is_plus_zero(spring[p]) and _is_plus_zero(fn[p])
               and _is_plus_zero(ft[p]) and _is_plus_zero(f[2 * p])
               and _is_plus_zero(f[2 * p + 1]))
        keep[p] = not out
        if not out:
            count += 1
    idx = np.empty(count, np.int64)
    chunk_start = np.empty(nchunk + 1, np.int64)
    a = 0
    for c in range(nchunk):
        chunk_start[c] = a
        for p in range(c * PAIR_CHUNK, min(npair, (c + 1) * PAIR_CHUNK)):
            if keep[p]:
                idx[a] = p
                a += 1
    chunk_start[nchunk] = a
    ai = np.empty(count, INDEX)
    aj = np.empty(count, INDEX)
    ash = np.empty(2 * count)
    asq = np.empty(count)
    asp = np.empty(count)
    for a in range(count):
        p = idx[a]
        ai[a] = pair_i[p]
        aj[a] = pair_j[p]
        ash[2 * a] = shift[2 * p]
        ash[2 * a + 1] = shift[2 * p + 1]
        asq[a] = sqrt_mass[p]
        asp[a] = spring[p]
    ref = np.array([h00, h11])
    return Active(np.ones(1, np.int64), idx, chunk_start, ai, aj, ash, asq, asp,
                  np.zeros(2 * count), np.zeros(count), np.zeros(count), s.copy(), ref)


@nb.njit(cache=True)
def sync_active(act, spring, f, fn, ft):
    """Write the sub-list's springs and forces into the full list's arrays (``f`` flat); the
    pairs left out hold +0.0 there already."""
    for a in range(act.idx.shape[0]):
        p = act.idx[a]
        spring[p] = act.spring[a]
        f[2 * p] = act.f[2 * a]
        f[2 * p + 1] = act.f[2 * a + 1]
        fn[p] = act.fn[a]
        ft[p] = act.ft[a]


@nb.njit(cache=True, inline="always")
def motion_bound(d2, h00, h11, ref_lengths, cut):
    """Bound on how much closer two grains within ``cut`` may have come since a reference:
    2 max_i |h (s_i - s_i^ref)| + max_a |L_a / L_a^ref - 1| cut, ``d2`` the max of the squared
    displacements.  The Verlet list is rebuilt when it exceeds the skin, the sub-list made
    anew when it exceeds half the margin."""
    eps = max(abs(h00 / ref_lengths[0] - 1.0), abs(h11 / ref_lengths[1] - 1.0))
    return 2.0 * math.sqrt(d2) + eps * cut


@nb.njit(cache=True)
def needs_refresh(act, d2a, h00, h11, margin, cut):
    """True if ``act`` is unused or its relative-motion bound exceeds half the margin;
    ``d2a`` = max |h (s - s^a)|^2."""
    if act.valid[0] == 0:
        return True
    return motion_bound(d2a, h00, h11, act.ref_lengths, cut) > 0.5 * margin

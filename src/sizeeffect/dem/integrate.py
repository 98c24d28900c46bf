"""Time integration: velocity Verlet for grains, cell dynamics per axis, blow-up detection.

One step n -> n+1 (all inside one numba loop, three parallel passes):

1. cell: for a stress-controlled axis r += dt (sigma_aa - target)/W (stress of step n-1), for
   a strain-rate axis r = -rate; L <- L (1 + r dt);
2. drift: v_half = v + dt F/(2m), s <- s + dt v_half / L (the grains follow the affine
   motion through the reduced coordinates), omega likewise;
3. neighbour list rebuilt if the displacement bound exceeds the skin (:mod:`.neighbors`), and
   on one thread its active sub-list refreshed likewise (:mod:`.active`);
4. pair forces (:func:`.contacts.pair_forces`; on one thread of the active sub-list only);
5. gather: per-particle sums in a fixed order (on one thread the pair kernel scatters them in
   that order instead), v = v_half + dt F/(2m), stress at n+1 — fused with the drift (2.) of
   the next step, whose cell update (1.) only needs the stress at n.

Sums over particles run over fixed chunks, so a run gives the same bits for any thread count,
and a run split by a checkpoint gives the same bits as an unbroken one.
"""

from __future__ import annotations

import math
import time as _time
from collections import namedtuple
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..errors import InputError
from .cell import STRESS, CellControl
from .active import (ACTIVE_MARGIN, MIN_ACTIVE_MARGIN, make_active, motion_bound, needs_refresh,
                     no_active, sync_active)
from .contacts import (BUFFER_STRIDE, CHUNK_BUFFERS, PK_R, PK_RWH, PK_SX, PK_SY, PK_VHX,
                       PK_VHY, PK_VPX, PK_VPY, U, U1, U2, U8, ContactLaw, pair_forces_flat,
                       pair_sqrt_mass)
from .neighbors import build_csr, build_pairs, transfer_springs
from .particles import DemState

#: particles handled per parallel work item (fixed: results independent of the thread count)
PARTICLE_CHUNK = 256
#: default time step as a fraction of sqrt(m_min / k_n) (~ t_c / 44 for the smallest pair,
#: t_c = pi sqrt(m_min / (2 k_n))): the engine's and the preparation's (the time-step study
#: of docs/VALIDATION.md, "dem — time step", moves Phi and Z* of the preparation beyond its
#: bounds at 0.1); the biaxial test uses :data:`.biaxial.TEST_DT_FRACTION`
DT_FRACTION = 0.05
#: default Verlet skin, in D_max
SKIN = 0.1
#: blow-up threshold on the overlap, as a fraction of D_min.  Quasi-static states reach 5 %:
#: the strongest force chain of a 100-grain LC1 sample at q = 3.2 (sigma1 = 4.2 sigma3,
#: K = 1000) carries f = 16.8 sigma3 D_max, i.e. an overlap of 0.050 D_min, rising smoothly
#: with the load (kinetic energy ~1e-5); a numerical blow-up grows past any such limit within
#: a few steps, so the limit sits at twice that.  Quasi-static overlaps scale as sigma/k_n: the
#: margin holds for K = k_n/sigma3 = 1000 (the paper's value) and grows with K; at K ~ 100
#: valid dense states under q ~ 3 would reach it.
OVERLAP_LIMIT = 0.10
#: below this many grains a run uses one thread by default
SMALL_SYSTEM = 2048

OK, BLOWUP_NAN, BLOWUP_OVERLAP, BLOWUP_CELL = 0, 1, 2, 3

# ---- what the compiled loop works on: a few named structures of arrays ----------------------
#: the grains: state arrays, constant per-grain factors and the step's work arrays (``packed``:
#: see :func:`.contacts.pack_particles`; ``omega_half``: half-step angular velocity)
Grains = namedtuple("Grains", ["s", "v", "omega", "force", "torque", "radius", "mass",
                               "inertia", "inv_mass", "inv_inertia", "packed", "omega_half"])
#: the contact list's arrays (:class:`.neighbors.ContactList`) and its active sub-list
#: (:class:`.active.Active`, one thread only); a rebuild returns a new one
Pairs = namedtuple("Pairs", ["i", "j", "shift", "sqrt_mass", "spring", "f", "fn", "ft",
                             "row_start", "j_start", "j_pair", "ref_s", "ref_lengths",
                             "active"])
#: the cell: lengths (Lx, Ly), strain rates, stress of this and the previous step
Cell = namedtuple("Cell", ["lengths", "rate", "stress", "stress_prev"])
#: the cell control per axis (:meth:`.cell.CellControl.arrays`)
Control = namedtuple("Control", ["kind", "value", "mass", "max_rate"])
#: contact law and numerics (floats): k_n, k_t, zeta, mu, dt, skin, overlap limit,
#: ``serial`` (one thread: the chunks run without a parallel launch, the same bits) and the
#: margin of the active sub-list (:mod:`.active`, one thread only; 0: off; the same bits)
Numerics = namedtuple("Numerics", ["kn", "kt", "zeta", "mu", "dt", "skin", "overlap_limit",
                                   "serial", "active_margin"])
#: flat (raveled, C order) views of the 2-D arrays the kernels index: grains' s, v, force,
#: packed (8 a grain) and the pairs' ref_s, shift, f (2 a row); made once per run and after
#: each rebuild (:func:`flat_views`), so each kernel indexes with constant strides
Flat = namedtuple("Flat", ["s", "v", "force", "packed", "ref_s", "shift", "f"])
#: work space of the step, allocated once per :func:`integrate` call (a step allocates
#: nothing): the serial pair kernel's chunk buffers, the per-chunk sums of the gather
#: (chunks of PARTICLE_CHUNK grains, 6 a chunk), its displacement buffer and an empty
#: chunk-bounds array (the full list's chunks, :func:`.contacts.pair_forces_flat`)
Work = namedtuple("Work", ["pair_buf", "acc", "d2", "no_chunks"])


class BlowUpError(InputError):
    """The run became unphysical (NaN, overlap > 10 % of D_min, collapsing cell).

    Subclass of InputError: the likely causes are parameters (time step too large, stiffness
    too low, strain rate or cell mass unsuited), so the CLI reports it on one line.
    """

    def __init__(self, message: str, step: int, cause: str):
        super().__init__(message)
        self.step = step
        self.cause = cause


@dataclass
class RunStats:
    """What one call to :meth:`Simulation.run` did (``refreshes``: of the active sub-list,
    :mod:`.active`)."""

    steps: int
    rebuilds: int
    wall_s: float
    refreshes: int = 0


@nb.njit(cache=True, inline="always")
def _drift_one(i, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh, h00, h11,
               half, dt, ref_s):
    """Half kick and drift of grain i (unsigned; s, v, force, pk, ref_s flat, see
    :data:`Flat`); returns |h (s - s_ref)|^2."""
    i2 = i * U2
    i8 = i * U8
    im = inv_mass[i]
    ax = force[i2] * im
    ay = force[i2 + U1] * im
    hx = v[i2] + half * ax
    hy = v[i2 + U1] + half * ay
    hw = w[i] + half * torque[i] * inv_inertia[i]
    wh[i] = hw
    sx = s[i2] + dt * hx / h00
    sy = s[i2 + U1] + dt * hy / h11
    s[i2] = sx
    s[i2 + U1] = sy
    pk[i8 + U(PK_SX)] = sx
    pk[i8 + U(PK_SY)] = sy
    pk[i8 + U(PK_VHX)] = hx
    pk[i8 + U(PK_VHY)] = hy
    pk[i8 + U(PK_VPX)] = hx + half * ax
    pk[i8 + U(PK_VPY)] = hy + half * ay
    pk[i8 + U(PK_R)] = radius[i]
    pk[i8 + U(PK_RWH)] = radius[i] * hw
    dx = h00 * (sx - ref_s[i2])
    dy = h11 * (sy - ref_s[i2 + U1])
    return dx * dx + dy * dy


@nb.njit(cache=True, inline="always")
def _moved2(i, s, h00, h11, ref_a):
    """|h (s_i - s_a)|^2 (unsigned i; s, ref_a flat): the displacement since the active
    sub-list was made."""
    i2 = i * U2
    ax = h00 * (s[i2] - ref_a[i2])
    ay = h11 * (s[i2 + U1] - ref_a[i2 + U1])
    return ax * ax + ay * ay


@nb.njit(cache=True, inline="always")
def _drift_chunk(c, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh, h00, h11,
                 half, dt, ref_s, ref_a):
    n = w.shape[0]
    m2 = 0.0
    m2a = 0.0
    i = U(c * PARTICLE_CHUNK)
    end = U(min(n, (c + 1) * PARTICLE_CHUNK))
    while i < end:
        d2 = _drift_one(i, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh,
                        h00, h11, half, dt, ref_s)
        d2a = _moved2(i, s, h00, h11, ref_a)
        if d2 > m2:
            m2 = d2
        if d2a > m2a:
            m2a = d2a
        i += U1
    return m2, m2a


@nb.njit(parallel=True, cache=True, error_model="numpy")
def _drift_parallel(nchunk, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh, h00,
                    h11, half, dt, ref_s, ref_a, cmax):
    for c in nb.prange(nchunk):
        cmax[c, 0], cmax[c, 1] = _drift_chunk(c, s, v, w, force, torque, inv_mass, inv_inertia,
                                              radius, pk, wh, h00, h11, half, dt, ref_s, ref_a)


@nb.njit(cache=True, error_model="numpy")
def _drift(g, fl, ref_a, h00, h11, dt, serial):
    """Half kick and drift of every grain; fills the packed array (half-step and predicted
    full-step velocities, see :func:`.contacts.pack_particles`) and ``omega_half``.
    Returns max |h (s - s_ref)|^2 and max |h (s - s_a)|^2 (``ref_a`` flat: the active
    sub-list's reference).  ``fl``: the flat views (:data:`Flat`); ``serial``: no parallel
    launch."""
    n = g.omega.shape[0]
    nchunk = (n + PARTICLE_CHUNK - 1) // PARTICLE_CHUNK
    cmax = np.zeros((max(nchunk, 1), 2))
    half = 0.5 * dt
    if serial:
        for c in range(nchunk):
            cmax[c, 0], cmax[c, 1] = _drift_chunk(
                c, fl.s, fl.v, g.omega, fl.force, g.torque, g.inv_mass, g.inv_inertia,
                g.radius, fl.packed, g.omega_half, h00, h11, half, dt, fl.ref_s, ref_a)
    else:
        _drift_parallel(nchunk, fl.s, fl.v, g.omega, fl.force, g.torque, g.inv_mass,
                        g.inv_inertia, g.radius, fl.packed, g.omega_half, h00, h11, half, dt,
                        fl.ref_s, ref_a, cmax)
    return cmax[:, 0].max(), cmax[:, 1].max()


@nb.njit(cache=True)
def _pack_static(s, v, w, radius, pk, wh):
    """``pk`` (N, 8) for a first force evaluation: all velocities are the current ones."""
    for i in range(s.shape[0]):
        pk[i, PK_SX] = s[i, 0]
        pk[i, PK_SY] = s[i, 1]
        pk[i, PK_VHX] = v[i, 0]
        pk[i, PK_VHY] = v[i, 1]
        pk[i, PK_VPX] = v[i, 0]
        pk[i, PK_VPY] = v[i, 1]
        pk[i, PK_R] = radius[i]
        pk[i, PK_RWH] = radius[i] * w[i]
        wh[i] = w[i]


@nb.njit(cache=True, error_model="numpy")
def _kick_drift(lo, hi, v, w, pk, wh, force, torque, inv_mass, inv_inertia, radius, kick,
                drift, s, h00, h11, dt, half, ref_s, d2_):
    """Second half kick of grains lo..hi-1 from their summed forces and, when ``drift``, the
    next step's half kick and drift (:func:`_drift_one`, |h (s - s_ref)|^2 into ``d2_``).
    No loop-carried sums: LLVM vectorises it (the divisions of the drift 4 at a time)."""
    i = U(lo)
    end = U(hi)
    q = U(0)
    while i < end:
        i2 = i * U2
        im = inv_mass[i]
        v[i2] = pk[i * U8 + U(PK_VHX)] + kick * force[i2] * im
        v[i2 + U1] = pk[i * U8 + U(PK_VHY)] + kick * force[i2 + U1] * im
        w[i] = wh[i] + kick * torque[i] * inv_inertia[i]
        if drift:
            d2_[q] = _drift_one(i, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk,
                                wh, h00, h11, half, dt, ref_s)
        i += U1
        q += U1


@nb.njit(cache=True, inline="always")
def _gather_chunk(c, v, w, pk, wh, force, torque, mass, inv_mass, inv_inertia, radius, kick,
                  pair_f, pair_ft, row_start, nbr_start, nbr_pair, acc, drift, s, h00, h11, dt,
                  half, ref_s, ref_a, d2_, summed):
    """Grains of chunk ``c`` (see :func:`_gather`; v, pk, force, pair_f, s, ref_s, ref_a flat;
    ``d2_``: PARTICLE_CHUNK floats of work space) in three passes: the force and torque sums
    (indexed loads), the kick and drift (:func:`_kick_drift`, vectorised), then the kinetic
    sums, the finiteness check and the largest displacement in grain order.  ``summed``: the
    pair kernel has already summed the forces (and the f_t into ``torque``; see
    :func:`.contacts.pair_forces_flat`), so the first pass only makes the torques."""
    n = w.shape[0]
    lo = c * PARTICLE_CHUNK
    hi = min(n, lo + PARTICLE_CHUNK)
    i = U(lo)
    end = U(hi)
    if summed:
        while i < end:
            torque[i] = -radius[i] * torque[i]
            i += U1
    else:
        while i < end:
            fx = 0.0
            fy = 0.0
            ft = 0.0
            e = U(nbr_start[i])
            e_end = U(nbr_start[i + U1])
            while e < e_end:
                p = U(nbr_pair[e])
                fx += pair_f[p * U2]
                fy += pair_f[p * U2 + U1]
                ft += pair_ft[p]
                e += U1
            p = U(row_start[i])
            p_end = U(row_start[i + U1])
            while p < p_end:
                fx -= pair_f[p * U2]
                fy -= pair_f[p * U2 + U1]
                ft += pair_ft[p]
                p += U1
            force[i * U2] = fx
            force[i * U2 + U1] = fy
            torque[i] = -radius[i] * ft
            i += U1
    _kick_drift(lo, hi, v, w, pk, wh, force, torque, inv_mass, inv_inertia, radius, kick,
                drift, s, h00, h11, dt, half, ref_s, d2_)
    kxx = 0.0
    kxy = 0.0
    kyy = 0.0
    bad = 0.0
    m2 = 0.0
    m2a = 0.0
    i = U(lo)
    q = U(0)
    while i < end:
        i2 = i * U2
        vx = v[i2]
        vy = v[i2 + U1]
        mi = mass[i]
        kxx += mi * vx * vx
        kxy += mi * vx * vy
        kyy += mi * vy * vy
        if not (math.isfinite(force[i2] + force[i2 + U1] + torque[i] + vx + vy)):
            bad = 1.0
        if drift:
            d2 = d2_[q]
            if d2 > m2:
                m2 = d2
            if summed:                         # one thread: the active sub-list's bound
                d2a = _moved2(i, s, h00, h11, ref_a)
                if d2a > m2a:
                    m2a = d2a
        i += U1
        q += U1
    acc[c, 0] = kxx
    acc[c, 1] = kxy
    acc[c, 2] = kyy
    acc[c, 3] = bad
    acc[c, 4] = m2
    acc[c, 5] = m2a


@nb.njit(parallel=True, cache=True, error_model="numpy")
def _gather_parallel(nchunk, v, w, pk, wh, force, torque, mass, inv_mass, inv_inertia, radius,
                     kick, pair_f, pair_ft, row_start, nbr_start, nbr_pair, acc, drift, s, h00,
                     h11, dt, half, ref_s, ref_a):
    for c in nb.prange(nchunk):
        d2_ = np.empty(PARTICLE_CHUNK)
        _gather_chunk(c, v, w, pk, wh, force, torque, mass, inv_mass, inv_inertia, radius,
                      kick, pair_f, pair_ft, row_start, nbr_start, nbr_pair, acc, drift, s, h00,
                      h11, dt, half, ref_s, ref_a, d2_, False)


@nb.njit(cache=True, error_model="numpy")
def _gather(g, fl, pairs, kick, drift, h00, h11, dt, sums, serial, work):
    """Per-particle force/torque sums, second half kick (``kick`` = dt/2), kinetic sums, and
    when ``drift`` the half kick and drift of the next step (cell h00, h11 of that step).

    Each grain sums its pairs in increasing partner order (pairs where it is j, then where it
    is i), so the result does not depend on when the list was built.
    sums[0:3] <- sum m v (x) v (xx, xy, yy); sums[3] <- 1 if a force or velocity is not
    finite; sums[4] <- max |h (s - s_ref)|^2 and, on one thread, sums[5] <- max
    |h (s - s_a)|^2 after the drift (s_a: the active sub-list's reference; 0 otherwise).
    ``fl``: the flat views
    (:data:`Flat`) of ``g`` and ``pairs``; ``serial``: no parallel launch, and the pair
    kernel has summed the forces already (the same operations in the same order).
    """
    n = g.omega.shape[0]
    nchunk = (n + PARTICLE_CHUNK - 1) // PARTICLE_CHUNK
    acc = work.acc
    half = 0.5 * dt
    ref_a = pairs.active.ref_s
    if serial:
        d2_ = work.d2
        for c in range(nchunk):
            _gather_chunk(c, fl.v, g.omega, fl.packed, g.omega_half, fl.force, g.torque, g.mass,
                          g.inv_mass, g.inv_inertia, g.radius, kick, fl.f, pairs.ft,
                          pairs.row_start, pairs.j_start, pairs.j_pair, acc, drift, fl.s, h00,
                          h11, dt, half, fl.ref_s, ref_a, d2_, True)
    else:
        _gather_parallel(nchunk, fl.v, g.omega, fl.packed, g.omega_half, fl.force, g.torque,
                         g.mass, g.inv_mass, g.inv_inertia, g.radius, kick, fl.f, pairs.ft,
                         pairs.row_start, pairs.j_start, pairs.j_pair, acc, drift, fl.s, h00,
                         h11, dt, half, fl.ref_s, ref_a)
    for k in range(6):
        sums[k] = 0.0
    for c in range(nchunk):
        for k in range(3):
            sums[k] += acc[c, k]
        if acc[c, 3] > 0:
            sums[3] = 1.0
        if acc[c, 4] > sums[4]:
            sums[4] = acc[c, 4]
        if acc[c, 5] > sums[5]:
            sums[5] = acc[c, 5]


@nb.njit(cache=True)
def new_work(n):
    """The :data:`Work` space of a step of ``n`` grains."""
    return Work(np.empty(CHUNK_BUFFERS * BUFFER_STRIDE),
                np.zeros((max((n + PARTICLE_CHUNK - 1) // PARTICLE_CHUNK, 1), 6)),
                np.empty(PARTICLE_CHUNK), np.zeros(0, np.int64))


@nb.njit(cache=True)
def flat_views(g, pairs):
    """The :data:`Flat` views of the grains' and the pairs' 2-D arrays (C-contiguous)."""
    return Flat(g.s.reshape(-1), g.v.reshape(-1), g.force.reshape(-1), g.packed.reshape(-1),
                pairs.ref_s.reshape(-1), pairs.shift.reshape(-1), pairs.f.reshape(-1))


@nb.njit(cache=True)
def _set_stress(stress, contact, kinetic, area):
    stress[0, 0] = (contact[0] + kinetic[0]) / area
    stress[0, 1] = (contact[1] + kinetic[1]) / area
    stress[1, 0] = (contact[2] + kinetic[1]) / area
    stress[1, 1] = (contact[3] + kinetic[2]) / area


@nb.njit(cache=True)
def _wrap(s):
    for i in range(s.shape[0]):
        for a in range(2):
            s[i, a] -= math.floor(s[i, a])


@nb.njit(cache=True)
def _rebuild(g, pairs, lengths, skin):
    """Wrap positions, rebuild the list, carry the springs over, reset the reference; the
    new :data:`Pairs` (forces zero until the next evaluation; the active sub-list marked
    unused: sync it first)."""
    n = g.s.shape[0]
    _wrap(g.s)
    ni, nj, nsh = build_pairs(g.s, g.radius, lengths[0], lengths[1], skin)
    new_spring = transfer_springs(pairs.i, pairs.j, pairs.spring, ni, nj, n)
    row_start, j_start, j_pair = build_csr(ni, nj, n)
    pairs.ref_s[:, :] = g.s
    pairs.ref_lengths[0] = lengths[0]
    pairs.ref_lengths[1] = lengths[1]
    npair = ni.shape[0]
    pairs.active.valid[0] = 0
    return Pairs(ni, nj, nsh, pair_sqrt_mass(g.mass, ni, nj), new_spring, np.zeros((npair, 2)),
                 np.zeros(npair), np.zeros(npair), row_start, j_start, j_pair, pairs.ref_s,
                 pairs.ref_lengths, pairs.active)


@nb.njit(cache=True)
def sync_pairs(pairs):
    """The active sub-list's springs and forces into the full list (if it is in use)."""
    act = pairs.active
    if act.valid[0] != 0:
        sync_active(act, pairs.spring, pairs.f.reshape(-1), pairs.fn, pairs.ft)


@nb.njit(cache=True)
def _with_active(pairs, act):
    """``pairs`` with the active sub-list ``act``."""
    return Pairs(pairs.i, pairs.j, pairs.shift, pairs.sqrt_mass, pairs.spring, pairs.f,
                 pairs.fn, pairs.ft, pairs.row_start, pairs.j_start, pairs.j_pair, pairs.ref_s,
                 pairs.ref_lengths, act)


@nb.njit(cache=True)
def _cell_update(hdiag, rate, stress_in, ctrl_kind, ctrl_value, ctrl_mass, ctrl_maxr, dt, cut):
    """Strain rates and lengths of the cell for the next step; False if it collapsed."""
    for a in range(2):
        if ctrl_kind[a] == STRESS:
            rate[a] += dt * (stress_in[a, a] - ctrl_value[a]) / ctrl_mass[a]
            if rate[a] > ctrl_maxr[a]:
                rate[a] = ctrl_maxr[a]
            elif rate[a] < -ctrl_maxr[a]:
                rate[a] = -ctrl_maxr[a]
        else:
            rate[a] = -ctrl_value[a]
        hdiag[a] *= 1.0 + rate[a] * dt
    return (math.isfinite(hdiag[0]) and math.isfinite(hdiag[1]) and hdiag[0] >= 2.0 * cut
            and hdiag[1] >= 2.0 * cut)


@nb.njit(cache=True)
def _forces(g, fl, pairs, cell, num, dt_spring, csum, work):
    """Pair forces of the current packed grains (on one thread, of the active sub-list when
    it is in use); returns the largest overlap."""
    act = pairs.active
    if num.serial and act.valid[0] != 0:
        return pair_forces_flat(fl.packed, cell.lengths[0], cell.lengths[1], cell.rate[0],
                                cell.rate[1], act.i, act.j, act.shift, act.sqrt_mass,
                                act.spring, act.f, act.fn, act.ft, num.kn, num.kt, num.zeta,
                                num.mu, dt_spring, csum, True, fl.force, g.torque,
                                work.pair_buf, act.chunk_start)
    return pair_forces_flat(fl.packed, cell.lengths[0], cell.lengths[1], cell.rate[0],
                            cell.rate[1], pairs.i, pairs.j, fl.shift, pairs.sqrt_mass,
                            pairs.spring, fl.f, pairs.fn, pairs.ft, num.kn, num.kt, num.zeta,
                            num.mu, dt_spring, csum, num.serial, fl.force, g.torque,
                            work.pair_buf, work.no_chunks)


@nb.njit(cache=True)
def integrate(nsteps, do_init, rebuild_now, g, pairs, cell, ctrl, num, info, synced=True):
    """Advance ``nsteps`` steps in place (one call of :meth:`Simulation.run`).

    ``do_init``: evaluate the forces of the current state first; ``rebuild_now``: rebuild the
    list first.  info <- [status, steps done, rebuilds, max overlap, refreshes of the active
    sub-list].  Returns the
    (possibly rebuilt) :data:`Pairs`, its active sub-list kept for the next call.
    ``synced``: the full list's springs and forces are current on return; else the caller
    calls :func:`sync_pairs` before it reads them (a loop of short calls, see
    :func:`.biaxial._test_rows`).
    """
    n = g.s.shape[0]
    dt = num.dt
    skin = num.skin
    hdiag = cell.lengths
    rate = cell.rate
    cut = 2.0 * g.radius.max() + skin
    sums = np.zeros(6)
    csum = np.zeros(4)
    work = new_work(n)
    rebuilds = 0
    refreshes = 0
    status = 0
    done = 0
    omax = 0.0
    d2 = 0.0
    d2a = 0.0
    if not (num.serial and num.active_margin > 0.0):
        sync_pairs(pairs)                      # a sub-list of an earlier call: not used here
        pairs.active.valid[0] = 0
    if rebuild_now:
        sync_pairs(pairs)
        pairs = _rebuild(g, pairs, hdiag, skin)
        rebuilds += 1
    fl = flat_views(g, pairs)
    if do_init:
        sync_pairs(pairs)                           # a first evaluation: the whole list
        pairs.active.valid[0] = 0
        _pack_static(g.s, g.v, g.omega, g.radius, g.packed, g.omega_half)
        omax = _forces(g, fl, pairs, cell, num, 0.0, csum, work)
        _gather(g, fl, pairs, 0.0, False, hdiag[0], hdiag[1], dt, sums, num.serial, work)
        _set_stress(cell.stress, csum, sums, hdiag[0] * hdiag[1])
        cell.stress_prev[:, :] = cell.stress
        if sums[3] > 0:
            status = 1
    if status == 0 and nsteps > 0:
        # cell and drift of the first step (later ones are fused with the gather)
        if not _cell_update(hdiag, rate, cell.stress_prev, ctrl.kind, ctrl.value, ctrl.mass,
                            ctrl.max_rate, dt, cut):
            status = 3
        else:
            d2, d2a = _drift(g, fl, pairs.active.ref_s, hdiag[0], hdiag[1], dt, num.serial)
    pk = g.packed
    pk_flat = fl.packed
    for step in range(nsteps):
        if status != 0:
            break
        if not math.isfinite(d2):
            status = 1
            break
        # neighbour list
        if motion_bound(d2, hdiag[0], hdiag[1], pairs.ref_lengths, cut) > skin:
            sync_pairs(pairs)
            pairs = _rebuild(g, pairs, hdiag, skin)
            fl = flat_views(g, pairs)
            for i in range(n):                 # positions were wrapped
                pk[i, PK_SX] = g.s[i, 0]
                pk[i, PK_SY] = g.s[i, 1]
            rebuilds += 1
        # its active sub-list (one thread)
        if num.serial and num.active_margin > 0.0 and needs_refresh(
                pairs.active, d2a, hdiag[0], hdiag[1], num.active_margin, cut):
            sync_pairs(pairs)
            pairs = _with_active(pairs, make_active(
                pk_flat, fl.s, hdiag[0], hdiag[1], pairs.i, pairs.j, fl.shift, pairs.sqrt_mass,
                pairs.spring, fl.f, pairs.fn, pairs.ft, num.active_margin, cut))
            refreshes += 1
        # pair forces
        hx = hdiag[0]
        hy = hdiag[1]
        omax = _forces(g, fl, pairs, cell, num, dt, csum, work)
        # cell of the next step (from the stress of this step's start), then gather + drift
        more = step + 1 < nsteps
        if more:
            if not _cell_update(hdiag, rate, cell.stress, ctrl.kind, ctrl.value, ctrl.mass,
                                ctrl.max_rate, dt, cut):
                status = 3
                more = False
        cell.stress_prev[:, :] = cell.stress
        _gather(g, fl, pairs, 0.5 * dt, more, hdiag[0], hdiag[1], dt, sums, num.serial, work)
        d2 = sums[4]
        d2a = sums[5]
        _set_stress(cell.stress, csum, sums, hx * hy)
        done += 1
        if status == 3:
            break
        if sums[3] > 0:
            status = 1
        elif omax > num.overlap_limit:
            status = 2
    if synced:
        sync_pairs(pairs)
    info[0] = status
    info[1] = done
    info[2] = rebuilds
    info[3] = omax
    info[4] = refreshes
    return pairs


class _Threads:
    def __init__(self, n):
        self.n = n

    def __enter__(self):
        self.previous = nb.get_num_threads()
        nb.set_num_threads(self.n)

    def __exit__(self, *exc):
        nb.set_num_threads(self.previous)


def default_dt(state: DemState, law: ContactLaw, fraction: float = DT_FRACTION) -> float:
    """``fraction * sqrt(m_min / k_n)`` (time units D_max sqrt(rho/sigma3))."""
    return float(fraction * math.sqrt(state.mass.min() / law.k_n))


class Simulation:
    """A :class:`DemState` with its contact law, cell control, time step and skin.

    ``law`` and ``control`` may be replaced between runs (e.g. mu = 0 during preparation,
    then mu = 1; stress control, then the biaxial test).  ``dt`` defaults to
    ``DT_FRACTION * sqrt(m_min/k_n)``.  :meth:`run` advances in place.  ``backend``:
    "cpu" (default) or "cuda" (:mod:`.gpu`: the same step on an NVIDIA GPU, numba-cuda).
    """

    def __init__(self, state: DemState, law: ContactLaw | None = None,
                 control: CellControl | None = None, dt: float | None = None,
                 skin: float = SKIN, threads: int | None = None, backend: str = "cpu"):
        self.backend = backend
        #: threads per block of the cuda backend (the bits depend on it; None: 128 on a
        #: device, 8 in numba-cuda's simulator)
        self.gpu_threads = None
        if not isinstance(state, DemState):
            raise InputError("Simulation: state must be a DemState")
        self.state = state
        self._law = law if law is not None else ContactLaw()
        self.control = control if control is not None else CellControl()
        if not isinstance(self._law, ContactLaw):
            raise InputError("Simulation: law must be a ContactLaw")
        if not isinstance(self.control, CellControl):
            raise InputError("Simulation: control must be a CellControl")
        self.dt = default_dt(state, self._law) if dt is None else float(dt)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise InputError(f"Simulation: dt must be > 0, got {dt!r}")
        if not (math.isfinite(skin) and skin > 0):
            raise InputError(f"Simulation: skin must be > 0, got {skin!r}")
        self.skin = float(skin)
        self.active_margin = ACTIVE_MARGIN
        if threads is not None and not (isinstance(threads, int) and threads >= 1):
            raise InputError(f"Simulation: threads must be a positive integer, got {threads!r}")
        self.threads = threads

    def copy(self) -> "Simulation":
        """An independent branch: the state copied (springs and neighbour list included), the
        same law, control, time step, skin and threads (e.g. LC1 and LC2 from one HC sample)."""
        sim = Simulation(self.state.copy(), self._law, self.control, dt=self.dt,
                         skin=self.skin, threads=self.threads, backend=self.backend)
        sim.gpu_threads = self.gpu_threads
        sim.active_margin = self.active_margin
        return sim

    def _thread_count(self) -> int:
        """Threads used by :meth:`run`: ``threads``, else 1 below SMALL_SYSTEM grains (the
        parallel overhead does not pay there), else numba's default.  Results do not depend
        on it."""
        if self.threads is not None:
            return min(self.threads, nb.config.NUMBA_NUM_THREADS)
        if self.state.n < SMALL_SYSTEM:
            return 1
        return nb.config.NUMBA_NUM_THREADS

    @property
    def backend(self) -> str:
        """"cpu" or "cuda" (numba-cuda and a device, or its simulator, needed: checked when
        set); may be changed between runs (the state stays on the host between them)."""
        return self._backend

    @backend.setter
    def backend(self, name: str):
        if name not in ("cpu", "cuda"):
            raise InputError(f"Simulation: backend must be 'cpu' or 'cuda', got {name!r}")
        if name == "cuda":
            from .gpu import require
            require()
        self._backend = name

    @property
    def active_margin(self) -> float:
        """Gap (D_max) beyond which the one-thread pair kernel leaves a pair out until the
        grains have moved (:mod:`.active`); 0: evaluate every pair.  The same bits either
        way: only a speed choice."""
        return self._active_margin

    @active_margin.setter
    def active_margin(self, value: float):
        if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(value) and (value == 0 or value >= MIN_ACTIVE_MARGIN)):
            raise InputError(f"Simulation: active_margin must be 0 (off) or a number >= "
                             f"{MIN_ACTIVE_MARGIN:g} (D_max), got {value!r}")
        self._active_margin = float(value)

    @property
    def law(self) -> ContactLaw:
        return self._law

    @law.setter
    def law(self, new: ContactLaw):
        if not isinstance(new, ContactLaw):
            raise InputError("Simulation.law must be a ContactLaw")
        self._law = new
        self.state.forces_valid = False

    def evaluate(self):
        """Make sure the neighbour list and the forces/stress of the current step exist."""
        if not (self.state.forces_valid and self.state.contacts.valid):
            self.run(0)

    def check_runnable(self) -> None:
        """InputError unless the cell can be advanced (diagonal, large enough)."""
        st = self.state
        h = st.h
        if h[0, 1] != 0.0 or h[1, 0] != 0.0:
            raise InputError("run: only diagonal cells are implemented")
        cut = 2.0 * st.radius.max() + self.skin
        if h[0, 0] < 2 * cut or h[1, 1] < 2 * cut:
            raise InputError(f"run: cell {h[0, 0]:.4g} x {h[1, 1]:.4g} too small for the "
                             f"neighbour search (each side must be >= 2 (D_max + skin) = "
                             f"{2 * cut:.4g})")

    def kernel_view(self):
        """(Grains, Pairs, Cell, Control, Numerics, do_init, rebuild_now) of the current
        state for the compiled loop (:func:`integrate`); :meth:`absorb` writes its result
        back.  The arrays are the state's own (updated in place), except the cell lengths."""
        st = self.state
        c = st.contacts
        if c.shift.dtype != np.float64:
            c.shift = c.shift.astype(np.float64)
        if c.sqrt_mass.shape[0] != c.i.shape[0]:
            c.valid = False
        g = Grains(st.s, st.v, st.omega, st.force, st.torque, st.radius, st.mass, st.inertia,
                   1.0 / st.mass, 1.0 / st.inertia, np.empty((st.n, 8)), np.empty(st.n))
        pairs = Pairs(c.i, c.j, c.shift, c.sqrt_mass, c.spring, c.f, c.fn, c.ft, c.row_start,
                      c.j_start, c.j_pair, c.ref_s, np.array([c.ref_h[0, 0], c.ref_h[1, 1]]),
                      no_active(st.n))
        cell = Cell(np.array([st.h[0, 0], st.h[1, 1]]), st.rate, st.stress, st.stress_prev)
        law = self._law
        num = Numerics(float(law.k_n), law.kt, float(law.zeta), float(law.mu), self.dt,
                       self.skin, OVERLAP_LIMIT * 2.0 * st.radius.min(),
                       self._thread_count() == 1, self.active_margin)
        return g, pairs, cell, Control(*self.control.arrays()), num, not st.forces_valid, \
            not c.valid

    def absorb(self, pairs, cell, done: int) -> None:
        """Write the compiled loop's pairs and cell back into the state, count ``done``
        steps (time += done dt, as one run of that many steps)."""
        st = self.state
        c = st.contacts
        (c.i, c.j, c.shift, c.sqrt_mass, c.spring, c.f, c.fn, c.ft, c.row_start, c.j_start,
         c.j_pair, c.ref_s) = pairs[:12]
        c.ref_h = np.diag(pairs.ref_lengths)
        c.valid = True
        st.h = np.diag(cell.lengths)
        st.step += done
        st.time += done * self.dt

    def threads_set(self):
        """Context: numba's thread count set to :meth:`_thread_count` while inside."""
        return _Threads(self._thread_count())

    def run(self, nsteps: int) -> RunStats:
        """Advance ``nsteps`` time steps in place; raise :class:`BlowUpError` on blow-up."""
        nsteps = int(nsteps)
        if nsteps < 0:
            raise InputError(f"run: nsteps must be >= 0, got {nsteps}")
        self.check_runnable()
        if self.backend == "cuda":
            from .gpu.runner import run_simulation
            return run_simulation(self, nsteps)
        g, pairs, cell, ctrl, num, do_init, rebuild_now = self.kernel_view()
        info = np.zeros(5)
        t0 = _time.perf_counter()
        with self.threads_set():
            pairs = integrate(nsteps, do_init, rebuild_now, g, pairs, cell, ctrl, num, info)
        wall = _time.perf_counter() - t0
        done = int(info[1])
        self.absorb(pairs, cell, done)
        self.finish(int(info[0]), info[3])
        return RunStats(steps=done, rebuilds=int(info[2]), wall_s=wall,
                        refreshes=int(info[4]))

    def finish(self, status: int, omax: float) -> None:
        """Mark the forces valid after a compiled run, or raise its blow-up."""
        if status != OK:
            self.state.forces_valid = False
            self._raise(status, self.state.step, omax)
        self.state.forces_valid = True

    def _raise(self, status: int, step: int, omax: float):
        dmin = 2.0 * self.state.radius.min()
        if status == BLOWUP_NAN:
            cause = "nan"
            msg = (f"DEM blow-up at step {step}: non-finite force or velocity; likely cause: "
                   f"time step too large (dt = {self.dt:.3g}) or stiffness too low")
        elif status == BLOWUP_OVERLAP:
            cause = "overlap"
            msg = (f"DEM blow-up at step {step}: overlap {omax:.3g} > {OVERLAP_LIMIT:.0%} of "
                   f"D_min ({dmin:.3g}); likely cause: stiffness too low for the load "
                   f"(k_n = {self._law.k_n:g}) or time step too large (dt = {self.dt:.3g})")
        else:
            cause = "cell"
            lx, ly = self.state.lengths
            msg = (f"DEM blow-up at step {step}: collapsing cell ({lx:.4g} x {ly:.4g}, smaller "
                   f"than 2 (D_max + skin) or not finite); likely cause: target stress too high "
                   f"for the stiffness, cell mass too small or time step too large")
        raise BlowUpError(msg, step, cause)

"""The step of one large sample on the whole device: a kernel per phase (numba-cuda).

One thread block a sample (:mod:`.kernels`) keeps a sample on one streaming multiprocessor;
above :data:`.runner.MULTI_BLOCK_N` grains a lone sample is advanced instead by a sequence of
launches per step, each over the whole grid (one thread a grain), with no host round trip:
the host queues every step's launches and reads the status only at the end of a chunk.

Per step, in the CPU engine's order (:func:`..integrate.integrate`), eleven launches:
``_pre`` (one thread: non-finite check, rebuild decision: displacement bound against the
skin), the rebuild (five kernels that return at once unless it is due: zero the cell
counts, wrap and count grains per cell with integer atomics, a block prefix scan of the
counts, fill the cells, rows and spring merge per grain), ``_forces`` (pair law and gather per grain, :func:`.phases.grain_forces`, and each
block's tree reduction of its grains' sums into one row of ``part``), ``_reduce`` (one block
sums the rows of ``part`` in a fixed order), ``_post`` (one thread: cell control, stress,
blow-up checks, the biaxial test's stress sample), ``_drift`` (per grain, each block's
largest displacement into ``part``) and ``_reduce`` again for the displacement bound.  Sums
are reduced in an order fixed by N and the block size, never with floating-point atomics:
a run gives the same bits every time (not those of the one-block kernel, whose sums are
grouped differently; both agree with the CPU engine to round-off).

The control array ``ctl`` (float64) carries the step's scalars between launches.
"""

from __future__ import annotations

import math
from functools import lru_cache

from numba import config, cuda, float64, int64

from .phases import tree_reduce
from .phases import (BLOWUP_CELL, BLOWUP_NAN, BLOWUP_OVERLAP, GRID_OVERFLOW, NRED, NSUM,
                     NUM_CUT, NUM_DT, NUM_KN, NUM_KT, NUM_MU, NUM_OLIM, NUM_SKIN, NUM_TZK,
                     ROW_OVERFLOW, cell_update, grain_drift, grain_forces, grain_rows,
                     grid_shape, set_stress)

#: slots of the control array: status, displacement bound d2, "more" (the next step's
#: drift is due), rebuild due, steps done, rebuilds, max overlap, grid ncx, ncy, brute
C_STATUS, C_D2, C_MORE, C_REBUILD, C_DONE, C_REBUILDS, C_OMAX, C_NCX, C_NCY, C_BRUTE = range(10)
N_CTL = 10
#: threads of the one-block kernels (prefix scan, reductions; the sums' order, so the bits,
#: depend on it): 256 on a device, 8 in the simulator (each thread a Python thread)
SCAN_THREADS = 8 if config.ENABLE_CUDASIM else 256


@cuda.jit
def _start(ctl):
    """Start of a launch: status and counters zero."""
    for k in range(N_CTL):
        if k != C_D2:
            ctl[k] = 0.0


@cuda.jit
def _pre(ctl, lengths, ref_len, num, cap, forced, area_len):
    """One thread: the start of a step (``forced``: a rebuild asked for, no step); area_len
    <- the cell lengths of the step's forces (its stress)."""
    if ctl[C_STATUS] != 0.0:
        return
    ctl[C_REBUILD] = 0.0
    skin = num[0, NUM_SKIN]
    cut = num[0, NUM_CUT]
    h0 = lengths[0, 0]
    h1 = lengths[0, 1]
    area_len[0] = h0
    area_len[1] = h1
    if forced:
        due = True
    else:
        d2 = ctl[C_D2]
        if not math.isfinite(d2):
            ctl[C_STATUS] = BLOWUP_NAN
            return
        eps = max(abs(h0 / ref_len[0, 0] - 1.0), abs(h1 / ref_len[0, 1] - 1.0))
        due = 2.0 * math.sqrt(d2) + eps * cut > skin
    if due:
        ncx, ncy, brute = grid_shape(h0, h1, cut)
        if ncx * ncy + 1 > cap:
            ctl[C_STATUS] = GRID_OVERFLOW
            return
        ctl[C_REBUILD] = 1.0
        ctl[C_NCX] = ncx
        ctl[C_NCY] = ncy
        ctl[C_BRUTE] = 1.0 if brute else 0.0
        ctl[C_REBUILDS] += 1.0


@cuda.jit
def _zero_cells(ctl, cstart):
    if ctl[C_REBUILD] == 0.0 or ctl[C_STATUS] != 0.0:
        return
    nc = int(ctl[C_NCX]) * int(ctl[C_NCY])
    for c in range(cuda.grid(1), nc + 1, cuda.gridsize(1)):
        cstart[0, c] = 0


@cuda.jit
def _count(ctl, n, s, cstart, cell_of):
    """Wrap the positions into [0, 1), count the grains of each cell (integer atomics)."""
    if ctl[C_REBUILD] == 0.0 or ctl[C_STATUS] != 0.0:
        return
    ncx = int(ctl[C_NCX])
    ncy = int(ctl[C_NCY])
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        for a in range(2):
            s[0, i, a] -= math.floor(s[0, i, a])
        cx = min(int(s[0, i, 0] * ncx), ncx - 1)
        cy = min(int(s[0, i, 1] * ncy), ncy - 1)
        c = cy * ncx + cx
        cell_of[0, i] = c
        cuda.atomic.add(cstart, (0, c + 1), 1)


@cuda.jit
def _scan(ctl, cstart, cfill):
    """One block of SCAN_THREADS: cstart[0..nc] <- its inclusive prefix sums (cell starts),
    cfill <- the starts; each thread scans a chunk, thread 0 the chunk totals."""
    if ctl[C_REBUILD] == 0.0 or ctl[C_STATUS] != 0.0:
        return
    tot = cuda.shared.array(SCAN_THREADS, int64)
    t = cuda.threadIdx.x
    nc = int(ctl[C_NCX]) * int(ctl[C_NCY])
    chunk = (nc + SCAN_THREADS) // SCAN_THREADS
    lo = t * chunk
    hi = min(lo + chunk, nc + 1)
    run = 0
    for c in range(lo, hi):
        run += cstart[0, c]
        cstart[0, c] = run
    tot[t] = run
    cuda.syncthreads()
    if t == 0:
        off = 0
        for k in range(SCAN_THREADS):
            here = tot[k]
            tot[k] = off
            off += here
    cuda.syncthreads()
    off = tot[t]
    for c in range(lo, hi):
        cstart[0, c] += off
        if c < nc:
            cfill[0, c] = cstart[0, c]


@cuda.jit
def _fill(ctl, n, cfill, members, cell_of):
    if ctl[C_REBUILD] == 0.0 or ctl[C_STATUS] != 0.0:
        return
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        k = cuda.atomic.add(cfill, (0, cell_of[0, i]), 1)
        members[0, k] = i


@cuda.jit
def _rows(ctl, n, s, radius, nbr, nsh, ncnt, spring, nbr_old, spring_old, cstart, members,
          cell_of, lengths, ref_len, ref_s, pk, num):
    """Rows and springs of every grain; the reference cell; packed positions (wrapped)."""
    if ctl[C_REBUILD] == 0.0 or ctl[C_STATUS] != 0.0:
        return
    ncx = int(ctl[C_NCX])
    ncy = int(ctl[C_NCY])
    brute = ctl[C_BRUTE] != 0.0
    h0 = lengths[0, 0]
    h1 = lengths[0, 1]
    skin = num[0, NUM_SKIN]
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if grain_rows(0, i, n, s, radius, nbr, nsh, ncnt, spring, nbr_old, spring_old, cstart,
                      members, cell_of, ncx, ncy, brute, h0, h1, skin, ref_s):
            ctl[C_STATUS] = ROW_OVERFLOW
        pk[0, i, 0] = s[0, i, 0]
        pk[0, i, 1] = s[0, i, 1]
    if cuda.grid(1) == 0:
        ref_len[0, 0] = h0
        ref_len[0, 1] = h1


@cuda.jit
def _pack(ctl, n, s, v, w, radius, pk, wh):
    """The packed state of a step start without a drift (the first force evaluation)."""
    if ctl[C_STATUS] != 0.0:
        return
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        pk[0, i, 0] = s[0, i, 0]
        pk[0, i, 1] = s[0, i, 1]
        pk[0, i, 2] = v[0, i, 0]
        pk[0, i, 3] = v[0, i, 1]
        pk[0, i, 4] = v[0, i, 0]
        pk[0, i, 5] = v[0, i, 1]
        pk[0, i, 6] = radius[0, i]
        pk[0, i, 7] = radius[0, i] * w[0, i]
        wh[0, i] = w[0, i]


@lru_cache(maxsize=None)
def make_grain_kernels(tpb: int):
    """(forces, drift) kernels for blocks of ``tpb`` threads (a power of two): one grain a
    thread, each block's sums tree-reduced into part[blockIdx]."""
    if tpb < 1 or tpb & (tpb - 1):
        raise ValueError(f"threads per block must be a power of two, got {tpb}")
    # the pair law holds ~250 registers a thread (ptxas, sm_90, the one-block kernel's)
    opts = {} if config.ENABLE_CUDASIM else {"max_registers": min(255, 65536 // tpb - 8)}

    @cuda.jit(**opts)
    def forces(ctl, n, pk, wh, lengths, rate, nbr, nsh, ncnt, spring, pf, mass, radius,
               inv_mass, inv_inertia, force, torque, v, w, num, dt_spring, kick, part):
        if ctl[C_STATUS] != 0.0:
            return
        red = cuda.shared.array((tpb, NRED), float64)
        t = cuda.threadIdx.x
        i = cuda.grid(1)
        for k in range(NRED):
            red[t, k] = 0.0
        if i < n:
            kt = num[0, NUM_KT]
            grain_forces(0, i, pk, wh, lengths[0, 0], lengths[0, 1], rate[0, 0], rate[0, 1],
                         num[0, NUM_KN], kt, num[0, NUM_TZK], num[0, NUM_MU], 1.0 / kt, nbr,
                         nsh, ncnt, spring, pf, mass, radius, inv_mass, inv_inertia, force,
                         torque, v, w, dt_spring, kick, red[t])
        tree_reduce(red, t, tpb)
        if t == 0:
            for k in range(NRED):
                part[cuda.blockIdx.x, k] = red[0, k]

    @cuda.jit
    def drift(ctl, n, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh, ref_s,
              lengths, num, part):
        if ctl[C_MORE] == 0.0:                   # the step's drift is not due
            return
        red = cuda.shared.array((tpb, NRED), float64)
        t = cuda.threadIdx.x
        i = cuda.grid(1)
        for k in range(NRED):
            red[t, k] = 0.0
        if i < n:
            dt = num[0, NUM_DT]
            red[t, 9] = grain_drift(0, i, s, v, w, force, torque, inv_mass, inv_inertia,
                                    radius, pk, wh, ref_s, lengths[0, 0], lengths[0, 1],
                                    0.5 * dt, dt)
        tree_reduce(red, t, tpb)
        if t == 0:
            for k in range(NRED):
                part[cuda.blockIdx.x, k] = red[0, k]

    return forces, drift


@cuda.jit
def _reduce(ctl, part, nparts, tot, gate):
    """One block of SCAN_THREADS: tot[k] <- the rows of ``part`` reduced in a fixed order
    (thread t takes rows t, t + SCAN_THREADS, ..., then a tree).  ``gate``: 0 always, 1 only
    when the drift ran (the displacement bound), then tot[9] -> ctl[C_D2]."""
    if gate == 1 and ctl[C_MORE] == 0.0:
        return
    if gate == 0 and ctl[C_STATUS] != 0.0:
        return
    red = cuda.shared.array((SCAN_THREADS, NRED), float64)
    t = cuda.threadIdx.x
    for k in range(NRED):
        red[t, k] = 0.0
    for r in range(t, nparts, SCAN_THREADS):
        for k in range(NRED):
            c = part[r, k]
            if k < NSUM:
                red[t, k] += c
            elif c > red[t, k]:
                red[t, k] = c
    tree_reduce(red, t, SCAN_THREADS)
    if t == 0:
        for k in range(NRED):
            tot[k] = red[0, k]
        if gate == 1:
            ctl[C_D2] = red[0, 9]


@cuda.jit
def _init_post(ctl, tot, lengths, stress, stress_prev):
    """One thread, after the first force evaluation: stress of the state, its copy as the
    previous step's, the non-finite check."""
    if ctl[C_STATUS] != 0.0:
        return
    ctl[C_OMAX] = tot[8]
    set_stress(0, stress, tot, lengths[0, 0] * lengths[0, 1])
    for x in range(2):
        for y in range(2):
            stress_prev[0, x, y] = stress[0, x, y]
    if tot[7] > 0:
        ctl[C_STATUS] = BLOWUP_NAN


@cuda.jit
def _first(ctl, lengths, rate, stress_prev, ckind, cvalue, cmass, cmaxr, num):
    """One thread: the cell of the first step of a launch (from the previous stress)."""
    ctl[C_MORE] = 0.0
    if ctl[C_STATUS] != 0.0:
        return
    if not cell_update(0, lengths, rate, stress_prev, ckind, cvalue, cmass, cmaxr,
                       num[0, NUM_DT], num[0, NUM_CUT]):
        ctl[C_STATUS] = BLOWUP_CELL
        return
    ctl[C_MORE] = 1.0


@cuda.jit
def _post(ctl, tot, step, nsteps, area_len, lengths, rate, stress, stress_prev, ckind, cvalue,
          cmass, cmaxr, num, every, acc):
    """One thread, after a step's forces: the next step's cell (from this step's starting
    stress), the stress, the blow-up checks, the test's stress sample; area_len holds the
    cell lengths the forces used."""
    if ctl[C_STATUS] != 0.0:
        ctl[C_MORE] = 0.0
        return
    ctl[C_OMAX] = tot[8]
    more = step + 1 < nsteps
    if more:
        if not cell_update(0, lengths, rate, stress, ckind, cvalue, cmass, cmaxr,
                           num[0, NUM_DT], num[0, NUM_CUT]):
            ctl[C_STATUS] = BLOWUP_CELL
            more = False
    for x in range(2):
        for y in range(2):
            stress_prev[0, x, y] = stress[0, x, y]
    set_stress(0, stress, tot, area_len[0] * area_len[1])
    ctl[C_MORE] = 1.0 if more else 0.0
    if ctl[C_STATUS] == 0.0:
        if tot[7] > 0:
            ctl[C_STATUS] = BLOWUP_NAN
        elif tot[8] > num[0, NUM_OLIM]:
            ctl[C_STATUS] = BLOWUP_OVERLAP
    if ctl[C_STATUS] == 0.0 and every[0] > 0 and (step + 1) % every[0] == 0:
        acc[0, 0] += stress[0, 0, 0]
        acc[0, 1] += stress[0, 1, 1]
        acc[0, 2] += 1.0
    ctl[C_DONE] += 1.0


@cuda.jit
def _info(ctl, info):
    info[0, 0] = ctl[C_STATUS]
    info[0, 1] = ctl[C_DONE]
    info[0, 2] = ctl[C_REBUILDS]
    info[0, 3] = ctl[C_OMAX]


def advance(d: dict, n: int, tpb: int, dt: float, nsteps: int, do_init: bool,
            rebuild_now: bool):
    """Queue the launches of ``nsteps`` steps (time step ``dt``) of the one sample in the
    device arrays ``d`` (those of :class:`.runner.DeviceBatch` plus ctl, part, tot,
    area_len) and write its info (status, steps done, rebuilds, max overlap) into
    d["info"]; asynchronous until the host reads it."""
    forces, drift = make_grain_kernels(tpb)
    blocks = (n + tpb - 1) // tpb
    ctl, part, tot = d["ctl"], d["part"], d["tot"]
    cap = d["cstart"].shape[1]
    g = (blocks, tpb)

    def rebuild(forced):
        _pre[1, 1](ctl, d["lengths"], d["ref_len"], d["num"], cap, forced, d["area_len"])
        _zero_cells[g](ctl, d["cstart"])
        _count[g](ctl, n, d["s"], d["cstart"], d["cell_of"])
        _scan[1, SCAN_THREADS](ctl, d["cstart"], d["cfill"])
        _fill[g](ctl, n, d["cfill"], d["members"], d["cell_of"])
        _rows[g](ctl, n, d["s"], d["radius"], d["nbr"], d["nsh"], d["ncnt"], d["spring"],
                 d["nbr_old"], d["spring_old"], d["cstart"], d["members"], d["cell_of"],
                 d["lengths"], d["ref_len"], d["ref_s"], d["pk"], d["num"])

    def evaluate(dt_spring, kick):
        forces[g](ctl, n, d["pk"], d["wh"], d["lengths"], d["rate"], d["nbr"], d["nsh"],
                  d["ncnt"], d["spring"], d["pf"], d["mass"], d["radius"], d["inv_mass"],
                  d["inv_inertia"], d["force"], d["torque"], d["v"], d["w"], d["num"],
                  dt_spring, kick, part)
        _reduce[1, SCAN_THREADS](ctl, part, blocks, tot, 0)

    def move():
        drift[g](ctl, n, d["s"], d["v"], d["w"], d["force"], d["torque"], d["inv_mass"],
                 d["inv_inertia"], d["radius"], d["pk"], d["wh"], d["ref_s"], d["lengths"],
                 d["num"], part)
        _reduce[1, SCAN_THREADS](ctl, part, blocks, tot, 1)

    _start[1, 1](ctl)
    if rebuild_now:
        rebuild(True)
    if do_init:
        _pack[g](ctl, n, d["s"], d["v"], d["w"], d["radius"], d["pk"], d["wh"])
        evaluate(0.0, 0.0)
        _init_post[1, 1](ctl, tot, d["lengths"], d["stress"], d["stress_prev"])
    if nsteps > 0:
        _first[1, 1](ctl, d["lengths"], d["rate"], d["stress_prev"], d["ckind"], d["cvalue"],
                     d["cmass"], d["cmaxr"], d["num"])
        move()
    for step in range(nsteps):
        rebuild(False)
        evaluate(dt, 0.5 * dt)
        _post[1, 1](ctl, tot, step, nsteps, d["area_len"], d["lengths"], d["rate"],
                    d["stress"], d["stress_prev"], d["ckind"], d["cvalue"], d["cmass"],
                    d["cmaxr"], d["num"], d["every"], d["acc"])
        move()
    _info[1, 1](ctl, d["info"])

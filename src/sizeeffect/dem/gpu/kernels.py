"""CUDA kernels of the DEM step (numba-cuda): one thread block advances one sample.

A launch of :func:`step_kernel` with B blocks advances B independent samples (padded to the
largest N) by its own number of steps with no host round trip: the neighbour search, the spring
transfer, the pair law, the gather, the integration, the cell control and the blow-up checks
all run inside the block, phases separated by ``syncthreads``.  The step is the CPU engine's
(:func:`..integrate.integrate`), in the same order, with the same arithmetic per pair.

Neighbour rows are per particle and *full* (each pair appears in the rows of both grains),
sorted by partner index, ``M`` slots wide.  A pair is always evaluated in its canonical
orientation a = min(i, j), b = max(i, j), so both rows compute the same bits and keep the
same copy of the tangential spring: a grain's force is summed by its own thread over its
partners in increasing order (partners below it as "j", above it as "i": the CPU's order),
with no floating-point atomics.  Block sums (stress, kinetic tensor) are tree reductions in a
fixed order, so a run gives the same bits every time for a given block size.  The only
atomics are integer ones, in the counting sort of grains into cells, whose order within a
cell does not matter (rows are sorted).
"""

from __future__ import annotations

import math
from functools import lru_cache

from numba import config, cuda, float64

from .phases import tree_reduce
from .phases import (BLOWUP_CELL, BLOWUP_NAN, BLOWUP_OVERLAP, GRID_OVERFLOW, N_NUM,  # noqa: F401
                     NRED, NSUM, NUM_CUT, NUM_DT, NUM_KN, NUM_KT, NUM_MU, NUM_OLIM, NUM_SKIN,
                     NUM_TZK, OK, ROW_OVERFLOW, cell_update, grain_drift, grain_forces,
                     grain_rows, grid_shape, set_stress)


@lru_cache(maxsize=None)
def make_step_kernel(tpb: int):
    """The step kernel for blocks of ``tpb`` threads (a power of two)."""
    if tpb < 1 or tpb & (tpb - 1):
        raise ValueError(f"threads per block must be a power of two, got {tpb}")

    @cuda.jit(device=True)
    def reduce(red, t):
        """Tree reduction of red[:, k] into red[0, k] (sums, then maxima); fixed order."""
        tree_reduce(red, t, tpb)

    @cuda.jit(device=True)
    def rebuild(b, t, n, s, ref_s, lengths, ref_len, radius, nbr, nsh, ncnt, spring,
                nbr_old, spring_old, cstart, cfill, members, cell_of, skin, cut, flags):
        """Wrap, cell lists (counting sort), full sorted rows, springs carried by a merge."""
        h0 = lengths[b, 0]
        h1 = lengths[b, 1]
        ncx, ncy, brute = grid_shape(h0, h1, cut)
        nc = ncx * ncy
        if nc + 1 > cstart.shape[1]:
            if t == 0:
                flags[0] = GRID_OVERFLOW
            cuda.syncthreads()
            return
        for i in range(t, n, tpb):
            for a in range(2):
                s[b, i, a] -= math.floor(s[b, i, a])
        for c in range(t, nc + 1, tpb):
            cstart[b, c] = 0
        cuda.syncthreads()
        for i in range(t, n, tpb):
            cx = min(int(s[b, i, 0] * ncx), ncx - 1)
            cy = min(int(s[b, i, 1] * ncy), ncy - 1)
            c = cy * ncx + cx
            cell_of[b, i] = c
            cuda.atomic.add(cstart, (b, c + 1), 1)
        cuda.syncthreads()
        if t == 0:
            for c in range(nc):
                cstart[b, c + 1] += cstart[b, c]
            for c in range(nc):
                cfill[b, c] = cstart[b, c]
        cuda.syncthreads()
        for i in range(t, n, tpb):
            k = cuda.atomic.add(cfill, (b, cell_of[b, i]), 1)
            members[b, k] = i
        cuda.syncthreads()
        for i in range(t, n, tpb):
            if grain_rows(b, i, n, s, radius, nbr, nsh, ncnt, spring, nbr_old, spring_old,
                          cstart, members, cell_of, ncx, ncy, brute, h0, h1, skin, ref_s):
                flags[0] = ROW_OVERFLOW
        if t == 0:
            ref_len[b, 0] = h0
            ref_len[b, 1] = h1
        cuda.syncthreads()

    @cuda.jit(device=True)
    def forces_gather(b, t, n, pk, wh, lengths, rate, nbr, nsh, ncnt, spring, pf, mass, radius,
                      inv_mass, inv_inertia, force, torque, v, w, num, dt_spring, kick, red):
        """Pair law per row (canonical orientation), per-grain sums in partner order, second
        half kick; this thread's partial contact and kinetic sums into red[t]."""
        h0 = lengths[b, 0]
        h1 = lengths[b, 1]
        r0 = rate[b, 0]
        r1 = rate[b, 1]
        kn = num[b, NUM_KN]
        kt = num[b, NUM_KT]
        tzk = num[b, NUM_TZK]
        mu = num[b, NUM_MU]
        inv_kt = 1.0 / kt
        for k in range(NRED):
            red[t, k] = 0.0
        acc = red[t]
        for i in range(t, n, tpb):
            grain_forces(b, i, pk, wh, h0, h1, r0, r1, kn, kt, tzk, mu, inv_kt, nbr, nsh, ncnt,
                         spring, pf, mass, radius, inv_mass, inv_inertia, force, torque, v, w,
                         dt_spring, kick, acc)

    @cuda.jit(device=True)
    def drift(b, t, n, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh, ref_s,
              lengths, dt, red):
        """Half kick and drift (the CPU's _drift_one); this thread's max displacement^2."""
        h0 = lengths[b, 0]
        h1 = lengths[b, 1]
        half = 0.5 * dt
        m2 = 0.0
        for i in range(t, n, tpb):
            d2 = grain_drift(b, i, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk,
                             wh, ref_s, h0, h1, half, dt)
            if d2 > m2:
                m2 = d2
        for k in range(NRED):
            red[t, k] = 0.0
        red[t, 9] = m2

    # the step uses ~250 registers a thread (ptxas, sm_90): above 128 threads a block the
    # register file (64 K) would refuse the launch, so the compiler is asked to stay within it
    # (the simulator takes no such option)
    opts = {} if config.ENABLE_CUDASIM else {"max_registers": min(255, 65536 // tpb - 8)}

    @cuda.jit(**opts)
    def step_kernel(todo, do_init, rebuild_now, n_arr, s, v, w, force, torque, radius, mass,
                    inv_mass, inv_inertia, pk, wh, ref_s, nbr, nsh, ncnt, spring, pf, nbr_old,
                    spring_old, cstart, cfill, members, cell_of, lengths, rate, stress,
                    stress_prev, ref_len, ckind, cvalue, cmass, cmaxr, num, every, acc, info):
        """Advance sample b = blockIdx.x by ``todo[b]`` steps (the CPU's integrate()).

        Stress sampling of the biaxial test: where every[b] > 0, after each step whose count
        in this launch is a multiple of every[b], acc[b] += (sigma_xx, sigma_yy, 1) (the CPU
        test's sums over its chunks of sample_steps steps).  info[b] <- [status, steps
        done, rebuilds, max overlap of the last evaluation]."""
        b = cuda.blockIdx.x
        t = cuda.threadIdx.x
        n = n_arr[b]
        nsteps = todo[b]
        sample_every = every[b]
        red = cuda.shared.array((tpb, NRED), float64)
        # flags: status, d2 of the last drift, "more" (drift of the next step), rebuild
        flags = cuda.shared.array(4, float64)
        dt = num[b, NUM_DT]
        skin = num[b, NUM_SKIN]
        cut = num[b, NUM_CUT]
        if t == 0:
            flags[0] = 0.0
            flags[1] = 0.0
            flags[2] = 0.0
        cuda.syncthreads()
        rebuilds = 0
        done = 0
        omax = 0.0
        if rebuild_now:
            rebuild(b, t, n, s, ref_s, lengths, ref_len, radius, nbr, nsh, ncnt, spring,
                    nbr_old, spring_old, cstart, cfill, members, cell_of, skin, cut, flags)
            rebuilds += 1
        if do_init and flags[0] == 0.0:
            for i in range(t, n, tpb):
                pk[b, i, 0] = s[b, i, 0]
                pk[b, i, 1] = s[b, i, 1]
                pk[b, i, 2] = v[b, i, 0]
                pk[b, i, 3] = v[b, i, 1]
                pk[b, i, 4] = v[b, i, 0]
                pk[b, i, 5] = v[b, i, 1]
                pk[b, i, 6] = radius[b, i]
                pk[b, i, 7] = radius[b, i] * w[b, i]
                wh[b, i] = w[b, i]
            cuda.syncthreads()
            forces_gather(b, t, n, pk, wh, lengths, rate, nbr, nsh, ncnt, spring, pf, mass,
                          radius, inv_mass, inv_inertia, force, torque, v, w, num, 0.0, 0.0,
                          red)
            reduce(red, t)
            omax = red[0, 8]
            if t == 0:
                set_stress(b, stress, red[0], lengths[b, 0] * lengths[b, 1])
                for x in range(2):
                    for y in range(2):
                        stress_prev[b, x, y] = stress[b, x, y]
                if red[0, 7] > 0:
                    flags[0] = BLOWUP_NAN
            cuda.syncthreads()
        if flags[0] == 0.0 and nsteps > 0:
            if t == 0:
                if not cell_update(b, lengths, rate, stress_prev, ckind, cvalue, cmass, cmaxr,
                                   dt, cut):
                    flags[0] = BLOWUP_CELL
            cuda.syncthreads()
            if flags[0] == 0.0:
                drift(b, t, n, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh,
                      ref_s, lengths, dt, red)
                reduce(red, t)
                if t == 0:
                    flags[1] = red[0, 9]
                cuda.syncthreads()
        for step in range(nsteps):
            if flags[0] != 0.0:
                break
            d2 = flags[1]
            if not math.isfinite(d2):
                if t == 0:
                    flags[0] = BLOWUP_NAN
                cuda.syncthreads()
                break
            eps = max(abs(lengths[b, 0] / ref_len[b, 0] - 1.0),
                      abs(lengths[b, 1] / ref_len[b, 1] - 1.0))
            if 2.0 * math.sqrt(d2) + eps * cut > skin:
                rebuild(b, t, n, s, ref_s, lengths, ref_len, radius, nbr, nsh, ncnt, spring,
                        nbr_old, spring_old, cstart, cfill, members, cell_of, skin, cut, flags)
                for i in range(t, n, tpb):
                    pk[b, i, 0] = s[b, i, 0]
                    pk[b, i, 1] = s[b, i, 1]
                rebuilds += 1
                cuda.syncthreads()
                if flags[0] != 0.0:
                    break
            hx = lengths[b, 0]
            hy = lengths[b, 1]
            forces_gather(b, t, n, pk, wh, lengths, rate, nbr, nsh, ncnt, spring, pf, mass,
                          radius, inv_mass, inv_inertia, force, torque, v, w, num, dt,
                          0.5 * dt, red)
            reduce(red, t)
            omax = red[0, 8]
            if t == 0:
                more = step + 1 < nsteps
                if more:
                    if not cell_update(b, lengths, rate, stress, ckind, cvalue, cmass, cmaxr,
                                       dt, cut):
                        flags[0] = BLOWUP_CELL
                        more = False
                for x in range(2):
                    for y in range(2):
                        stress_prev[b, x, y] = stress[b, x, y]
                set_stress(b, stress, red[0], hx * hy)
                flags[2] = 1.0 if more else 0.0
                if flags[0] == 0.0:
                    if red[0, 7] > 0:
                        flags[0] = BLOWUP_NAN
                    elif red[0, 8] > num[b, NUM_OLIM]:
                        flags[0] = BLOWUP_OVERLAP
                if flags[0] == 0.0 and sample_every > 0 and (step + 1) % sample_every == 0:
                    acc[b, 0] += stress[b, 0, 0]
                    acc[b, 1] += stress[b, 1, 1]
                    acc[b, 2] += 1.0
            cuda.syncthreads()
            done += 1
            if flags[2] != 0.0:
                drift(b, t, n, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh,
                      ref_s, lengths, dt, red)
                reduce(red, t)
                if t == 0:
                    flags[1] = red[0, 9]
                cuda.syncthreads()
        if t == 0:
            info[b, 0] = flags[0]
            info[b, 1] = done
            info[b, 2] = rebuilds
            info[b, 3] = omax

    return step_kernel


@cuda.jit
def normal_forces_kernel(pf, fn):
    """fn[b, i, k] <- pf[b, i, k, 2]: the normal forces of the rows, for a record row's
    download (a quarter of the pair forces)."""
    b = cuda.blockIdx.x
    n_i = pf.shape[1]
    m = pf.shape[2]
    for e in range(cuda.threadIdx.x, n_i * m, cuda.blockDim.x):
        i = e // m
        k = e - i * m
        fn[b, i, k] = pf[b, i, k, 2]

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

#: status codes (the first four are those of :mod:`..integrate`)
OK, BLOWUP_NAN, BLOWUP_OVERLAP, BLOWUP_CELL, ROW_OVERFLOW, GRID_OVERFLOW = range(6)
#: columns of the per-sample numerics array
NUM_KN, NUM_KT, NUM_TZK, NUM_MU, NUM_DT, NUM_SKIN, NUM_OLIM, NUM_CUT = range(8)
N_NUM = 8
#: reduction slots: 0-3 contact f (x) l, 4-6 kinetic m v (x) v, then maxima: bad, overlap, d2
_NSUM = 7
_NRED = 10
_STRESS = 1


@cuda.jit(device=True, inline=True)
def _nearest(d):
    if d > 0.5:
        return -1.0
    if d < -0.5:
        return 1.0
    return 0.0


@lru_cache(maxsize=None)
def make_step_kernel(tpb: int):
    """The step kernel for blocks of ``tpb`` threads (a power of two)."""
    if tpb < 1 or tpb & (tpb - 1):
        raise ValueError(f"threads per block must be a power of two, got {tpb}")

    @cuda.jit(device=True)
    def reduce(red, t):
        """Tree reduction of red[:, k] into red[0, k] (sums, then maxima); fixed order."""
        stride = tpb // 2
        while stride > 0:
            cuda.syncthreads()
            if t < stride:
                for k in range(_NRED):
                    a = red[t, k]
                    c = red[t + stride, k]
                    if k < _NSUM:
                        red[t, k] = a + c
                    elif c > a:
                        red[t, k] = c
            stride //= 2
        cuda.syncthreads()

    @cuda.jit(device=True)
    def rebuild(b, t, n, s, ref_s, lengths, ref_len, radius, nbr, nsh, ncnt, spring,
                nbr_old, spring_old, cstart, cfill, members, cell_of, skin, cut, flags):
        """Wrap, cell lists (counting sort), full sorted rows, springs carried by a merge."""
        m_cap = nbr.shape[2]
        h0 = lengths[b, 0]
        h1 = lengths[b, 1]
        ncx = int(h0 / cut)
        ncy = int(h1 / cut)
        brute = ncx < 3 or ncy < 3
        if brute:
            ncx = 1
            ncy = 1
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
            m_old = ncnt[b, i]
            for k in range(m_old):
                nbr_old[b, i, k] = nbr[b, i, k]
                spring_old[b, i, k] = spring[b, i, k]
            cnt = 0
            c0 = cell_of[b, i]
            cx0 = c0 % ncx
            cy0 = c0 // ncx
            ncell = 1 if brute else 9
            for q in range(ncell):
                if brute:
                    lo = 0
                    hi = n
                else:
                    cy = cy0 + q // 3 - 1
                    cx = cx0 + q % 3 - 1
                    if cy < 0:
                        cy += ncy
                    elif cy >= ncy:
                        cy -= ncy
                    if cx < 0:
                        cx += ncx
                    elif cx >= ncx:
                        cx -= ncx
                    cc = cy * ncx + cx
                    lo = cstart[b, cc]
                    hi = cstart[b, cc + 1]
                for e in range(lo, hi):
                    j = members[b, e] if not brute else e
                    if j == i:
                        continue
                    lo_i = min(i, j)
                    hi_i = max(i, j)
                    dx = s[b, hi_i, 0] - s[b, lo_i, 0]
                    dy = s[b, hi_i, 1] - s[b, lo_i, 1]
                    shx = _nearest(dx)
                    shy = _nearest(dy)
                    lx = h0 * (dx + shx)
                    ly = h1 * (dy + shy)
                    cij = radius[b, lo_i] + radius[b, hi_i] + skin
                    if lx * lx + ly * ly < cij * cij:
                        if cnt == m_cap:
                            flags[0] = ROW_OVERFLOW
                            continue
                        k = cnt - 1
                        while k >= 0 and nbr[b, i, k] > j:
                            nbr[b, i, k + 1] = nbr[b, i, k]
                            nsh[b, i, k + 1, 0] = nsh[b, i, k, 0]
                            nsh[b, i, k + 1, 1] = nsh[b, i, k, 1]
                            k -= 1
                        nbr[b, i, k + 1] = j
                        nsh[b, i, k + 1, 0] = shx
                        nsh[b, i, k + 1, 1] = shy
                        cnt += 1
            ncnt[b, i] = cnt
            ptr = 0
            for k in range(cnt):
                jj = nbr[b, i, k]
                while ptr < m_old and nbr_old[b, i, ptr] < jj:
                    ptr += 1
                if ptr < m_old and nbr_old[b, i, ptr] == jj:
                    spring[b, i, k] = spring_old[b, i, ptr]
                else:
                    spring[b, i, k] = 0.0
            ref_s[b, i, 0] = s[b, i, 0]
            ref_s[b, i, 1] = s[b, i, 1]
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
        for k in range(_NRED):
            red[t, k] = 0.0
        for i in range(t, n, tpb):
            fx = 0.0
            fy = 0.0
            ft_sum = 0.0
            for k in range(ncnt[b, i]):
                j = nbr[b, i, k]
                if j < i:
                    a = j
                    c = i
                else:
                    a = i
                    c = j
                lx = h0 * (pk[b, c, 0] - pk[b, a, 0] + nsh[b, i, k, 0])
                ly = h1 * (pk[b, c, 1] - pk[b, a, 1] + nsh[b, i, k, 1])
                rsum = pk[b, a, 6] + pk[b, c, 6]
                r2 = lx * lx + ly * ly
                if r2 > rsum * rsum:
                    spring[b, i, k] = 0.0
                    pfx = 0.0
                    pfy = 0.0
                    fn = 0.0
                    ft = 0.0
                else:
                    r = math.sqrt(r2)
                    inv_r = 1.0 / r
                    nx = lx * inv_r
                    ny = ly * inv_r
                    delta = rsum - r
                    if j > i and delta > red[t, 8]:
                        red[t, 8] = delta
                    ax = r0 * lx
                    ay = r1 * ly
                    ddelta = -((pk[b, c, 4] - pk[b, a, 4] + ax) * nx
                               + (pk[b, c, 5] - pk[b, a, 5] + ay) * ny)
                    ma = mass[b, a]
                    mc = mass[b, c]
                    sqm = math.sqrt(ma * mc / (ma + mc))
                    fn = kn * delta + tzk * sqm * ddelta
                    if fn < 0.0:
                        fn = 0.0
                    vt = (-(pk[b, c, 2] - pk[b, a, 2] + ax) * ny
                          + (pk[b, c, 3] - pk[b, a, 3] + ay) * nx
                          - (pk[b, a, 7] + pk[b, c, 7]))
                    u = spring[b, i, k] + vt * dt_spring
                    ft = -kt * u
                    lim = mu * fn
                    if ft > lim:
                        ft = lim
                        u = -lim * inv_kt
                    elif ft < -lim:
                        ft = -lim
                        u = lim * inv_kt
                    spring[b, i, k] = u
                    pfx = fn * nx - ft * ny
                    pfy = fn * ny + ft * nx
                    if j > i:
                        red[t, 0] += pfx * lx
                        red[t, 1] += pfx * ly
                        red[t, 2] += pfy * lx
                        red[t, 3] += pfy * ly
                pf[b, i, k, 0] = pfx
                pf[b, i, k, 1] = pfy
                pf[b, i, k, 2] = fn
                pf[b, i, k, 3] = ft
                if j < i:
                    fx += pfx
                    fy += pfy
                else:
                    fx -= pfx
                    fy -= pfy
                ft_sum += ft
            tq = -radius[b, i] * ft_sum
            force[b, i, 0] = fx
            force[b, i, 1] = fy
            torque[b, i] = tq
            im = inv_mass[b, i]
            vx = pk[b, i, 2] + kick * fx * im
            vy = pk[b, i, 3] + kick * fy * im
            v[b, i, 0] = vx
            v[b, i, 1] = vy
            w[b, i] = wh[b, i] + kick * tq * inv_inertia[b, i]
            mi = mass[b, i]
            red[t, 4] += mi * vx * vx
            red[t, 5] += mi * vx * vy
            red[t, 6] += mi * vy * vy
            if not math.isfinite(fx + fy + tq + vx + vy):
                red[t, 7] = 1.0

    @cuda.jit(device=True)
    def drift(b, t, n, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh, ref_s,
              lengths, dt, red):
        """Half kick and drift (the CPU's _drift_one); this thread's max displacement^2."""
        h0 = lengths[b, 0]
        h1 = lengths[b, 1]
        half = 0.5 * dt
        m2 = 0.0
        for i in range(t, n, tpb):
            im = inv_mass[b, i]
            ax = force[b, i, 0] * im
            ay = force[b, i, 1] * im
            hx = v[b, i, 0] + half * ax
            hy = v[b, i, 1] + half * ay
            hw = w[b, i] + half * torque[b, i] * inv_inertia[b, i]
            wh[b, i] = hw
            sx = s[b, i, 0] + dt * hx / h0
            sy = s[b, i, 1] + dt * hy / h1
            s[b, i, 0] = sx
            s[b, i, 1] = sy
            pk[b, i, 0] = sx
            pk[b, i, 1] = sy
            pk[b, i, 2] = hx
            pk[b, i, 3] = hy
            pk[b, i, 4] = hx + half * ax
            pk[b, i, 5] = hy + half * ay
            pk[b, i, 6] = radius[b, i]
            pk[b, i, 7] = radius[b, i] * hw
            dx = h0 * (sx - ref_s[b, i, 0])
            dy = h1 * (sy - ref_s[b, i, 1])
            d2 = dx * dx + dy * dy
            if d2 > m2:
                m2 = d2
        for k in range(_NRED):
            red[t, k] = 0.0
        red[t, 9] = m2

    @cuda.jit(device=True)
    def cell_update(b, lengths, rate, sig, ckind, cvalue, cmass, cmaxr, dt, cut):
        """The CPU's _cell_update for sample b (one thread); False if the cell collapsed."""
        for a in range(2):
            if ckind[b, a] == _STRESS:
                rate[b, a] += dt * (sig[b, a, a] - cvalue[b, a]) / cmass[b, a]
                if rate[b, a] > cmaxr[b, a]:
                    rate[b, a] = cmaxr[b, a]
                elif rate[b, a] < -cmaxr[b, a]:
                    rate[b, a] = -cmaxr[b, a]
            else:
                rate[b, a] = -cvalue[b, a]
            lengths[b, a] *= 1.0 + rate[b, a] * dt
        h0 = lengths[b, 0]
        h1 = lengths[b, 1]
        return (math.isfinite(h0) and math.isfinite(h1) and h0 >= 2.0 * cut
                and h1 >= 2.0 * cut)

    @cuda.jit(device=True)
    def set_stress(b, stress, red, area):
        stress[b, 0, 0] = (red[0, 0] + red[0, 4]) / area
        stress[b, 0, 1] = (red[0, 1] + red[0, 5]) / area
        stress[b, 1, 0] = (red[0, 2] + red[0, 5]) / area
        stress[b, 1, 1] = (red[0, 3] + red[0, 6]) / area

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
        red = cuda.shared.array((tpb, _NRED), float64)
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
                set_stress(b, stress, red, lengths[b, 0] * lengths[b, 1])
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
                set_stress(b, stress, red, hx * hy)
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

"""Per-grain pieces of the CUDA step (numba-cuda device functions) and its constants.

Shared by the step kernel that gives a sample one thread block (:mod:`.kernels`) and the
kernel-per-phase step of one large sample (:mod:`.grid`): each piece is what one thread does
for grain i, with the arithmetic of the CPU engine (:func:`..integrate.integrate`), so both
paths compute the same per-grain values; they differ only in how the block sums are reduced.
Arrays carry a leading sample index b.
"""

from __future__ import annotations

import math

from numba import cuda

#: status codes (the first four are those of :mod:`..integrate`)
OK, BLOWUP_NAN, BLOWUP_OVERLAP, BLOWUP_CELL, ROW_OVERFLOW, GRID_OVERFLOW = range(6)
#: columns of the per-sample numerics array
NUM_KN, NUM_KT, NUM_TZK, NUM_MU, NUM_DT, NUM_SKIN, NUM_OLIM, NUM_CUT = range(8)
N_NUM = 8
#: reduction slots: 0-3 contact f (x) l, 4-6 kinetic m v (x) v, then maxima: bad, overlap, d2
NSUM = 7
NRED = 10
#: control kind of a stress-controlled axis (:data:`..cell.STRESS`)
STRESS = 1


@cuda.jit(device=True, inline=True)
def nearest(d):
    """The image shift (-1, 0, 1) that brings a reduced difference into [-1/2, 1/2]."""
    if d > 0.5:
        return -1.0
    if d < -0.5:
        return 1.0
    return 0.0


@cuda.jit(device=True)
def grid_shape(h0, h1, cut):
    """(cells along x, cells along y, brute) of the cell lists of an h0 x h1 cell: cells of
    side >= cut; fewer than 3 along an axis: one cell, every pair tried (brute)."""
    ncx = int(h0 / cut)
    ncy = int(h1 / cut)
    brute = ncx < 3 or ncy < 3
    if brute:
        ncx = 1
        ncy = 1
    return ncx, ncy, brute


@cuda.jit(device=True)
def grain_rows(b, i, n, s, radius, nbr, nsh, ncnt, spring, nbr_old, spring_old, cstart,
               members, cell_of, ncx, ncy, brute, h0, h1, skin, ref_s):
    """Grain i's full row, sorted by partner: every grain within r_i + r_j + skin in the 9
    cells around its own (all grains when ``brute``), image shifts of the canonical pair;
    springs carried from its old row by a merge; reference position reset.  The cell lists
    (cstart, members, cell_of) must be complete.  Returns True on a row overflow."""
    m_cap = nbr.shape[2]
    overflow = False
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
            shx = nearest(dx)
            shy = nearest(dy)
            lx = h0 * (dx + shx)
            ly = h1 * (dy + shy)
            cij = radius[b, lo_i] + radius[b, hi_i] + skin
            if lx * lx + ly * ly < cij * cij:
                if cnt == m_cap:
                    overflow = True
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
    return overflow


@cuda.jit(device=True)
def grain_forces(b, i, pk, wh, h0, h1, r0, r1, kn, kt, tzk, mu, inv_kt, nbr, nsh, ncnt, spring,
                 pf, mass, radius, inv_mass, inv_inertia, force, torque, v, w, dt_spring, kick,
                 acc):
    """Pair law over grain i's row (each pair in its canonical orientation), its force and
    torque summed in partner order, second half kick; adds its pairs j > i to the contact
    sums acc[0:4], its kinetic tensor to acc[4:7], a non-finite flag to acc[7] and the
    largest overlap of its pairs j > i to acc[8]."""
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
            if j > i and delta > acc[8]:
                acc[8] = delta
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
                acc[0] += pfx * lx
                acc[1] += pfx * ly
                acc[2] += pfy * lx
                acc[3] += pfy * ly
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
    acc[4] += mi * vx * vx
    acc[5] += mi * vx * vy
    acc[6] += mi * vy * vy
    if not math.isfinite(fx + fy + tq + vx + vy):
        acc[7] = 1.0


@cuda.jit(device=True)
def grain_drift(b, i, s, v, w, force, torque, inv_mass, inv_inertia, radius, pk, wh, ref_s,
                h0, h1, half, dt):
    """Half kick and drift of grain i (the CPU's _drift_one); returns its displacement^2
    since the last rebuild."""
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
    return dx * dx + dy * dy


@cuda.jit(device=True)
def cell_update(b, lengths, rate, sig, ckind, cvalue, cmass, cmaxr, dt, cut):
    """The CPU's _cell_update for sample b (one thread); False if the cell collapsed."""
    for a in range(2):
        if ckind[b, a] == STRESS:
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
def set_stress(b, stress, sums, area):
    """Stress of sample b from the reduced sums (contact + kinetic) over the cell area."""
    stress[b, 0, 0] = (sums[0] + sums[4]) / area
    stress[b, 0, 1] = (sums[1] + sums[5]) / area
    stress[b, 1, 0] = (sums[2] + sums[5]) / area
    stress[b, 1, 1] = (sums[3] + sums[6]) / area


@cuda.jit(device=True)
def tree_reduce(red, t, tpb):
    """Tree reduction of red[:, k] into red[0, k] over ``tpb`` threads (sums for k < NSUM,
    then maxima); fixed order."""
    stride = tpb // 2
    while stride > 0:
        cuda.syncthreads()
        if t < stride:
            for k in range(NRED):
                a = red[t, k]
                c = red[t + stride, k]
                if k < NSUM:
                    red[t, k] = a + c
                elif c > a:
                    red[t, k] = c
        stride //= 2
    cuda.syncthreads()

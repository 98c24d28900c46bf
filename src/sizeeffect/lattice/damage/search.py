"""The damage model's numba search: O(N) field update fused with the search of the next event.

Notation (SI tension-positive algebra, user load compression positive): axial load s
(sigma_a >= 0), confinement p >= 0, so sigma_x^ext - sigma_y^ext = s - p and
sigma_x^ext + sigma_y^ext = -(s + p).  At every site the Coulomb function is affine (linearised
criterion) or |affine 2-vector| + affine (exact eigenvalues) in s, so each site has an exact
trigger load s* (F(s*) = 0) and the next event is the site of smallest s*.
"""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.inf


@njit(cache=True)
def add_shifted_rows(rx, ry, prop_x_row, prop_y_row, ix, dX, dY):
    """rx += dX prop_x_row and ry += dY prop_y_row, the propagator rows shifted by ``ix``
    (periodic)."""
    L = rx.shape[0]
    off = L - ix
    for x in range(ix):
        rx[x] += dX * prop_x_row[x + off]
        ry[x] += dY * prop_y_row[x + off]
    for x in range(ix, L):
        rx[x] += dX * prop_x_row[x - ix]
        ry[x] += dY * prop_y_row[x - ix]


@njit(cache=True)
def _coulomb_row(rx, ry, rthr, c1, c2, confinement, load, out):
    """out[x] = F(load) of the sites of one row (see :func:`update_argmax`); vectorised."""
    for x in range(rx.shape[0]):
        out[x] = (c1 + rx[x] - ry[x]) * load - (confinement * (c2 + rx[x] + ry[x]) + rthr[x])


@njit(cache=True)
def _row_max(v):
    """Largest value of ``v`` (-inf if none is larger; NaN never wins, as with ``>``).

    Four independent running maxima: the comparisons do not wait on each other, which is what
    made the fused one-pass search slow.  Max is exact, so the value does not depend on the
    order of the comparisons."""
    n = v.shape[0]
    m0 = m1 = m2 = m3 = -INF
    x = 0
    while x + 4 <= n:
        if v[x] > m0:
            m0 = v[x]
        if v[x + 1] > m1:
            m1 = v[x + 1]
        if v[x + 2] > m2:
            m2 = v[x + 2]
        if v[x + 3] > m3:
            m3 = v[x + 3]
        x += 4
    while x < n:
        if v[x] > m0:
            m0 = v[x]
        x += 1
    if m1 > m0:
        m0 = m1
    if m3 > m2:
        m2 = m3
    if m2 > m0:
        m0 = m2
    return m0


@njit(cache=True)
def update_argmax(X, Y, prop_x, prop_y, iy, ix, dX, dY, threshold, c1, c2, confinement, load):
    """Add dX prop_x(r - r_i) to X and dY prop_y(r - r_i) to Y (skipped if iy < 0), then find the
    most unstable site at ``load``.

    X, Y: sigma_s^el per unit (sigma_x - sigma_y) and (sigma_x + sigma_y) at every site
    (non-local S15 fields B4*f + sin(phi) B2*f and B2*g, plus the on-site terms);
    prop_x, prop_y: their real-space propagators (elastic kernels); threshold = 2 cos(phi) tau_C
    (+inf at capped sites); p = ``confinement``.
    F(s) = s (c1 + X - Y) - p (c2 + X + Y) - threshold, c1 = 1 - sin phi, c2 = 1 + sin phi.
    Returns (flat index, F) of the largest F, the first in row-major order on ties ((-1, -inf)
    if every F is -inf).  O(N): each row is updated, its F evaluated into a buffer and its
    maximum taken while it is in cache; only the winning row is searched for the index.
    """
    L = X.shape[0]
    row_f = np.empty(L)
    fmax, brow = -INF, -1
    for y in range(L):
        rx = X[y]
        ry = Y[y]
        if iy >= 0:
            ky = y - iy
            if ky < 0:
                ky += L
            add_shifted_rows(rx, ry, prop_x[ky], prop_y[ky], ix, dX, dY)
        _coulomb_row(rx, ry, threshold[y], c1, c2, confinement, load, row_f)
        m = _row_max(row_f)
        if m > fmax:
            fmax, brow = m, y
    if brow < 0:
        return -1, fmax
    _coulomb_row(X[brow], Y[brow], threshold[brow], c1, c2, confinement, load, row_f)
    for x in range(L):
        if row_f[x] == fmax:
            return brow * L + x, fmax
    return -1, fmax  # not reached: the row's maximum is one of its values


@njit(cache=True)
def coulomb_at(X, Y, threshold, c1, c2, confinement, load, iy, ix):
    """F(load) of one site (the expression of :func:`_coulomb_row`, to the bit)."""
    rx, ry = X[iy, ix], Y[iy, ix]
    return (c1 + rx - ry) * load - (confinement * (c2 + rx + ry) + threshold[iy, ix])


@njit(cache=True)
def argmax_excluding(X, Y, threshold, c1, c2, confinement, load, skip):
    """(flat index, F) of the largest F over every site but ``skip``, the first in row-major
    order on ties ((-1, -inf) if none is larger than -inf); F as in :func:`update_argmax`."""
    L = X.shape[0]
    fmax, imax = -INF, -1
    for y in range(L):
        for x in range(L):
            i = y * L + x
            if i == skip:
                continue
            f = coulomb_at(X, Y, threshold, c1, c2, confinement, load, y, x)
            if f > fmax:
                fmax, imax = f, i
    return imax, fmax


@njit(cache=True)
def argmax_with(rest_i, rest_f, site, f_site):
    """What :func:`update_argmax` returns, from the best of the other sites (rest_i, rest_f:
    :func:`argmax_excluding`) and the F of ``site`` itself."""
    if f_site > rest_f or (f_site == rest_f and site < rest_i):
        return site, f_site
    if rest_i < 0:
        return -1, -INF
    return rest_i, rest_f


@njit(cache=True)
def trigger_min(X, Y, threshold, c1, c2, confinement, load):
    """Smallest load s* > ``load`` at which F(s*) = 0 (same F as :func:`update_argmax`),
    over the sites with F(load) < 0 and a positive slope.  Returns (flat index, s*)."""
    L = X.shape[0]
    tmin, imin = INF, -1
    for y in range(L):
        for x in range(L):
            slope = c1 + X[y, x] - Y[y, x]
            if slope <= 0.0:
                continue
            b = confinement * (c2 + X[y, x] + Y[y, x]) + threshold[y, x]
            if b < tmin * slope and b > load * slope:
                tmin, imin = b / slope, y * L + x
    return imin, tmin


@njit(cache=True)
def scan_affine(a0, a1, b0, b1, c, d, k, active, load, exact):
    """Scan sites whose Coulomb function is F(s) = |s a + b| + c s + d - k (``exact``) or
    F(s) = (s a0 + b0) + c s + d - k (linearised; a1, b1 unused).

    Returns (i_max, F_max at ``load``, i_min, s*_min) with s* the smallest load >= ``load`` at
    which F reaches 0 (inf if never) for sites with F(load) < 0.
    """
    n = a0.size
    fmax, imax = -INF, -1
    tmin, imin = INF, -1
    for i in range(n):
        if not active[i]:
            continue
        if exact:
            v0 = load * a0[i] + b0[i]
            v1 = load * a1[i] + b1[i]
            F = np.sqrt(v0 * v0 + v1 * v1) + c[i] * load + d[i] - k[i]
        else:
            F = load * (a0[i] + c[i]) + b0[i] + d[i] - k[i]
        if F > fmax:
            fmax, imax = F, i
        if F >= 0.0:
            continue
        t = INF
        if exact:
            h0 = k[i] - d[i]
            A = a0[i] * a0[i] + a1[i] * a1[i] - c[i] * c[i]
            B = 2.0 * (a0[i] * b0[i] + a1[i] * b1[i] + c[i] * h0)
            C = b0[i] * b0[i] + b1[i] * b1[i] - h0 * h0
            if abs(A) < 1e-14:
                if B != 0.0:
                    r = -C / B
                    if r > load and h0 - c[i] * r >= 0.0:
                        t = r
            else:
                disc = B * B - 4.0 * A * C
                if disc >= 0.0:
                    sq = np.sqrt(disc)
                    r1 = (-B - sq) / (2.0 * A)
                    r2 = (-B + sq) / (2.0 * A)
                    if r1 > r2:
                        r1, r2 = r2, r1
                    if r1 > load and h0 - c[i] * r1 >= 0.0:
                        t = r1
                    elif r2 > load and h0 - c[i] * r2 >= 0.0:
                        t = r2
        else:
            slope = a0[i] + c[i]
            if slope > 0.0:
                t = (k[i] - b0[i] - d[i]) / slope
        if t < tmin:
            tmin, imin = t, i
    return imax, fmax, imin, tmin


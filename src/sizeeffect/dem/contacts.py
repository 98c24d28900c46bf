"""Contact law of the SI: linear spring-dashpot in the normal direction, incremental
tangential spring with Coulomb slip; no cohesion, no rolling resistance.

For a pair i < j with branch vector l = x_j - x_i (periodic image), n = l/|l|, t = (-n_y, n_x),
overlap delta = R_i + R_j - |l| (> 0 in contact):

- normal:  f_n = k_n delta + gamma_n d(delta)/dt,  gamma_n = 2 zeta sqrt(m_ij k_n),
  m_ij = m_i m_j / (m_i + m_j), clamped to f_n >= 0 (no attraction: the contact ends when the
  total normal force vanishes, slightly before the overlap does);
- tangential: u_t += v_t dt with v_t the tangential velocity of j's contact point relative to
  i's (affine velocity difference included), f_t = -k_t u_t, |f_t| <= mu f_n (slip: u_t is
  cut back to the Coulomb limit);
- the force on j is f_n n + f_t t, the force on i its opposite; torques -R_i f_t and -R_j f_t.

Time discretisation (velocity Verlet): the spring increment uses the half-step velocities (the
exact relative displacement of the step) and the damping the predicted full-step velocities
v + dt F/m, which keeps the scheme second-order accurate with damping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..errors import InputError
from .simd import gather_four_pairs

#: pairs handled per parallel work item (fixed, so results do not depend on the thread count)
PAIR_CHUNK = 1024
#: distance (floats) between the work buffers of a chunk: a chunk plus 3 cache lines, so that
#: the buffers' q-th elements do not all fall into the same L1 set (at a stride of 8 KB the
#: 10 buffers map onto one set of the 8-way L1 and evict each other)
BUFFER_STRIDE = PAIR_CHUNK + 24


@dataclass(frozen=True)
class ContactLaw:
    """Contact parameters, in units sigma3 = D_max = rho = 1.

    k_n: normal stiffness (force per length per length in 2D); K = k_n / sigma3 = 1000 default.
    k_t: tangential stiffness; None means k_t = k_n (the SI's choice).
    zeta: normal damping ratio, gamma_n = 2 zeta sqrt(m_ij k_n).  Default 0.98 (near-critical,
        as in the MD simulations of Agnolin & Roux, the SI's ref. 18): restitution ~ 1e-6 for
        the unclamped law; with the f_n >= 0 clamp e = 0.139 remains (docs/VALIDATION.md).
    mu: Coulomb friction coefficient (mu = 1 for the biaxial test, 0 for HC preparation).
    """

    k_n: float = 1000.0
    k_t: float | None = None
    zeta: float = 0.98
    mu: float = 1.0

    def __post_init__(self):
        for name in ("k_n", "zeta", "mu"):
            val = getattr(self, name)
            if not isinstance(val, (int, float)) or not math.isfinite(val):
                raise InputError(f"ContactLaw: {name} must be a finite number, got {val!r}")
        if self.k_n <= 0:
            raise InputError(f"ContactLaw: k_n must be > 0, got {self.k_n}")
        if self.k_t is not None and not (math.isfinite(self.k_t) and self.k_t > 0):
            raise InputError(f"ContactLaw: k_t must be > 0, got {self.k_t}")
        if not 0.0 <= self.zeta <= 1.0:
            raise InputError(f"ContactLaw: zeta must be in [0, 1], got {self.zeta}")
        if self.mu < 0:
            raise InputError(f"ContactLaw: mu must be >= 0, got {self.mu}")

    @property
    def kt(self) -> float:
        """Tangential stiffness actually used (k_t, or k_n when k_t is None)."""
        return float(self.k_n if self.k_t is None else self.k_t)

    def as_dict(self) -> dict:
        return {"k_n": self.k_n, "k_t": self.k_t, "zeta": self.zeta, "mu": self.mu}


#: columns of the packed per-grain array read by :func:`pair_forces`
PK_SX, PK_SY, PK_VHX, PK_VHY, PK_VPX, PK_VPY, PK_R, PK_RWH = range(8)


def pack_particles(s, vh, vp, radius, wh) -> np.ndarray:
    """Packed per-grain array (N, 8) for :func:`pair_forces`: reduced position, half-step
    velocity, predicted velocity, radius and R * (half-step omega), one cache line a grain."""
    pk = np.empty((s.shape[0], 8))
    pk[:, 0:2] = s
    pk[:, 2:4] = vh
    pk[:, 4:6] = vp
    pk[:, 6] = radius
    pk[:, 7] = radius * wh
    return pk


@nb.njit(cache=True)
def pair_sqrt_mass(mass, pair_i, pair_j):
    """sqrt(m_ij), m_ij = m_i m_j / (m_i + m_j), of every pair (law independent)."""
    out = np.empty(pair_i.shape[0])
    for p in range(pair_i.shape[0]):
        mi = mass[pair_i[p]]
        mj = mass[pair_j[p]]
        out[p] = math.sqrt(mi * mj / (mi + mj))
    return out


#: unsigned index constants: the kernels index flat arrays with unsigned integers, so that
#: numba emits no negative-index wraparound and the row strides are constants (the same
#: floating-point operations in the same order as with 2-D signed indexing, so the same bits,
#: at ~60 % of the integer instructions; docs/PERFORMANCE.md, issue 14 "index arithmetic")
U = nb.uint64
U1 = np.uint64(1)
U2 = np.uint64(2)
U8 = np.uint64(8)

#: the first pass four pairs at a time in vector code (:mod:`.simd`); an intrinsic has no
#: pure-Python form, so with ``NUMBA_DISABLE_JIT=1`` (debugging) every pair takes the scalar
#: loop, the same operations in the same order (a constant to the compiled kernels)
VECTOR_FIRST_PASS = not nb.config.DISABLE_JIT


#: work buffers of one chunk (:func:`_pair_chunk`): l_x, l_y, R_i + R_j (then the overlap),
#: the predicted and half-step velocity differences (x, y), R_i w_i + R_j w_j, f_x, f_y
CHUNK_BUFFERS = 10


#: offsets (floats) of the work buffers in ``buf``
B_LX, B_LY, B_RSUM, B_DVPX, B_DVPY, B_DVHX, B_DVHY, B_RW, B_FX, B_FY = (
    k * BUFFER_STRIDE for k in range(CHUNK_BUFFERS))


@nb.njit(cache=True, fastmath=False, error_model="numpy")
def _contact_law(buf, lo, m, sqm, spring, fn_, ft_, rate0, rate1, kn, kt, two_zeta_sqrt_kn,
                 inv_kt, mu, dt_spring):
    """The contact law on the ``m`` pairs ``lo..lo+m-1`` of a chunk, branch-free so that
    LLVM vectorises it (4 pairs per AVX2 instruction, square root and division included).
    Every pair is evaluated; a pair out of contact (|l| > R_i + R_j) then gets zero spring,
    forces and overlap, as the scalar ``if`` did: the same IEEE operations in the same
    order, so the same bits.  In (``buf``, see :func:`_pair_chunk`): branch vector,
    R_i + R_j, velocity differences j - i, R w sums; sqrt(m_ij) and springs (pair arrays);
    out: springs, f_n, f_t (pair arrays), f (x, y) and the overlap (into R_i + R_j) in
    ``buf``.  Offsets, not slices: a slice costs two atomic reference counts."""
    mkt = -kt
    n = U(m)
    q = U(0)
    b = U(lo)
    while q < n:
        lx = buf[U(B_LX) + q]
        ly = buf[U(B_LY) + q]
        rsum = buf[U(B_RSUM) + q]
        r2 = lx * lx + ly * ly
        touching = not (r2 > rsum * rsum)
        r = math.sqrt(r2)
        inv_r = 1.0 / r
        nx = lx * inv_r
        ny = ly * inv_r
        delta = rsum - r
        # relative velocity of j's contact point with respect to i's (affine part included)
        ax = rate0 * lx
        ay = rate1 * ly
        ddelta = -((buf[U(B_DVPX) + q] + ax) * nx + (buf[U(B_DVPY) + q] + ay) * ny)
        fn = kn * delta + two_zeta_sqrt_kn * sqm[b + q] * ddelta
        fn = 0.0 if fn < 0.0 else fn
        # t = (-ny, nx)
        vt = -(buf[U(B_DVHX) + q] + ax) * ny + (buf[U(B_DVHY) + q] + ay) * nx - buf[U(B_RW) + q]
        u = spring[b + q] + vt * dt_spring
        ft = mkt * u
        lim = mu * fn
        above = ft > lim
        below = ft < -lim
        u = (-lim * inv_kt) if above else ((lim * inv_kt) if below else u)
        ft = lim if above else (-lim if below else ft)
        fx = fn * nx - ft * ny
        fy = fn * ny + ft * nx
        spring[b + q] = u if touching else 0.0
        fn_[b + q] = fn if touching else 0.0
        ft_[b + q] = ft if touching else 0.0
        buf[U(B_FX) + q] = fx if touching else 0.0
        buf[U(B_FY) + q] = fy if touching else 0.0
        buf[U(B_RSUM) + q] = delta if touching else 0.0
        q += U1


@nb.njit(cache=True, fastmath=False, inline="always")
def _pair_chunk(lo, hi, buf, pk, h00, h11, rate0, rate1, pair_i, pair_j, pair_shift, pair_sqm,
                spring, pair_f, pair_fn, pair_ft, kn, kt, two_zeta_sqrt_kn, inv_kt, mu,
                dt_spring, scatter, force, torque_sum):
    """Pairs ``lo..hi-1``, one chunk (see :func:`pair_forces_flat`; pk, pair_shift and pair_f flat;
    ``buf``: CHUNK_BUFFERS * BUFFER_STRIDE floats of work space, the buffers at the offsets
    ``B_*``) in three passes: the grains' data of each pair into contiguous buffers
    (indexed loads; four pairs at a time in hand-written vector code,
    :func:`.simd.gather_four_pairs`, the remainder in the scalar loop), the contact law on
    the block (:func:`_contact_law`, vectorised), then
    the forces written back and the chunk's largest overlap and stress sums in pair order
    (pairs out of contact add exact zeros: a sum that starts at +0 never becomes -0, so the
    sums equal those over contacts only).  ``scatter``: the write-back also adds each pair's
    force to its two grains (see :func:`pair_forces_flat`; ``force`` flat 2N, ``torque_sum``
    N).  Returns (largest overlap, sum f_x l_x, f_x l_y, f_y l_x, f_y l_y)."""
    m = hi - lo
    base = U(lo)
    mu_ = U(m)
    q = U(0)
    four = mu_ - mu_ % U(4) if VECTOR_FIRST_PASS else U(0)
    while q < four:
        gather_four_pairs(pk, pair_i, pair_j, pair_shift, buf, base + q, q, U(BUFFER_STRIDE),
                          h00, h11)
        q += U(4)
    while q < mu_:
        p = base + q
        i8 = U(pair_i[p]) * U8
        j8 = U(pair_j[p]) * U8
        p2 = p * U2
        buf[U(B_LX) + q] = h00 * (pk[j8] - pk[i8] + pair_shift[p2])
        buf[U(B_LY) + q] = h11 * (pk[j8 + U1] - pk[i8 + U1] + pair_shift[p2 + U1])
        buf[U(B_RSUM) + q] = pk[i8 + U(PK_R)] + pk[j8 + U(PK_R)]
        buf[U(B_DVPX) + q] = pk[j8 + U(PK_VPX)] - pk[i8 + U(PK_VPX)]
        buf[U(B_DVPY) + q] = pk[j8 + U(PK_VPY)] - pk[i8 + U(PK_VPY)]
        buf[U(B_DVHX) + q] = pk[j8 + U(PK_VHX)] - pk[i8 + U(PK_VHX)]
        buf[U(B_DVHY) + q] = pk[j8 + U(PK_VHY)] - pk[i8 + U(PK_VHY)]
        buf[U(B_RW) + q] = pk[i8 + U(PK_RWH)] + pk[j8 + U(PK_RWH)]
        q += U1
    _contact_law(buf, lo, m, pair_sqm, spring, pair_fn, pair_ft, rate0, rate1, kn, kt,
                 two_zeta_sqrt_kn, inv_kt, mu, dt_spring)
    omax = 0.0
    cxx = 0.0
    cxy = 0.0
    cyx = 0.0
    cyy = 0.0
    q = U(0)
    while q < mu_:
        p = base + q
        p2 = p * U2
        fx = buf[U(B_FX) + q]
        fy = buf[U(B_FY) + q]
        pair_f[p2] = fx
        pair_f[p2 + U1] = fy
        if scatter:
            ft = pair_ft[p]
            j = U(pair_j[p])
            force[j * U2] += fx
            force[j * U2 + U1] += fy
            torque_sum[j] += ft
            i = U(pair_i[p])
            force[i * U2] -= fx
            force[i * U2 + U1] -= fy
            torque_sum[i] += ft
        lx = buf[U(B_LX) + q]
        ly = buf[U(B_LY) + q]
        cxx += fx * lx
        cxy += fx * ly
        cyx += fy * lx
        cyy += fy * ly
        delta = buf[U(B_RSUM) + q]
        if delta > omax:
            omax = delta
        q += U1
    return omax, cxx, cxy, cyx, cyy


@nb.njit(parallel=True, cache=True, fastmath=False, error_model="numpy")
def _pair_chunks_parallel(nchunk, pk, h00, h11, rate0, rate1, pair_i, pair_j, pair_shift,
                          pair_sqm, spring, pair_f, pair_fn, pair_ft, kn, kt, two_zeta_sqrt_kn,
                          inv_kt, mu, dt_spring, chunk_max, chunk_sum):
    for c in nb.prange(nchunk):
        buf = np.empty(CHUNK_BUFFERS * BUFFER_STRIDE)
        lo = c * PAIR_CHUNK
        omax, cxx, cxy, cyx, cyy = _pair_chunk(
            lo, min(pair_i.shape[0], lo + PAIR_CHUNK), buf, pk, h00, h11, rate0, rate1, pair_i,
            pair_j, pair_shift, pair_sqm, spring, pair_f, pair_fn, pair_ft, kn, kt,
            two_zeta_sqrt_kn, inv_kt, mu, dt_spring, False, pair_f, pair_fn)
        chunk_max[c] = omax
        chunk_sum[c, 0] = cxx
        chunk_sum[c, 1] = cxy
        chunk_sum[c, 2] = cyx
        chunk_sum[c, 3] = cyy


@nb.njit(cache=True, fastmath=False, error_model="numpy")
def pair_forces_flat(pk, h00, h11, rate0, rate1, pair_i, pair_j, pair_shift, pair_sqm,
                     spring, pair_f, pair_fn, pair_ft, kn, kt, zeta, mu, dt_spring, contact_sum,
                     serial, force, torque_sum, buf, chunk_start):
    """:func:`pair_forces` on flat (C-order raveled) ``pk`` (8N), ``pair_shift`` and
    ``pair_f`` (2P): what the compiled step loop calls, with views made once per run.

    ``chunk_start`` (serial only): empty for the chunks of PAIR_CHUNK pairs, or the bounds
    of the chunks of a compacted list (:mod:`.active`): chunk c is pairs
    ``chunk_start[c]..chunk_start[c+1]-1``, those of the full list's chunk c that may touch,
    so that the chunks' sums are those of the full list.

    When ``serial`` it also sums the forces on the grains: ``force`` (flat 2N) <- sum over
    the pairs of each grain of +f (as j) and -f (as i), ``torque_sum`` (N) <- sum of f_t, each
    grain's terms added in pair order.  Pairs are sorted by (i, j), so a grain x receives
    first its pairs as j (increasing i < x), then its row as i (increasing j): the very
    operations, in the very order, of the per-grain gather (:func:`.integrate._gather`),
    which the parallel path keeps (a scatter would race) — the same bits, without the
    gather's indexed loads and its loops of unpredictable length.  ``buf``: the serial
    path's work space (CHUNK_BUFFERS * BUFFER_STRIDE floats, allocated once per run).  Not
    serial: ``force``, ``torque_sum`` and ``buf`` are not touched.  The chunks' stress sums
    are added in chunk order either way."""
    npair = pair_i.shape[0]
    nchunk = (npair + PAIR_CHUNK - 1) // PAIR_CHUNK
    two_zeta_sqrt_kn = 2.0 * zeta * math.sqrt(kn)
    inv_kt = 1.0 / kt
    for k in range(4):
        contact_sum[k] = 0.0
    omax = 0.0
    if serial:
        force[:] = 0.0
        torque_sum[:] = 0.0
        compact = chunk_start.shape[0] > 0
        if compact:
            nchunk = chunk_start.shape[0] - 1
        for c in range(nchunk):
            if compact:
                lo = chunk_start[c]
                hi = chunk_start[c + 1]
            else:
                lo = c * PAIR_CHUNK
                hi = min(npair, lo + PAIR_CHUNK)
            m, cxx, cxy, cyx, cyy = _pair_chunk(
                lo, hi, buf, pk, h00, h11, rate0, rate1, pair_i, pair_j, pair_shift, pair_sqm,
                spring, pair_f, pair_fn, pair_ft, kn, kt, two_zeta_sqrt_kn, inv_kt, mu,
                dt_spring, True, force, torque_sum)
            contact_sum[0] += cxx
            contact_sum[1] += cxy
            contact_sum[2] += cyx
            contact_sum[3] += cyy
            if m > omax:
                omax = m
        return omax
    chunk_max = np.zeros(max(nchunk, 1))
    chunk_sum = np.zeros((max(nchunk, 1), 4))
    _pair_chunks_parallel(nchunk, pk, h00, h11, rate0, rate1, pair_i, pair_j, pair_shift,
                          pair_sqm, spring, pair_f, pair_fn, pair_ft, kn, kt, two_zeta_sqrt_kn,
                          inv_kt, mu, dt_spring, chunk_max, chunk_sum)
    for c in range(chunk_sum.shape[0]):
        for k in range(4):
            contact_sum[k] += chunk_sum[c, k]
    return chunk_max.max()


@nb.njit(cache=True, fastmath=False, error_model="numpy")
def pair_forces(pk, h00, h11, rate0, rate1, pair_i, pair_j, pair_shift, pair_sqm,
                spring, pair_f, pair_fn, pair_ft, kn, kt, zeta, mu, dt_spring, contact_sum,
                serial=False):
    """Evaluate every pair of the neighbour list (in place); return the largest overlap.

    pk: packed grains (N, 8) (:func:`pack_particles`): half-step velocities drive the spring
    increment, predicted full-step velocities the damping; pair_shift (P, 2); pair_sqm:
    sqrt(m_ij) per pair; pair_f (P, 2); dt_spring: time over which the springs advance (0 for
    a first evaluation).  Pairs out of contact get zero force and their spring reset.
    contact_sum[0:4] <- sum of f (x) l (xx, xy, yx, yy), f the force on j, l the branch
    vector i -> j (compression positive), summed over fixed chunks in a fixed order.
    ``serial``: run the chunks in this thread (the same bits; no parallel launch, which costs
    ~30 % of a step below ~2000 grains).  Coincident grains (|l| = 0) give non-finite forces
    (the engine reports a blow-up), not an exception.  All arrays C-contiguous.
    """
    return pair_forces_flat(pk.reshape(-1), h00, h11, rate0, rate1, pair_i, pair_j,
                            pair_shift.reshape(-1), pair_sqm, spring, pair_f.reshape(-1),
                            pair_fn, pair_ft, kn, kt, zeta, mu, dt_spring, contact_sum, serial,
                            np.zeros(2 * pk.shape[0]), np.zeros(pk.shape[0]),
                            np.empty(CHUNK_BUFFERS * BUFFER_STRIDE), np.zeros(0, np.int64))

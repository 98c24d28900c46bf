"""The hand-written vector first pass of the pair kernel (dem/simd.py): the same bits as the
scalar code it replaces, for int32 and int64 pair indices, with every other slot of the work
space left alone; and the pair kernel on lists of any length (the 4-pair blocks plus a scalar
remainder) equal, pair by pair, to the scalar path."""

import os
import subprocess
import sys
from pathlib import Path

import numba as nb
import numpy as np
import pytest

from sizeeffect.dem.contacts import (B_DVHX, B_DVHY, B_DVPX, B_DVPY, B_LX, B_LY, B_RSUM, B_RW,
                                     BUFFER_STRIDE, CHUNK_BUFFERS, PK_R, PK_RWH, PK_SX, PK_SY,
                                     PK_VHX, PK_VHY, PK_VPX, PK_VPY, pair_forces)
from sizeeffect.dem.simd import BUFFER_ORDER, ROW_LAYOUT, gather_four_pairs


def test_layouts_are_those_the_vector_code_assumes():
    assert (PK_SX, PK_SY, PK_VHX, PK_VHY, PK_VPX, PK_VPY, PK_R, PK_RWH) == tuple(
        ROW_LAYOUT.index(k) for k in ("sx", "sy", "vhx", "vhy", "vpx", "vpy", "r", "rwh"))
    assert (B_LX, B_LY, B_RSUM, B_DVPX, B_DVPY, B_DVHX, B_DVHY, B_RW) == tuple(
        BUFFER_ORDER.index(k) * BUFFER_STRIDE
        for k in ("lx", "ly", "rsum", "dvpx", "dvpy", "dvhx", "dvhy", "rw"))


@nb.njit
def _gather(pk, pair_i, pair_j, pair_shift, buf, p, q, h00, h11):
    gather_four_pairs(pk, pair_i, pair_j, pair_shift, buf, np.uint64(p), np.uint64(q),
                      np.uint64(BUFFER_STRIDE), h00, h11)


@pytest.mark.parametrize("dtype", [np.int32, np.int64])
def test_gather_four_pairs_same_bits_as_scalar_code(dtype):
    rng = np.random.default_rng(7)
    n, npair = 300, 64
    # magnitudes over 30 decades and signed zeros, so that any reordering shows in the bits
    pk = (rng.standard_normal((n, 8)) * 10.0 ** rng.uniform(-15, 15, (n, 8)))
    pk[rng.random((n, 8)) < 0.05] = -0.0
    pair_i = np.sort(rng.integers(0, n, npair)).astype(dtype)
    pair_j = rng.integers(0, n, npair).astype(dtype)
    shift = rng.integers(-1, 2, (npair, 2)).astype(float)
    h00, h11 = 0.37, 1.9
    i, j = pair_i.astype(np.int64), pair_j.astype(np.int64)
    want = {
        B_LX: h00 * (pk[j, PK_SX] - pk[i, PK_SX] + shift[:, 0]),
        B_LY: h11 * (pk[j, PK_SY] - pk[i, PK_SY] + shift[:, 1]),
        B_RSUM: pk[i, PK_R] + pk[j, PK_R],
        B_DVPX: pk[j, PK_VPX] - pk[i, PK_VPX],
        B_DVPY: pk[j, PK_VPY] - pk[i, PK_VPY],
        B_DVHX: pk[j, PK_VHX] - pk[i, PK_VHX],
        B_DVHY: pk[j, PK_VHY] - pk[i, PK_VHY],
        B_RW: pk[i, PK_RWH] + pk[j, PK_RWH],
    }
    sentinel = 12345.678
    buf = np.full(CHUNK_BUFFERS * BUFFER_STRIDE, sentinel)
    # pairs 1..npair-4 (blocks that start off a multiple of 4) into slots q0.. of the buffers
    first, q0 = 1, 8
    last = first + 4 * ((npair - first) // 4)
    for p in range(first, last, 4):
        _gather(pk.ravel(), pair_i, pair_j, shift.ravel(), buf, p, q0 + p - first, h00, h11)
    written = np.zeros(buf.shape, bool)
    for offset, values in want.items():
        got = buf[offset + q0:offset + q0 + last - first]
        assert np.array_equal(got.view(np.int64), values[first:last].view(np.int64)), offset
        written[offset + q0:offset + q0 + last - first] = True
    assert np.all(buf[~written] == sentinel)


def _random_pairs(rng, npair):
    """A cloud of overlapping disks' pair data (about half the pairs in contact)."""
    n = 40
    s = rng.random((n, 2)) * 0.12
    radius = rng.uniform(0.03, 0.09, n)
    pk = np.empty((n, 8))
    pk[:, 0:2] = s
    pk[:, 2:6] = rng.standard_normal((n, 4)) * 0.1
    pk[:, 6] = radius
    pk[:, 7] = radius * rng.standard_normal(n)
    pair_i = np.sort(rng.integers(0, n - 1, npair)).astype(np.int32)
    pair_j = (pair_i + rng.integers(1, n - pair_i)).astype(np.int32)
    return pk, pair_i, pair_j


@pytest.mark.parametrize("npair", [1, 3, 4, 5, 11, 1024, 1031])
def test_pair_kernel_blocks_equal_the_scalar_path(npair):
    """The whole list at once (4-pair vector blocks and a remainder) against each pair as a
    list of its own (the scalar path only): forces, springs and sums, to the bit."""
    rng = np.random.default_rng(npair)
    pk, pair_i, pair_j = _random_pairs(rng, npair)
    shift = rng.integers(-1, 2, (npair, 2)) * 0.01      # small image shifts, to stay in reach
    sqm = rng.uniform(0.05, 0.2, npair)
    spring0 = rng.standard_normal(npair) * 1e-3
    args = (1.3, 1.1, 1e-4, -2e-4)
    law = (1000.0, 900.0, 0.7, 0.5, 1e-3)

    def run(sl):
        spring = spring0[sl].copy()
        f = np.zeros((len(spring), 2))
        fn = np.zeros(len(spring))
        ft = np.zeros(len(spring))
        sums = np.zeros(4)
        omax = pair_forces(pk, *args, pair_i[sl], pair_j[sl], shift[sl], sqm[sl], spring, f,
                           fn, ft, *law, sums, serial=True)
        return spring, f, fn, ft, omax

    whole = run(slice(None))
    if npair >= 11:                     # pairs in and out of contact both
        assert 0 < np.count_nonzero(whole[2]) < npair
    single = [run(slice(p, p + 1)) for p in range(npair)]
    for k in range(4):
        got = whole[k].reshape(npair, -1)
        want = np.concatenate([s[k].reshape(1, -1) for s in single])
        assert np.array_equal(got.view(np.int64), want.view(np.int64)), k
    assert whole[4] == max(s[4] for s in single)


def test_pair_kernel_takes_integer_cell_lengths():
    """h00, h11 given as Python ints are cast, as in the scalar code they replaced."""
    rng = np.random.default_rng(3)
    pk, pair_i, pair_j = _random_pairs(rng, 9)

    def run(h):
        f = np.zeros((9, 2))
        pair_forces(pk, h, h, 0.0, 0.0, pair_i, pair_j, np.zeros((9, 2)), np.ones(9),
                    np.zeros(9), f, np.zeros(9), np.zeros(9), 1000.0, 1000.0, 0.5, 0.5, 1e-3,
                    np.zeros(4), serial=True)
        return f

    assert np.array_equal(run(1), run(1.0))
    assert np.count_nonzero(run(1)) > 0


CHECKPOINT = Path(__file__).parent / "data" / "dem_checkpoint_v1.h5"


def frictional_run(steps: int):
    """The stored packing with friction and stirred grains (so that springs, slip and rotation
    all enter the kernels), run ``steps`` steps."""
    from sizeeffect.dem import ContactLaw
    from sizeeffect.dem.io import load_checkpoint
    sim = load_checkpoint(CHECKPOINT)
    sim.law = ContactLaw(k_n=sim.law.k_n, zeta=sim.law.zeta, mu=0.5)
    rng = np.random.default_rng(np.random.SeedSequence(7))
    sim.state.v += rng.normal(0.0, 0.02, sim.state.v.shape)
    sim.state.forces_valid = False
    sim.run(steps)
    return sim


_STATE_FIELDS = ("s", "v", "omega", "force", "stress")


def test_engine_without_jit_gives_the_compiled_bits(tmp_path):
    """``NUMBA_DISABLE_JIT=1`` (numba's debugging mode: every kernel as plain Python) runs the
    engine, the first pass in its scalar loop, and gives the compiled engine's state to the
    bit: the vector pass, LLVM's vectorised loops and the Python operations agree."""
    steps, out = 60, tmp_path / "python.npz"
    script = ("import sys, numpy as np; sys.path.insert(0, sys.argv[1]); "
              "from test_dem_simd import frictional_run, _STATE_FIELDS; "
              "st = frictional_run(int(sys.argv[2])).state; "
              "np.savez(sys.argv[3], **{k: getattr(st, k) for k in _STATE_FIELDS})")
    subprocess.run([sys.executable, "-c", script, str(Path(__file__).parent), str(steps),
                    str(out)], env={**os.environ, "NUMBA_DISABLE_JIT": "1"}, check=True,
                   timeout=600)
    sim = frictional_run(steps)
    assert sim.state.contacts.i.size > 100          # a packing with contacts
    assert np.count_nonzero(sim.state.omega) > 0    # friction turned the grains
    got = np.load(out)
    for name in _STATE_FIELDS:
        want = getattr(sim.state, name)
        assert np.array_equal(got[name].view(np.int64), want.view(np.int64)), name

"""Hand-written vector code for the first pass of the pair kernel (:mod:`.contacts`).

numba leaves LLVM's SLP vectoriser off and its loop vectoriser does not gather, so the first
pass read a pair's two packed grain rows with 16 scalar loads and wrote its eight terms with
eight scalar stores.  :func:`gather_four_pairs` reads each row with two 4-wide loads, forms
the differences and sums in vector registers, transposes four pairs' terms and writes each
buffer with one 4-wide store.  Every lane is the very IEEE operation of the scalar code, in
the same order, so the results are the same bits for every input that is not NaN (an
``i + j`` of two NaNs may keep the other NaN's payload: IEEE addition is commutative except
for which NaN survives; a NaN in the state is a blow-up, which the engine reports)
(docs/PERFORMANCE.md, issue 14 "sixth pass"; ``tests/test_dem_simd.py``).
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

_I32 = ir.IntType(32)
_I64 = ir.IntType(64)
_V4 = ir.VectorType(ir.DoubleType(), 4)

#: the packed row (:func:`.contacts.pack_particles`) this code assumes:
#: s x, y; vh x, y | vp x, y; R; R w  (lanes 0-3 and 4-5 give j - i, lanes 6-7 i + j)
ROW_LAYOUT = ("sx", "sy", "vhx", "vhy", "vpx", "vpy", "r", "rwh")
#: the work buffers it writes, in order, at ``q + k * stride``
#: (:data:`.contacts.CHUNK_BUFFERS`' first eight)
BUFFER_ORDER = ("lx", "ly", "rsum", "dvpx", "dvpy", "dvhx", "dvhy", "rw")


def _mask(*lanes):
    return ir.Constant(ir.VectorType(_I32, len(lanes)), list(lanes))


def _splat(builder, x):
    v = builder.insert_element(ir.Constant(_V4, ir.Undefined), x, ir.Constant(_I32, 0))
    return builder.shuffle_vector(v, ir.Constant(_V4, ir.Undefined), _mask(0, 0, 0, 0))


def _transpose(builder, rows):
    """Four 4-vectors (one a pair) -> four 4-vectors (one a term)."""
    sh = builder.shuffle_vector
    t0 = sh(rows[0], rows[1], _mask(0, 4, 2, 6))
    t1 = sh(rows[0], rows[1], _mask(1, 5, 3, 7))
    t2 = sh(rows[2], rows[3], _mask(0, 4, 2, 6))
    t3 = sh(rows[2], rows[3], _mask(1, 5, 3, 7))
    return (sh(t0, t2, _mask(0, 1, 4, 5)), sh(t1, t3, _mask(0, 1, 4, 5)),
            sh(t0, t2, _mask(2, 3, 6, 7)), sh(t1, t3, _mask(2, 3, 6, 7)))


def _is_flat(a, dtype):
    return isinstance(a, types.Array) and a.ndim == 1 and a.dtype == dtype and a.layout == "C"


@intrinsic
def gather_four_pairs(typingctx, pk, pair_i, pair_j, pair_shift, buf, p, q, stride, h00, h11):
    """First pass of the pair kernel for pairs ``p..p+3`` into buffer slots ``q..q+3``.

    ``pk``: flat packed rows (8 floats a grain, :data:`ROW_LAYOUT`); ``pair_i``, ``pair_j``:
    grain indices (both int32 or both int64, >= 0); ``pair_shift``: flat (2P) periodic image
    shifts; ``h00``, ``h11``: the cell's diagonal (cast to float64).  Writes, at ``buf[q + k * stride]`` for the k-th name of
    :data:`BUFFER_ORDER`: l = h (s_j - s_i + shift) (x, y), R_i + R_j, vp_j - vp_i, vh_j - vh_i,
    R_i w_i + R_j w_j.  ``p``, ``q``, ``stride``: cast to uint64.  No bounds check: the caller keeps
    every index in range."""
    indices = [a for a in (pair_i, pair_j) if isinstance(a, types.Array)]
    if not (_is_flat(pk, types.float64) and _is_flat(pair_shift, types.float64)
            and _is_flat(buf, types.float64) and len(indices) == 2
            and pair_i.dtype in (types.int32, types.int64)
            and all(_is_flat(a, pair_i.dtype) for a in indices)):
        return None
    sig = types.none(pk, pair_i, pair_j, pair_shift, buf, types.uint64, types.uint64,
                     types.uint64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        pkd, pid, pjd, shd, bufd = (
            context.make_array(signature.args[k])(context, builder, args[k]).data
            for k in range(5))
        p, q, stride, h00, h11 = args[5:]

        def const(k):
            return ir.Constant(_I64, k)

        def load4(base, offset):
            ptr = builder.bitcast(builder.gep(base, [offset]), _V4.as_pointer())
            return builder.load(ptr, align=8)

        def row(index_data, pair):
            index = builder.load(builder.gep(index_data, [pair]))
            if index.type.width < 64:
                index = builder.zext(index, _I64)
            return builder.shl(index, const(3))

        lo, hi = [], []
        for k in range(4):
            pair = builder.add(p, const(k))
            i8, j8 = row(pid, pair), row(pjd, pair)
            i_hi = load4(pkd, builder.add(i8, const(4)))
            j_hi = load4(pkd, builder.add(j8, const(4)))
            lo.append(builder.fsub(load4(pkd, j8), load4(pkd, i8)))
            hi.append(builder.shuffle_vector(builder.fsub(j_hi, i_hi), builder.fadd(i_hi, j_hi),
                                             _mask(0, 1, 6, 7)))
        dsx, dsy, dvhx, dvhy = _transpose(builder, lo)
        dvpx, dvpy, rsum, rw = _transpose(builder, hi)
        p2 = builder.shl(p, const(1))
        s01 = load4(shd, p2)
        s23 = load4(shd, builder.add(p2, const(4)))
        shift_x = builder.shuffle_vector(s01, s23, _mask(0, 2, 4, 6))
        shift_y = builder.shuffle_vector(s01, s23, _mask(1, 3, 5, 7))
        lx = builder.fmul(_splat(builder, h00), builder.fadd(dsx, shift_x))
        ly = builder.fmul(_splat(builder, h11), builder.fadd(dsy, shift_y))
        terms = {"lx": lx, "ly": ly, "rsum": rsum, "dvpx": dvpx, "dvpy": dvpy, "dvhx": dvhx,
                 "dvhy": dvhy, "rw": rw}
        for k, name in enumerate(BUFFER_ORDER):
            v = terms[name]
            at = builder.add(q, builder.mul(stride, const(k)))
            builder.store(v, builder.bitcast(builder.gep(bufd, [at]), _V4.as_pointer()),
                          align=8)
        return context.get_dummy_value()

    return sig, codegen


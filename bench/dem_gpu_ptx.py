"""Compile every CUDA kernel of the DEM for sm_90 (H100) without a GPU and report ptxas's
registers and spills per kernel (issue 18: the check that needs no device).

    PYTHONPATH=src python bench/dem_gpu_ptx.py

Needs numba-cuda and an NVVM (e.g. ``pip install numba-cuda "nvidia-cuda-nvcc-cu12"``) and
``ptxas`` on PATH; no driver: the current device is stubbed as compute capability 9.0.  Writes
the PTX and cubins to a temporary directory; one line per kernel on stdout.
"""

import subprocess
import sys
import tempfile

import numba
import numba.cuda.dispatcher as _d
import numpy as np
from numba import cuda, types


class _Dev:
    compute_capability = (9, 0)


_d.get_current_device = lambda: _Dev()        # compile for sm_90 with no driver

from sizeeffect import dem  # noqa: E402
from sizeeffect.dem.gpu import grid as G  # noqa: E402
from sizeeffect.dem.gpu import kernels as K  # noqa: E402
from sizeeffect.dem.gpu import runner as R  # noqa: E402

OUT = tempfile.mkdtemp(prefix="dem_ptx_")


class _HostBatch(R.DeviceBatch):
    """A DeviceBatch whose "device" arrays stay on the host: their types for compile_ptx."""

    def __init__(self, sims):
        class _Copy:
            @staticmethod
            def to_device(a):
                return a
        self.cuda = _Copy
        self.sims = sims
        self.threads = 128
        self.m = R.MAX_NEIGHBORS
        self.upload()


def comp(name, fn, args):
    ptx, _ = cuda.compile_ptx(fn, tuple(args), cc=(9, 0))
    path = f"{OUT}/{name}.ptx"
    with open(path, "w") as f:
        f.write(ptx)
    out = subprocess.run(["ptxas", "-arch=sm_90", "-v", path, "-o", f"{OUT}/{name}.cubin"],
                         capture_output=True, text=True)
    info = [ln.split(":", 1)[-1].strip() for ln in (out.stdout + out.stderr).splitlines()
            if "registers" in ln or "spill" in ln]
    print(f"{name:14s} rc={out.returncode} " + " | ".join(info[-2:]), flush=True)


def main():
    rng = np.random.default_rng(1)
    g = np.arange(6) + 0.5
    st = dem.make_state(np.c_[np.repeat(g, 6), np.tile(g, 6)], dem.sample_diameters(36, rng),
                        (6, 6))
    h = _HostBatch([dem.Simulation(st)]).host

    def T(k):
        return numba.typeof(h[k])

    i64, f64, part = types.int64, types.float64[::1], types.float64[:, ::1]
    for tpb in (128, 256):
        comp(f"step{tpb}", K.make_step_kernel(tpb).py_func,
             [T("todo"), types.boolean, types.boolean] + [T(k) for k in R.DeviceBatch._ORDER])
    comp("normal_forces", K.normal_forces_kernel.py_func, [T("pf"), T("spring")])
    comp("pre", G._pre.py_func, [f64, T("lengths"), T("ref_len"), T("num"), i64,
                                 types.boolean, f64])
    comp("zero_cells", G._zero_cells.py_func, [f64, T("cstart")])
    comp("count", G._count.py_func, [f64, i64, T("s"), T("cstart"), T("cell_of")])
    comp("scan", G._scan.py_func, [f64, T("cstart"), T("cfill")])
    comp("fill", G._fill.py_func, [f64, i64, T("cfill"), T("members"), T("cell_of")])
    comp("rows", G._rows.py_func, [f64, i64] + [T(k) for k in (
        "s", "radius", "nbr", "nsh", "ncnt", "spring", "nbr_old", "spring_old", "cstart",
        "members", "cell_of", "lengths", "ref_len", "ref_s", "pk", "num")])
    comp("pack", G._pack.py_func, [f64, i64] + [T(k) for k in ("s", "v", "w", "radius", "pk",
                                                                 "wh")])
    for tpb in (128, 256):
        forces, drift = G.make_grain_kernels(tpb)
        comp(f"forces{tpb}", forces.py_func, [f64, i64] + [T(k) for k in (
            "pk", "wh", "lengths", "rate", "nbr", "nsh", "ncnt", "spring", "pf", "mass",
            "radius", "inv_mass", "inv_inertia", "force", "torque", "v", "w", "num")]
            + [types.float64, types.float64, part])
        comp(f"drift{tpb}", drift.py_func, [f64, i64] + [T(k) for k in (
            "s", "v", "w", "force", "torque", "inv_mass", "inv_inertia", "radius", "pk", "wh",
            "ref_s", "lengths", "num")] + [part])
    comp("reduce", G._reduce.py_func, [f64, part, i64, f64, i64])
    comp("init_post", G._init_post.py_func, [f64, f64, T("lengths"), T("stress"),
                                             T("stress_prev")])
    comp("first", G._first.py_func, [f64] + [T(k) for k in (
        "lengths", "rate", "stress_prev", "ckind", "cvalue", "cmass", "cmaxr", "num")])
    comp("post", G._post.py_func, [f64, f64, i64, i64, f64] + [T(k) for k in (
        "lengths", "rate", "stress", "stress_prev", "ckind", "cvalue", "cmass", "cmaxr", "num",
        "every", "acc")])
    comp("info", G._info.py_func, [f64, T("info")])


if __name__ == "__main__":
    sys.exit(main())

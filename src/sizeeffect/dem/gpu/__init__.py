"""CUDA backend of the DEM engine (numba-cuda; ``pip install "sizeeffect[gpu]"``).

``Simulation(..., backend="cuda")`` runs :meth:`Simulation.run` on an NVIDIA GPU (or in
numba-cuda's simulator, NUMBA_ENABLE_CUDASIM=1) with the CPU engine's state, contact law,
cell control and checkpoints; :func:`run_batch` advances many samples in one launch.
Nothing here is imported by the CPU engine: numba-cuda is needed only when a backend "cuda"
is asked for (:func:`require`).  Kernels: :mod:`.kernels`; host side: :mod:`.runner`.
"""

from __future__ import annotations

from ...errors import InputError


def require() -> None:
    """InputError (one line) unless numba-cuda is installed and a device (or the simulator)
    is there."""
    try:
        from numba import cuda
    except ImportError:
        raise InputError("backend 'cuda' needs numba-cuda: pip install 'sizeeffect[gpu]'") \
            from None
    try:
        ok = cuda.is_available()
    except Exception:  # a broken driver or toolkit: same answer
        ok = False
    if not ok:
        raise InputError("backend 'cuda': no CUDA device found (set NUMBA_ENABLE_CUDASIM=1 "
                         "to run the kernels in numba-cuda's simulator)")


def run_batch(sims, nsteps: int, threads: int | None = None):
    """Advance the simulations ``sims`` (each its own state, law, control, dt) by ``nsteps``
    steps together, one thread block per sample; states written back.  Returns (steps,
    rebuilds, wall seconds).  The same bits as running each alone with the same threads
    (None: :func:`.runner.default_threads`)."""
    require()
    from .runner import run_batch as _run
    return _run(sims, nsteps, threads)


__all__ = ["require", "run_batch"]

"""Host side of the CUDA backend: DemStates to device arrays and back, chunked launches.

:class:`DeviceBatch` holds B samples on the device (padded to the largest N) and advances them
together (:meth:`DeviceBatch.run`: one launch per chunk of steps, one thread block a sample);
:meth:`DeviceBatch.download` writes each state back (the same :class:`..particles.DemState`,
contact list, springs and pair forces as the CPU engine leaves), for checkpoints,
measurements and records.  :func:`run_simulation` is :meth:`Simulation.run` on the device.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...errors import InputError
from ..contacts import pair_sqrt_mass
from ..neighbors import INDEX, ContactList, build_csr
from . import kernels as K

#: threads per block (one block per sample) on a device
THREADS = 128
#: threads per block in numba-cuda's simulator (each simulated thread is a Python thread)
SIM_THREADS = 8
#: neighbour slots per grain (a grain of D_max touches at most ~13 of D_min/3 within the skin)
MAX_NEIGHBORS = 32
#: steps per launch: status and overlap come back to the host this often
CHUNK_STEPS = 2000
#: a lone sample of at least this many grains runs on the whole device, a kernel per phase
#: (:class:`DeviceSample`); below, one thread block (one streaming multiprocessor) holds it.
#: A design choice (128 blocks of 128 grains ~ the 132 SMs of an H100), not a measured one
MULTI_BLOCK_N = 16384


def _rows_from_contacts(c: ContactList, n: int, m: int):
    """Full per-grain rows (partners increasing) from a CPU contact list: partner index,
    image shift of the canonical pair (i < j), spring, pair force (fx, fy, fn, ft)."""
    i = np.asarray(c.i, np.int64)
    j = np.asarray(c.j, np.int64)
    owner = np.concatenate([i, j])
    partner = np.concatenate([j, i])
    pair = np.concatenate([np.arange(i.size), np.arange(i.size)])
    order = np.lexsort((partner, owner))
    owner, partner, pair = owner[order], partner[order], pair[order]
    count = np.bincount(owner, minlength=n)
    if count.size and count.max() > m:
        raise InputError(f"cuda backend: a grain has {count.max()} neighbours, more than "
                         f"max_neighbors = {m}")
    start = np.concatenate([[0], np.cumsum(count)])[:-1]
    slot = np.arange(owner.size) - start[owner]
    nbr = np.zeros((n, m), np.int32)
    nsh = np.zeros((n, m, 2))
    spring = np.zeros((n, m))
    pf = np.zeros((n, m, 4))
    nbr[owner, slot] = partner
    nsh[owner, slot] = c.shift[pair]
    spring[owner, slot] = c.spring[pair]
    if c.f.shape[0] == i.size:
        pf[owner, slot, 0:2] = c.f[pair]
        pf[owner, slot, 2] = c.fn[pair]
        pf[owner, slot, 3] = c.ft[pair]
    return nbr, nsh, count.astype(np.int32), spring, pf


def own_slots(nbr: np.ndarray, cnt: np.ndarray):
    """(grain i, slot) of every pair i < j in full rows ``nbr`` (N, M) with ``cnt`` (N,)
    partners, in the order of the CPU contact list (i, then j increasing)."""
    n, m = nbr.shape
    own = (nbr > np.arange(n)[:, None]) & (np.arange(m)[None, :] < cnt[:, None])
    pi, slot = np.nonzero(own)
    return pi.astype(INDEX), slot


def default_threads() -> int:
    """Threads per block when none are asked for: :data:`THREADS` on a device,
    :data:`SIM_THREADS` in the simulator (the bits depend on it)."""
    from numba import config
    return SIM_THREADS if config.ENABLE_CUDASIM else THREADS


class DeviceBatch:
    """B simulations (:class:`..integrate.Simulation`) resident on the device.

    Each keeps its own state, law, control, time step and skin; they advance together.
    ``threads``: threads per block (a power of two; the bits depend on it, not on B; None:
    :func:`default_threads`); ``max_neighbors``: row width.
    """

    def __init__(self, sims, threads: int | None = None, max_neighbors: int = MAX_NEIGHBORS):
        from numba import cuda
        self.cuda = cuda
        self.sims = list(sims)
        if not self.sims:
            raise InputError("cuda backend: no simulations to run")
        self.threads = default_threads() if threads is None else int(threads)
        self.m = int(max_neighbors)
        self.kernel = K.make_step_kernel(self.threads)
        self.upload()

    # ---- host <-> device ---------------------------------------------------------------
    def upload(self) -> None:
        """Copy every state to the device (its list, springs and reference included)."""
        sims = self.sims
        bsz = len(sims)
        nmax = max(s.state.n for s in sims)
        m = self.m
        host = {
            "n": np.array([s.state.n for s in sims], np.int32),
            "s": np.zeros((bsz, nmax, 2)), "v": np.zeros((bsz, nmax, 2)),
            "w": np.zeros((bsz, nmax)), "force": np.zeros((bsz, nmax, 2)),
            "torque": np.zeros((bsz, nmax)), "radius": np.zeros((bsz, nmax)),
            "mass": np.ones((bsz, nmax)), "inv_mass": np.ones((bsz, nmax)),
            "inv_inertia": np.ones((bsz, nmax)), "pk": np.zeros((bsz, nmax, 8)),
            "wh": np.zeros((bsz, nmax)), "ref_s": np.zeros((bsz, nmax, 2)),
            "nbr": np.zeros((bsz, nmax, m), np.int32), "nsh": np.zeros((bsz, nmax, m, 2)),
            "ncnt": np.zeros((bsz, nmax), np.int32), "spring": np.zeros((bsz, nmax, m)),
            "pf": np.zeros((bsz, nmax, m, 4)), "nbr_old": np.zeros((bsz, nmax, m), np.int32),
            "spring_old": np.zeros((bsz, nmax, m)), "members": np.zeros((bsz, nmax), np.int32),
            "cell_of": np.zeros((bsz, nmax), np.int32),
            "lengths": np.zeros((bsz, 2)), "rate": np.zeros((bsz, 2)),
            "stress": np.zeros((bsz, 2, 2)), "stress_prev": np.zeros((bsz, 2, 2)),
            "ref_len": np.zeros((bsz, 2)), "ckind": np.zeros((bsz, 2), np.int64),
            "cvalue": np.zeros((bsz, 2)), "cmass": np.ones((bsz, 2)),
            "cmaxr": np.zeros((bsz, 2)), "num": np.zeros((bsz, K.N_NUM)),
        }
        ncell = 1
        self.do_init = []
        self.rebuild_now = []
        for b, sim in enumerate(sims):
            sim.check_runnable()
            st = sim.state
            n = st.n
            c = st.contacts
            host["s"][b, :n] = st.s
            host["v"][b, :n] = st.v
            host["w"][b, :n] = st.omega
            host["force"][b, :n] = st.force
            host["torque"][b, :n] = st.torque
            host["radius"][b, :n] = st.radius
            host["mass"][b, :n] = st.mass
            host["inv_mass"][b, :n] = 1.0 / st.mass
            host["inv_inertia"][b, :n] = 1.0 / st.inertia
            host["ref_s"][b, :n] = c.ref_s
            nbr, nsh, cnt, spring, pf = _rows_from_contacts(c, n, m)
            host["nbr"][b, :n] = nbr
            host["nsh"][b, :n] = nsh
            host["ncnt"][b, :n] = cnt
            host["spring"][b, :n] = spring
            host["pf"][b, :n] = pf
            host["lengths"][b] = (st.h[0, 0], st.h[1, 1])
            host["rate"][b] = st.rate
            host["stress"][b] = st.stress
            host["stress_prev"][b] = st.stress_prev
            host["ref_len"][b] = (c.ref_h[0, 0], c.ref_h[1, 1])
            kind, value, cmass, maxr = sim.control.arrays()
            host["ckind"][b] = kind
            host["cvalue"][b] = value
            host["cmass"][b] = cmass
            host["cmaxr"][b] = maxr
            law = sim.law
            cut = 2.0 * st.radius.max() + sim.skin
            host["num"][b] = [law.k_n, law.kt, 2.0 * law.zeta * math.sqrt(law.k_n), law.mu,
                              sim.dt, sim.skin, 0.0, cut]
            from ..integrate import OVERLAP_LIMIT
            host["num"][b, K.NUM_OLIM] = OVERLAP_LIMIT * 2.0 * st.radius.min()
            # grid capacity: the cell may grow to twice its size per axis before a launch
            ncell = max(ncell, (int(2 * st.h[0, 0] / cut) + 1) * (int(2 * st.h[1, 1] / cut) + 1))
            self.do_init.append(not st.forces_valid)
            self.rebuild_now.append(not c.valid)
        host["cstart"] = np.zeros((bsz, ncell + 1), np.int32)
        host["cfill"] = np.zeros((bsz, ncell + 1), np.int32)
        host["info"] = np.zeros((bsz, 4))
        host["todo"] = np.zeros(bsz, np.int64)
        host["every"] = np.zeros(bsz, np.int64)
        host["acc"] = np.zeros((bsz, 3))
        self.host = host
        self.dev = {k: self.cuda.to_device(a) for k, a in host.items()}

    _ORDER = ("n", "s", "v", "w", "force", "torque", "radius", "mass", "inv_mass",
              "inv_inertia", "pk", "wh", "ref_s", "nbr", "nsh", "ncnt", "spring", "pf",
              "nbr_old", "spring_old", "cstart", "cfill", "members", "cell_of", "lengths",
              "rate", "stress", "stress_prev", "ref_len", "ckind", "cvalue", "cmass", "cmaxr",
              "num", "every", "acc", "info")

    def _launch(self, nsteps, do_init: bool, rebuild_now: bool) -> np.ndarray:
        """One launch: sample b advances nsteps[b] steps (an int: the same for all);
        returns info (B, 4): status, steps done, rebuilds, max overlap."""
        d = self.dev
        todo = np.broadcast_to(np.asarray(nsteps, np.int64), (len(self.sims),))
        d["todo"].copy_to_device(np.ascontiguousarray(todo))
        self.kernel[len(self.sims), self.threads](d["todo"], do_init, rebuild_now,
                                                  *(d[k] for k in self._ORDER))
        return d["info"].copy_to_host()

    def stage(self) -> np.ndarray | None:
        """Bring every sample to the same stage (list built, forces evaluated) with a
        launch of no steps, so that later launches need no per-sample start flags.
        Returns that launch's info (B, 4), None when no launch was needed."""
        if not (any(self.do_init) or any(self.rebuild_now)):
            return None
        info = self._launch(0, any(self.do_init), any(self.rebuild_now))
        self.do_init = [False] * len(self.sims)
        self.rebuild_now = [False] * len(self.sims)
        return info

    def set_sampling(self, every, acc) -> None:
        """Stress samples of the biaxial test: sample b adds its (sigma_xx, sigma_yy, 1) to
        its window sums every ``every[b]`` steps of a launch (0: never); ``acc`` (B, 3) the
        sums to start from."""
        self.dev["every"].copy_to_device(np.asarray(every, np.int64))
        self.dev["acc"].copy_to_device(np.ascontiguousarray(acc, dtype=np.float64))

    def window_sums(self) -> np.ndarray:
        """The window sums (B, 3) on the device."""
        return self.dev["acc"].copy_to_host()

    def row_data(self):
        """What a record row needs, from the device: cell lengths (B, 2), window sums
        (B, 3), partners (B, N, M), partner counts (B, N) and normal forces (B, N, M)."""
        d = self.dev
        if "fn" not in d:
            d["fn"] = self.cuda.device_array(d["nbr"].shape, np.float64)
        K.normal_forces_kernel[len(self.sims), self.threads](d["pf"], d["fn"])
        return (d["lengths"].copy_to_host(), d["acc"].copy_to_host(), d["nbr"].copy_to_host(),
                d["ncnt"].copy_to_host(), d["fn"].copy_to_host())

    def run(self, nsteps: int, chunk: int = CHUNK_STEPS):
        """Advance every sample ``nsteps`` steps (chunks of ``chunk`` steps per launch);
        returns (steps done, rebuilds, wall seconds) and leaves the states on the device
        (:meth:`download` brings them back).  Raises the first sample's blow-up after
        writing every state back."""
        nsteps = int(nsteps)
        if nsteps < 0:
            raise InputError(f"run: nsteps must be >= 0, got {nsteps}")
        if len(set(self.do_init)) > 1 or len(set(self.rebuild_now)) > 1:
            # states at different stages: bring the lagging ones to the same stage first
            self._launch(0, True, True)
            self.do_init = [False] * len(self.sims)
            self.rebuild_now = [False] * len(self.sims)
        t0 = time.perf_counter()
        done = 0
        rebuilds = 0
        first = True
        while first or done < nsteps:
            k = min(chunk, nsteps - done)
            info = self._launch(k, self.do_init[0] if first else False,
                                self.rebuild_now[0] if first else False)
            first = False
            self.do_init = [False] * len(self.sims)
            self.rebuild_now = [False] * len(self.sims)
            rebuilds += int(info[:, 2].max())
            status = info[:, 0].astype(int)
            self._last_info = info
            if status.any():
                self._steps = done + info[:, 1].astype(int)
                self.download(info[:, 1].astype(int))
                b = int(np.flatnonzero(status)[0])
                self._raise(b, int(status[b]), info[b, 3])
            done += k
            if k == 0:
                break
        self.cuda.synchronize()
        return done, rebuilds, time.perf_counter() - t0

    def _raise(self, b: int, status: int, omax: float):
        sim = self.sims[b]
        where = f" (sample {b} of the batch)" if len(self.sims) > 1 else ""
        if status == K.ROW_OVERFLOW:
            sim.state.forces_valid = False
            raise InputError(f"cuda backend{where}: a grain has more than max_neighbors = "
                             f"{self.m} neighbours; raise max_neighbors")
        if status == K.GRID_OVERFLOW:
            sim.state.forces_valid = False
            raise InputError(f"cuda backend{where}: the cell more than doubled within one "
                             f"launch; run fewer steps per call")
        try:
            sim.finish(status, omax)
        except Exception as exc:
            if where:
                raise type(exc)(str(exc) + where, exc.step, exc.cause) from None
            raise

    def download(self, done=None) -> None:
        """Write the device states back into the simulations' DemStates; ``done`` (B,)
        steps to count per sample (time and step advance)."""
        h = {k: self.dev[k].copy_to_host() for k in
             ("s", "v", "w", "force", "torque", "ref_s", "nbr", "nsh", "ncnt", "spring", "pf",
              "lengths", "rate", "stress", "stress_prev", "ref_len")}
        for b, sim in enumerate(self.sims):
            st = sim.state
            n = st.n
            st.s[:] = h["s"][b, :n]
            st.v[:] = h["v"][b, :n]
            st.omega[:] = h["w"][b, :n]
            st.force[:] = h["force"][b, :n]
            st.torque[:] = h["torque"][b, :n]
            st.rate[:] = h["rate"][b]
            st.stress[:] = h["stress"][b]
            st.stress_prev[:] = h["stress_prev"][b]
            st.h = np.diag(h["lengths"][b])
            pi, slot = own_slots(h["nbr"][b, :n], h["ncnt"][b, :n])
            pj = h["nbr"][b, :n][pi, slot].astype(INDEX)
            pf = h["pf"][b, :n][pi, slot]
            row_start, j_start, j_pair = build_csr(pi, pj, n)
            st.contacts = ContactList(
                i=pi, j=pj, shift=h["nsh"][b, :n][pi, slot].copy(),
                sqrt_mass=pair_sqrt_mass(st.mass, pi, pj), spring=h["spring"][b, :n][pi, slot],
                f=pf[:, 0:2].copy(), fn=pf[:, 2].copy(), ft=pf[:, 3].copy(),
                row_start=row_start, j_start=j_start, j_pair=j_pair,
                ref_s=h["ref_s"][b, :n].copy(), ref_h=np.diag(h["ref_len"][b]), valid=True)
            if done is not None:
                st.step += int(done[b])
                st.time += int(done[b]) * sim.dt
            st.forces_valid = True


class DeviceSample(DeviceBatch):
    """One sample on the whole device: every step a sequence of launches over the grid, a
    kernel per phase (:mod:`.grid`); the rest (upload, download, test sampling, record rows)
    is :class:`DeviceBatch`'s.  The bits are those of every run of it (fixed-order sums, set
    by N and ``threads``), not those of the one-block kernel."""

    def __init__(self, sim, threads: int | None = None, max_neighbors: int = MAX_NEIGHBORS):
        super().__init__([sim], threads, max_neighbors)
        from . import grid as G
        self.grid = G
        n = sim.state.n
        blocks = (n + self.threads - 1) // self.threads
        cuda = self.cuda
        self.dev["ctl"] = cuda.to_device(np.zeros(G.N_CTL))
        self.dev["part"] = cuda.to_device(np.zeros((blocks, K.NRED)))
        self.dev["tot"] = cuda.to_device(np.zeros(K.NRED))
        self.dev["area_len"] = cuda.to_device(np.zeros(2))

    def _launch(self, nsteps, do_init: bool, rebuild_now: bool) -> np.ndarray:
        k = int(np.broadcast_to(np.asarray(nsteps, np.int64), (1,))[0])
        self.grid.advance(self.dev, self.sims[0].state.n, self.threads,
                          float(self.host["num"][0, K.NUM_DT]), k, do_init, rebuild_now)
        return self.dev["info"].copy_to_host()


def device_batch(sims, threads: int | None = None):
    """The device holder for ``sims``: a :class:`DeviceSample` for one sample of at least
    :data:`MULTI_BLOCK_N` grains, else a :class:`DeviceBatch`."""
    sims = list(sims)
    if len(sims) == 1 and sims[0].state.n >= MULTI_BLOCK_N:
        return DeviceSample(sims[0], threads)
    return DeviceBatch(sims, threads)


def run_simulation(sim, nsteps: int):
    """:meth:`Simulation.run` on the device: upload, advance, download."""
    from ..integrate import RunStats
    batch = device_batch([sim], threads=sim.gpu_threads)
    done, rebuilds, wall = batch.run(nsteps)
    batch.download([done])
    return RunStats(steps=done, rebuilds=rebuilds, wall_s=wall)


def run_batch(sims, nsteps: int, threads: int | None = None):
    """Advance several simulations ``nsteps`` steps in one launch per chunk (batched mode);
    their states are written back.  Returns (steps, rebuilds, wall seconds).  A lone
    sample of :data:`MULTI_BLOCK_N` grains or more runs on the whole device."""
    batch = device_batch(sims, threads=threads)
    done, rebuilds, wall = batch.run(nsteps)
    batch.download([done] * len(batch.sims))
    return done, rebuilds, wall

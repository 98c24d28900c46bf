"""Biaxial tests on the device: the CUDA side of :class:`..biaxial.BiaxialTest`.

Each launch advances every test to the end of its record window (or of its step budget)
with the stress samples and the window sums on the device (the kernel's ``every`` / ``acc``:
sigma_xx, sigma_yy of every ``sample_steps``-th step, as the CPU loop samples them).  At a
window's end only what its row needs comes back — cell lengths, window sums, each grain's
partners and normal forces — and the row, the peak and the stopping rule are computed by the
CPU test's own :func:`..biaxial.record_row` (z, Z* from the normal forces).  The whole state
comes back once, at the end of :func:`advance_tests`.

Several tests advance together, one thread block each (a batch: e.g. the pending samples of
one size of a campaign); a test that blows up ends with its error and the others go on.
"""

from __future__ import annotations

import time

import numpy as np

from ..biaxial import CURVE_COLUMNS, record_row
from .runner import device_batch, own_slots


def _advance_clock(clock: np.ndarray, steps: int, sample_steps: int, dt: float) -> None:
    """clock [step, time] += steps, the time summed per ``sample_steps`` as the CPU loop
    sums it (the same bits)."""
    for _ in range(steps // sample_steps):
        clock[1] += sample_steps * dt
    rest = steps % sample_steps
    if rest:
        clock[1] += rest * dt
    clock[0] += steps


def advance_tests(tests, max_rows: int | None = None, max_steps: int | None = None,
                  threads: int | None = None):
    """Advance running :class:`..biaxial.BiaxialTest` s together on the device, by whole
    record windows, until each stops on its rule, has written ``max_rows`` more rows or has
    done ``max_steps`` more steps (rounded up to whole stress samples, as the CPU loop does;
    None: no limit).  Rows, peak, status, window sums and states are written back into the
    tests.  Returns [(steps done, rows written, error or None)] in the order of ``tests``;
    a test's error (a :class:`..integrate.BlowUpError`, or an InputError of the backend)
    ends that test only.  ``threads``: per block (None: :func:`.runner.default_threads`)."""
    from . import require
    require()
    out = [(0, 0, None)] * len(tests)
    live = [k for k, t in enumerate(tests) if t.status == "running"]
    if not live:
        return out
    run = [tests[k] for k in live]
    for t in run:
        t.sim.check_runnable()
    nb = len(run)
    specs = [t._spec() for t in run]
    batch = device_batch([t.sim for t in run], threads=threads)
    batch.set_sampling([sp.sample_steps for sp in specs], np.array([t.acc for t in run]))
    clocks = [np.array([float(t.sim.state.step), t.sim.state.time]) for t in run]
    peaks = [t.peak_array() for t in run]
    rows = [[] for _ in run]
    stops = [0] * nb
    done = np.zeros(nb, np.int64)
    errors = [None] * nb
    active = np.ones(nb, bool)

    def fail(b, status, omax):
        run[b].sim.state.step = int(clocks[b][0])
        try:
            batch._raise(b, status, omax)
        except Exception as exc:  # BlowUpError or the backend's InputError: this test only
            errors[b] = exc
        active[b] = False

    info = batch.stage()
    if info is not None:
        for b in np.flatnonzero(info[:, 0]):
            fail(b, int(info[b, 0]), info[b, 3])
    while True:
        todo = np.zeros(nb, np.int64)
        for b in np.flatnonzero(active):
            sp = specs[b]
            k = sp.steps_per_row - (int(clocks[b][0]) - sp.step0) % sp.steps_per_row
            if max_steps is not None:
                left = max_steps - int(done[b])
                if left <= 0:
                    active[b] = False
                    continue
                k = min(k, -(-left // sp.sample_steps) * sp.sample_steps)
            todo[b] = k
        if not todo.any():
            break
        info = batch._launch(todo, False, False)
        at_row = []
        for b in np.flatnonzero(todo):
            sp = specs[b]
            k = int(info[b, 1])
            _advance_clock(clocks[b], k, sp.sample_steps, run[b].sim.dt)
            if int(info[b, 0]) != 0:
                fail(b, int(info[b, 0]), info[b, 3])
                continue
            done[b] += k
            if (int(clocks[b][0]) - sp.step0) % sp.steps_per_row == 0:
                at_row.append(b)
        if not at_row:
            continue
        lengths, acc, nbr, ncnt, fn_rows = batch.row_data()
        for b in at_row:
            n = run[b].sim.state.n
            pi, slot = own_slots(nbr[b, :n], ncnt[b, :n])
            pj = nbr[b, :n][pi, slot].astype(pi.dtype)
            fn = np.ascontiguousarray(fn_rows[b, :n][pi, slot])
            row = np.empty(len(CURVE_COLUMNS))
            sums = acc[b].copy()
            stop = record_row(row, clocks[b], sums, lengths[b].copy(), pi, pj, fn, n,
                              specs[b], peaks[b], peaks[b][3] + len(rows[b]))
            acc[b] = sums
            rows[b].append(row)
            if stop != 0:
                stops[b] = int(stop)
                active[b] = False
            elif max_rows is not None and len(rows[b]) >= max_rows:
                active[b] = False
        batch.dev["acc"].copy_to_device(acc)
    sums = batch.window_sums()
    batch.download()
    for b, t in enumerate(run):
        st = t.sim.state
        st.step = int(clocks[b][0])
        st.time = float(clocks[b][1])
        if errors[b] is not None:
            st.forces_valid = False
        t.acc[:] = sums[b]
        t.absorb_rows(np.array(rows[b]).reshape(-1, len(CURVE_COLUMNS)), peaks[b], stops[b])
        out[live[b]] = (int(done[b]), len(rows[b]), errors[b])
    return out


def run_tests(tests, threads: int | None = None):
    """Run the tests ``tests`` together on the device to their stopping rule (one call of
    :func:`advance_tests`, no checkpoints); each test's ``wall_s`` and ``cpu_s`` grow by its
    share of the batch's wall and CPU time (time / number of tests).  Returns the errors
    (None for a test that ended normally), in order."""
    t0, c0 = time.perf_counter(), time.process_time()
    res = advance_tests(tests, threads=threads)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    for t in tests:
        t.wall_s += wall / len(tests)
        t.cpu_s += cpu / len(tests)
    return [err for _, _, err in res]

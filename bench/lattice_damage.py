"""Benchmark of the damage model: events/s and time to failure vs L, and the O(N) update against
a plain numpy implementation doing one full FFT per event (side by side, same machine).

    .venv/bin/python bench/lattice_damage.py            # all parts
    .venv/bin/python bench/lattice_damage.py scaling    # events/s, time to failure, exponent
    .venv/bin/python bench/lattice_damage.py reference  # ratio against one FFT per event
    .venv/bin/python bench/lattice_damage.py identity   # refresh_tol=0 reproduces it exactly
    .venv/bin/python bench/lattice_damage.py kernel     # update + search, ns/site vs one-pass
    .venv/bin/python bench/lattice_damage.py runaway    # whole samples, O(1) runaway search on/off

Default model parameters (stress control, linearised criterion, S8 superposition), one thread.
Times are CPU seconds of this process (time.process_time; the shared 2-core box is usually
oversubscribed, so wall times are printed too but are not the measure).  Prints one figure per
line.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from numba import njit

from sizeeffect.lattice.damage import DamageModel, simulate
from sizeeffect.lattice.damage.fields import effective_log_modulus
from sizeeffect.lattice.damage.search import add_shifted_rows, update_argmax


def scaling(sizes=(16, 32, 64, 128, 256), extra=512, extra_events=20000):
    simulate(16, 0)  # compile / load the numba cache
    rows = []
    for L in sizes:
        t, c = time.perf_counter(), time.process_time()
        r = simulate(L, 1, record=False)
        dt, dc = time.perf_counter() - t, time.process_time() - c
        ev = r.scalars["events"]
        rows.append((L, ev, dc))
        print(f"L={L:4d} events_to_failure={ev:8d} time_to_failure_s wall={dt:8.2f} cpu={dc:8.2f} "
              f"events_per_cpu_s={ev / dc:9.0f} strength={r.strength:.4f}")
    Ls = np.array([r[0] for r in rows if r[0] >= 32], float)
    ts = np.array([r[2] for r in rows if r[0] >= 32])
    es = np.array([r[1] for r in rows if r[0] >= 32], float)
    z = np.polyfit(np.log(Ls), np.log(ts), 1)[0]
    ze = np.polyfit(np.log(Ls), np.log(es), 1)[0]
    zr = np.polyfit(np.log(Ls), np.log(ts / es), 1)[0]
    print(f"cost_exponent_cpu_time_to_failure (L>=32) = {z:.2f}   [events ~ L^{ze:.2f}, time/event ~ L^{zr:.2f}]")
    if extra:
        t = time.process_time()
        r = simulate(extra, 1, record=False, max_events=extra_events)
        dt = time.process_time() - t
        ev = r.scalars["events"]
        est = es[-1] * (extra / Ls[-1]) ** ze
        print(f"L={extra:4d} events_per_cpu_s={ev / dt:9.0f} over the first {ev} events; "
              f"cpu_time_to_failure_s ~ {est / (ev / dt):.0f} (extrapolated, {est:.0f} events)")


def reference_run(L, seed, max_events):
    """Plain numpy: recompute E_bar, D^fluc and the S8 fields by FFT after every event.

    Same model and random stream as :class:`DamageModel` (default parameters).
    Returns (events, sites, loads, seconds).
    """
    m = DamageModel(L, seed)  # thresholds and renewal stream
    p, k, s, c = m.params, m.kappa, m.sinphi, m.cosphi
    mult = m.internal.multipliers
    mx = (mult["B4"] + s * mult["B2"])[:, : L // 2 + 1]
    my = mult["B2"][:, : L // 2 + 1]
    logm, tau, active = np.zeros((L, L)), m.tau.copy(), np.ones((L, L), bool)
    load, pc, n, size = m.confinement, m.confinement, 0, 0
    sites, loads = [], []
    t0 = time.process_time()
    while n < max_events:
        dfl = -np.expm1(logm - effective_log_modulus(logm, m.nu))
        f = -2 * dfl / (1 + k * (1 - dfl))
        g = -dfl / (1 + 2 * (1 - dfl) / (k - 1))
        X = np.fft.irfft2(np.fft.rfft2(f) * mx, s=(L, L)) + 0.5 * f
        Y = np.fft.irfft2(np.fft.rfft2(g) * my, s=(L, L)) + g * s
        slope = 1 - s + X - Y
        icpt = -pc * (1 + s + X + Y) - 2 * c * tau
        F = np.where(active, slope * load + icpt, -np.inf)
        i = int(np.argmax(F))
        if F.flat[i] <= m._tiny:
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(active & (slope > 0) & (F < 0), -icpt / slope, np.inf)
            i = int(np.argmin(t))
            load, size = max(load, float(t.flat[i])), 0
        iy, ix = divmod(i, L)
        logm[iy, ix] = max(logm[iy, ix] + m.log_step, m.log_cap)
        if logm[iy, ix] <= m.log_cap + 1e-12:
            active[iy, ix] = False
        tau[iy, ix] = m.cohesion.draw_one()
        sites.append(i)
        loads.append(load)
        n, size = n + 1, size + 1
        if size >= p["failure_size"]:
            break
    return n, sites, loads, time.process_time() - t0


def reference(sizes=(32, 64, 128, 256), events=3000):
    DamageModel(16, 0).run()
    for L in sizes:
        n_ref, s_ref, l_ref, t_ref = reference_run(L, 1, events)
        m = DamageModel(L, 1, max_events=n_ref)
        t = time.process_time()
        r = m.run()
        t_fast = time.process_time() - t
        s_fast = list(r.curves["site"])
        same = next((j for j, (a, b) in enumerate(zip(s_ref, s_fast)) if a != b), len(s_ref))
        dl = abs(r.curves["load"].iloc[min(same, len(s_ref)) - 1] - l_ref[min(same, len(s_ref)) - 1])
        print(f"L={L:4d} events={n_ref} numpy_fft_per_event_events_per_s={n_ref / t_ref:8.0f} "
              f"numba_O(N)_events_per_s={n_ref / t_fast:8.0f} ratio={t_ref / t_fast:6.1f} "
              f"identical_event_sequence_for_first={same} load_diff_there={dl:.1e}")


def identity(L=32, events=3000):
    """With refresh_tol = 0 the O(N) model must reproduce the reference event by event."""
    n, s_ref, l_ref, _ = reference_run(L, 1, events)
    r = DamageModel(L, 1, max_events=n, refresh_tol=0.0).run()
    same = sum(a == b for a, b in zip(s_ref, r.curves["site"]))
    dl = float(np.max(np.abs(np.array(l_ref) - r.curves["load"].to_numpy())))
    print(f"L={L} refresh_tol=0: identical sites {same}/{n}, max load difference {dl:.1e}")


@njit(cache=True)
def one_pass_update_argmax(X, Y, KX, KY, iy, ix, dX, dY, K, c1, c2, p, load):
    """The update + search as it was before 13 Dec 2026 (reference for ``kernel``): one pass,
    the running (max, index) carried from site to site."""
    L = X.shape[0]
    fmax, imax = -np.inf, -1
    for y in range(L):
        rx, ry = X[y], Y[y]
        if iy >= 0:
            ky = y - iy if y >= iy else y - iy + L
            add_shifted_rows(rx, ry, KX[ky], KY[ky], ix, dX, dY)  # the update is unchanged
        rk = K[y]
        for x in range(L):
            F = (c1 + rx[x] - ry[x]) * load - (p * (c2 + rx[x] + ry[x]) + rk[x])
            if F > fmax:
                fmax, imax = F, y * L + x
    return imax, fmax


def kernel(sizes=(64, 128, 256, 512), calls=400, repeats=5):
    """ns per site of one update + search: the current kernel against the one-pass reference,
    on the same random fields, interleaved; checks that both give the same bits."""
    for L in sizes:
        rng = np.random.default_rng(np.random.SeedSequence([2014, L]))
        X, Y = rng.normal(0, 0.01, (L, L)), rng.normal(0, 0.01, (L, L))
        KX, KY = rng.normal(0, 1e-3, (L, L)), rng.normal(0, 1e-3, (L, L))
        K = 1.0 + rng.random((L, L))
        fields = {"current": (X.copy(), Y.copy()), "one_pass": (X.copy(), Y.copy())}
        funcs = {"current": update_argmax, "one_pass": one_pass_update_argmax}
        best = {name: np.inf for name in funcs}
        same = True
        for rep in range(repeats):
            for name, f in funcs.items():
                A, B = fields[name]
                t = time.process_time()
                out = [f(A, B, KX, KY, i % L, (7 * i) % L, 1e-3, -1e-3, K, 0.74, 1.26, 0.0, 3.5)
                       for i in range(calls)]
                best[name] = min(best[name], (time.process_time() - t) / calls)
                if name == "current":
                    ref_out = out
                else:
                    same &= out == ref_out
            same &= all(np.array_equal(a, b) for a, b in zip(*fields.values()))
        ns = {k: v / L**2 * 1e9 for k, v in best.items()}
        print(f"L={L:4d} ns_per_site current={ns['current']:.2f} one_pass={ns['one_pass']:.2f} "
              f"speedup={ns['one_pass'] / ns['current']:.2f} identical={same}")


def runaway(cases=((128, 3, 45.0), (128, 4, 45.0), (256, 1, 45.0), (256, 2, 30.0),
                    (128, 2, 15.0)), disorder=0.2, rounds=2):
    """Whole samples with the runaway cell's O(1) search (loop.QUIET_SHORTCUT) and without,
    alternating, fastest of ``rounds``; the events must be the same."""
    from sizeeffect.lattice.damage import loop

    simulate(16, 1)  # compile
    total = {True: 0.0, False: 0.0}
    for L, seed, phi in cases:
        best, curves = {}, {}
        for _ in range(rounds):
            for on in (True, False):
                loop.QUIET_SHORTCUT = on
                t = time.process_time()
                r = simulate(L, seed, disorder=disorder, friction_angle=phi)
                dt = time.process_time() - t
                best[on] = min(best.get(on, math.inf), dt)
                curves[on] = r.curves.to_numpy()
        loop.QUIET_SHORTCUT = True
        same = np.array_equal(curves[True], curves[False])
        for on in best:
            total[on] += best[on]
        print(f"L={L:4d} seed={seed} phi={phi:g} events={len(curves[True])} "
              f"cpu_s shortcut={best[True]:.2f} full_search={best[False]:.2f} "
              f"speedup={best[False] / best[True]:.2f} same_events={same}", flush=True)
    print(f"all cases: speedup={total[False] / total[True]:.2f}")


if __name__ == "__main__":
    parts = sys.argv[1:] or ["scaling", "reference", "identity", "kernel", "runaway"]
    for part in parts:
        globals()[part]()

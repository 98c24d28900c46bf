"""The DEM time step: biaxial strength, preparation and energy against dt_fraction
(docs/VALIDATION.md, "dem — time step"; issue 14, requirement 3).

dt = dt_fraction * sqrt(m_min / k_n), K = k_n / sigma3 = 1000.  Four parts, one task list
(crash-safe, shared by worker processes, see ``tasklist.py``):

(a) paired biaxial tests: the L = 20 samples of seeds 1-10 (HC, and LC1 / LC2 branched from
    the HC sample of the same seed), prepared once with dt_fraction 0.05, each tested at
    I = 5e-5 with every dt_fraction of FRACTIONS; default softening stop, axial-strain cap
    CAPS[protocol]; recorded: strength, strain at peak, the largest overlap over the test
    (read every 4 sqrt(m_min / k_n), relative to D_min), Phi and Z* at the peak and at the
    end, the lateral stress error and the wall time.  The trajectories of different dt part
    at the first slip events, so the strengths of one sample differ by chaos as much as by
    the time step; the start of the curves (q at EARLY_STRAINS, before those events) is
    compared too, from the whole tests and from short tests to EARLY_CAP ("early");
(b) the preparation with each dt_fraction (same seeds; the shaking gas keeps its duration,
    shaking_steps = 2e5 * 0.05 / dt_fraction = 94 time units, and each compression its time
    limit, max_steps = 3e6 * 0.05 / dt_fraction): Phi, Z*, rattler fraction, and the
    preparations that did not reach equilibrium;
(c) energy: an elastic frictionless gas at fixed volume (zeta = 0, mu = 0; kinetic + elastic
    energy conserved) with the same start for every dt_fraction, dilute (the L = 20 lattice
    of seed 1, Phi = 0.42) and dense (the seed-1 HC sample expanded by 1.1 as LC2, Phi = 0.70),
    r.m.s. velocity 0.1 per component (the preparation's gases), T_ENERGY time units, E sampled
    every 1.2 sqrt(m_min / k_n) (the same instants for every dt_fraction);
(d) the chaos floor: each sample of (a) tested again at the default dt_fraction with every
    grain moved by a seeded random shift of r.m.s. CHAOS_SHIFTS D_max (1e-10 and 1e-6, far
    below any physical length): the paired differences from the unmoved test show how far one
    sample's strength moves by chaos alone, the yardstick for the differences between time
    steps in (a).

Tasks, in order (:func:`tasks`): the samples (prep at 0.05), energy, the whole tests of seed 1,
the short tests of LC1 / LC2, then HC, for seeds 2-10, the preparations at the other dt, the whole HC
tests of seeds 2-10 (the reference and the default first), then the whole LC tests of seeds
2-10 (the costliest; within a seed largest dt first), and last the chaos floor (d).  A run
stopped part-way (``touch OUT/STOP``) leaves complete pairs.

    NUMBA_NUM_THREADS=1 nice -n 15 .venv/bin/python validation/dem_dt_study.py work  # x2
    .venv/bin/python validation/dem_dt_study.py collect   # docs/data/dem_dt_*.csv, figure, tables
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
import sys
from pathlib import Path

import numpy as np

import tasklist

ROOT = Path(__file__).resolve().parents[1]
PROTOCOLS = ("HC", "LC1", "LC2")
#: dt / sqrt(m_min / k_n), largest (cheapest) first
FRACTIONS = (0.2, 0.15, 0.1, 0.05, 0.025)
REFERENCE = 0.025
#: dt_fraction of the shared samples of part (a) (the default)
PREP_FRACTION = 0.05
SEEDS = tuple(range(1, 11))
SIZE = 20
INERTIAL = 5e-5
#: axial-strain cap per protocol: HC peaks at <= 1.5 % and LC1 at <= 4.7 %, LC2 at <= 6.6 %
#: (docs/VALIDATION.md); every test normally ends on the softening rule before its cap
CAPS = {"HC": 0.05, "LC1": 0.08, "LC2": 0.1}
#: interval between overlap readings in a test (units sqrt(m_min / k_n))
OVERLAP_EVERY = 4.0
#: cap of the short tests that read the start of the curves, and the axial strains there at
#: which q is compared (before the first slip events the trajectories of different dt stay
#: together, so these paired differences measure the time step's bias, not chaos)
EARLY_CAP = 0.0025
EARLY_STRAINS = (0.00025, 0.0005, 0.001)
#: shaking gas duration of the default preparation: 2e5 steps at dt_fraction 0.05
SHAKING_STEPS = 200_000
#: duration of the energy runs (time units D_max sqrt(rho / sigma3)) and sampling interval
#: (units sqrt(m_min / k_n): a multiple of every dt_fraction)
T_ENERGY = 50.0
ENERGY_EVERY = 1.2
GASES = ("dilute", "dense")
#: inertial number of the energy-balance segments (that of validation/dem_energy_budget.py)
BUDGET_INERTIAL = 1e-3
#: part (d): r.m.s. shift of the grains (D_max) per task kind, and the root of its seeds: a
#: shift far below the overlaps (1e-10) and one of the size of a time step's own change of the
#: forces (1e-6 D_max ~ 1e-4 of an overlap; dt_fraction 0.05 against 0.025 moves q by 7e-4
#: before the first slip events), to see whether the floor depends on the shift's size
CHAOS_SHIFTS = {"chaos": 1e-10, "chaos6": 1e-6}
CHAOS_SEED = 1414
#: the rule of issue 14: strength within 0.5 % and a third of the paired s.e.; Phi, Z*
RULE_REL, RULE_SE, RULE_PHI, RULE_Z = 0.005, 1.0 / 3.0, 0.001, 0.01


def tasks():
    """The task list, cheapest and most decisive first (see the module docstring)."""
    out = [("prep", s, PREP_FRACTION) for s in SEEDS]
    out += [("energy", g, f) for g in GASES for f in FRACTIONS]
    out += [("biax", 1, p, f) for f in FRACTIONS for p in PROTOCOLS]
    out += [("early", s, p, f) for s in SEEDS[1:] for f in FRACTIONS for p in ("LC1", "LC2")]
    out += [("early", s, "HC", f) for s in SEEDS[1:] for f in FRACTIONS]
    out += [("prep", s, f) for s in SEEDS for f in FRACTIONS if f != PREP_FRACTION]
    out += [("budget", p, f) for p in PROTOCOLS for f in FRACTIONS]
    out += [("biax", s, "HC", f) for s in SEEDS[1:] for f in (0.025, 0.05, 0.1, 0.2, 0.15)]
    # the LC tests at 0.05 last: their strengths are also those of docs/data/dem_biaxial.csv
    # (the same samples and test, bit for bit: checked on seed 1)
    out += [("biax", s, p, f) for s in SEEDS[1:] for f in (0.2, 0.15, 0.1, 0.025, 0.05)
            for p in ("LC1", "LC2")]
    # part (d), added after the rest had run: the chaos floor at the default step
    out += [(k, s, p, PREP_FRACTION) for k in CHAOS_SHIFTS for s in SEEDS for p in PROTOCOLS]
    return out


def name(task) -> str:
    if task[0] == "prep":
        return f"prep_s{task[1]}_dt{task[2]:g}"
    if task[0] in ("energy", "budget"):
        return f"{task[0]}_{task[1]}_dt{task[2]:g}"
    return f"{task[0]}_s{task[1]}_{task[2]}_dt{task[3]:g}"


def sample_path(out: Path, protocol: str, seed: int) -> Path:
    return out / "samples" / f"L{SIZE}_{protocol}_s{seed}.h5"


def ready(out: Path, task) -> bool:
    if task[0] in ("biax", "early", *CHAOS_SHIFTS):
        return (out / f"{name(('prep', task[1], PREP_FRACTION))}.json").exists()
    if task[0] == "budget" or (task[0] == "energy" and task[1] == "dense"):
        return (out / f"{name(('prep', 1, PREP_FRACTION))}.json").exists()
    return True


def prep_params(dt_fraction: float):
    """The default preparation at ``dt_fraction``, its shaking duration and the time limit of
    each compression (max_steps) those of the default time step."""
    from sizeeffect.dem.prepare import PrepParams
    scale = PREP_FRACTION / dt_fraction
    return PrepParams(dt_fraction=dt_fraction, shaking_steps=round(SHAKING_STEPS * scale),
                      max_steps=round(PrepParams().max_steps * scale))


def max_overlap(state) -> float:
    """Largest overlap R_i + R_j - r over the pairs of the neighbour list (D_max)."""
    from sizeeffect.dem.measure import _branches
    c = state.contacts
    if c.i.size == 0:
        return 0.0
    r = np.hypot(*_branches(state).T)
    return float(np.max(state.radius[c.i] + state.radius[c.j] - r))


def run_prep(out: Path, seed: int, dt_fraction: float) -> dict:
    import time
    from sizeeffect.dem.biaxial import save_sample
    from sizeeffect.dem.prepare import EquilibriumError, continue_lc, prepare_hc, summarize
    params = prep_params(dt_fraction)
    keep = dt_fraction == PREP_FRACTION
    (out / "samples").mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        sim, log = prepare_hc(SIZE, seed, params)
    except EquilibriumError as err:
        return {"rows": [], "failed": [{"protocol": "HC", "seed": seed,
                                        "dt_fraction": dt_fraction, "error": str(err)}]}
    t_hc = time.perf_counter() - t0
    rows, failed = [], []
    for proto in PROTOCOLS:
        t1 = time.perf_counter()
        s2, log2 = sim, log
        if proto != "HC":
            s2, log2 = sim.copy(), list(log)
            try:
                continue_lc(s2, proto, seed, log2, params)
            except EquilibriumError as err:
                failed.append({"protocol": proto, "seed": seed, "dt_fraction": dt_fraction,
                               "error": str(err)})
                continue
        sm = summarize(s2, proto, SIZE, log2)
        sm.update(seed=seed, dt_fraction=dt_fraction, shaking_steps=params.shaking_steps,
                  max_overlap=max_overlap(s2.state) / (2.0 * s2.state.radius.min()),
                  wall_s=t_hc + (time.perf_counter() - t1 if proto != "HC" else 0.0))
        if keep:
            save_sample(sample_path(out, proto, seed), s2, sm, log2, params.as_dict())
        rows.append(sm)
    return {"rows": rows, "failed": failed}


def run_biax(out: Path, seed: int, protocol: str, dt_fraction: float,
             kind: str = "biax") -> dict:
    """One test of task kind ``kind``: "biax" (whole test), "early" (only to EARLY_CAP, the
    start of the curve, before slip events) or a key of CHAOS_SHIFTS (whole test, every grain
    first moved by a seeded random displacement of that r.m.s. size per component, D_max;
    part (d))."""
    from sizeeffect.dem.biaxial import BiaxialParams, BiaxialTest, load_sample
    sim, sample, _ = load_sample(sample_path(out, protocol, seed))
    early = kind == "early"
    shift = CHAOS_SHIFTS.get(kind, 0.0)
    if shift:
        st = sim.state
        rng = np.random.default_rng(np.random.SeedSequence([CHAOS_SEED, seed]))
        st.s += rng.normal(0.0, shift, st.s.shape) / st.lengths[None, :]
        st.forces_valid = False
    cap = EARLY_CAP if early else CAPS[protocol]
    params = BiaxialParams(inertial_number=INERTIAL, max_strain=cap, dt_fraction=dt_fraction)
    test = BiaxialTest.start(sim, params, sample)
    # the test advances in chunks of OVERLAP_EVERY sqrt(m_min / k_n) (a whole number of stress
    # samples; the same instants for every dt_fraction; a chunked test is the unbroken one
    # to the last bit), the largest overlap read at the end of each
    n_sample = test.ref["sample_steps"]
    chunk = n_sample * max(1, round(OVERLAP_EVERY / (n_sample * dt_fraction)))
    largest = 0.0
    while test.run(max_steps=chunk) == "running":
        largest = max(largest, max_overlap(sim.state))
    if (sim.state.step - test.ref["step0"]) % chunk == 0:
        largest = max(largest, max_overlap(sim.state))
    res = test.summary()
    cur = test.curves()
    k = int(test.ref["row_peak"])
    phi0 = float(sample["phi"])
    ev = cur["volumetric_strain"].to_numpy()
    res.update(seed=seed, dt_fraction=dt_fraction, max_strain=cap,
               dt=float(sim.dt),
               max_overlap=largest / (2.0 * sim.state.radius.min()),
               phi_peak=phi0 / (1.0 - ev[k]), z_star_peak=float(cur["z_star"].iloc[k]),
               phi_end=phi0 / (1.0 - ev[-1]), z_star_end=float(cur["z_star"].iloc[-1]))
    (out / "curves").mkdir(parents=True, exist_ok=True)
    cur.to_csv(out / "curves" / f"{name((kind, seed, protocol, dt_fraction))}.csv",
               index=False)
    return {"rows": [res]}


def gas_state(out: Path, gas: str):
    """The start of an energy run: (state, rng of its velocities)."""
    from sizeeffect.dem.biaxial import load_sample
    from sizeeffect.dem.prepare import EXPANSION, lattice_state, seed_streams
    r_lattice, _, r_shake = seed_streams(1)
    if gas == "dilute":
        return lattice_state(SIZE, r_lattice), r_shake
    sim, _, _ = load_sample(sample_path(out, "HC", 1))
    st = sim.state
    st.set_lengths(st.lengths * EXPANSION["LC2"], affine=True)
    return st, r_shake


def run_energy(out: Path, gas: str, dt_fraction: float) -> dict:
    from sizeeffect.dem import (CellControl, ContactLaw, Simulation, default_dt,
                                elastic_energy, kinetic_energy)
    from sizeeffect.dem.prepare import shake
    st, rng = gas_state(out, gas)
    params = prep_params(dt_fraction)
    law = ContactLaw(k_n=params.stiffness, zeta=0.0, mu=0.0)
    sim = Simulation(st, law, CellControl.fixed(), dt=default_dt(st, law, dt_fraction))
    shake(sim, replace(params, shaking_steps=0), rng, [])   # velocities, law, fixed cell
    every = round(ENERGY_EVERY / dt_fraction)
    t0 = math.sqrt(st.mass.min() / params.stiffness)
    samples = round(T_ENERGY / (ENERGY_EVERY * t0))

    def energy():
        sim.evaluate()
        return kinetic_energy(st)["total"] + elastic_energy(st, params.stiffness)

    e = [energy()]
    for _ in range(samples):
        sim.run(every)
        e.append(energy())
    e = np.asarray(e)
    err = e / e[0] - 1.0
    return {"rows": [{"gas": gas, "dt_fraction": dt_fraction, "dt": float(sim.dt),
                      "phi": float(np.pi * np.sum(st.radius ** 2) / st.area),
                      "duration": float(samples * every * sim.dt), "samples": int(samples), "energy0": float(e[0]),
                      "max_abs_error": float(np.max(np.abs(err))),
                      "final_error": float(err[-1]),
                      "rms_error": float(np.sqrt(np.mean(err ** 2)))}],
            "error": err[:: max(1, samples // 500)].tolist()}


def run_budget(out: Path, protocol: str, dt_fraction: float) -> dict:
    """Energy balance of two biaxial segments of the seed-1 sample (validation/
    dem_energy_budget.py's segments: one time unit at I = 1e-3 from the start and after 3)."""
    import dem_energy_budget as eb
    from sizeeffect.dem.biaxial import load_sample
    sim, sample, _ = load_sample(sample_path(out, protocol, 1))
    rows = []
    for before in (0.0, eb.LATER):
        led, e0, e1 = eb.segment(sim, sample, BUDGET_INERTIAL, dt_fraction, before)
        w = led.work
        rows.append({"protocol": protocol, "dt_fraction": dt_fraction, "strain0": e0,
                     "strain1": e1, "work": w, "dissipation_normal": led.dissipation_normal / w,
                     "dissipation_slip": led.dissipation_slip / w, "kinetic": led.kinetic / w,
                     "residual": led.residual / w, "closure": led.closure,
                     "events": led.discretisation_events / w,
                     "frame": led.discretisation_frame / w, "roundoff": led.roundoff / w})
    return {"rows": rows}


def run(out: Path, task) -> dict:
    if task[0] == "prep":
        return run_prep(out, *task[1:])
    if task[0] == "budget":
        return run_budget(out, *task[1:])
    if task[0] == "energy":
        return run_energy(out, *task[1:])
    return run_biax(out, *task[1:], kind=task[0])


# ---- collect -------------------------------------------------------------------------------
def frames(out: Path):
    import pandas as pd
    rows = {"prep": [], "biax": [], "early": [], "energy": [], "budget": [], "failed": [],
            **{k: [] for k in CHAOS_SHIFTS}}
    for t, res in tasklist.results(out, tasks(), name):
        rows[t[0]].extend({**r, "kind": t[0]} for r in res["rows"])
        for f in res.get("failed", []):
            rows["failed"].append(f)
            if f["protocol"] == "HC":    # LC1 and LC2 branch from the HC sample
                rows["failed"] += [{**f, "protocol": p, "error": "its HC sample failed"}
                                   for p in ("LC1", "LC2")]
    return {k: pd.DataFrame(v) for k, v in rows.items()}


def paired_table(biax):
    """Per protocol and dt_fraction: paired differences of the strength (and the other
    recorded quantities) against REFERENCE over the seeds that have both."""
    import pandas as pd
    rows = []
    for proto in PROTOCOLS:
        b = biax[biax.protocol == proto].set_index(["seed", "dt_fraction"])
        ref = b.xs(REFERENCE, level="dt_fraction") if REFERENCE in b.index.levels[1] else None
        for f in FRACTIONS[::-1]:
            if ref is None or f not in b.index.levels[1]:
                continue
            cur = b.xs(f, level="dt_fraction")
            seeds = cur.index.intersection(ref.index)
            n = len(seeds)
            if n < 1:
                continue
            d = cur.loc[seeds, "strength"] - ref.loc[seeds, "strength"]
            mean_ref = float(ref.loc[seeds, "strength"].mean())
            se = float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
            md = float(d.mean())
            rows.append({
                "protocol": proto, "dt_fraction": f, "pairs": n,
                "strength": float(cur.loc[seeds, "strength"].mean()),
                "strength_ref": mean_ref,
                "strength_ref_se": (float(ref.loc[seeds, "strength"].std(ddof=1) / math.sqrt(n))
                                    if n > 1 else math.nan),
                "diff": md, "diff_se": se, "rel_diff": md / mean_ref,
                "diff_sd": float(d.std(ddof=1)) if n > 1 else math.nan,
                "rel_bound": (abs(md) + 2.0 * se) / mean_ref,
                "pass_rel": abs(md) < RULE_REL * mean_ref,
                "pass_se": f == REFERENCE or (n > 1 and abs(md) < RULE_SE * se),
                "strain_at_peak": float(cur.loc[seeds, "strain_at_peak"].mean()),
                "max_overlap_mean": float(cur.loc[seeds, "max_overlap"].mean()),
                "max_overlap_max": float(cur.loc[seeds, "max_overlap"].max()),
                "phi_peak": float(cur.loc[seeds, "phi_peak"].mean()),
                "phi_peak_diff": float((cur.loc[seeds, "phi_peak"]
                                        - ref.loc[seeds, "phi_peak"]).mean()),
                "z_star_peak": float(cur.loc[seeds, "z_star_peak"].mean()),
                "z_star_peak_diff": float((cur.loc[seeds, "z_star_peak"]
                                           - ref.loc[seeds, "z_star_peak"]).mean()),
                "z_star_end": float(cur.loc[seeds, "z_star_end"].mean()),
                "lateral_error_max": float(cur.loc[seeds, "lateral_stress_error"].max()),
                "peak_margin_min": float((cur.loc[seeds, "max_strain"]
                                          - cur.loc[seeds, "strain_at_peak"]).min()),
                "softening_stops": int((cur.loc[seeds, "stop_reason"] == "softening").sum()),
                "wall_s": float(cur.loc[seeds, "wall_s"].mean()),
            })
    return pd.DataFrame(rows)


def chaos_table(biax, chaos, paired):
    """Per protocol and shift: the chaos floor (part (d): the paired differences of the moved
    test from the unmoved one at PREP_FRACTION) next to the scatter of the paired differences
    between time steps, with the two-sided F-test of their variances (a time step whose
    differences scatter no more than chaos alone moves the strength by nothing measurable
    beyond it).  ``chaos``: the moved tests, with their ``shift``."""
    import pandas as pd
    from scipy import stats
    rows = []
    for proto, shift in [(p, x) for x in sorted(chaos["shift"].unique()) for p in PROTOCOLS]:
        c = chaos[(chaos.protocol == proto) & (chaos["shift"] == shift)].set_index("seed")
        b = biax[(biax.protocol == proto) & (biax.dt_fraction == PREP_FRACTION)].set_index("seed")
        seeds = c.index.intersection(b.index)
        if len(seeds) < 2:
            continue
        d = c.loc[seeds, "strength"] - b.loc[seeds, "strength"]
        n, sd = len(seeds), float(d.std(ddof=1))
        base = {"protocol": proto, "shift": float(shift), "chaos_pairs": n, "chaos_mean": float(d.mean()),
                "chaos_se": sd / math.sqrt(n), "chaos_sd": sd,
                "chaos_rms": float(np.sqrt(np.mean(d ** 2))),
                "chaos_rel_sd": sd / float(b.loc[seeds, "strength"].mean())}
        for _, r in paired[(paired.protocol == proto)
                           & (paired.dt_fraction != REFERENCE)].iterrows():
            ratio = (r.diff_sd / sd) ** 2
            cdf = stats.f.cdf(ratio, r.pairs - 1, n - 1)
            rows.append({**base, "dt_fraction": r.dt_fraction, "pairs": int(r.pairs),
                         "diff": r["diff"], "diff_se": r.diff_se, "diff_sd": r.diff_sd,
                         "sd_ratio": r.diff_sd / sd, "f_p": float(2.0 * min(cdf, 1.0 - cdf)),
                         "t_chaos": abs(r["diff"]) / (sd / math.sqrt(r.pairs))})
    return pd.DataFrame(rows)


def chaos_markdown(ct) -> str:
    lines = ["| protocol | shift (D_max) | chaos floor: moved minus unmoved at 0.05, mean ± s.e. "
             "(pairs) | its s.d. (relative) | dt_fraction | s.d. of the differences from 0.025 "
             "| ratio to the floor | F-test p (variances equal) "
             "| mean difference / (floor s.d. / sqrt(pairs)) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for _, r in ct.iterrows():
        lines.append(f"| {r.protocol} | {r['shift']:g} | {r.chaos_mean:+.3f} ± {r.chaos_se:.3f} "
                     f"({r.chaos_pairs}) | "
                     f"{r.chaos_sd:.3f} ({r.chaos_rel_sd:.1%}) | {r.dt_fraction:g} | "
                     f"{r.diff_sd:.3f} | {r.sd_ratio:.2f} | {r.f_p:.3f} | {r.t_chaos:.2f} |")
    return "\n".join(lines)


def prep_table(prep, failed):
    """Per protocol and dt_fraction: ensemble means and s.e. of Phi, Z*, rattlers, and the
    difference of the means from REFERENCE (unpaired: the gas is chaotic)."""
    import pandas as pd
    rows = []
    for proto in PROTOCOLS:
        p = prep[prep.protocol == proto]
        ref = p[p.dt_fraction == REFERENCE]
        for f in FRACTIONS[::-1]:
            cur = p[p.dt_fraction == f]
            if len(cur) < 2:
                continue
            nfail = (int(((failed.protocol == proto) & (failed.dt_fraction == f)).sum())
                     if "protocol" in failed else 0)
            row = {"protocol": proto, "dt_fraction": f, "seeds": len(cur), "failed": nfail,
                   "wall_s": float(cur.wall_s.mean()), "steps": float(cur.steps.mean()),
                   "max_overlap": float(cur.max_overlap.max())}
            for q in ("phi", "z_star", "rattler_fraction"):
                row[q] = float(cur[q].mean())
                row[f"{q}_se"] = float(cur[q].std(ddof=1) / math.sqrt(len(cur)))
                if len(ref) >= 2:
                    row[f"{q}_diff"] = row[q] - float(ref[q].mean())
                    row[f"{q}_diff_se"] = math.hypot(row[f"{q}_se"], float(
                        ref[q].std(ddof=1) / math.sqrt(len(ref))))
            if len(ref) >= 2:
                row["pass"] = (abs(row["phi_diff"]) < RULE_PHI
                               and abs(row["z_star_diff"]) < RULE_Z and nfail == 0)
            rows.append(row)
    return pd.DataFrame(rows)


def choice(paired, prept) -> tuple[float | None, list[str]]:
    """The largest dt_fraction that passes the rule for every protocol (strength: complete
    pairs only; preparation: when measured), with the reasons the larger ones fail."""
    why = []
    for f in FRACTIONS:
        fails = []
        for proto in PROTOCOLS:
            r = paired[(paired.protocol == proto) & (paired.dt_fraction == f)]
            if r.empty:
                fails.append(f"{proto}: no pairs")
                continue
            r = r.iloc[0]
            if not r.pass_rel:
                fails.append(f"{proto} strength {r.rel_diff:+.2%} (limit 0.5 %, {r.pairs} pairs)")
            if not r.pass_se:
                fails.append(f"{proto} strength |{r['diff']:+.4f}| >= s.e./3 = "
                             f"{r.diff_se / 3:.4f} ({r.pairs} pairs)")
            if not prept.empty and "pass" in prept:
                pr = prept[(prept.protocol == proto) & (prept.dt_fraction == f)]
                if not pr.empty and not bool(pr.iloc[0]["pass"]):
                    pr = pr.iloc[0]
                    fails.append(f"{proto} prep dPhi {pr.phi_diff:+.4f}, dZ* "
                                 f"{pr.z_star_diff:+.4f}, {pr.failed} not in equilibrium")
        if not fails:
            return f, why
        why.append(f"dt_fraction {f:g}: " + "; ".join(fails))
    return None, why


def _num(x, fmt: str) -> str:
    return "—" if math.isnan(x) else format(x, fmt)


def markdown(paired, prept, energy) -> str:
    lines = ["| protocol | dt_fraction | pairs | mean strength | minus 0.025: mean ± paired s.e. "
             "| relative | bias bound (abs. mean + 2 s.e., relative) | s.d. of differences "
             "| passes | strain at peak | largest overlap / D_min (mean, max) | Z* at peak "
             "| lateral error (max) | wall s / test |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in paired.iterrows():
        ok = "—" if r.dt_fraction == REFERENCE else (
            "yes" if r.pass_rel and r.pass_se else
            ("0.5 % only" if r.pass_rel else ("s.e./3 only" if r.pass_se else "no")))
        lines.append(
            f"| {r.protocol} | {r.dt_fraction:g} | {r.pairs} | {r.strength:.4f} | "
            f"{r['diff']:+.4f} ± {_num(r.diff_se, '.4f')} | {r.rel_diff:+.2%} | "
            f"{_num(r.rel_bound, '.1%')} | {_num(r.diff_sd, '.4f')} | {ok} | "
            f"{r.strain_at_peak:.4f} | {r.max_overlap_mean:.4f}, {r.max_overlap_max:.4f} | "
            f"{r.z_star_peak:.3f} | {r.lateral_error_max:.1e} | {r.wall_s:.0f} |")
    lines += ["", "| protocol | dt_fraction | seeds | not in equilibrium | Phi | Phi minus 0.025 "
              "| Z* | Z* minus 0.025 | rattlers | largest overlap / D_min | steps | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in prept.iterrows():
        dphi = (f"{r.phi_diff:+.4f} ± {r.phi_diff_se:.4f}" if "phi_diff" in r
                and not math.isnan(r.phi_diff) else "")
        dz = (f"{r.z_star_diff:+.4f} ± {r.z_star_diff_se:.4f}" if "z_star_diff" in r
              and not math.isnan(r.z_star_diff) else "")
        lines.append(f"| {r.protocol} | {r.dt_fraction:g} | {r.seeds} | {r.failed} | "
                     f"{r.phi:.4f} ± "
                     f"{r.phi_se:.4f} | {dphi} | {r.z_star:.3f} ± {r.z_star_se:.3f} | {dz} | "
                     f"{r.rattler_fraction:.1%} | {r.max_overlap:.4f} | {r.steps:.0f} | "
                     f"{r.wall_s:.1f} |")
    if not energy.empty:
        lines += ["", "| gas | Phi | dt_fraction | max abs(E/E0 - 1) | E(T)/E0 - 1 | rms |",
                  "|---|---|---|---|---|---|"]
        for _, r in energy.sort_values(["gas", "dt_fraction"]).iterrows():
            lines.append(f"| {r.gas} | {r.phi:.3f} | {r.dt_fraction:g} | "
                         f"{r.max_abs_error:.2e} | {r.final_error:+.2e} | {r.rms_error:.2e} |")
    return "\n".join(lines)


def _rows(table, protocol):
    """The rows of one protocol (an empty table when there are none)."""
    return table[table.protocol == protocol] if "protocol" in table else table


def figure(out: Path, biax, paired, prept, energy, et, budget, ct, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd
    fig, ax = plt.subplots(2, 5, figsize=(25, 8.5))
    colors = {"HC": "C0", "LC1": "C1", "LC2": "C2"}
    shift = {"HC": -0.003, "LC1": 0.0, "LC2": 0.003}
    a = ax[0, 0]
    for proto in PROTOCOLS:
        p = _rows(paired, proto)
        if p.empty:
            continue
        a.errorbar(p.dt_fraction + shift[proto], 100 * p.rel_diff, 100 * p.diff_se / p.strength_ref,
                   fmt="o-", color=colors[proto], capsize=3, label=proto)
    a.axhspan(-100 * RULE_REL, 100 * RULE_REL, color="0.85", label="±0.5 %")
    a.axhline(0, color="k", lw=0.5)
    a.set(xlabel="dt_fraction", ylabel="paired strength difference from 0.025 (%)",
          title="(a) strength, same samples (± paired s.e.)")
    a.legend()
    a = ax[0, 2]
    for proto in PROTOCOLS:
        p = _rows(biax, proto)
        if p.empty:
            continue
        g = p.groupby("dt_fraction").max_overlap
        a.plot(g.max().index, g.max(), "o-", color=colors[proto], label=f"{proto} max")
        a.plot(g.mean().index, g.mean(), "s--", color=colors[proto], mfc="none",
               label=f"{proto} mean")
    a.set(xlabel="dt_fraction", ylabel="largest overlap over the test / D_min",
          title="(c) largest overlap in the biaxial tests")
    a.legend(fontsize=8)
    a = ax[0, 3]
    for gas, m in (("dilute", "o-"), ("dense", "s-")):
        e = energy[energy.gas == gas].sort_values("dt_fraction")
        if not e.empty:
            a.loglog(e.dt_fraction, e.max_abs_error, m, label=f"{gas} gas, Phi = {e.phi.iloc[0]:.2f}")
    if not budget.empty:
        g = budget.groupby("dt_fraction").closure.median()
        a.loglog(g.index, g, "^-", label="biaxial segments, |residual|/W (median)")
    if not energy.empty:
        f = np.array([FRACTIONS[-1], FRACTIONS[0]])
        e0 = energy[energy.dt_fraction == PREP_FRACTION].max_abs_error.max()
        a.loglog(f, e0 * (f / PREP_FRACTION) ** 2, "k:", label="∝ dt²")
    a.set_xticks(FRACTIONS, [f"{f:g}" for f in FRACTIONS])
    a.minorticks_off()
    a.set(xlabel="dt_fraction", ylabel=f"gas: max |E/E0 - 1| over {T_ENERGY:g} time units",
          title="(d) energy: elastic gas, biaxial balance")
    a.legend(fontsize=8)
    for a, q, lab, tol in ((ax[1, 0], "phi", "Phi", RULE_PHI), (ax[1, 1], "z_star", "Z*", RULE_Z)):
        for proto in PROTOCOLS:
            p = _rows(prept, proto)
            if p.empty or f"{q}_diff" not in p:
                continue
            a.errorbar(p.dt_fraction + shift[proto], p[f"{q}_diff"], p[f"{q}_diff_se"],
                       fmt="o-", capsize=3, color=colors[proto], label=proto)
        a.axhspan(-tol, tol, color="0.85", label=f"±{tol:g}")
        a.axhline(0, color="k", lw=0.5)
        a.set(xlabel="dt_fraction", ylabel=f"{lab} minus that at 0.025 (mean ± s.e.)",
              title=f"({'e' if q == 'phi' else 'f'}) {lab} of the prepared samples")
        a.legend(fontsize=8)
    a = ax[1, 2]
    for f, ls in zip(FRACTIONS, ("-", "--", "-.", ":", "-")):
        c = out / "curves" / f"{name(('biax', 1, 'HC', f))}.csv"
        if c.exists():
            d = pd.read_csv(c)
            a.plot(100 * d.axial_strain, d.q, ls, lw=1, label=f"dt_fraction {f:g}")
    a.set(xlabel="axial strain (%)", ylabel="q", title="(g) HC seed 1: q at each dt_fraction")
    a.legend(fontsize=8)
    a = ax[0, 1]
    for e, fmt in zip(EARLY_STRAINS[::2], ("o-", "s:")):
        for proto in PROTOCOLS:
            p = _rows(et, proto)
            if not p.empty:
                a.errorbar(p.dt_fraction + shift[proto], 100 * p[f"rel_{e:g}"],
                           100 * p[f"rel_{e:g}_se"], fmt=fmt, capsize=3, color=colors[proto],
                           mfc="none" if fmt != "o-" else None,
                           label=f"{proto}, {100 * e:g} % strain")
    a.axhspan(-100 * RULE_REL, 100 * RULE_REL, color="0.85", label="±0.5 %")
    a.axhline(0, color="k", lw=0.5)
    a.set(xlabel="dt_fraction", ylabel="paired difference of q from 0.025 (%)",
          title="(b) start of the curves (before slip events)")
    a.legend(fontsize=8)
    a = ax[1, 3]
    for f, ls in zip(FRACTIONS, ("-", "--", "-.", ":", "-")):
        c = out / "curves" / f"{name(('biax', 1, 'LC2', f))}.csv"
        if c.exists():
            d = pd.read_csv(c)
            a.plot(100 * d.axial_strain, d.q, ls, lw=1, label=f"dt_fraction {f:g}")
    a.set(xlabel="axial strain (%)", ylabel="q", title="(h) LC2 seed 1: q at each dt_fraction")
    a.legend(fontsize=8)
    a = ax[0, 4]
    for proto in PROTOCOLS:
        p = _rows(paired, proto)
        p = p[p.dt_fraction != REFERENCE] if not p.empty else p
        if p.empty:
            continue
        a.plot(p.dt_fraction, p.diff_sd, "o-", color=colors[proto], label=f"{proto}: dt vs 0.025")
        c = _rows(ct, proto) if not ct.empty else ct
        for shift, ls in zip(sorted(CHAOS_SHIFTS.values()), ("--", ":")):
            f = c[c["shift"] == shift] if not c.empty else c
            if not f.empty:
                a.axhline(f.chaos_sd.iloc[0], color=colors[proto], ls=ls,
                          label=f"{proto}: chaos floor (grains moved {shift:g} D_max)")
    a.set_ylim(bottom=0)
    a.set(xlabel="dt_fraction", ylabel="s.d. of the paired strength differences",
          title="(i) time step against chaos alone")
    a.legend(fontsize=7)
    ax[1, 4].axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def q_at(curve, strains) -> list[float]:
    """q at the given axial strains, interpolated between record windows (each row is the
    mean over its window, so it is placed at the window's middle strain)."""
    ea = curve["axial_strain"].to_numpy()
    q = curve["q"].to_numpy()
    mid = 0.5 * (ea[1:] + ea[:-1])
    return [float(np.interp(e, mid, q[1:], right=np.nan)) for e in strains]


def early_frame(out: Path, tests):
    """q at EARLY_STRAINS of every test (full and early; a full test where both exist)."""
    import pandas as pd
    rows = {}
    for _, t in tests.sort_values("kind", ascending=False).iterrows():   # "early" first
        c = out / "curves" / f"{name((t.kind, t.seed, t.protocol, t.dt_fraction))}.csv"
        if c.exists():
            vals = q_at(pd.read_csv(c), EARLY_STRAINS)
            rows[(t.protocol, t.seed, t.dt_fraction)] = {
                "protocol": t.protocol, "seed": t.seed, "dt_fraction": t.dt_fraction,
                "test": "full" if t.kind == "biax" else "early",
                **{f"q_{e:g}": v for e, v in zip(EARLY_STRAINS, vals)}}
    return pd.DataFrame(list(rows.values()))


def early_table(early):
    """Per protocol, dt_fraction and strain: relative paired difference of q from REFERENCE."""
    import pandas as pd
    rows = []
    for proto in PROTOCOLS:
        b = early[early.protocol == proto].set_index(["seed", "dt_fraction"])
        if REFERENCE not in b.index.get_level_values(1):
            continue
        ref = b.xs(REFERENCE, level="dt_fraction")
        for f in FRACTIONS[::-1]:
            if f == REFERENCE or f not in b.index.get_level_values(1):
                continue
            cur = b.xs(f, level="dt_fraction")
            seeds = cur.index.intersection(ref.index)
            if len(seeds) < 2:
                continue
            row = {"protocol": proto, "dt_fraction": f, "pairs": len(seeds)}
            for e in EARLY_STRAINS:
                k = f"q_{e:g}"
                r = cur.loc[seeds, k] / ref.loc[seeds, k] - 1.0
                row[f"rel_{e:g}"] = float(r.mean())
                row[f"rel_{e:g}_se"] = float(r.std(ddof=1) / math.sqrt(len(seeds)))
                row[f"q_{e:g}"] = float(ref.loc[seeds, k].mean())
            rows.append(row)
    return pd.DataFrame(rows)


def early_markdown(et) -> str:
    head = " | ".join(f"q({100 * e:g} %) rel. diff." for e in EARLY_STRAINS)
    lines = [f"| protocol | dt_fraction | pairs | {head} |",
             "|---|---|---|" + "---|" * len(EARLY_STRAINS)]
    for _, r in et.iterrows():
        cells = " | ".join(f"{r[f'rel_{e:g}']:+.2%} ± {r[f'rel_{e:g}_se']:.2%}"
                           for e in EARLY_STRAINS)
        lines.append(f"| {r.protocol} | {r.dt_fraction:g} | {r.pairs} | {cells} |")
    return "\n".join(lines)


def budget_markdown(budget) -> str:
    lines = ["| protocol | eps_a (%) | dt_fraction | work | D_n/W | D_slip/W | dKE/W | residual/W |",
             "|---|---|---|---|---|---|---|---|"]
    budget = budget.assign(later=budget.strain0 > 0)
    for _, r in budget.sort_values(["protocol", "later", "dt_fraction"]).iterrows():
        lines.append(f"| {r.protocol} | {100 * r.strain0:.2f}-{100 * r.strain1:.2f} | "
                     f"{r.dt_fraction:g} | {r.work:.4f} | {r.dissipation_normal:.3f} | "
                     f"{r.dissipation_slip:.3f} | {r.kinetic:+.3f} | {r.residual:+.2e} |")
    med = budget.groupby("dt_fraction").closure.agg(["median", "max"])
    lines += ["", "| dt_fraction | median abs(residual)/W | largest |", "|---|---|---|"]
    lines += [f"| {f:g} | {r['median']:.1e} | {r['max']:.1e} |" for f, r in med.iterrows()]
    return "\n".join(lines)


def decision_markdown(paired, prept, et, energy, budget) -> str:
    """One row per protocol and dt_fraction: every quantity the rule reads, and the cheap
    deterministic and energy measures beside them."""
    def one(table, proto, f):
        if table.empty or "protocol" not in table:
            return None
        r = table[(table.protocol == proto) & (table.dt_fraction == f)]
        return None if r.empty else r.iloc[0]

    e_gas = energy.groupby("dt_fraction").max_abs_error.max() if not energy.empty else {}
    e_bal = budget.groupby("dt_fraction").closure.median() if not budget.empty else {}
    lines = ["| protocol | dt_fraction | strength minus 0.025 (pairs) | relative | "
             "q(0.025 %) minus 0.025, relative | Phi minus 0.025 | Z* minus 0.025 | "
             "preparations not in equilibrium | largest overlap / D_min | gas energy error | "
             "biaxial balance residual / work |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    e = EARLY_STRAINS[0]
    for proto in PROTOCOLS:
        for f in FRACTIONS[::-1]:
            if f == REFERENCE:
                continue
            b, q, pr = one(paired, proto, f), one(et, proto, f), one(prept, proto, f)
            cells = [proto, f"{f:g}",
                     f"{b['diff']:+.3f} ± {_num(b.diff_se, '.3f')} ({b.pairs})" if b is not None
                     else "", f"{b.rel_diff:+.1%}" if b is not None else "",
                     f"{q[f'rel_{e:g}']:+.2%} ± {q[f'rel_{e:g}_se']:.2%}" if q is not None
                     else "",
                     f"{pr.phi_diff:+.4f} ± {pr.phi_diff_se:.4f}" if pr is not None else "",
                     f"{pr.z_star_diff:+.3f} ± {pr.z_star_diff_se:.3f}" if pr is not None else "",
                     f"{pr.failed} of {pr.seeds + pr.failed}" if pr is not None else "",
                     f"{b.max_overlap_max:.4f}" if b is not None else "",
                     f"{e_gas[f]:.1e}" if f in e_gas else "",
                     f"{e_bal[f]:.1e}" if f in e_bal else ""]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def collect(out: Path) -> None:
    fr = frames(out)
    prep, biax, energy = fr["prep"], fr["biax"], fr["energy"]
    data = ROOT / "docs" / "data"
    if not biax.empty:
        cols = ["protocol", "seed", "dt_fraction", "dt", "strength", "strain_at_peak",
                "max_strain", "stop_reason", "final_axial_strain", "max_overlap", "phi_peak",
                "z_star_peak", "phi_end", "z_star_end", "lateral_stress_error", "phi_ini",
                "z_star_ini", "steps", "wall_s"]
        biax[cols].sort_values(["protocol", "seed", "dt_fraction"]).to_csv(
            data / "dem_dt_biaxial.csv", index=False)
        margin = (biax.max_strain - biax.strain_at_peak).min()
        capped = int((biax.stop_reason == "max_strain").sum())
        print(f"{len(biax)} tests; smallest cap - strain at peak: {margin:.4f}; "
              f"{capped} stopped at their cap, the others on the softening rule")
    tests = pd_concat([biax, fr["early"]])
    early = early_frame(out, tests) if not tests.empty else tests
    if not early.empty:
        early.sort_values(["protocol", "seed", "dt_fraction"]).to_csv(
            data / "dem_dt_early.csv", index=False)
    if not prep.empty:
        cols = ["protocol", "seed", "dt_fraction", "shaking_steps", "phi", "z_star",
                "rattler_fraction", "z", "max_overlap", "steps", "wall_s"]
        prep[cols].sort_values(["protocol", "seed", "dt_fraction"]).to_csv(
            data / "dem_dt_prep.csv", index=False)
    if not energy.empty:
        energy.drop(columns="kind").sort_values(["gas", "dt_fraction"]).to_csv(
            data / "dem_dt_energy.csv", index=False)
    paired = paired_table(biax) if not biax.empty else biax
    prept = prep_table(prep, fr["failed"]) if not prep.empty else prep
    if not fr["failed"].empty:
        print("preparations not in equilibrium:")
        print(fr["failed"].to_string(index=False))
    et = early_table(early) if not early.empty else early
    print(markdown(paired, prept, energy))
    if not et.empty:
        print()
        print(early_markdown(et))
    budget = fr["budget"]
    if not budget.empty:
        budget.drop(columns="kind").sort_values(["protocol", "strain0", "dt_fraction"]).to_csv(
            data / "dem_dt_budget.csv", index=False)
        print()
        print(budget_markdown(budget))
    if not paired.empty:
        print()
        print(decision_markdown(paired, prept, et, energy, budget))
    chosen, why = choice(paired, prept) if not paired.empty else (None, [])
    print("\n".join(why))
    print(f"largest dt_fraction passing the rule: {chosen}")
    chaos = pd_concat([fr[k].assign(shift=v) for k, v in CHAOS_SHIFTS.items() if not fr[k].empty])
    ct = chaos_table(biax, chaos, paired) if not (chaos.empty or paired.empty) else chaos
    if not ct.empty:
        cols = ["protocol", "seed", "shift", "dt_fraction", "strength", "strain_at_peak", "steps"]
        chaos[cols].sort_values(["protocol", "shift", "seed"]).to_csv(
            data / "dem_dt_chaos.csv", index=False)
        print()
        print(chaos_markdown(ct))
    figure(out, biax, paired, prept, energy, et, budget, ct,
           ROOT / "docs" / "figures" / "dem_dt.png")


def pd_concat(frames_):
    import pandas as pd
    frames_ = [f for f in frames_ if not f.empty]
    return pd.concat(frames_, ignore_index=True) if frames_ else pd.DataFrame()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("work", "collect"))
    ap.add_argument("--out", default=str(ROOT / "out" / "dem_dt"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    if a.mode == "work":
        tasklist.work(out, tasks(), name, lambda t: ready(out, t), lambda t: run(out, t))
    else:
        collect(out)


if __name__ == "__main__":
    sys.exit(main())

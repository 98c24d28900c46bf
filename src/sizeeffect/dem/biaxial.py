"""The biaxial test of one prepared sample, its stopping rule and strength (DESIGN §3).

Units D_max = sigma3 = rho = 1; stresses and strains compression positive.

Loading: friction mu = 1; the axial (y) cell length shortens at the constant true strain rate
eps_dot = I sqrt(sigma3 / m_mean) (inertial number I = eps_dot sqrt(m_mean / sigma3),
default 5e-5); the lateral (x) stress is held at sigma3 = 1 by cell dynamics
(dr/dt = (sigma_xx - sigma3)/W, W = 1, the grains carrying the affine velocity).

Recording: the run advances in chunks of ``sample_steps`` steps; the stress of the last step of
each chunk is accumulated, and every ``record_strain`` of axial strain (a fixed number of steps)
one curve row is written with the window means of sigma_xx, sigma_yy and
q = (sigma_yy - sigma_xx) / sigma3, the axial strain eps_a = 1 - Ly/Ly0, the volumetric strain
eps_v = 1 - A/A0 (both compression positive, so dilation gives eps_v < 0), the coordination z
(all grains) and Z* (backbone) at the window end.

Strength: the largest windowed q (peak of (sigma1 - sigma3)/sigma3); ``strain_at_peak`` its
axial strain.  Stopping rule: eps_a >= ``max_strain``, or a clear softening after the peak:
q <= (1 - ``softening_drop``) q_peak while eps_a >= eps_peak + ``softening_strain``.

Checkpoints: the whole simulation plus the curves and window accumulators are written to the
run file every ``checkpoint_interval_s`` seconds (atomically); :func:`run_biaxial` with
``resume=True`` continues such a file and gives the same bits as an unbroken run.
"""

from __future__ import annotations

import math
import os
import time
from collections import namedtuple
from dataclasses import asdict, dataclass, replace

import numba as nb
import numpy as np

from ..errors import InputError
from .cell import CellControl
from .contacts import ContactLaw
from .integrate import Simulation, default_dt, integrate, sync_pairs
from .io import load_checkpoint, save_checkpoint
from .measure import backbone, backbone_counts, coordination

#: columns of the curves of a biaxial test
CURVE_COLUMNS = ("step", "time", "axial_strain", "volumetric_strain", "q", "sigma_xx",
                 "sigma_yy", "z", "z_star")
RUN_FORMAT = "sizeeffect.dem.biaxial"
#: default time step of the test / sqrt(m_min / k_n): the preparation's.  The time-step
#: study (docs/VALIDATION.md, "dem — time step") does not support 0.1: the start of the curves
#: moves by only +0.20 % there, but the HC peaks of its paired tests rose with the step
#: (+2.6 % at 0.05, +6.0 % at 0.1 against 0.025, 2 pairs); kept as an option
TEST_DT_FRACTION = 0.05
#: why a test stopped (code of the compiled loop -> name)
STOP_REASONS = {1: "max_strain", 2: "softening"}
#: wall seconds one call of the compiled loop aims at (progress and checkpoints in between)
CALL_SECONDS = 2.0

#: the constants of a test for the compiled loop (:func:`_test_rows`)
TestSpec = namedtuple("TestSpec", ["step0", "steps_per_row", "sample_steps", "ly0", "area0",
                                   "confinement", "frictional", "max_strain", "softening_drop",
                                   "softening_strain"])


@nb.njit(cache=True)
def _stop_code(ea, q, q_peak, strain_at_peak, row_peak, spec):
    """The stopping rule after a row: 1 at the strain cap, 2 on a clear softening, else 0."""
    if ea >= spec.max_strain:
        return 1
    if spec.softening_drop > 0 and row_peak > 0:
        if q <= (1.0 - spec.softening_drop) * q_peak and ea >= strain_at_peak + spec.softening_strain:
            return 2
    return 0


@nb.njit(cache=True)
def record_row(row, clock, acc, lengths, pair_i, pair_j, pair_fn, n, spec, peak, row_number):
    """Write one curve row of :data:`CURVE_COLUMNS` into ``row`` at the end of a record
    window and return the stopping rule's code (:func:`_stop_code`).

    clock: [step, time]; acc: window sums (sigma_xx, sigma_yy, samples), reset here;
    lengths: (Lx, Ly); pair_i, pair_j, pair_fn: the contact list (normal forces; z counts the
    pairs with fn > 0, Z* those of the backbone); peak: [q_peak, strain_at_peak, row of the
    peak, ...] updated when this row (``row_number`` from the test's start) is higher.
    The CPU loop (:func:`_test_rows`) and the device's (:mod:`.gpu.biaxial`) both use it.
    """
    sxx = acc[0] / acc[2]
    syy = acc[1] / acc[2]
    h = np.zeros((2, 2))
    h[0, 0] = lengths[0]
    h[1, 1] = lengths[1]
    ea = 1.0 - lengths[1] / spec.ly0
    ev = 1.0 - abs(np.linalg.det(h)) / spec.area0
    q = (syy - sxx) / spec.confinement
    n_carry = 0
    for p in range(pair_fn.shape[0]):
        if pair_fn[p] > 0.0:
            n_carry += 1
    n_b, n_c = backbone_counts(pair_i, pair_j, pair_fn, n, spec.frictional)
    row[0] = float(int(clock[0]) - spec.step0)
    row[1] = clock[1]
    row[2] = ea
    row[3] = ev
    row[4] = q
    row[5] = sxx
    row[6] = syy
    row[7] = 2.0 * n_carry / n
    row[8] = 2.0 * n_c / n_b if n_b else 0.0
    if q > peak[0]:
        peak[0] = q
        peak[1] = ea
        peak[2] = row_number
    acc[0] = 0.0
    acc[1] = 0.0
    acc[2] = 0.0
    return _stop_code(ea, q, peak[0], peak[1], peak[2], spec)


@nb.njit(cache=True)
def _test_rows(max_rows, max_steps, first_init, first_rebuild, g, pairs, cell, ctrl, num, spec,
               clock, acc, peak, rows, info):
    """Advance a biaxial test by whole record rows, all bookkeeping compiled.

    Runs ``sample_steps`` steps at a time (as many :meth:`Simulation.run` calls would),
    adds the stress of each chunk's last step to ``acc`` (sum sigma_xx, sum sigma_yy,
    count), and every ``steps_per_row`` steps writes a row of :data:`CURVE_COLUMNS` into
    ``rows`` (window means of the stresses, strains, z, Z*), updates ``peak`` (q_peak,
    strain_at_peak, row of the peak counted from the test's start) and applies the stopping
    rule.  Stops after ``max_rows`` rows, after ``max_steps`` steps (< 0: no limit), on the
    rule or on a blow-up.  clock: [step, time] of the state.  info <- [status, rows written,
    stop code, steps done, rebuilds, max overlap of the last run].  Returns the Pairs.
    """
    n = g.s.shape[0]
    sub = np.zeros(5)
    nrows = 0
    done_here = 0
    rebuilds = 0
    status = 0
    stop = 0
    do_init = first_init
    rebuild_now = first_rebuild
    while True:
        if max_steps >= 0 and done_here >= max_steps:
            break
        pairs = integrate(spec.sample_steps, do_init, rebuild_now, g, pairs, cell, ctrl, num,
                          sub, False)
        do_init = False
        rebuild_now = False
        done = int(sub[1])
        clock[0] += done
        clock[1] += done * num.dt
        rebuilds += int(sub[2])
        status = int(sub[0])
        if status != 0:
            break
        done_here += spec.sample_steps
        acc[0] += cell.stress[0, 0]
        acc[1] += cell.stress[1, 1]
        acc[2] += 1.0
        if (int(clock[0]) - spec.step0) % spec.steps_per_row == 0:
            sync_pairs(pairs)
            stop = record_row(rows[nrows], clock, acc, cell.lengths, pairs.i, pairs.j,
                              pairs.fn, n, spec, peak, peak[3] + nrows)
            nrows += 1
            if stop != 0 or nrows >= max_rows:
                break
    sync_pairs(pairs)
    peak[3] += nrows
    info[0] = status
    info[1] = nrows
    info[2] = stop
    info[3] = done_here
    info[4] = rebuilds
    info[5] = sub[3]
    return pairs


@dataclass(frozen=True)
class BiaxialParams:
    """Parameters of the test (units sigma3 = D_max = rho = 1).

    inertial_number: I = eps_dot sqrt(m_mean/sigma3).  max_strain: axial strain that ends the
    test.  friction: mu during the test.  damping: zeta of the normal dashpot (None: keep the
    sample's).  cell_mass: W of the lateral stress control.  confinement: sigma3 (= 1, the
    stress unit).  record_strain: axial strain per curve row.  sample_steps: steps between
    stress samples.  softening_drop / softening_strain: the softening stop (see module);
    softening_drop = 0 disables it.  checkpoint_interval_s: wall seconds between checkpoints.
    dt_fraction: time step / sqrt(m_min / k_n) during the test (default
    :data:`TEST_DT_FRACTION`; None: keep the sample's, i.e. its preparation's).
    """

    inertial_number: float = 5e-5
    max_strain: float = 0.1
    friction: float = 1.0
    damping: float | None = None
    cell_mass: float = 1.0
    confinement: float = 1.0
    record_strain: float = 1e-4
    sample_steps: int = 20
    softening_drop: float = 0.2
    softening_strain: float = 0.02
    checkpoint_interval_s: float = 180.0
    dt_fraction: float | None = TEST_DT_FRACTION

    def __post_init__(self):
        for name in ("inertial_number", "max_strain", "cell_mass", "confinement",
                     "record_strain"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise InputError(f"{name} must be a positive number, got {val!r}")
        if self.inertial_number > 0.1:
            raise InputError(f"inertial_number must be <= 0.1 (quasi-static test), got "
                             f"{self.inertial_number}")
        if self.max_strain >= 0.9:
            raise InputError(f"max_strain must be < 0.9, got {self.max_strain}")
        if not (isinstance(self.friction, (int, float)) and math.isfinite(self.friction)
                and self.friction >= 0):
            raise InputError(f"friction must be >= 0, got {self.friction!r}")
        if self.damping is not None and not (isinstance(self.damping, (int, float))
                                             and 0.0 <= self.damping <= 1.0):
            raise InputError(f"damping must be in [0, 1], got {self.damping!r}")
        if not (isinstance(self.sample_steps, (int, np.integer)) and self.sample_steps >= 1):
            raise InputError(f"sample_steps must be a positive integer, got {self.sample_steps!r}")
        if not (0.0 <= self.softening_drop < 1.0):
            raise InputError(f"softening_drop must be in [0, 1), got {self.softening_drop!r}")
        if not (self.softening_strain >= 0 and math.isfinite(self.softening_strain)):
            raise InputError(f"softening_strain must be >= 0, got {self.softening_strain!r}")
        if not (self.checkpoint_interval_s >= 0):
            raise InputError("checkpoint_interval_s must be >= 0")
        if self.dt_fraction is not None and not (
                isinstance(self.dt_fraction, (int, float)) and 0 < self.dt_fraction <= 0.3):
            raise InputError(f"dt_fraction must be in (0, 0.3], got {self.dt_fraction!r}")

    def as_dict(self) -> dict:
        return asdict(self)


def strain_rate(inertial_number: float, mass_mean: float, confinement: float = 1.0) -> float:
    """Axial true strain rate eps_dot = I sqrt(sigma3 / m_mean) (1/time)."""
    return float(inertial_number * math.sqrt(confinement / mass_mean))


class BiaxialTest:
    """A biaxial test in progress: the simulation, its reference cell, curves and stop state.

    Build with :meth:`start` (from a prepared sample) or :meth:`from_file` (a run file), then
    :meth:`run`.  ``summary()`` gives the JSON of ``dem biaxial``.
    """

    def __init__(self, sim: Simulation, params: BiaxialParams, sample: dict, ref: dict,
                 rows: dict, acc: np.ndarray, status: str = "running", wall_s: float = 0.0,
                 cpu_s: float = 0.0):
        self.sim = sim
        self.params = params
        self.sample = sample
        self.ref = ref
        self.rows = rows
        self.acc = acc
        self.status = status
        self.wall_s = wall_s  # wall seconds of the test so far, over all its runs
        self.cpu_s = cpu_s  # CPU seconds of the same (NaN: a run file that did not keep them)

    # ---- construction --------------------------------------------------------------------
    @classmethod
    def start(cls, sim: Simulation, params: BiaxialParams, sample: dict | None = None):
        """Set the test's law and control on ``sim`` (a prepared sample, modified in place)."""
        st = sim.state
        zeta = sim.law.zeta if params.damping is None else params.damping
        sim.law = ContactLaw(k_n=sim.law.k_n, k_t=sim.law.k_t, zeta=zeta, mu=params.friction)
        if params.dt_fraction is not None:
            sim.dt = default_dt(st, sim.law, params.dt_fraction)
        rate = strain_rate(params.inertial_number, float(st.mass.mean()), params.confinement)
        sim.control = CellControl.biaxial(rate, params.confinement, params.cell_mass)
        st.rate[0] = 0.0
        steps_per_row = max(1, int(round(params.record_strain / (rate * sim.dt))))
        sample_steps = min(params.sample_steps, steps_per_row)
        steps_per_row = sample_steps * max(1, round(steps_per_row / sample_steps))
        sim.evaluate()
        ref = {"ly0": float(st.h[1, 1]), "area0": st.area, "step0": int(st.step),
               "strain_rate": rate, "steps_per_row": int(steps_per_row),
               "sample_steps": int(sample_steps), "q_peak": -math.inf, "strain_at_peak": 0.0,
               "row_peak": -1}
        rows = {c: [] for c in CURVE_COLUMNS}
        test = cls(sim, params, dict(sample or {}), ref, rows, np.zeros(3))
        test._append_row(float(st.stress[0, 0]), float(st.stress[1, 1]))
        return test

    @classmethod
    def from_file(cls, path) -> "BiaxialTest":
        """Reload a run file written by :meth:`save` (InputError if it is not one)."""
        sim, extra = load_checkpoint(path, with_extra=True)
        if extra.get("format") != RUN_FORMAT:
            raise InputError(f"{path}: not a biaxial run file (a prepared sample? use it as "
                             f"SAMPLE, not with --resume)")
        params = BiaxialParams(**extra["params"])
        rows = {c: list(np.asarray(extra[f"curve_{c}"], float)) for c in CURVE_COLUMNS}
        return cls(sim, params, extra["sample"], extra["ref"], rows,
                   np.asarray(extra["acc"], float), extra["status"], float(extra["wall_s"]),
                   float(extra.get("cpu_s", math.nan)))

    def extend(self, max_strain: float) -> None:
        """Raise the axial-strain cap to ``max_strain``: a test that stopped at its cap runs
        on (status back to "running"), one still running gets the new cap.  Nothing else
        changes, so the continued test equals an unbroken one with the higher cap (a test that
        ended on the softening rule would end there again: InputError, as for a lower cap)."""
        old = self.params.max_strain
        if max_strain == old:
            return
        if not max_strain > old:
            raise InputError(f"max_strain {max_strain:g}: a test can only be extended "
                             f"(its cap is {old:g})")
        if self.status == "done" and self.ref.get("stop_reason") != "max_strain":
            raise InputError(f"the test ended on {self.ref.get('stop_reason')} at axial "
                             f"strain {self.rows['axial_strain'][-1]:.4g}, not at its cap: "
                             f"a higher max_strain would not change it")
        self.params = replace(self.params, max_strain=float(max_strain))
        if self.status == "done":
            self.status = "running"
            self.ref.pop("stop_reason", None)
            # the last row may already meet the softening rule (the cap was checked first)
            reason = self._stop_reason()
            if reason is not None:
                self.status, self.ref["stop_reason"] = "done", reason

    # ---- bookkeeping ---------------------------------------------------------------------
    def strain(self) -> tuple[float, float]:
        """(axial, volumetric) strain now, compression positive."""
        st = self.sim.state
        return 1.0 - st.h[1, 1] / self.ref["ly0"], 1.0 - st.area / self.ref["area0"]

    def _append_row(self, sxx: float, syy: float):
        st = self.sim.state
        ea, ev = self.strain()
        q = (syy - sxx) / self.params.confinement
        bb = backbone(st, frictional=self.sim.law.mu > 0)
        for name, val in zip(CURVE_COLUMNS, (st.step - self.ref["step0"], st.time, ea, ev, q,
                                             sxx, syy, coordination(st), bb["z_star"])):
            self.rows[name].append(float(val))
        if q > self.ref["q_peak"]:
            self.ref.update(q_peak=float(q), strain_at_peak=float(ea),
                            row_peak=len(self.rows["q"]) - 1)

    def _spec(self) -> TestSpec:
        ref, p = self.ref, self.params
        return TestSpec(int(ref["step0"]), int(ref["steps_per_row"]), int(ref["sample_steps"]),
                        float(ref["ly0"]), float(ref["area0"]), float(p.confinement),
                        bool(self.sim.law.mu > 0), float(p.max_strain), float(p.softening_drop),
                        float(p.softening_strain))

    def _stop_reason(self) -> str | None:
        """The stopping rule on the last row (the compiled loop's :func:`_stop_code`)."""
        code = _stop_code(self.rows["axial_strain"][-1], self.rows["q"][-1],
                          self.ref["q_peak"], self.ref["strain_at_peak"],
                          float(self.ref["row_peak"]), self._spec())
        return STOP_REASONS.get(int(code))

    def curves(self):
        """The curves as a pandas DataFrame (one row per record window)."""
        import pandas as pd
        return pd.DataFrame({c: np.asarray(self.rows[c]) for c in CURVE_COLUMNS})

    def lateral_error(self, window: float = 0.01) -> float:
        """Largest |mean sigma_xx / sigma3 - 1| over consecutive axial-strain windows."""
        ea = np.asarray(self.rows["axial_strain"])
        sxx = np.asarray(self.rows["sigma_xx"])
        if ea.size < 2:
            return float("nan")
        k = np.floor(ea[1:] / window).astype(int)
        errs = [abs(sxx[1:][k == b].mean() / self.params.confinement - 1.0)
                for b in np.unique(k)]
        return float(max(errs))

    # ---- running -------------------------------------------------------------------------
    def run(self, path=None, max_steps: int | None = None, progress=None) -> str:
        """Advance until the stopping rule (status "done") or ``max_steps`` more steps
        (status stays "running"); checkpoint to ``path`` every ``checkpoint_interval_s`` and
        at the end.  ``progress(axial_strain, q)`` is called at every row.

        The steps, stress samples, record rows, peak and stopping rule run in one compiled
        loop (:func:`_test_rows`) that returns to Python every ~``CALL_SECONDS`` of wall time
        (for progress and checkpoints)."""
        sim, st, ref = self.sim, self.sim.state, self.ref
        t_start, c_start = time.perf_counter(), time.process_time()
        t_ckpt = t_start
        done_here = 0
        rows_per_call = 1
        while self.status == "running":
            if max_steps is not None and done_here >= max_steps:
                break
            left = -1 if max_steps is None else max_steps - done_here
            t_call = time.perf_counter()
            done_steps, n_rows = self._advance_rows(rows_per_call, left)
            per_row = (time.perf_counter() - t_call) / max(n_rows, 1)
            rows_per_call = int(min(max(1, CALL_SECONDS / max(per_row, 1e-9)), 10_000))
            done_here += done_steps
            if progress is not None:
                for k in range(len(self.rows["q"]) - n_rows, len(self.rows["q"])):
                    progress(self.rows["axial_strain"][k], self.rows["q"][k])
            now = time.perf_counter()
            if path is not None and now - t_ckpt >= self.params.checkpoint_interval_s \
                    and self.status == "running":
                self.wall_s += now - t_start
                self.cpu_s += time.process_time() - c_start
                t_start, c_start = now, time.process_time()
                self.save(path)
                t_ckpt = time.perf_counter()
        self.wall_s += time.perf_counter() - t_start
        self.cpu_s += time.process_time() - c_start
        if path is not None:
            self.save(path)
        return self.status

    def _advance_rows(self, max_rows: int, max_steps: int) -> tuple[int, int]:
        """One call of the compiled loop: (steps done, rows written); appends the rows,
        updates the peak and the status, raises BlowUpError on a blow-up.  On the backend
        "cuda" the device runs the loop (:func:`.gpu.biaxial.advance_tests`)."""
        sim, st, ref = self.sim, self.sim.state, self.ref
        if sim.backend == "cuda":
            from .gpu.biaxial import advance_tests
            (done_steps, n_rows, error), = advance_tests(
                [self], max_rows, None if max_steps < 0 else max_steps, sim.gpu_threads)
            if error is not None:
                raise error
            return done_steps, n_rows
        sim.check_runnable()
        g, pairs, cell, ctrl, num, do_init, rebuild_now = sim.kernel_view()
        spec = self._spec()
        clock = np.array([float(st.step), st.time])
        peak = self.peak_array()
        rows = np.empty((max_rows, len(CURVE_COLUMNS)))
        info = np.zeros(6)
        with sim.threads_set():
            pairs = _test_rows(max_rows, max_steps, do_init, rebuild_now, g, pairs, cell, ctrl,
                               num, spec, clock, self.acc, peak, rows, info)
        sim.absorb(pairs, cell, 0)
        st.step = int(clock[0])
        st.time = float(clock[1])
        n_rows = int(info[1])
        self.absorb_rows(rows[:n_rows], peak, int(info[2]))
        sim.finish(int(info[0]), info[5])
        return int(info[3]), n_rows

    def peak_array(self) -> np.ndarray:
        """[q_peak, strain_at_peak, row of the peak, rows so far] for :func:`record_row`."""
        ref = self.ref
        return np.array([ref["q_peak"], ref["strain_at_peak"], float(ref["row_peak"]),
                         float(len(self.rows["q"]))])

    def absorb_rows(self, rows: np.ndarray, peak: np.ndarray, stop: int) -> None:
        """Append rows written by :func:`record_row`, take the peak, and end the test on a
        stop code other than 0."""
        for k in range(rows.shape[0]):
            for c, name in enumerate(CURVE_COLUMNS):
                self.rows[name].append(float(rows[k, c]))
        self.ref.update(q_peak=float(peak[0]), strain_at_peak=float(peak[1]),
                        row_peak=int(peak[2]))
        if stop != 0:
            self.status = "done"
            self.ref["stop_reason"] = STOP_REASONS[stop]

    def save(self, path) -> None:
        """Write the run file: the whole simulation, curves, accumulators and summary."""
        extra = {"format": RUN_FORMAT, "params": self.params.as_dict(), "sample": self.sample,
                 "ref": self.ref, "acc": self.acc.tolist(), "status": self.status,
                 "wall_s": self.wall_s, "cpu_s": self.cpu_s, "summary": self.summary()}
        for c in CURVE_COLUMNS:
            extra[f"curve_{c}"] = np.asarray(self.rows[c], float)
        save_checkpoint(path, self.sim, extra=extra)

    def summary(self) -> dict:
        """JSON of ``dem biaxial``: strength (peak q), strain_at_peak, the sample's phi_ini,
        z_star_ini, rattler_fraction_ini, n_grains, steps, wall_s, status, stop_reason,
        inertial_number, strain_rate, final strains and lateral_stress_error."""
        ea, ev = (self.rows["axial_strain"][-1], self.rows["volumetric_strain"][-1])
        s = self.sample
        return {
            "strength": float(self.ref["q_peak"]),
            "strain_at_peak": float(self.ref["strain_at_peak"]),
            "phi_ini": s.get("phi"), "z_star_ini": s.get("z_star"),
            "rattler_fraction_ini": s.get("rattler_fraction"),
            "protocol": s.get("protocol"), "size": s.get("size"),
            "n_grains": int(self.sim.state.n),
            "steps": int(self.sim.state.step - self.ref["step0"]),
            "wall_s": float(self.wall_s), "status": self.status,
            "stop_reason": self.ref.get("stop_reason"),
            "inertial_number": self.params.inertial_number,
            "strain_rate": self.ref["strain_rate"], "final_axial_strain": float(ea),
            "final_volumetric_strain": float(ev),
            "lateral_stress_error": self.lateral_error(),
        }


def load_sample(path):
    """(sim, sample summary, preparation log) of a sample file written by ``dem prepare``."""
    if not os.path.exists(os.fspath(path)):
        raise InputError(f"{path}: no such sample file")
    sim, extra = load_checkpoint(path, with_extra=True)
    if extra.get("format") == RUN_FORMAT:
        raise InputError(f"{path}: a biaxial run file, not a prepared sample (use --resume "
                         f"with --out {path})")
    if "sample" not in extra:
        raise InputError(f"{path}: a DEM checkpoint without a preparation record (not written "
                         f"by 'dem prepare')")
    return sim, extra["sample"], extra.get("prep_log", [])


def save_sample(path, sim: Simulation, summary: dict, log: list, params: dict) -> None:
    """Write a prepared sample (state with contacts and springs, summary, log, parameters)."""
    save_checkpoint(path, sim, extra={"sample": summary, "prep_log": log,
                                      "prep_params": params})

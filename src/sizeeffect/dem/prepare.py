"""Sample preparation: the HC, LC1 and LC2 protocols (SI "Sample Preparation", DESIGN §3).

Units D_max = sigma3 = rho = 1 (time D_max sqrt(rho/sigma3)); stresses compression positive.

Every protocol starts the same way (so HC, LC1 and LC2 of one seed share their first stages):

1. ``lattice``: N = L^2 disks (areas uniform, D_max = 3 D_min) in random order on the sites of
   an L x L square lattice of spacing D_max, in an L x L periodic cell (Phi ~ 0.44);
2. ``mix``: an elastic (zeta = 0), frictionless granular gas at fixed volume, random Gaussian
   velocities of r.m.s. ``gas_speed`` per component, run until the configuration is
   disordered: r.m.s. displacement >= ``mix_distance`` D_max *and* the square-lattice order
   parameter S = |<exp(2 pi i x)>|^2 (mean of both axes) below 5/N (its value for random
   positions is 1/N); then all velocities are set to zero;
3. ``compress``: isotropic compression to sigma3 = 1 under stress control (cell mass W, strain
   rate bounded by ``compression_rate``) with mu = 0 until equilibrium (:func:`equilibrate`).

HC stops there.  LC1 / LC2 continue from the HC state:

4. ``expand``: all coordinates multiplied by alpha = 1.01 / 1.1 (Phi / alpha^2);
5. ``shake``: a strongly agitated elastic frictionless gas at fixed volume, fresh random
   velocities of r.m.s. ``gas_speed`` per component, ``shaking_steps`` time steps (the
   SI's n_it: too few leave the LC structure closer to HC, with a higher Z*);
6. ``compress``: velocities set to zero, isotropic compression to sigma3 with mu = 1 until
   equilibrium.

Equilibrium (the documented criteria, checked every ``check_every`` steps): both normal
stresses within ``stress_tol`` (0.1 %) of sigma3, kinetic energy per backbone grain below
``kinetic_tol`` (units sigma3 D_max^2, i.e. a velocity ~ sqrt(2e-7 / m) ~ 5e-4; rattlers are
left out: a free rattler keeps its spin, see :func:`equilibrium_report`), unbalanced force
(mean |net force| / mean contact normal force) below ``force_tol``, and cell strain rate below
``rate_tol`` (1/time).  Every stage is recorded in a log (a list of dicts) kept in the sample
file.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numba as nb
import numpy as np

from ..checks import check_seed
from ..errors import InputError
from .cell import CellControl
from .contacts import ContactLaw
from .integrate import DT_FRACTION, Simulation
from .measure import backbone, kinetic_energy, measure, peel_rattlers
from .particles import make_state, sample_diameters

PROTOCOLS = ("HC", "LC1", "LC2")
#: expansion factor alpha of the LC protocols
EXPANSION = {"LC1": 1.01, "LC2": 1.1}
#: friction of the final isotropic compression
COMPRESSION_MU = {"HC": 0.0, "LC1": 1.0, "LC2": 1.0}


class EquilibriumError(InputError):
    """A compression that did not meet the equilibrium criteria within ``max_steps`` (one
    line on the command line; a failed sample, not a bad campaign, in :func:`~.model.simulate`)."""


@dataclass(frozen=True)
class PrepParams:
    """Parameters of the preparation (units sigma3 = D_max = rho = 1).

    stiffness: K = k_n / sigma3 (k_t = k_n).  damping: zeta of the normal dashpot during the
    compressions (the gases are elastic, zeta = 0).  gas_speed: r.m.s. velocity per component
    of the mixing and shaking gases (sqrt(sigma3/rho)); 0.1 keeps overlaps below ~1 % of
    D_min at K = 1000.  mix_distance: r.m.s. displacement that ends the mixing (D_max).
    shaking_steps: time steps of the LC shaking gas (2e5 ~ 94 time units; with 5e4 the LC1
    Z* stays ~0.08 higher, see docs/VALIDATION.md).  compression_rate: bound on the
    compression strain rate (1/time).  cell_mass: W of the stress control.  dt_fraction:
    time step / sqrt(m_min / k_n).  Equilibrium tolerances: stress_tol (relative),
    kinetic_tol (energy per backbone grain, sigma3 D_max^2), force_tol (unbalanced force), rate_tol
    (cell strain rate); check_every, max_steps (per compression, then InputError).
    """

    stiffness: float = 1000.0
    damping: float = 0.98
    gas_speed: float = 0.1
    mix_distance: float = 1.0
    shaking_steps: int = 200_000
    compression_rate: float = 0.01
    cell_mass: float = 1.0
    dt_fraction: float = DT_FRACTION
    stress_tol: float = 1e-3
    kinetic_tol: float = 1e-7
    force_tol: float = 1e-3
    rate_tol: float = 1e-5
    check_every: int = 500
    max_steps: int = 3_000_000

    def __post_init__(self):
        positive = ("stiffness", "gas_speed", "mix_distance", "compression_rate", "cell_mass",
                    "dt_fraction", "stress_tol", "kinetic_tol", "force_tol", "rate_tol")
        for name in positive:
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise InputError(f"{name} must be a positive number, got {val!r}")
        if not (isinstance(self.damping, (int, float)) and 0.0 <= self.damping <= 1.0):
            raise InputError(f"damping must be in [0, 1], got {self.damping!r}")
        for name in ("shaking_steps", "check_every", "max_steps"):
            val = getattr(self, name)
            if not isinstance(val, (int, np.integer)) or isinstance(val, bool) or val < 0 \
                    or (name != "shaking_steps" and val == 0):
                raise InputError(f"{name} must be a non-negative integer, got {val!r}")
        if self.dt_fraction > 0.3:
            raise InputError(f"dt_fraction must be <= 0.3 (got {self.dt_fraction})")

    def as_dict(self) -> dict:
        return asdict(self)


def check_protocol(protocol: str) -> str:
    """Upper-cased protocol name, InputError unless HC, LC1 or LC2."""
    p = str(protocol).upper()
    if p not in PROTOCOLS:
        raise InputError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
    return p


def check_size(size) -> int:
    """L as an int; at least 6 (the periodic cell must hold the neighbour search)."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 6:
        raise InputError(f"size must be an integer L >= 6 (N = L^2 grains), got {size!r}")
    return int(size)


def lattice_state(size: int, rng: np.random.Generator):
    """Stage 1: random diameters on the L x L square lattice of spacing D_max (= 1)."""
    d = sample_diameters(size * size, rng)
    g = np.arange(size) + 0.5
    x, y = np.meshgrid(g, g)
    return make_state(np.c_[x.ravel(), y.ravel()], d, (float(size), float(size)))


def lattice_order(state) -> float:
    """Square-lattice order parameter S = mean over axes of |<exp(2 pi i x_a / D_max)>|^2
    (1 on the initial lattice, ~1/N for random positions)."""
    x = state.positions
    return float(np.mean(np.abs(np.exp(2j * np.pi * x).mean(axis=0)) ** 2))


def _gas_velocities(state, speed: float, rng: np.random.Generator) -> np.ndarray:
    v = speed * rng.standard_normal((state.n, 2))
    v -= np.average(v, axis=0, weights=state.mass)      # zero total momentum
    return v


def _min_image_step(s_new, s_old):
    d = s_new - s_old
    return d - np.round(d)


def mix(sim: Simulation, params: PrepParams, rng: np.random.Generator, log: list,
        max_steps: int | None = None, progress=None) -> None:
    """Stage 2: elastic frictionless gas at fixed volume until disordered, then rest;
    ``progress(steps, {"rms_displacement", "lattice_order"})`` after every chunk."""
    st = sim.state
    sim.law = ContactLaw(k_n=params.stiffness, zeta=0.0, mu=0.0)
    sim.control = CellControl.fixed()
    st.set_velocities(v=_gas_velocities(st, params.gas_speed, rng), omega=np.zeros(st.n))
    disp = np.zeros((st.n, 2))
    limit = params.max_steps if max_steps is None else max_steps
    steps = 0
    chunk = 200
    while True:
        s_old = st.s.copy()
        sim.run(chunk)
        steps += chunk
        disp += _min_image_step(st.s, s_old) * st.lengths[None, :]
        rms = float(np.sqrt(np.mean(np.sum(disp ** 2, axis=1))))
        order = lattice_order(st)
        if progress is not None:
            progress(steps, {"rms_displacement": rms, "lattice_order": order})
        if rms >= params.mix_distance and order < 5.0 / st.n:
            break
        if steps >= limit:
            raise InputError(f"mixing did not disorder the lattice in {steps} steps "
                             f"(rms displacement {rms:.3g}, order {order:.3g}); raise gas_speed")
    st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    log.append({"stage": "mix", "steps": steps, "rms_displacement": rms,
                "lattice_order": order, "phi": float(np.pi * np.sum(st.radius ** 2) / st.area)})


def shake(sim: Simulation, params: PrepParams, rng: np.random.Generator, log: list) -> None:
    """Stage 5: strongly agitated elastic frictionless gas at fixed volume, shaking_steps."""
    st = sim.state
    sim.law = ContactLaw(k_n=params.stiffness, zeta=0.0, mu=0.0)
    sim.control = CellControl.fixed()
    st.rate[:] = 0.0
    st.set_velocities(v=_gas_velocities(st, params.gas_speed, rng), omega=np.zeros(st.n))
    sim.run(params.shaking_steps)
    log.append({"stage": "shake", "steps": int(params.shaking_steps),
                "kinetic_energy": kinetic_energy(st)["total"]})


@nb.njit(cache=True)
def _equilibrium_numbers(v, omega, mass, inertia, force, pair_i, pair_j, pair_fn, stress, rate,
                         target, frictional):
    """(stress error, kinetic energy per backbone grain, per grain, unbalanced force, largest
    cell rate) of the current step, in one compiled pass (see :func:`equilibrium_report`)."""
    n = v.shape[0]
    alive = peel_rattlers(pair_i, pair_j, pair_fn > 0.0, n, 2 if frictional else 3)
    e_all = 0.0
    e_alive = 0.0
    n_alive = 0
    fsum = 0.0
    for x in range(n):
        e = 0.5 * (mass[x] * (v[x, 0] * v[x, 0] + v[x, 1] * v[x, 1])
                   + inertia[x] * omega[x] * omega[x])
        e_all += e
        if alive[x]:
            e_alive += e
            n_alive += 1
        fsum += math.hypot(force[x, 0], force[x, 1])
    fn_sum = 0.0
    n_touch = 0
    for p in range(pair_fn.shape[0]):
        if pair_fn[p] > 0.0:
            fn_sum += pair_fn[p]
            n_touch += 1
    unbalanced = (fsum / n) / (fn_sum / n_touch) if n_touch else np.nan
    err = max(abs(stress[0, 0] - target), abs(stress[1, 1] - target)) / target
    per_alive = e_alive / n_alive if n_alive else e_all / n
    return err, per_alive, e_all / n, unbalanced, max(abs(rate[0]), abs(rate[1]))


def equilibrium_report(state, target: float = 1.0, frictional: bool = True) -> dict:
    """The quantities of the equilibrium criteria, for the current step (one compiled pass).

    ``kinetic_per_grain`` is the kinetic energy per grain *of the backbone* (all grains while
    there is no backbone): rattlers carry no force, and a rattler that lost its last contact
    while spinning keeps its spin for ever (nothing damps a free grain), which alone kept some
    frictional compressions from ever meeting an all-grain criterion.  The all-grain value is
    reported too (``kinetic_per_grain_all``).  ``unbalanced_force``: mean |net force| / mean
    contact normal force (:func:`.measure.unbalanced_force`)."""
    c = state.contacts
    err, per_b, per_all, unb, rate = _equilibrium_numbers(
        state.v, state.omega, state.mass, state.inertia, state.force, c.i, c.j, c.fn,
        state.stress, state.rate, float(target), bool(frictional))
    return {"stress_error": float(err), "kinetic_per_grain": float(per_b),
            "kinetic_per_grain_all": float(per_all), "unbalanced_force": float(unb),
            "cell_rate": float(rate)}


def equilibrate(sim: Simulation, params: PrepParams, mu: float, log: list,
                target: float = 1.0, progress=None) -> dict:
    """Stages 3 / 6: isotropic compression to ``target`` under stress control with friction
    ``mu`` until the equilibrium criteria hold (see the module docstring).

    InputError if they do not hold within ``max_steps``.  Returns the last report.
    """
    st = sim.state
    sim.law = ContactLaw(k_n=params.stiffness, zeta=params.damping, mu=mu)
    sim.control = CellControl.isotropic_stress(target, cell_mass=params.cell_mass,
                                               max_rate=params.compression_rate)
    steps = 0
    while True:
        sim.run(params.check_every)
        steps += params.check_every
        rep = equilibrium_report(st, target, frictional=mu > 0)
        if progress is not None:
            progress(steps, rep)
        if (rep["stress_error"] < params.stress_tol
                and rep["kinetic_per_grain"] < params.kinetic_tol
                and rep["unbalanced_force"] < params.force_tol
                and rep["cell_rate"] < params.rate_tol):
            break
        if steps >= params.max_steps:
            raise EquilibriumError(
                f"isotropic compression (mu = {mu:g}) not in equilibrium after {steps} steps "
                f"(stress error {rep['stress_error']:.2g}, kinetic/backbone grain "
                f"{rep['kinetic_per_grain']:.2g}, unbalanced force "
                f"{rep['unbalanced_force']:.2g}); raise max_steps")
    entry = {"stage": "compress", "mu": float(mu), "steps": steps}
    entry.update(rep)
    m = measure(st, frictional=mu > 0)
    entry.update({"phi": m["phi"], "z_star": m["z_star"],
                  "rattler_fraction": m["rattler_fraction"]})
    log.append(entry)
    return rep


def seed_streams(seed) -> tuple[np.random.Generator, ...]:
    """The three random streams of a preparation (lattice, mixing gas, shaking gas), derived
    from ``seed`` (int or SeedSequence) without modifying it: same seed, same streams."""
    ss = check_seed(seed)
    return tuple(np.random.default_rng(np.random.SeedSequence(
        entropy=ss.entropy, spawn_key=tuple(ss.spawn_key) + (k,))) for k in range(3))


def prepare_hc(size: int, seed, params: PrepParams | None = None, progress=None,
               backend: str = "cpu"):
    """Stages 1-3 (the HC protocol): returns ``(sim, log)``; ``backend``: where its runs go
    (:class:`~.integrate.Simulation`)."""
    size = check_size(size)
    params = PrepParams() if params is None else params
    r_lattice, r_mix, _ = seed_streams(seed)
    log: list = []
    st = lattice_state(size, r_lattice)
    law = ContactLaw(k_n=params.stiffness, zeta=0.0, mu=0.0)
    dt = params.dt_fraction * math.sqrt(st.mass.min() / params.stiffness)
    sim = Simulation(st, law, CellControl.fixed(), dt=dt, backend=backend)
    log.append({"stage": "lattice", "n_grains": st.n, "lx": float(size), "ly": float(size)})
    mix(sim, params, r_mix, log, progress=_stage_progress(progress, "mix"))
    equilibrate(sim, params, 0.0, log, progress=_stage_progress(progress, "compress HC"))
    return sim, log


def continue_lc(sim: Simulation, protocol: str, seed, log: list,
                params: PrepParams | None = None, progress=None) -> None:
    """Stages 4-6 of LC1 / LC2 on an HC sample ``sim`` of the same ``seed`` (in place)."""
    protocol = check_protocol(protocol)
    if protocol == "HC":
        raise InputError("continue_lc: protocol must be LC1 or LC2")
    params = PrepParams() if params is None else params
    _, _, r_shake = seed_streams(seed)
    st = sim.state
    alpha = EXPANSION[protocol]
    st.set_lengths(st.lengths * alpha, affine=True)
    st.rate[:] = 0.0
    log.append({"stage": "expand", "alpha": alpha,
                "phi": float(np.pi * np.sum(st.radius ** 2) / st.area)})
    shake(sim, params, r_shake, log)
    st.set_velocities(v=np.zeros((st.n, 2)), omega=np.zeros(st.n))
    equilibrate(sim, params, COMPRESSION_MU[protocol], log,
                progress=_stage_progress(progress, f"compress {protocol}"))


def _stage_progress(progress, name):
    if progress is None:
        return None
    return lambda steps, rep: progress(name, steps, rep)


def prepare(protocol: str, size: int, seed, params: PrepParams | None = None,
            progress=None, backend: str = "cpu"):
    """Build one sample: returns ``(sim, summary, log)``.

    ``sim``: the :class:`~.integrate.Simulation` in equilibrium at sigma3 = 1 (law mu of the
    last compression).  ``summary``: JSON-able dict with ``protocol``, ``size``, ``n_grains``,
    ``phi``, ``z_star``, ``rattler_fraction`` (rattlers: < 2 force-carrying contacts with
    friction, < 3 without, removed repeatedly), ``z`` (all grains), ``sigma_xx``,
    ``sigma_yy`` (compression positive), ``kinetic_energy``, ``unbalanced_force``,
    ``steps``.  ``log``: one dict per stage.  ``progress(stage, steps, report)`` is called
    during the mixing (report: rms displacement, lattice order) and the compressions (the
    equilibrium report).  LC1 and LC2 of a seed start from the HC sample of that seed.
    ``backend`` "cuda": every run of the stages on the GPU (the state comes back to the host
    between runs for the checks: every 200 mixing steps, every ``check_every`` compression
    steps); the sample then agrees with the CPU's only statistically (the gases amplify
    round-off), and ``sim`` keeps the backend.
    """
    protocol = check_protocol(protocol)
    size = check_size(size)
    params = PrepParams() if params is None else params
    sim, log = prepare_hc(size, seed, params, progress, backend)
    if protocol != "HC":
        continue_lc(sim, protocol, seed, log, params, progress)
    return sim, summarize(sim, protocol, size, log), log


def summarize(sim: Simulation, protocol: str, size: int, log: list) -> dict:
    """The JSON summary of a prepared sample (see :func:`prepare`)."""
    st = sim.state
    frictional = sim.law.mu > 0
    m = measure(st, frictional=frictional)
    bb = backbone(st, frictional)
    return {"protocol": protocol, "size": size, "n_grains": st.n, "phi": m["phi"],
            "z_star": bb["z_star"], "rattler_fraction": bb["rattler_fraction"], "z": m["z"],
            "sigma_xx": m["sigma_xx"], "sigma_yy": m["sigma_yy"],
            "kinetic_energy": m["kinetic_energy"], "unbalanced_force": m["unbalanced_force"],
            "lx": m["lx"], "ly": m["ly"], "steps": int(sum(e.get("steps", 0) for e in log))}

"""Compressive-damage depinning model (SI Eq. S5-S17; DESIGN section 4).

One sample: an L x L periodic lattice, E = E0 (1 - d0)^n per cell (n events; fixed nu), random
cohesion tau_C(r), friction angle phi.  Loading: confinement p on x, axial load sigma_a on y,
both compression positive (the SI's tension-positive remote stress is (-p, -sigma_a)).

State: the log modulus ln(E/E0) = n ln(1 - d0) per cell, unbounded.  Everything the stress
depends on is a ratio E_i/E_bar (the self-consistent E_bar, the contrasts D^fluc = 1 - E/E_bar),
so a uniform shift of ln E changes nothing: under stress control the model is a depinning model
in the unbounded height n, and no cell is ever frozen unless an explicit ``damage_cap`` < 1
asks for it (the old behaviour: a cell reaching D = cap stops damaging; such a cap stops band
avalanches that would run away and invents a second failure route at L > ~44).

Each step: the self-consistent E_bar (fields.effective_log_modulus), the contrasts, the
S8 internal stress by FFT with the lattice kernels (plus the on-site Eshelby term), the Coulomb
function F (S15-S16 linearised or S9 exact eigenvalues).  F is affine in sigma_a (or
|affine| + affine for the exact criterion), so every site has an exact trigger load; events: the
unstable site of largest F (or, if none, the site of smallest trigger load) gets
E <- E (1 - d0).  Driving: imposed axial strain (the load follows
sigma_a = (E_bar eps_a + nu(1+nu) p)/(1 - nu^2) and falls as E_bar falls) or imposed stress (the
load stays; failure = an avalanche that does not stop, taken as one of ``failure_size`` events,
default N = L^2: the whole damage front advanced by one step on average in a single avalanche).
Under imposed strain the run stops at such an avalanche, when the load fell below
``stop_fraction`` x peak, or when D_bar reaches ``stop_dbar``; strength = peak load.

Update: after each event the non-local fields get the kernel of the damaged site in O(N)
(numba, fused with the search of the next event; the whole event loop runs in numba,
loop.py, driven by driver.py, with ``engine="python"`` as its tested reference); ln E_bar is tracked to first
order and the fields are recomputed by FFT whenever it drifted by more than ``refresh_tol``.
Kernels: ``kernels="point"`` (the SI's point inclusions, default) or ``"pixel"`` (the exact
first-order response of a square cell; see fields.pixel_multipliers).
Public entry: :func:`simulate`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from ...checks import check_seed
from ...errors import InputError
from ...result import SampleResult
from . import loop
from . import search
from .fields import InternalStress, effective_log_modulus, kappa_of, log_contrast
from .loop import contrast_terms
from .params import DEFAULTS, Cohesion, DamageParams, validate

#: defaults that changed before campaign stores recorded them (issue 16: the cap 0.99 was the
#: default of every damage store made before 17 Dec 2026)
LEGACY_DEFAULTS = {"damage_cap": 0.99}

__all__ = ["simulate", "homogeneous_strength", "DamageModel", "DamageParams", "DEFAULTS",
           "LEGACY_DEFAULTS", "validate"]


def homogeneous_strength(cohesion: float, friction_angle: float, confinement: float = 0.0) -> float:
    """Coulomb strength of the intact material: 2 tau_C cos(phi)/(1 - sin phi) + p (1 + sin phi)/(1 - sin phi)."""
    s = math.sin(math.radians(friction_angle))
    c = math.cos(math.radians(friction_angle))
    return (2.0 * cohesion * c + confinement * (1.0 + s)) / (1.0 - s)


class DamageModel:
    """State and driving of one damage sample (see the module docstring).

    State: ``log_modulus`` = ln(E/E0) per cell (unbounded below: the event count n times
    ln(1 - d0)), ``active`` (False only at cells frozen by an explicit damage cap), ``tau``
    (cohesions); ``log_ebar`` = ln(E_bar/E0), tracked to first order between refreshes, and
    ``log_ebar_ref``, the value the non-local fields were computed with.  Damage D = 1 - E/E0
    is derived (:attr:`D`)."""

    def __init__(self, size: int, seed, params: DamageParams | None = None, **kw):
        if params is None:
            params = validate(size, **kw)
        elif not isinstance(params, DamageParams) or kw:
            raise InputError("params: give a DamageParams or keyword parameters, not both")
        else:
            params = validate(size, **dataclasses.asdict(params))
        self.params = params
        self.L = L = int(size)
        self.max_events, self.failure_size = params.events_limit(L), params.failure_events(L)
        self.nu, self.kappa = params.poisson, kappa_of(params.poisson)
        phi = math.radians(params.friction_angle)
        self.sinphi, self.cosphi = math.sin(phi), math.cos(phi)
        self.confinement = params.confinement
        self.log_step = math.log1p(-params.damage_step)
        cap = params.damage_cap
        self.log_cap = -math.inf if cap >= 1.0 else math.log1p(-cap)
        self.rng = np.random.default_rng(check_seed(seed))
        self.cohesion = Cohesion(self.rng, params.cohesion, params.disorder, params.distribution)
        self.tau = self.cohesion.draw(L * L).reshape(L, L)
        self.log_modulus = np.zeros((L, L))
        self.active = np.ones((L, L), dtype=np.bool_)
        self.internal = InternalStress(L, self.nu, params.coefficients, params.self_stress,
                                       kernels=params.kernels)
        self.eshelby = params.self_stress == "eshelby"
        self.fast = params.stress == "superposition" and params.criterion == "linearized"
        k = self.internal.real_space_kernels()
        if params.stress == "superposition":
            tg = k.get("Tg", 0.0 * k["B2"])
            if self.fast:  # propagators of X (driven by f) and Y (driven by g)
                names, kern = ("X", "Y"), [k["B4"] + self.sinphi * k["A2"], k["B2"] + self.sinphi * tg]
                driven_by_f = [True, False]
            else:
                names = ("A2", "B4", "B2", "C4", "C2", "Tg")
                kern = [k["A2"], k["B4"], k["B2"], k["C4"], k["C2"], tg]
                driven_by_f = [True, True, False, True, False, False]
            self.propagators = {n: np.ascontiguousarray(x) for n, x in zip(names, kern)}
            self.driven_by_f = dict(zip(names, driven_by_f))
        else:
            from ..elasticity import CellSolver

            self.solver = CellSolver(L, self.nu, params.refine)
        self.refreshes = 0
        self._need_refresh = False
        self._tiny = 1e-12 * max(1.0, params.cohesion)
        self._refresh()

    @property
    def D(self) -> np.ndarray:
        """Damage 1 - E/E0 per cell (derived from the log modulus; rounds to 1 beyond ~37/d0 events)."""
        return -np.expm1(self.log_modulus)

    @property
    def dbar(self) -> float:
        """Effective damage 1 - E_bar/E0 (current, first-order tracked)."""
        return -math.expm1(self.log_ebar)

    # -- fields -----------------------------------------------------------------------------
    def _refresh(self):
        """Exact E_bar, source fields and FFT convolutions (or exact solves) from scratch."""
        self._need_refresh = False
        self.log_ebar = self.log_ebar_ref = effective_log_modulus(self.log_modulus, self.nu)
        self._slope_sum()
        self.refreshes += 1
        if self.params.stress == "exact":
            self._solve_exact()
            return
        self.source_f, self.source_g = self.internal.contrast_fields(self._contrast())
        m = self.internal.multipliers
        if self.fast:
            from ..propagators import convolve

            mx = m["B4"] + self.sinphi * m["A2"]
            my = m["B2"] + self.sinphi * m["Tg"] if "Tg" in m else m["B2"]
            on_x, on_y = self._self_terms()
            self.fields = {"X": convolve(self.source_f, mx) + on_x,
                           "Y": convolve(self.source_g, my) + on_y}
            self.threshold = np.where(self.active, 2.0 * self.cosphi * self.tau, np.inf)
        else:
            self.fields = self.internal.convolutions(self.source_f, self.source_g)

    def _contrast(self) -> np.ndarray:
        """D^fluc = 1 - E/E_bar_ref per cell (the reference E_bar of the non-local fields)."""
        return log_contrast(self.log_modulus, self.log_ebar_ref)

    def _self_terms(self):
        """On-site parts (Eshelby interior) of the X and Y fields: f/2 and g_verified sin(phi)
        of D^fluc against the reference E_bar, like the non-local fields."""
        if not self.eshelby:
            z = np.zeros_like(self.log_modulus)
            return z, z.copy()
        f, g = contrast_terms(self.log_modulus, self.log_ebar_ref, self.kappa)
        return 0.5 * f, g * self.sinphi

    def _slope_sum(self):
        r = np.exp(self.log_modulus - self.log_ebar)
        self.slope_sum = float(np.sum((1.0 + self.kappa) * r / (1.0 + self.kappa * r) ** 2))

    def _solve_exact(self):
        # the solver sees E/E_max (stresses do not depend on the scale; strains scale as 1/E)
        self._exact_scale = float(self.log_modulus.max())
        e = np.exp(self.log_modulus - self._exact_scale)
        u = self.solver.solve(e, (0.0, -1.0, 0.0), key="u")  # unit axial compression
        v = self.solver.solve(e, (-1.0, 0.0, 0.0), key="v") if self.confinement > 0 else None
        self.exact_u, self.exact_v = u, v

    # -- macroscopic response ---------------------------------------------------------------
    def compliance(self):
        """(cu, cv): axial strain eps_a = cu sigma_a + cv p (compression positive, units 1/E0)."""
        if self.params.stress == "exact":
            inv = math.exp(-self._exact_scale)
            cu = -self.exact_u[3][1] * inv
            cv = -self.exact_v[3][1] * inv if self.exact_v is not None else 0.0
            return cu, cv
        return loop.compliance(self.log_ebar, self.nu)

    def strain_of(self, load):
        cu, cv = self.compliance()
        return cu * load + cv * self.confinement

    def load_at(self, strain):
        cu, cv = self.compliance()
        return (strain - cv * self.confinement) / cu

    # -- scan -------------------------------------------------------------------------------
    def _coefficients(self):
        """Per-site affine coefficients of F(s) (general path), flat arrays.

        On-site and non-local terms both use the contrasts against the reference E_bar of the
        fields (as the fast path does)."""
        s, pc = self.sinphi, self.confinement
        if self.params.stress == "exact":
            ux, uy, uxy, _ = self.exact_u
            a0, a1, c = ux - uy, 2.0 * uxy, (ux + uy) * s
            if self.exact_v is not None:
                vx, vy, vxy, _ = self.exact_v
                b0, b1, d = pc * (vx - vy), pc * 2.0 * vxy, pc * (vx + vy) * s
            else:
                b0 = b1 = d = np.zeros_like(a0)
        else:
            fl = self.fields
            if self.eshelby:
                sd, st = contrast_terms(self.log_modulus, self.log_ebar_ref, self.kappa)
                sd = 0.5 * sd  # deviator per unit (sx - sy): f/2; trace per unit (sx + sy): g
            else:
                st = sd = 0.0
            st = st + fl["Tg"]  # trace per unit (sx + sy): on-site term + pixel kernel Tg
            a0 = 1.0 + fl["B4"] + sd - fl["B2"]
            a1 = fl["C4"] - fl["C2"]
            b0 = -pc * (1.0 + fl["B4"] + sd + fl["B2"])
            b1 = -pc * (fl["C4"] + fl["C2"])
            c = (fl["A2"] - 1.0 - st) * s
            d = -pc * (1.0 + st + fl["A2"]) * s
        k = 2.0 * self.cosphi * self.tau
        shape = self.log_modulus.shape
        return [np.ascontiguousarray(np.broadcast_to(x, shape), dtype=float).ravel()
                for x in (a0, a1, b0, b1, c, d, k)]

    def scan(self, load, pending=None):
        """(i_max, F_max, i_min, s*_min); ``pending`` = (iy, ix, df, dg) applies an update first."""
        if self._need_refresh:
            self._refresh()
            pending = None
        if self.fast:
            iy, ix, dX, dY = (-1, 0, 0.0, 0.0) if pending is None else pending
            s, pc = self.sinphi, self.confinement
            X, Y = self.fields["X"], self.fields["Y"]
            imax, fmax = search.update_argmax(X, Y, self.propagators["X"], self.propagators["Y"],
                                          iy, ix, dX, dY, self.threshold, 1.0 - s, 1.0 + s, pc,
                                          load)
            if fmax > self._tiny:
                return imax, fmax, -1, np.inf
            imin, tmin = search.trigger_min(X, Y, self.threshold, 1.0 - s, 1.0 + s, pc, load)
            return imax, fmax, imin, tmin
        if pending is not None and self.params.stress == "superposition":
            iy, ix, df, dg = pending
            for name, kern in self.propagators.items():
                amp = df if self.driven_by_f[name] else dg
                self.fields[name] += amp * np.roll(kern, (iy, ix), axis=(0, 1))
        a = self._coefficients()
        return search.scan_affine(*a, self.active.ravel(), load, self.params.criterion == "exact")

    # -- events -----------------------------------------------------------------------------
    def damage_site(self, i):
        """Damage site i (flat index); returns the pending field update for :meth:`scan`."""
        L, params, k = self.L, self.params, self.kappa
        iy, ix = divmod(int(i), L)
        lold = float(self.log_modulus[iy, ix])
        lnew, frozen, self.log_ebar, self.slope_sum = loop.damage_step(
            lold, self.log_step, self.log_cap, self.log_ebar, self.slope_sum, k)
        if frozen:
            self.active[iy, ix] = False
        self.log_modulus[iy, ix] = lnew
        if params.renewal:
            self.tau[iy, ix] = self.cohesion.draw_one()
        if params.stress == "exact":
            self._refresh()
            return None
        if abs(self.log_ebar - self.log_ebar_ref) > params.refresh_tol:
            self._need_refresh = True  # done before the next scan (as in loop.run_block)
            return None
        # source-field change with the reference E_bar of the current non-local fields
        fo, go = loop.contrast_terms(lold, self.log_ebar_ref, k)
        fn, gn = loop.contrast_terms(lnew, self.log_ebar_ref, k)
        if self.fast:
            if self.eshelby:  # on-site terms f/2 and g_verified sin(phi), stored in X and Y
                self.fields["X"][iy, ix] += 0.5 * (fn - fo)
                self.fields["Y"][iy, ix] += (gn - go) * self.sinphi
            self.threshold[iy, ix] = (2.0 * self.cosphi * self.tau[iy, ix] if self.active[iy, ix]
                                      else np.inf)
        if params.coefficients == "si":
            go, gn = -0.5 * go, -0.5 * gn
        self.source_f[iy, ix], self.source_g[iy, ix] = fn, gn
        return (iy, ix, fn - fo, gn - go)

    # -- driving ----------------------------------------------------------------------------
    def run(self) -> SampleResult:
        """Drive the sample to its stop (see the module docstring); the whole run's result."""
        from .driver import run

        return run(self)


def simulate(size: int, seed, params: DamageParams | None = None, **kw) -> SampleResult:
    """Simulate one damage sample of side ``size`` with ``seed`` (int or SeedSequence).

    ``params``: a :class:`DamageParams`, or the same as keywords ``kw`` (the CLI options with
    underscores, see :data:`DEFAULTS`): disorder,
    cohesion, friction_angle (deg), confinement (compression positive), poisson, damage_step,
    damage_cap (1, default: none; < 1 freezes a cell at D = cap), control (strain|stress),
    criterion (linearized|exact), stress
    (superposition|exact), coefficients (verified|si), self_stress, distribution, renewal, ...
    Returns a SampleResult: scalars["strength"] = peak axial compressive stress / cohesion,
    scalars["peak_deviator"] = strength - confinement / cohesion, scalars["censored"] = the run
    ended on max_events (or no cell could break) before failing, so the strength is not
    measured and a campaign refuses the sample; curves = one row per event
    (event, avalanche, site, load = sigma_a at the event, strain = axial strain E0-units,
    stress_after = sigma_a after the event, dbar); fields["damage"] = final L x L damage.
    Unknown or invalid parameters raise InputError naming the parameter.
    """
    return DamageModel(size, seed, params, **kw).run()

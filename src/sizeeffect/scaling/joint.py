"""Joint depinning fit of several groups (e.g. disorders) with one shared exponent nu_FS.

Each group g keeps its own sigma_inf, A, B (mean sigma_inf + A L^(-1/nu), scatter B L^(-1/nu),
Gaussian at each L, as :class:`~.laws.Depinning`); nu is common.  The fit maximises the summed
log-likelihood; the 95 % interval of nu is the profile-likelihood one (2 Delta lnL = 3.84).
Given a numeric value per group (``disorder``: delta tau_c / tau_c), the exponents of L_A, L_B
and B/sigma_inf against it are the slopes of their logarithms on ln disorder, with 95 % intervals
from stratified bootstrap replicates of every group (or, without replicates, from the
regression's t interval), to set beside the SI's predictions: L_{A,B} ~ lambda (delta tau_c /
tau_c)^nu_FS (exponent nu) and delta sigma_f / sigma_inf = C (delta tau_c / tau_c)
(L / lambda)^(-1/nu), i.e. B / sigma_inf ~ delta tau_c / tau_c at a fixed lambda (exponent 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy import optimize, stats

from ..errors import InputError
from .data import SizeData
from .laws import Depinning

_LAW = Depinning()
_NU_BOUNDS = _LAW.bounds[3]
_CHI2_95 = float(stats.chi2.ppf(0.95, 1))
#: the per-group quantities whose exponent against the disorder is measured (SI: nu, nu, 1)
EXPONENTS = ("L_A", "L_B", "B/sigma_inf")


def _scales(triple, nu) -> dict:
    """The derived lengths (L_A, L_B) and B/sigma_inf of one group's (sigma_inf, A, B) at ``nu``."""
    s, _, b = triple
    return {**_LAW.derived(np.array([*triple, nu])),
            "B/sigma_inf": b / s if s > 0 else float("nan")}


@dataclass(frozen=True)
class SharedNuFit:
    """nu (shared), its profile 95 % interval, per-group parameters (sigma_inf, A, B, L_A, L_B),
    the summed log-likelihood with its parameter count, and, with disorders, the exponents
    ``exponents[name] = (slope, (lo, hi))`` for name in :data:`EXPONENTS`."""

    nu: float
    nu_ci95: tuple[float, float]
    groups: dict
    loglik: float
    n_params: int
    disorder: dict = field(default_factory=dict)
    exponents: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-ready form (the ``--json`` of ``sizeeffect fit --shared-nu``)."""
        return {"nu": self.nu, "nu_ci95": list(self.nu_ci95), "loglik": self.loglik,
                "n_params": self.n_params, "groups": self.groups, "disorder": self.disorder,
                "exponents": {k: {"value": v, "ci95": list(ci)}
                              for k, (v, ci) in self.exponents.items()}}


def _fit_at_nu(groups, nu):
    """Per-group maximum-likelihood (sigma_inf, A, B) at fixed nu; (list of triples, sum lnL).

    With x = L^(-1/nu) the scatter is B x, so B^2 = Q/N at the optimum, Q = sum (m2 + n (mean -
    sigma_inf - A x)^2)/x^2: (sigma_inf, A) minimise a weighted linear least-squares sum (weights
    n/x^2), in closed form (sigma_inf clipped at its bound 0)."""
    out, total = [], 0.0
    for d in groups:
        x = d.sizes ** (-1.0 / nu)
        w = d.n / x**2
        M = np.array([[w.sum(), (w * x).sum()], [(w * x).sum(), (w * x * x).sum()]])
        s, a = np.linalg.solve(M, [(w * d.mean).sum(), (w * x * d.mean).sum()])
        if s < 0:
            s, a = 0.0, float((w * x * d.mean).sum() / (w * x * x).sum())
        N = d.n.sum()
        q = float(((d.m2 + d.n * (d.mean - s - a * x) ** 2) / x**2).sum())
        b = max(np.sqrt(q / N), _LAW.bounds[2][0])
        ll = float(-0.5 * N * np.log(2 * np.pi) - (d.n * np.log(x)).sum() - N * np.log(b)
                   - q / (2 * b * b))
        out.append(np.array([s, a, b]))
        total += ll
    return out, total


def _profile(groups):
    """(nu, triples, lnL) maximising the profile likelihood over nu."""
    memo = {}

    def neg(nu):
        res = _fit_at_nu(groups, nu)
        memo[nu] = res
        return -res[1]

    lo, hi = _NU_BOUNDS
    grid = np.geomspace(max(lo, 0.2), min(hi, 8.0), 25)
    vals = [neg(n) for n in grid]
    i = int(np.argmin(vals))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    r = optimize.minimize_scalar(neg, bounds=(a, b), method="bounded", options={"xatol": 1e-7})
    nu = float(r.x)
    triples, ll = memo[nu] if nu in memo else _fit_at_nu(groups, nu)
    return nu, triples, ll, neg


def fit_shared_nu(groups: Mapping[str, SizeData], disorder: Mapping[str, float] | None = None,
                  bootstrap: int = 0, seed: int = 0) -> SharedNuFit:
    """Joint depinning fit of ``groups`` (label -> SizeData) with one nu; see the module
    docstring.  ``disorder``: label -> positive number (at least 2 groups) for the exponents;
    ``bootstrap``: replicates for their intervals (``numpy.random.SeedSequence(seed)``)."""
    labels = list(groups)
    if len(labels) < 2:
        raise InputError(f"a shared-nu fit needs at least 2 groups, got {len(labels)}",
                         param="groups")
    data = [groups[k] for k in labels]
    for k, d in zip(labels, data):  # own sigma_inf, A, B: 2 sizes; the shared nu: 3 somewhere
        d.require_scatter()
        if d.sizes.size < 2:
            raise InputError(f"group {k!r} has {d.sizes.size} distinct size(s); a shared-nu fit "
                             f"needs at least 2 per group", param="groups")
    if max(d.sizes.size for d in data) < 3:
        raise InputError("a shared-nu fit needs at least 3 distinct sizes in some group",
                         param="groups")
    if disorder is not None:
        missing = [k for k in labels if k not in disorder]
        if missing or any(not np.isfinite(float(disorder[k])) or float(disorder[k]) <= 0
                          for k in labels):
            raise InputError(f"needs a positive number for every group, got {dict(disorder)} "
                             f"for groups {labels}", param="disorder")
    nu, triples, ll, neg = _profile(data)
    ci = []
    for end in (_NU_BOUNDS[0], _NU_BOUNDS[1]):
        f = lambda n: -neg(n) - (ll - 0.5 * _CHI2_95)  # noqa: E731
        ci.append(float(optimize.brentq(f, nu, end, xtol=1e-6)) if f(end) < 0 else float(end))
    out = {}
    for k, (s, a, b) in zip(labels, triples):
        out[k] = {"sigma_inf": float(s), "A": float(a), "B": float(b), **_scales((s, a, b), nu)}
    exponents, dis = {}, {}
    if disorder is not None:
        dis = {k: float(disorder[k]) for k in labels}
        x = np.log([dis[k] for k in labels])
        reps = []
        if bootstrap:
            rng = np.random.default_rng(np.random.SeedSequence(seed))
            for _ in range(bootstrap):
                rd = [d.resample(rng) for d in data]
                n_r, t_r, _, _ = _profile(rd)
                scales = [_scales(t, n_r) for t in t_r]
                reps.append({n: _slope(x, [sc[n] for sc in scales])[0] for n in EXPONENTS})
        for name in EXPONENTS:
            slope, se = _slope(x, [out[k][name] for k in labels])
            if reps:
                v = np.array([r[name] for r in reps])
                v = v[np.isfinite(v)]
                lo_hi = tuple(map(float, np.percentile(v, [2.5, 97.5]))) if v.size else (np.nan,) * 2
            else:
                t = stats.t.ppf(0.975, max(len(labels) - 2, 1))
                lo_hi = (slope - t * se, slope + t * se)
            exponents[name] = (slope, lo_hi)
    return SharedNuFit(nu, (ci[0], ci[1]), out, float(ll), 3 * len(labels) + 1, dis, exponents)


def _slope(x, lengths):
    """(slope, its standard error) of ln(length) on x; NaN where a length is not positive."""
    y = np.asarray(lengths, float)
    if not np.all(np.isfinite(y) & (y > 0)):
        return float("nan"), float("nan")
    y = np.log(y)
    if len(x) == 2:
        return float((y[1] - y[0]) / (x[1] - x[0])), float("nan")
    res = stats.linregress(x, y)
    return float(res.slope), float(res.stderr)

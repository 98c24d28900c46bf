"""Fitting one size-effect law: maximum likelihood or joint weighted least squares,
standard errors, bound flags and the stratified bootstrap.

- ``mle``: maximises the law's log-likelihood of the individual specimens (for
  Gaussian laws the per-size sufficient statistics make this exact for
  aggregated rows too).
- ``wls``: joint weighted least squares of the per-size means and standard
  deviations, weighted by their standard errors sigma(L)/sqrt(n) and
  sigma(L)/sqrt(2(n-1)), with the law's parameters (nu shared by mean and scatter
  for ``depinning``).  sigma(L) is the law's own scatter at the estimate, found by
  iterated reweighting from the sample s.d.: weights from the sample s.d. alone let a
  size of 2 or 3 specimens that happen to agree weigh without bound.

Standard errors come from the inverse observed information (MLE) or from the
Jacobian (WLS); 95 % intervals from the stratified bootstrap when asked for
(bias-corrected percentile, BC), else Wald intervals (estimate +- 1.96 stderr).
validation/scaling_coverage.py measures their coverage (docs/VALIDATION.md).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import optimize, stats
from threadpoolctl import threadpool_limits

from ..errors import ConvergenceWarning
from .data import SizeData
from .lawfit import LawFit
from .laws import Law, make_law

METHODS = ("mle", "wls")
_BOUND_RTOL = 1e-4


# -- objective functions -------------------------------------------------------
def _negloglik(law: Law, data: SizeData):
    def f(x):
        with np.errstate(all="ignore"):
            value = law.loglik(x, data)
        return -value if np.isfinite(value) else 1e300

    return f


def _wls_residuals(law: Law, data: SizeData, scatter=None):
    """Residuals of the joint WLS; ``scatter`` (per size) sets the weights, the sample
    s.d. when None."""
    sd = data.std if scatter is None else scatter
    with np.errstate(invalid="ignore", divide="ignore"):
        se_m, se_s = sd / np.sqrt(data.n), sd / np.sqrt(2.0 * (data.n - 1.0))

    def r(x):
        with np.errstate(all="ignore"):
            res = np.concatenate([(data.mean - law.mean(data.sizes, x)) / se_m,
                                  (data.std - law.std(data.sizes, x)) / se_s])
        return np.where(np.isfinite(res), res, 1e150)

    return r


def _law_scatter(law: Law, data: SizeData, x):
    """The law's s.d. at each size at ``x`` (the sample s.d. where it is not positive)."""
    with np.errstate(all="ignore"):
        sd = np.asarray(law.std(data.sizes, x), float)
    return np.where(np.isfinite(sd) & (sd > 0), sd, data.std)


_REWEIGHTS = 30


def _wls_solve(law: Law, data: SizeData, x0):
    """Iteratively reweighted joint WLS from ``x0``: solve with fixed weights, reset
    them to the law's scatter at the solution, until the estimate stops moving.
    Returns (x, objective at the final weights, converged)."""
    lo = [b[0] for b in law.bounds]
    hi = [b[1] for b in law.bounds]
    scatter, x, ok = None, x0, True
    for _ in range(_REWEIGHTS):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = optimize.least_squares(_wls_residuals(law, data, scatter), x, bounds=(lo, hi),
                                         x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14,
                                         max_nfev=20000)
        moved = np.max(np.abs(res.x - x) / np.maximum(np.abs(x), 1e-8))
        x, ok = res.x, bool(res.success)
        if scatter is not None and moved < 1e-7:
            break
        scatter = _law_scatter(law, data, x)
    else:
        ok = False
    return x, 0.5 * float(res.fun @ res.fun), ok


def _clip_to_bounds(law: Law, x):
    lo = np.array([b[0] for b in law.bounds])
    hi = np.array([b[1] for b in law.bounds])
    span = np.where(np.isfinite(hi - lo), hi - lo, np.maximum(np.abs(x), 1.0))
    return np.clip(x, lo + 1e-9 * span, hi - 1e-9 * span)


def _minimise(law: Law, data: SizeData, starts, method: str, polish: bool = True):
    """Best optimum over the starting points; returns (x, converged).

    ``polish`` adds a bounded Powell search from the L-BFGS-B optimum (used for
    the point estimate; bootstrap replicates start at that estimate and skip it)."""
    best, best_val, converged = None, np.inf, False
    if method == "mle":
        f = _negloglik(law, data)
        for x0 in starts:
            x0 = _clip_to_bounds(law, np.asarray(x0, float))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = optimize.minimize(f, x0, method="L-BFGS-B", bounds=law.bounds,
                                        options={"maxiter": 2000, "ftol": 1e-13, "gtol": 1e-9})
                found = [res]
                if polish:
                    found.append(optimize.minimize(f, res.x, method="Powell", bounds=law.bounds,
                                                   options={"xtol": 1e-10, "ftol": 1e-13, "maxfev": 20000}))
            for r in found:
                if r.fun < best_val:
                    best, best_val, converged = r.x, r.fun, bool(r.success)
    else:
        for x0 in starts:
            x, val, ok = _wls_solve(law, data, _clip_to_bounds(law, np.asarray(x0, float)))
            if val < best_val:
                best, best_val, converged = x, val, ok
    return np.asarray(best, float), converged


def _at_bound(law: Law, x) -> list[str]:
    flagged = []
    for name, value, (lo, hi) in zip(law.params, x, law.bounds):
        for b in (lo, hi):
            if np.isfinite(b) and abs(value - b) <= _BOUND_RTOL * max(abs(b), 1e-3):
                flagged.append(name)
    return flagged


def _hessian(f, x, free):
    """Central-difference Hessian of f at x over the indices ``free``."""
    k = len(free)
    h = np.array([1e-4 * max(abs(x[i]), 1e-3) for i in free])
    H = np.zeros((k, k))
    f0 = f(x)
    for a in range(k):
        for b in range(a, k):
            def shifted(sa, sb):
                y = x.copy()
                y[free[a]] += sa * h[a]
                y[free[b]] += sb * h[b]
                return f(y)
            if a == b:
                H[a, a] = (shifted(1, 0) - 2 * f0 + shifted(-1, 0)) / h[a] ** 2
            else:
                H[a, b] = H[b, a] = (
                    shifted(1, 1) - shifted(1, -1) - shifted(-1, 1) + shifted(-1, -1)
                ) / (4 * h[a] * h[b])
    return H


def _covariance(law, data, x, method, at_bound):
    free = [i for i, n in enumerate(law.params) if n not in at_bound]
    cov = np.full((law.n_params, law.n_params), np.nan)
    if not free:
        return cov
    if method == "mle":
        H = _hessian(_negloglik(law, data), x, free)
    else:
        resid = _wls_residuals(law, data, _law_scatter(law, data, x))
        J = optimize.approx_fprime(x, resid, [1e-6 * max(abs(v), 1e-3) for v in x])[:, free]
        H = J.T @ J
    try:
        sub = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return cov
    if not np.all(np.isfinite(sub)) or np.any(np.diag(sub) < 0):
        return cov
    cov[np.ix_(free, free)] = sub
    return cov


def _derived_stderr(law, x, cov) -> dict:
    """Delta-method standard errors of the derived parameters."""
    names = list(law.derived(x))
    if not names:
        return {}
    base = np.array([law.derived(x)[n] for n in names])
    grad = np.zeros((len(names), law.n_params))
    for i in range(law.n_params):
        h = 1e-6 * max(abs(x[i]), 1e-3)
        y = x.copy()
        y[i] += h
        grad[:, i] = (np.array([law.derived(y)[n] for n in names]) - base) / h
    c = np.nan_to_num(cov, nan=0.0)
    var = np.einsum("ij,jk,ik->i", grad, c, grad)
    out = {}
    for n, v, g in zip(names, var, grad):
        unknown = np.any(np.isnan(np.diag(cov))[g != 0]) if np.any(g != 0) else False
        out[n] = None if unknown or not np.isfinite(v) or v < 0 else float(np.sqrt(v))
    return out


# Many tiny optimisations: threaded BLAS inside L-BFGS-B only adds contention
# (a fit was seen 40x slower on a loaded 2-core machine without this limit).
@threadpool_limits.wrap(limits=1, user_api="blas")
def fit_law(
    name_or_law,
    data: SizeData,
    method: str = "mle",
    bootstrap: int = 0,
    rng: np.random.Generator | None = None,
    dim: float = 2.0,
    replicates: list[SizeData] | None = None,
) -> LawFit:
    """Fit one law to ``data``.

    Parameters
    ----------
    name_or_law : str or Law
        A law name (:data:`~sizeeffect.scaling.laws.LAW_NAMES`) or a built law.
    data : SizeData
        The specimens (or aggregated rows).
    method : {"mle", "wls"}
        Maximum likelihood on the specimens, or joint weighted least squares of the
        per-size means and standard deviations.
    bootstrap : int
        Stratified bootstrap replicates drawn with ``rng`` for the 95 % intervals
        (bias-corrected percentiles); 0 gives Wald intervals.  ``replicates``, when
        given, are used instead (:func:`~sizeeffect.scaling.report.fit_laws` shares one
        set across laws, so that their replicate AICs compare).
    dim : float
        Dimension d of the weakest-link law.

    Returns
    -------
    LawFit

    Warns
    -----
    ConvergenceWarning
        When the optimiser does not report convergence (the fit also carries a note).
    """
    law = name_or_law if isinstance(name_or_law, Law) else make_law(name_or_law, data, dim)
    law.check(data)
    if method == "wls":
        data.require_scatter()
    values, converged = _minimise(law, data, law.initial(data), method)
    loglik = float(law.loglik(values, data))
    at_bound = _at_bound(law, values)
    cov = _covariance(law, data, values, method, at_bound)
    stderr = {n: (None if n in at_bound or not np.isfinite(cov[i, i]) else float(np.sqrt(cov[i, i])))
              for i, n in enumerate(law.params)}
    stderr.update(_derived_stderr(law, values, cov))
    likelihood = "exact"
    notes = []
    if data.specimens is None and law.name == "weibull":
        likelihood = "gaussian-moments"
        notes.append("aggregated data: the Weibull likelihood is replaced by a Gaussian with its mean and std")
    if at_bound:
        notes.append(f"at a bound of its range (not a fitted value): {', '.join(at_bound)}")
    if not converged:
        notes.append("optimiser did not report convergence")
        warnings.warn(f"{data.source}: law '{law.name}': the optimiser did not report "
                      "convergence", ConvergenceWarning, stacklevel=2)

    samples = samples_loglik = None
    if replicates is None and bootstrap:
        rng = rng if rng is not None else np.random.default_rng()
        replicates = [data.resample(rng) for _ in range(bootstrap)]
    if replicates:
        samples = np.array([_minimise(law, rep, [values], method, polish=False)[0] for rep in replicates])
        with np.errstate(all="ignore"):
            samples_loglik = np.array([law.loglik(s, rep) for s, rep in zip(samples, replicates)])
        ci95, ci_method = bootstrap_intervals(law, values, samples, "bc"), "bootstrap-bc"
    else:
        ci95, ci_method = _wald_intervals(law, values, stderr), "wald"
    return LawFit(law, method, values, stderr, ci95, ci_method, loglik, data.n_samples,
                  at_bound, converged, likelihood, samples, samples_loglik, notes)


def _interval(values, estimate, kind):
    """95 % interval of bootstrap ``values``: plain percentile, or bias-corrected
    percentile (``bc``: percentiles shifted by z0 = Phi^-1(fraction below the estimate))."""
    values = values[np.isfinite(values)]
    if values.size < 2:
        return [None, None]
    probs = np.array([0.025, 0.975])
    if kind == "bc" and np.isfinite(estimate):
        frac = (np.sum(values < estimate) + 0.5 * np.sum(values == estimate)) / values.size
        frac = np.clip(frac, 0.5 / values.size, 1 - 0.5 / values.size)
        z0 = stats.norm.ppf(frac)
        probs = stats.norm.cdf(2 * z0 + stats.norm.ppf(probs))
    return [float(v) for v in np.percentile(values, 100 * probs)]


def bootstrap_intervals(law, x, samples, kind="percentile") -> dict:
    """95 % intervals of the free and derived parameters from bootstrap ``samples``."""
    estimate = {**law.as_dict(x), **law.derived(x)}
    derived = [law.derived(s) for s in samples]
    out = {n: _interval(samples[:, i], estimate[n], kind) for i, n in enumerate(law.params)}
    for n in (derived[0] if derived else {}):
        out[n] = _interval(np.array([d[n] for d in derived]), estimate[n], kind)
    return out


def _wald_intervals(law, x, stderr) -> dict:
    values = {**law.as_dict(x), **law.derived(x)}
    out = {}
    for n, v in values.items():
        se = stderr.get(n)
        out[n] = [None, None] if se is None or not np.isfinite(v) else [v - 1.96 * se, v + 1.96 * se]
    return out

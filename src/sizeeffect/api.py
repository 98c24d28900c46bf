"""The Python entry points: :func:`fit`, :func:`simulate` and :func:`open_store`.

They are what ``import sizeeffect`` offers (``sizeeffect.fit`` ...), with the same meaning
and the same checks as the commands ``sizeeffect fit``, ``sizeeffect lattice|dem`` and
``sizeeffect campaign``; an error names the Python parameter (``bootstrap must be ...``)
where the command line names its flag.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from .errors import InputError


def fit(data, *, size: str = "size", strength: str = "strength", group: str | None = None,
        laws: str = "all", method: str = "mle", bootstrap: int = 0, seed: int | None = 0,
        dim: float = 2.0):
    """Fit the size-effect laws to strength-versus-size data and compare them.

    Parameters
    ----------
    data : pandas.DataFrame, str, pathlib.Path or SizeData
        One row per specimen (columns ``size`` and ``strength``), or one row per size with
        columns ``size, mean, std, n``; a path is read as CSV (or Parquet by its suffix).
    size, strength : str
        Column names of the specimen size L (> 0, any length unit) and of the strength
        (compression positive, any stress unit).
    group : str, optional
        A column whose values are fitted separately (e.g. a rock type or protocol).
    laws : str
        ``"all"`` or comma-separated names among depinning, weibull, carpinteri, bazant,
        hoek-brown (which brings hoek-brown-free).  With ``all`` a law the data cannot
        support is skipped (listed in ``FitReport.skipped``).
    method : {"mle", "wls"}
        Maximum likelihood on the specimens, or joint weighted least squares of the
        per-size means and standard deviations.
    bootstrap : int
        Stratified bootstrap replicates (resampling within each size) for the 95 %
        intervals and the prediction bands; 0 gives Wald intervals.
    seed : int
        Seed of the bootstrap (``numpy.random.SeedSequence(seed)``).
    dim : float
        Dimension d of the weakest-link (Weibull) law.

    Returns
    -------
    FitReport
        Or, with ``group``, a dict group value -> FitReport.

    Examples
    --------
    >>> import sizeeffect
    >>> from sizeeffect.scaling.synthetic import TABLE_S1, PAPER_SIZES, draw
    >>> specimens = draw("depinning", TABLE_S1["HC"], PAPER_SIZES, 80, seed=1)
    >>> report = sizeeffect.fit(specimens, laws="depinning,weibull")
    >>> report.preferred
    'depinning'
    >>> report.laws["depinning"].params["sigma_inf"]
    <Parameter sigma_inf = 2.16 ± 0.003 [2.16, 2.17]>
    >>> design = report.predict([1000], quantiles=[0.05])
    >>> design[["law", "size", "q05"]].round(2)
             law    size   q05
    0  depinning  1000.0  2.16
    1    weibull  1000.0  1.51
    """
    from .scaling.data import SizeData, frame_groups, read_table
    from .scaling.report import fit_laws

    if isinstance(data, SizeData):
        if group is not None:
            raise InputError("cannot be given with SizeData (it holds one group)", param="group")
        groups = {"all": data}
    elif isinstance(data, pd.DataFrame):
        groups = frame_groups(data, size, strength, group, "data")
    elif isinstance(data, (str, Path)):
        groups = frame_groups(read_table(data), size, strength, group, str(data))
    else:
        raise InputError(f"expected a DataFrame, a CSV/Parquet path or SizeData, got "
                         f"{type(data).__name__}", param="data")
    reports = {g: fit_laws(d, laws, method, bootstrap, seed, dim) for g, d in groups.items()}
    return reports if group is not None else reports["all"]


def simulate(model: str, size: int, seed=0, **params):
    """Simulate one sample of a model.

    Parameters
    ----------
    model : str
        ``"damage"`` (compressive-damage lattice), ``"plasticity"`` (amorphous-plasticity
        lattice), ``"coulomb"`` (Coulomb-plasticity lattice, the SI's granular medium),
        ``"dem"`` (2D discrete elements: preparation and biaxial test), or a
        ``"package.module:function"`` with the same signature.
    size : int
        L: the lattice side, or sqrt(N) grains for the DEM.
    seed : int or numpy.random.SeedSequence
        The sample's randomness (a campaign uses ``SeedSequence([seed, L, i])``).
    **params
        The model's options, as its command-line options with underscores
        (``friction_angle=30``, ``disorder=0.3``, ``protocol="LC1"``); unknown or invalid
        ones raise :class:`~sizeeffect.errors.InputError` naming them.  The DEM also takes
        ``backend="cuda"``: its biaxial test on an NVIDIA GPU (numba-cuda; the preparation
        stays on the CPU), and ``checkpoint="FILE.h5"``: the test is saved there as it runs
        (and left there at its end), and a later call for the same sample (size, seed,
        parameters) resumes a test that was stopped part-way, with the result of an
        unbroken run.

    Returns
    -------
    SampleResult
        ``scalars`` (``strength`` first), ``curves`` (the loading), ``fields`` (L x L).

    Examples
    --------
    >>> import sizeeffect
    >>> r = sizeeffect.simulate("plasticity", 16, seed=1, max_strain=1.0)
    >>> r.model, r.fields["eps_p"].shape
    ('plasticity', (16, 16))
    >>> r.strength > 0
    True
    """
    from .campaign.models import load_model

    m = load_model(model)
    if params.get("checkpoint") is not None and not m.checkpoints:
        raise InputError(f"is not taken by model {model!r} (its simulate keeps no "
                         f"checkpoint; the DEM's does)", param="checkpoint")
    result = m.simulate(size, seed, **params)
    result.model = model
    return result


def open_store(path):
    """Open a campaign store (the directory of ``sizeeffect campaign run``) to read it.

    Returns
    -------
    sizeeffect.campaign.Store
        With ``.frame()`` (the done samples as a DataFrame), ``.fit(**kw)`` (group label ->
        FitReport; keywords as :func:`fit`), ``.counts()``, ``.groups()``; a context
        manager that closes it.

    Examples
    --------
    A small campaign of the plasticity lattice (4 sizes, 8 samples each), then its fit:

    >>> import tempfile, sizeeffect
    >>> from sizeeffect.campaign import parse_config, run_campaign
    >>> config = parse_config({"model": "plasticity", "sizes": [8, 12, 16, 24], "samples": 8,
    ...                        "seed": 1, "params": {"max_strain": 1.0}})
    >>> path = tempfile.mkdtemp() + "/demo.store"
    >>> run_campaign(config, path, workers=1, progress=False).done
    32
    >>> with sizeeffect.open_store(path) as store:
    ...     samples = store.frame()
    ...     reports = store.fit(laws="depinning,weibull")
    >>> len(samples), list(reports)
    (32, ['plasticity'])
    >>> sorted(reports["plasticity"].laws)
    ['depinning', 'weibull']
    """
    from .campaign.store import Store

    return Store.open(path)

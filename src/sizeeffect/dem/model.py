"""The DEM as a campaign model: prepare one sample and run its biaxial test.

``simulate(size, seed, **params)`` is what a campaign (``model = "dem"``) calls; ``DEFAULTS``
lists every parameter it takes, ``validate`` checks them before anything runs, and
``SampleFailed`` marks a sample that failed although its parameters were valid (recorded as
failed by a campaign, not a bad campaign).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time

from ..errors import InputError
from .biaxial import BiaxialParams, BiaxialTest
from .integrate import BlowUpError
from .prepare import EquilibriumError, PrepParams, check_protocol, check_size, prepare


class SampleFailed(RuntimeError):
    """One campaign sample could not be simulated (a blow-up, or a preparation that never
    reached equilibrium) although its parameters are valid."""



_PREP_KEYS = tuple(PrepParams.__dataclass_fields__)
#: defaults of the samples in stores made before stores recorded the model's defaults
#: (17 Dec 2026): the test ran at the sample's time step, 0.05 sqrt(m_min / k_n)
#: (:func:`sizeeffect.campaign.models.model_defaults`; such a store refuses new samples)
LEGACY_DEFAULTS = {"test_dt_fraction": 0.05}
#: the test's time step (BiaxialParams.dt_fraction) as a campaign parameter; dt_fraction is
#: the preparation's
_TEST_KEYS = {"test_dt_fraction": "dt_fraction"}
#: parameters of both stages (given once, applied to the preparation and the test)
_SHARED_KEYS = ("damping",)
_BIAX_KEYS = tuple(k for k in BiaxialParams.__dataclass_fields__
                   if k not in _SHARED_KEYS and k not in _TEST_KEYS.values())
#: every parameter simulate() takes, with its default (damping applies to both stages)
DEFAULTS = {"protocol": "HC", **{k: getattr(PrepParams(), k) for k in _PREP_KEYS},
            **{k: getattr(BiaxialParams(), k) for k in _BIAX_KEYS},
            **{k: getattr(BiaxialParams(), f) for k, f in _TEST_KEYS.items()}}


def split_params(params: dict):
    """(protocol, PrepParams, BiaxialParams) from simulate()'s keyword parameters."""
    unknown = sorted(set(params) - set(DEFAULTS))
    if unknown:
        raise InputError(f"unknown DEM parameter(s) {', '.join(unknown)} (known: "
                         f"{', '.join(DEFAULTS)})")
    protocol = check_protocol(params.get("protocol", "HC"))
    prep = {k: params[k] for k in _PREP_KEYS if k in params}
    biax = {k: params[k] for k in _BIAX_KEYS if k in params}
    for k in _SHARED_KEYS:
        if k in params:
            biax[k] = params[k]
    for k, f in _TEST_KEYS.items():
        if k in params:
            biax[f] = params[k]
    for k in ("shaking_steps", "check_every", "max_steps", "sample_steps"):
        for d in (prep, biax):
            if k in d and isinstance(d[k], float) and d[k].is_integer():
                d[k] = int(d[k])
    return protocol, PrepParams(**prep), BiaxialParams(**biax)


def validate(size, **params) -> None:
    """Check a campaign's size and parameters (InputError naming the bad one)."""
    check_size(size)
    split_params(params)


def _start(protocol, size, seed, prep, biax, backend):
    """Prepare one sample (on the CPU) and start its test on ``backend``: (test, prep wall
    seconds, prep CPU seconds).  The test's first force evaluation runs where the
    preparation ran."""
    t0, c0 = time.perf_counter(), time.process_time()
    sim, summary, _ = prepare(protocol, size, seed, prep)
    prep_wall, prep_cpu = time.perf_counter() - t0, time.process_time() - c0
    test = BiaxialTest.start(sim, biax, summary)
    sim.backend = backend
    return test, prep_wall, prep_cpu


def _sample_key(protocol, size, seed, prep, backend) -> list:
    """What names one sample's test in a checkpoint: protocol, size, seed, preparation, the
    backend and the package version (a file of other code is not resumed)."""
    from .. import __version__
    return [protocol, int(size), str(getattr(seed, "entropy", seed)),
            list(getattr(seed, "spawn_key", ())), dataclasses.asdict(prep), backend,
            __version__]


def _resume(checkpoint, key, biax):
    """The test saved in ``checkpoint`` if it is this sample's (same ``key``, same test
    parameters), else None (no file, another sample's, or a file that cannot be read)."""
    if not os.path.exists(checkpoint):
        return None
    try:
        test = BiaxialTest.from_file(checkpoint)
    except (InputError, OSError, KeyError, ValueError, TypeError):
        return None
    if test.sample.get("campaign_sample") != key or test.params != biax:
        return None
    return test


def _start_or_resume(protocol, size, seed, prep, biax, backend, checkpoint):
    """(test, prep wall seconds, (wall, CPU) seconds spent before this call): resumed from
    ``checkpoint`` when it holds this sample's test (the earlier cost: its preparation and
    the test's saved part), else prepared and started (earlier cost 0; saved there at once,
    when given, so that a stop from then on never repeats the preparation)."""
    key = _sample_key(protocol, size, seed, prep, backend)
    test = _resume(checkpoint, key, biax) if checkpoint else None
    if test is not None:
        test.sim.backend = backend
        prep_wall = float(test.sample["prep_wall_s"])
        earlier = (prep_wall + test.wall_s,
                   float(test.sample.get("prep_cpu_s", math.nan)) + test.cpu_s)
        return test, prep_wall, earlier
    test, prep_wall, prep_cpu = _start(protocol, size, seed, prep, biax, backend)
    if checkpoint:
        test.sample.update(campaign_sample=key, prep_wall_s=prep_wall, prep_cpu_s=prep_cpu)
        os.makedirs(os.path.dirname(os.path.abspath(checkpoint)), exist_ok=True)
        test.save(checkpoint)
    return test, prep_wall, (0.0, 0.0)


def _result(test, prep_wall):
    from ..result import SampleResult
    scalars = test.summary()
    scalars["prep_wall_s"] = prep_wall
    return SampleResult(scalars=scalars, curves=test.curves(), fields={})


def simulate(size, seed, *, backend: str = "cpu", checkpoint=None, **params):
    """Prepare one sample and run its biaxial test: a :class:`sizeeffect.result.SampleResult`.

    ``params``: ``protocol`` (HC, LC1, LC2) and the options of :class:`PrepParams` and
    :class:`BiaxialParams` (e.g. ``inertial_number``, ``max_strain``, ``stiffness``,
    ``damping``, ``shaking_steps``).  ``backend``: where the test runs, "cpu" or "cuda" (the
    preparation runs on the CPU either way; not a parameter of the sample: the results agree
    to round-off).  ``checkpoint``: a file path (not a parameter of the sample) where the test
    is saved after the preparation, every ``checkpoint_interval_s`` (180 s) and at its end
    (the file is left in place); a later call for the same sample (size, seed, parameters,
    backend, package version) that finds it there resumes it, with the result of an unbroken
    run, and any other file there is ignored and overwritten.
    Scalars: the ``dem biaxial`` JSON plus ``phi_ini``, ``z_star_ini``,
    ``rattler_fraction_ini`` and ``prep_wall_s``; curves: q, strains, z, Z*.
    A blow-up or a compression out of steps raises :class:`SampleFailed` (bad parameters raise
    InputError).
    """
    check_size(size)
    protocol, prep, biax = split_params(params)
    if checkpoint is not None and seed is None:
        raise InputError("needs a seed (seed=None draws another sample on every call)",
                         param="checkpoint")
    if backend == "cuda":
        from .gpu import require
        require()
    try:
        test, prep_wall, earlier = _start_or_resume(protocol, size, seed, prep, biax,
                                                    backend, checkpoint)
        test.run(path=checkpoint)
    except (BlowUpError, EquilibriumError) as exc:
        # this sample failed (its parameters were valid): a campaign records it as failed
        # and goes on, instead of stopping as it does for a bad parameter
        raise SampleFailed(str(exc)) from None
    result = _result(test, prep_wall)
    result.resumed_wall_s, result.resumed_cpu_s = earlier
    return result


def prepare_sample(job):
    """One preparation of a batch: ``job`` = (protocol, size, seed, PrepParams) ->
    (sim, summary, wall seconds), or the :class:`SampleFailed` of a preparation that blew up
    or never reached equilibrium.  At module level (picklable): a batch maps it over worker
    processes."""
    protocol, size, seed, prep = job
    t0 = time.perf_counter()
    try:
        sim, summary, _ = prepare(protocol, size, seed, prep)
    except (BlowUpError, EquilibriumError) as exc:
        return SampleFailed(str(exc))
    return sim, summary, time.perf_counter() - t0


def simulate_batch(size, seeds, pool_map=map, **params):
    """The samples ``seeds`` of one size with the same ``params``: their preparations on the
    CPU (:func:`prepare_sample` through ``pool_map(fn, items)``, e.g. a process pool's map;
    default: one after another here), then their biaxial tests together on the GPU
    (:func:`.gpu.biaxial.run_tests`, one thread block a sample).  Returns one entry per seed,
    in order: the :class:`sizeeffect.result.SampleResult` that :func:`simulate` gives (to
    round-off), or the sample's :class:`SampleFailed` (or InputError of the backend).  Bad
    parameters or no device: InputError.  ``wall_s`` of a sample: its share of the batch's
    test time; ``prep_wall_s``: its own preparation's.
    """
    check_size(size)
    protocol, prep, biax = split_params(params)
    from .gpu import require
    from .gpu.biaxial import run_tests
    require()
    out = [None] * len(seeds)
    started = []
    prepared = pool_map(prepare_sample, [(protocol, size, seed, prep) for seed in seeds])
    for k, got in enumerate(prepared):
        if isinstance(got, SampleFailed):
            out[k] = got
            continue
        sim, summary, prep_wall = got
        test = BiaxialTest.start(sim, biax, summary)
        sim.backend = "cuda"
        started.append((k, test, prep_wall))
    errors = run_tests([test for _, test, _ in started])
    for (k, test, prep_wall), err in zip(started, errors):
        if err is None:
            out[k] = _result(test, prep_wall)
        else:
            out[k] = SampleFailed(str(err)) if isinstance(err, BlowUpError) else err
    return out

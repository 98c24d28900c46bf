"""The one model contract (:class:`Model`) and the models a campaign can name.

A campaign's ``model`` is either a registered name (:data:`MODELS`) or any
``"package.module:function"``; :func:`load_model` turns either into a :class:`Model`, and the
campaign code (checking a campaign, recording its defaults, running a task) and
:func:`sizeeffect.simulate` use nothing else.  What a model's module provides:

- ``simulate(size, seed, **params) -> SampleResult`` (required; ``seed`` an int or a
  :class:`numpy.random.SeedSequence`, ``params`` the model's CLI options with underscores);
- ``DEFAULTS``: every parameter with its default (else the keyword defaults of simulate);
- ``validate(size, **params)``: complete and check the parameters before anything runs,
  raising :class:`~sizeeffect.errors.InputError` naming the bad one, and return them (the
  model's frozen parameter dataclass); without it the names are checked against DEFAULTS;
- ``LEGACY_DEFAULTS`` (optional): defaults that changed before stores recorded them;
- a keyword ``checkpoint`` of simulate (optional, not a parameter of the sample): a file
  path where the model saves its progress and from which it resumes a sample stopped
  part-way, giving the result an unbroken run gives (``campaign run`` on local workers passes
  one per sample, :meth:`.store.Store.checkpoint_path`; the DEM's biaxial test uses it);
- ``simulate_batch(size, seeds, pool_map, **params)`` (optional): several samples of one size
  at once on a GPU (``campaign run --gpu``), one SampleResult or the sample's exception per
  seed; ``pool_map(fn, items)`` maps a module-level function over worker processes (for the
  CPU part, e.g. the DEM's preparations).

Modules are imported only when a campaign needs them, so a model appears as soon as its
module exists.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol, runtime_checkable

from ..errors import InputError

#: registered model name -> "module:function" returning a SampleResult
MODELS = {
    "damage": "sizeeffect.lattice.damage:simulate",
    "plasticity": "sizeeffect.lattice.plasticity:simulate",
    "coulomb": "sizeeffect.lattice.coulomb:simulate",
    "dem": "sizeeffect.dem.model:simulate",
}
#: arguments of a model's simulate that are not parameters of the sample
NOT_PARAMS = ("size", "seed", "checkpoint")


@runtime_checkable
class Model(Protocol):
    """What a campaign needs of a model: its name, defaults, a check and a simulation."""

    name: str
    #: every parameter the model takes -> its default
    defaults: Mapping[str, Any]
    #: ``defaults`` with the values of those that changed before stores recorded them
    legacy_defaults: Mapping[str, Any]

    def validate(self, size: int, **params) -> Any:
        """The complete, checked parameters at ``size`` (InputError naming a bad one)."""

    def simulate(self, size: int, seed, **params):
        """One sample: a :class:`~sizeeffect.result.SampleResult`."""


def model_target(model: str) -> str:
    """The ``"module:function"`` of a model name (registered name or explicit target)."""
    if model in MODELS:
        return MODELS[model]
    if ":" in model:
        return model
    raise InputError(f"model {model!r} is not one of {sorted(MODELS)} and not a 'module:function'")


@dataclass(frozen=True)
class _ModuleModel:
    """A :class:`Model` from a module's simulate function and its optional DEFAULTS,
    validate and LEGACY_DEFAULTS (see the module docstring)."""

    name: str
    function: Callable
    defaults: Mapping[str, Any]
    legacy_defaults: Mapping[str, Any]
    validator: Callable | None = None
    open_ended: bool = False  # simulate takes **params and the module lists no DEFAULTS
    known: tuple[str, ...] = field(default=())
    #: the module's simulate_batch (None: the model has no GPU batch)
    batch: Callable | None = None
    #: simulate takes a ``checkpoint`` file path (see the module docstring)
    checkpoints: bool = False

    def validate(self, size: int, **params):
        """Names checked against the model's parameters, then the module's validate."""
        for key in params:
            if key in NOT_PARAMS:
                raise InputError(f"is not a parameter of a sample of model {self.name!r} (the "
                                 f"campaign sets it)", param=key)
        if not self.open_ended:
            for key in params:
                if key not in self.known:
                    raise InputError(f"not an option of model {self.name!r} (options: "
                                     f"{', '.join(self.known) or 'none'})", param=key)
        if self.validator is not None:
            return self.validator(size, **params)
        return {**self.defaults, **params}

    def simulate(self, size: int, seed, checkpoint: str | None = None, **params):
        """The module's simulate function (which checks its parameters itself);
        ``checkpoint`` is passed on to a model that takes it, else ignored."""
        if checkpoint is not None and self.checkpoints:
            return self.function(size, seed, checkpoint=checkpoint, **params)
        return self.function(size, seed, **params)

    def simulate_batch(self, size: int, seeds, pool_map=map, **params):
        """The module's simulate_batch: one SampleResult or exception per seed."""
        if self.batch is None:
            raise InputError(f"model {self.name!r} has no GPU batch (simulate_batch)")
        return self.batch(size, seeds, pool_map, **params)


def load_model(model: str) -> Model:
    """The :class:`Model` named ``model`` (InputError if it cannot be imported)."""
    target = model_target(model)
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise InputError(f"model {model!r}: cannot import {module_name} ({exc})") from None
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise InputError(f"model {model!r}: {module_name} has no function {attr!r}")
    sig = inspect.signature(fn)
    takes_any = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    defaults = getattr(module, "DEFAULTS", None)
    checkpoints = "checkpoint" in sig.parameters
    known = [n for n, p in sig.parameters.items()
             if n not in NOT_PARAMS and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if isinstance(defaults, dict) and takes_any:
        known, takes_any = list(defaults), False
    if not isinstance(defaults, dict):
        defaults = {n: p.default for n, p in sig.parameters.items()
                    if n not in NOT_PARAMS and p.default is not inspect.Parameter.empty}
    legacy = {**defaults, **getattr(module, "LEGACY_DEFAULTS", {})}
    validator = getattr(module, "validate", None)
    batch = getattr(module, "simulate_batch", None)
    return _ModuleModel(model, fn, dict(defaults), legacy,
                        validator if callable(validator) else None, takes_any, tuple(known),
                        batch if callable(batch) else None, checkpoints)


def model_defaults(model: str) -> tuple[dict, dict]:
    """(defaults now, defaults of stores that predate recorded defaults) of ``model``.

    A store records the first when it is created, so that samples made under another
    default never mix with new ones (:meth:`Store.for_run` refuses, naming the parameter).
    """
    m = load_model(model)
    return dict(m.defaults), dict(m.legacy_defaults)


def resolved_params(model: str, params: dict, size: int) -> dict | None:
    """Every parameter ``model`` runs with at ``size`` (its defaults filled in), or None when
    its ``validate`` does not return them (as a dict or a dataclass)."""
    out = load_model(model).validate(size, **params)
    if dataclasses.is_dataclass(out) and not isinstance(out, type):
        out = dataclasses.asdict(out)
    return dict(out) if isinstance(out, dict) else None


def check_params(model: str, params: dict, sizes, source: str = "<campaign>") -> None:
    """Reject parameters (or sizes) the model does not take, before anything runs: the
    model's ``validate`` at every size of ``sizes``.  Values a model checks only while
    running are caught on the first task (see the driver)."""
    try:
        m = load_model(model)
    except InputError as exc:
        raise InputError(f"{source}: key 'model': {exc}") from None
    for size in sizes:
        try:
            m.validate(size, **params)
        except InputError as exc:
            if exc.param in params and exc.detail.startswith("not an option"):
                raise InputError(f"{source}: key 'params.{exc.param}': {exc.detail}") from None
            raise InputError(f"{source}: model {model!r} at size {size}: {exc}") from None

"""One task = one sample (group, size L, index i); its seed and how a worker runs it.

Seeds: sample i at size L of a campaign with seed S is simulated with
``numpy.random.SeedSequence([S, L, i])`` (entropy is the list ``[S, L, i]``,
no spawn key), whatever the group, the executor, the worker count or the
order. Groups of a sweep share these seeds (common random numbers), so that
they differ only by their parameters.
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError


def sample_seed(campaign_seed: int, size: int, index: int) -> np.random.SeedSequence:
    """The SeedSequence of sample ``index`` at size ``size``: ``SeedSequence([S, L, i])``."""
    return np.random.SeedSequence([int(campaign_seed), int(size), int(index)])


@dataclass(frozen=True)
class Task:
    """What a worker needs to simulate one sample; small and picklable."""

    group: str  # params hash
    model: str
    size: int
    index: int
    campaign_seed: int
    params: dict = field(default_factory=dict, hash=False, compare=False)
    #: a file where a model that takes ``checkpoint`` keeps the sample's progress, so that
    #: a task stopped part-way (a killed worker or driver) resumes there; None: no checkpoint
    checkpoint: str | None = field(default=None, hash=False, compare=False)

    @property
    def key(self) -> tuple[str, int, int]:
        return (self.group, self.size, self.index)

    @property
    def seed_text(self) -> str:
        return f"[{self.campaign_seed}, {self.size}, {self.index}]"


@dataclass
class Outcome:
    """What a worker sends back: a result or the error text."""

    ok: bool
    scalars: dict | None = None
    curves: object = None  # pandas.DataFrame
    fields: dict | None = None
    wall_s: float = 0.0
    cpu_s: float | None = None  # CPU seconds of the worker process (None: not measured)
    worker: str = ""
    error: str = ""
    input_error: bool = False
    lost: bool = False  # the worker process died (crash, OOM kill): no verdict on the task
    final: bool = False  # a failure the same seed repeats (a censored run): not retried
    version: str = ""  # sizeeffect version of the worker that computed it


def _result_outcome(model: str, result, wall_s: float, worker: str,
                    cpu_s: float | None = None) -> Outcome:
    """The Outcome of a model's SampleResult (RuntimeError if it has no strength); a censored
    run (scalar ``censored`` true: it stopped on its event budget before the strength was
    read) is a final failure, so that no lower bound enters the fits as a strength."""
    from .. import __version__
    scalars = {k: _plain(v) for k, v in result.scalars.items()}
    if "strength" not in scalars:
        raise RuntimeError(f"model {model!r} returned no 'strength' scalar")
    if scalars.get("censored"):
        stop = scalars.get("stop_reason", scalars.get("stop", "?"))
        return Outcome(ok=False, final=True, wall_s=wall_s, cpu_s=cpu_s, worker=worker,
                       version=__version__,
                       error=f"censored: the run stopped on {stop} after {scalars.get('events')} "
                             f"events, before its strength was read (strength so far "
                             f"{scalars['strength']:.6g}, a lower bound); its attempts are "
                             f"marked used up, since the same seed stops the same way: raise "
                             f"max_events in [params] (a new group) to measure it")
    return Outcome(ok=True, scalars=scalars, curves=result.curves,
                   fields={k: np.asarray(v) for k, v in result.fields.items()},
                   wall_s=wall_s, cpu_s=cpu_s, worker=worker, version=__version__)


def _worker() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_task(task: Task) -> Outcome:
    """Simulate one sample; never raises (errors come back in the Outcome).  Its cost is
    measured twice: wall seconds, and CPU seconds of the worker process (all its threads),
    which on a loaded machine stay near what the sample takes on an idle core; a sample
    resumed from a checkpoint adds what its saved parts cost (``SampleResult.resumed_*``)."""
    from .. import __version__
    from .models import load_model  # imported here: cheap in workers that already have it

    worker = _worker()
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        model = load_model(task.model)
        result = model.simulate(task.size, sample_seed(task.campaign_seed, task.size, task.index),
                                checkpoint=task.checkpoint, **task.params)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        # a sample resumed from a checkpoint: its cost includes the parts saved there
        wall += float(getattr(result, "resumed_wall_s", 0.0))
        cpu += float(getattr(result, "resumed_cpu_s", 0.0))
        return _result_outcome(task.model, result, wall, worker,
                               cpu if math.isfinite(cpu) else None)
    except InputError as exc:
        return Outcome(ok=False, error=str(exc), input_error=True,
                       wall_s=time.perf_counter() - t0, worker=worker)
    except Exception as exc:  # a failed sample is recorded, not fatal
        tb = traceback.format_exc(limit=-6)
        return Outcome(ok=False, error=f"{type(exc).__name__}: {exc}\n{tb}",
                       wall_s=time.perf_counter() - t0, worker=worker, version=__version__)


def run_task_batch(tasks: list[Task], pool_map=map) -> list[Outcome]:
    """Simulate tasks of one group and one size together with the model's
    ``simulate_batch`` (the DEM: the preparations through ``pool_map``, the biaxial tests
    on a GPU); never raises: one Outcome per task, in order, each as :func:`run_task` would
    give it (its wall_s: its share of the batch's time).  A failure of the whole batch is
    every task's."""
    from .. import __version__
    from .models import load_model

    worker = _worker()
    t0 = time.perf_counter()
    first = tasks[0]
    try:
        model = load_model(first.model)
        results = model.simulate_batch(
            first.size, [sample_seed(t.campaign_seed, t.size, t.index) for t in tasks],
            pool_map, **first.params)
    except InputError as exc:
        wall = (time.perf_counter() - t0) / len(tasks)
        return [Outcome(ok=False, error=str(exc), input_error=True, wall_s=wall, worker=worker)
                for _ in tasks]
    except Exception as exc:
        tb = traceback.format_exc(limit=-6)
        wall = (time.perf_counter() - t0) / len(tasks)
        return [Outcome(ok=False, error=f"{type(exc).__name__}: {exc}\n{tb}", wall_s=wall,
                        worker=worker, version=__version__) for _ in tasks]
    wall = (time.perf_counter() - t0) / len(tasks)
    out = []
    for result in results:
        if isinstance(result, InputError):
            out.append(Outcome(ok=False, error=str(result), input_error=True, wall_s=wall,
                               worker=worker))
        elif isinstance(result, BaseException):
            out.append(Outcome(ok=False, error=f"{type(result).__name__}: {result}",
                               wall_s=wall, worker=worker, version=__version__))
        else:
            try:
                out.append(_result_outcome(first.model, result, wall, worker))
            except RuntimeError as exc:
                out.append(Outcome(ok=False, error=f"RuntimeError: {exc}", wall_s=wall,
                                   worker=worker, version=__version__))
    return out


def _plain(value):
    """numpy scalars -> Python scalars, for JSON."""
    if isinstance(value, np.generic):
        return value.item()
    return value

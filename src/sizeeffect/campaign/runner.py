"""The driver: turn a campaign into tasks, run what is missing, record every outcome.

``run_campaign`` is idempotent: it skips samples already done, retries failed
ones that have attempts left, and can be killed at any moment and called
again (resume). Outcomes are recorded in the order they arrive; since each
sample's seed depends only on (seed, L, i), the stored results do not depend
on that order, on the executor or on the number of workers.
"""

from __future__ import annotations

import logging
import sys
import time
from collections import deque
from dataclasses import dataclass, replace

from .. import __version__
from ..errors import InputError
from .config import CampaignConfig, params_hash
from .executors import make_executor
from .models import check_params

log = logging.getLogger(__name__)
from .store import Store
from .tasks import Outcome, Task


class Interrupted(Exception):
    """Ctrl-C during a run: what was done is kept."""


@dataclass
class RunSummary:
    done: int = 0
    failed: int = 0  # samples that used up their attempts in this run
    retried: int = 0
    remaining: int = 0  # tasks not finished when the run ended (interrupted)
    executor: str = ""

    def line(self) -> str:
        return (f"{self.done} samples done, {self.failed} failed, {self.retried} retries "
                f"on {self.executor}")


def plan_tasks(config: CampaignConfig, states: dict, groups: list[dict] | None = None
               ) -> list[Task]:
    """Tasks still to run: not recorded, or failed with attempts left.

    ``groups``: the parameter sets to run (default: all of ``config.groups()``). Ordered
    index-major (all sizes get their first samples first), largest size first within an
    index so that long tasks do not end the run alone.
    """
    wanted = config.samples_per_size()
    tasks = []
    groups = [(params_hash(config.model, p), p) for p in (groups or config.groups())]
    for index in range(max(wanted.values())):
        for size in sorted(wanted, reverse=True):
            if index >= wanted[size]:
                continue
            for group, params in groups:
                state = states.get((group, size, index))
                if state is None or (state[0] == "failed" and state[1] < config.max_attempts):
                    tasks.append(Task(group=group, model=config.model, size=size, index=index,
                                      campaign_seed=config.seed, params=params))
    return tasks


def run_campaign(config: CampaignConfig, store_path, *, workers: int | None = None,
                 scheduler: str | None = None, progress: bool = True,
                 source: str = "<campaign>", only: dict | None = None,
                 gpu: bool = False) -> RunSummary:
    """Run the missing samples of ``config`` into the store at ``store_path``.

    ``only`` ({sweep key: value as typed}) runs just the matching groups (the store still
    records the whole campaign, and a later run without it does the rest).  ``gpu``: the
    pending samples of a size run together on this process's GPU
    (:class:`.executors.GpuExecutor`; the same seeds, records, retries and resume).
    """
    chosen = config.select_groups(only) if only else None  # refused before anything starts
    for params in config.groups():
        check_params(config.model, params, config.sizes, source)
    executor = make_executor(workers, scheduler, config.model if gpu else None)
    try:
        store = Store.for_run(store_path, config, source)
    except BaseException:
        executor.close(cancel=True)
        raise
    others = sorted(v for v in store.versions() if v != __version__)
    if others:
        log.warning("%s holds samples made by sizeeffect %s; new ones are made by %s (each "
                    "sample records its version)", store_path, ", ".join(others), __version__)
    states = store.states()
    queue = deque(plan_tasks(config, states, chosen))
    store.prune_checkpoints()
    # workers that see the store's disk keep each sample's progress there
    if getattr(executor, "checkpoints", False):
        queue = deque(replace(t, checkpoint=str(store.checkpoint_path(t))) for t in queue)
    attempts = {key: st[1] for key, st in states.items()}
    summary = RunSummary(executor=executor.name)
    run_id = store.start_run(executor.name, len(queue))
    bar = _progress_bar(len(queue), progress)
    in_flight = {}
    # tasks that were running when a worker process died: rerun one at a time, so that a
    # crash is charged to the sample that caused it, not to its neighbours
    suspects, alone = deque(), set()
    outcome_word = "interrupted"
    try:
        cap, cap_time = 2 * executor.capacity, time.monotonic()
        while queue or in_flight or suspects:
            if time.monotonic() - cap_time > 5:  # Dask workers may join or leave
                cap, cap_time = 2 * executor.capacity, time.monotonic()
            if suspects and not in_flight:
                task = suspects.popleft()
                fut = executor.submit(task)
                in_flight[fut] = task
                alone.add(fut)
            # nothing joins a task rerun alone: a crash beside it would be charged to it
            while queue and not suspects and not alone and len(in_flight) < cap:
                task = queue.popleft()
                in_flight[executor.submit(task)] = task
            for fut in executor.wait(in_flight):
                task = in_flight.pop(fut)
                outcome = executor.outcome(fut)
                if outcome.lost and fut not in alone:
                    suspects.append(task)
                    continue
                alone.discard(fut)
                if outcome.input_error:
                    raise InputError(f"{source}: model {config.model!r} rejected [params] "
                                     f"(size {task.size}, sample {task.index}): {outcome.error}")
                tries = attempts.get(task.key, 0) + 1
                if outcome.final:  # the same seed would fail the same way: no retry
                    tries = max(tries, config.max_attempts)
                attempts[task.key] = tries
                try:
                    store.record(task, outcome, tries, curves=config.store_curves,
                                 fields=config.store_fields)
                except (TypeError, ValueError, OSError) as exc:  # e.g. a curve Parquet refuses
                    outcome = Outcome(ok=False, error=f"storing the result failed: "
                                      f"{type(exc).__name__}: {exc}", worker=outcome.worker)
                    store.record(task, outcome, tries)
                store.drop_checkpoint(task)  # recorded: a retry starts afresh
                if outcome.ok:
                    summary.done += 1
                    bar.update(1)
                elif tries < config.max_attempts:
                    summary.retried += 1
                    queue.appendleft(task)
                else:
                    summary.failed += 1
                    bar.update(1)
                bar.set_postfix(failed=summary.failed, refresh=False)
        outcome_word = "complete"
    except KeyboardInterrupt:
        summary.remaining = len(queue) + len(in_flight) + len(suspects)
        raise Interrupted(summary) from None
    except InputError:
        outcome_word = "refused"
        raise
    finally:
        bar.close()
        executor.close(cancel=outcome_word != "complete")
        store.finish_run(run_id, outcome_word)
        store.close()
    return summary


def _progress_bar(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="sample", desc="samples", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.05)

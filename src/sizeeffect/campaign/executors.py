"""Where tasks run: a local process pool, a Dask distributed cluster or this process's GPU.

Both expose the same small interface to the driver: ``capacity`` (tasks that
can run at once), ``submit(task) -> future``, ``wait(futures) -> finished
futures`` (returns within ``poll_s`` so Ctrl-C is seen), ``outcome(future) ->
Outcome`` (a lost worker becomes a failed Outcome, never an exception) and
``close()``. Workers only compute; they never touch the store's catalog or sample
files (local workers may write their own sample's checkpoint, see ``checkpoints``).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import threading
import time

from ..errors import InputError
from .tasks import Outcome, Task, run_task, run_task_batch

#: environment set in every local worker: one thread each, the pool gives the parallelism
_ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                 "NUMBA_NUM_THREADS")}


def _watch_driver(driver_pid: int):
    parent = os.getppid()
    while True:
        try:
            os.kill(driver_pid, 0)
            alive = os.getppid() == parent
        except ProcessLookupError:
            alive = False
        except PermissionError:
            alive = True
        if not alive:
            os._exit(1)  # the driver died (SIGKILL...): do not linger as an orphan
        time.sleep(0.5)


def _init_local_worker(driver_pid: int):
    """Worker start-up: ignore Ctrl-C (the driver handles it), one thread, die with the driver."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.update(_ONE_THREAD)
    threading.Thread(target=_watch_driver, args=(driver_pid,), daemon=True).start()


def _context():
    """Workers fork from a fresh single-threaded server (nothing of the driver's threads or
    open catalog is inherited) that has numpy and pandas imported already."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        from multiprocessing import forkserver

        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["sizeeffect.campaign.tasks", "pandas"])
        saved = {k: os.environ.get(k) for k in _ONE_THREAD}
        os.environ.update(_ONE_THREAD)  # seen by the server's numpy/BLAS at import
        try:
            forkserver.ensure_running()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        return ctx
    return multiprocessing.get_context("spawn")


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class LocalExecutor:
    """A pool of ``workers`` local processes (forkserver, else spawn)."""

    #: the workers see the store's disk: tasks get a checkpoint file in the store
    checkpoints = True

    def __init__(self, workers: int | None = None, poll_s: float = 0.5):
        if workers is not None and workers < 1:
            raise InputError(f"must be at least 1, got {workers}", param="workers")
        self.workers = workers or _usable_cores()
        self.poll_s = poll_s
        self.name = f"local:{self.workers}"
        self._pool = None

    @property
    def capacity(self) -> int:
        return self.workers

    def _ensure_pool(self):
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers, mp_context=_context(),
                initializer=_init_local_worker, initargs=(os.getpid(),))
        return self._pool

    def submit(self, task: Task):
        try:
            return self._ensure_pool().submit(run_task, task)
        except cf.process.BrokenProcessPool:
            self._discard_pool()
            return self._ensure_pool().submit(run_task, task)

    def wait(self, futures) -> set:
        done, _ = cf.wait(list(futures), timeout=self.poll_s, return_when=cf.FIRST_COMPLETED)
        return done

    def outcome(self, future) -> Outcome:
        try:
            return future.result()
        except cf.process.BrokenProcessPool as exc:
            self._discard_pool()
            return Outcome(ok=False, error=f"worker process died ({exc})", lost=True)
        except cf.CancelledError:
            # a task still queued in a pool that broke (another task's worker died) and was
            # discarded: it never ran, so it carries no verdict and is not charged an attempt
            return Outcome(ok=False, error="cancelled: its worker pool broke before it ran",
                           lost=True)
        except Exception as exc:  # e.g. a result that cannot be unpickled
            return Outcome(ok=False, error=f"{type(exc).__name__}: {exc}")

    def _discard_pool(self):
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def close(self, cancel: bool = False):
        """Stop the pool; with ``cancel`` the running tasks are abandoned (workers terminated)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if cancel:
            procs = list(getattr(pool, "_processes", {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            for proc in procs:
                proc.join(timeout=5)
        else:
            pool.shutdown(wait=True)


class DaskExecutor:
    """Tasks on a Dask distributed scheduler (``tcp://HOST:PORT``) and its workers."""

    #: a cluster's workers need not see the store's disk: no checkpoints
    checkpoints = False

    def __init__(self, address: str, poll_s: float = 0.5, connect_timeout: float = 20):
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - a declared dependency
            raise InputError(f"needs dask.distributed ({exc})", param="scheduler") from None
        self.address = address
        self.poll_s = poll_s
        self.name = f"dask:{address}"
        try:
            self.client = Client(address, timeout=connect_timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"{address}: cannot connect ({exc})", param="scheduler") from None
        self._futures = set()

    @property
    def capacity(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def submit(self, task: Task):
        fut = self.client.submit(run_task, task, pure=False,
                                 key=f"sample-{task.group}-L{task.size}-{task.index}-"
                                     f"{time.monotonic_ns()}")
        self._futures.add(fut)
        return fut

    def wait(self, futures) -> set:
        from distributed import wait

        futures = list(futures)
        if not futures:
            return set()
        try:
            with self.client.as_current():
                done, _ = wait(futures, timeout=self.poll_s, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return set()
        return set(done)

    def outcome(self, future) -> Outcome:
        self._futures.discard(future)
        try:
            return future.result()
        except Exception as exc:  # KilledWorker, CancelledError, ...
            return Outcome(ok=False, error=f"{type(exc).__name__}: {exc}")

    def close(self, cancel: bool = False):
        if cancel and self._futures:
            self.client.cancel(list(self._futures))
        self._futures.clear()
        self.client.close()


class _Done:
    """A GpuExecutor's future: the task's Outcome once its batch has run."""

    __slots__ = ("task", "result")

    def __init__(self, task: Task):
        self.task = task
        self.result = None


class GpuExecutor:
    """Tasks on this process's GPU: at each :meth:`wait`, the submitted tasks of one (group,
    size), at most ``batch`` of them, run together (:func:`.tasks.run_task_batch`: the
    model's ``simulate_batch``; the DEM prepares them in ``workers`` local processes, default
    all cores, then tests them together on the GPU, one thread block a sample).  Takes every
    task the driver has (capacity unbounded), so each batch holds all the pending samples
    of a size; the first size submitted runs first.  ``model``: the campaign's (InputError
    naming --gpu unless it has a GPU batch and a CUDA device, or the simulator, is there)."""

    #: a batch runs on the GPU in one go: no per-sample checkpoints
    checkpoints = False

    def __init__(self, model: str, workers: int | None = None, batch: int = 256):
        from ..dem.gpu import require
        from .models import load_model

        if getattr(load_model(model), "batch", None) is None:
            raise InputError(f"model {model!r} has no GPU batch (only 'dem' has)", param="gpu")
        try:
            require()
        except InputError as exc:
            raise InputError(exc.detail, param="gpu") from None
        if workers is not None and workers < 1:
            raise InputError(f"must be at least 1, got {workers}", param="workers")
        self.workers = workers or _usable_cores()
        self.batch = int(batch)
        self.name = f"gpu (preparing on local:{self.workers})"
        self._queued = []

    def _run(self, tasks) -> list:
        """One batch, its CPU part on a fresh pool of worker processes (a worker that dies
        fails this batch only)."""
        pool = cf.ProcessPoolExecutor(max_workers=min(self.workers, len(tasks)),
                                      mp_context=_context(), initializer=_init_local_worker,
                                      initargs=(os.getpid(),))
        try:
            return run_task_batch(tasks, lambda fn, items: list(pool.map(fn, items)))
        finally:
            pool.shutdown(wait=False, cancel_futures=True)

    @property
    def capacity(self) -> int:
        return 1 << 30

    def submit(self, task: Task):
        fut = _Done(task)
        self._queued.append(fut)
        return fut

    def wait(self, futures) -> set:
        finished = {f for f in futures if f.result is not None}
        if finished:
            return finished
        pending = [f for f in self._queued if f in futures]
        if not pending:
            return set()
        key = (pending[0].task.group, pending[0].task.size)
        chosen = [f for f in pending if (f.task.group, f.task.size) == key][:self.batch]
        for fut, out in zip(chosen, self._run([f.task for f in chosen])):
            fut.result = out
        ids = {id(f) for f in chosen}
        self._queued = [f for f in self._queued if id(f) not in ids]
        return set(chosen)

    def outcome(self, future) -> Outcome:
        return future.result

    def close(self, cancel: bool = False):
        self._queued.clear()


def make_executor(workers: int | None = None, scheduler: str | None = None,
                  gpu_model: str | None = None):
    """The executor asked for: ``workers`` local processes, the Dask ``scheduler``, or the
    GPU of this process for the campaign model ``gpu_model`` (``workers``: its preparing
    processes)."""
    if gpu_model is not None and scheduler:
        raise InputError("excludes scheduler (the GPU runs in the driver's process)",
                         param="gpu")
    if gpu_model is not None:
        return GpuExecutor(gpu_model, workers)
    if scheduler and workers:
        raise InputError("workers and scheduler exclude each other (Dask workers are "
                         "started with the cluster)")
    if scheduler:
        return DaskExecutor(scheduler)
    return LocalExecutor(workers)

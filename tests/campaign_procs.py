"""Helpers of the campaign process tests: start drivers and Dask clusters, find children."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

TESTS = str(Path(__file__).resolve().parent)


def env(**extra):
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([TESTS, e.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    e.update({"OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}, **extra)
    return e


def cli(*args, check=True, **kw):
    return subprocess.run([sys.executable, "-m", "sizeeffect.cli", *map(str, args)],
                          capture_output=True, text=True, env=env(), check=check, **kw)


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def start_run(toml, store, *extra, ignore_sigint=False):
    """A ``campaign run`` driver; ``ignore_sigint`` starts it with SIGINT ignored, as a
    non-interactive shell starts a background job."""
    return subprocess.Popen([sys.executable, "-m", "sizeeffect.cli", "campaign", "run", str(toml),
                             "--store", str(store), "--no-progress", *map(str, extra)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(),
                            preexec_fn=_ignore_sigint if ignore_sigint else None)


def done_count(store) -> int:
    path = Path(store) / "catalog.sqlite"
    if not path.exists():
        return 0
    try:
        conn = sqlite3.connect(path, timeout=5)
        try:
            return conn.execute("SELECT COUNT(*) FROM samples WHERE status='done'").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.OperationalError:  # catalog not created yet
        return 0


def wait_until(predicate, timeout, step=0.05):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


def descendants(pid: int) -> set[int]:
    """All live descendants of ``pid`` (from /proc)."""
    children = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


class DaskCluster:
    """A ``dask scheduler`` and ``dask worker`` processes on loopback, as a user starts them."""

    def __init__(self, tmp_path, nworkers=2):
        self.file = Path(tmp_path) / "scheduler.json"
        dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
        common = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env(),
                      start_new_session=True)
        self.procs = [subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", "0",
                                               "--no-dashboard", "--scheduler-file",
                                               str(self.file)], **common)]
        if not wait_until(self.file.exists, 60):
            self.close()
            raise RuntimeError("dask scheduler did not start")
        self.address = json.loads(self.file.read_text())["address"]
        self.procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", self.address, "--nworkers",
             str(nworkers), "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1",
             "--memory-limit", "0"], **common))
        from distributed import Client

        with Client(self.address, timeout=60) as client:
            client.wait_for_workers(nworkers, timeout=90)

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()

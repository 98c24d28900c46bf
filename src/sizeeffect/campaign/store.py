"""The campaign store: a directory with an SQLite catalog and per-sample files.

Layout of ``DIR``::

    catalog.sqlite                      WAL mode; tables meta, groups, samples, runs
    driver.lock                         locked by the running driver (one at a time)
    samples/<group>/L<size>/<i>.parquet the sample's curves (stress-strain...)
    samples/<group>/L<size>/<i>.h5      the sample's fields (damage, eps_p: L x L)

One ``samples`` row per (group, size, index): status ``done`` or ``failed``,
the seed entropy ``[S, L, i]``, the number of attempts, strength and all scalars
(JSON), wall time, worker, error text, the package version that produced it and
the group's parameter hash. Only the driver writes. A sample's files are
written first (to a temporary name, then renamed), its row is committed after,
so a row always points to complete files; killing the driver at any moment
loses at most the samples in flight, and never duplicates one (primary key).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import InputError
from .config import CampaignConfig, normalise, params_hash
from .models import model_defaults
from .tasks import Outcome, Task

FORMAT = "1"
CATALOG = "catalog.sqlite"
LOCK = "driver.lock"  # held (flock) by the one driver writing the store; freed by the kernel

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS groups(
    params_hash TEXT PRIMARY KEY, model TEXT NOT NULL, params TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS samples(
    params_hash TEXT NOT NULL, size INTEGER NOT NULL, idx INTEGER NOT NULL,
    seed TEXT NOT NULL, status TEXT NOT NULL CHECK (status IN ('done', 'failed')),
    attempts INTEGER NOT NULL, strength REAL, scalars TEXT, wall_s REAL, worker TEXT,
    error TEXT, version TEXT NOT NULL, curves_file TEXT, fields_file TEXT,
    finished TEXT NOT NULL,
    PRIMARY KEY (params_hash, size, idx));
CREATE TABLE IF NOT EXISTS sample_cpu(
    params_hash TEXT NOT NULL, size INTEGER NOT NULL, idx INTEGER NOT NULL, cpu_s REAL NOT NULL,
    PRIMARY KEY (params_hash, size, idx));
CREATE TABLE IF NOT EXISTS runs(
    id INTEGER PRIMARY KEY, pid INTEGER, host TEXT, executor TEXT, started TEXT,
    finished TEXT, outcome TEXT, version TEXT, planned INTEGER);
"""
RUN_COLUMNS = ["id", "pid", "host", "executor", "started", "finished", "outcome", "version",
               "planned"]  # planned (samples this run set out to compute) added 13 Dec 2026


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def _canon(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_json_default)


def _columns(conn: sqlite3.Connection, table: str) -> list[str]:
    return [row[1] for row in conn.execute(f"PRAGMA table_info({table})")]


def _first_difference(old: dict, new: dict, prefix="") -> str:
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key, "<absent>"), new.get(key, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            diff = _first_difference(a, b, f"{prefix}{key}.")
            if diff:
                return diff
        elif _canon(normalise(a)) != _canon(normalise(b)):
            return f"{prefix}{key} was {a!r}, now {b!r}"
    return ""


class Store:
    """A campaign store directory; see the module docstring."""

    def __init__(self, path, conn: sqlite3.Connection):
        self.path = Path(path)
        self.conn = conn

    # ------------------------------------------------------------------ opening
    @classmethod
    def _connect(cls, path: Path) -> sqlite3.Connection:
        conn = sqlite3.connect(path / CATALOG, timeout=60, isolation_level=None)
        conn.execute("PRAGMA busy_timeout=60000")
        return conn

    @classmethod
    def open(cls, path) -> "Store":
        """Open an existing store to read it (status, export, fit, report)."""
        path = Path(path)
        if not (path / CATALOG).is_file():
            raise InputError(f"{path}: not a campaign store (no {CATALOG})")
        try:
            conn = cls._connect(path)
            fmt = conn.execute("SELECT value FROM meta WHERE key='format'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise InputError(f"{path}/{CATALOG}: unreadable catalog ({exc})") from None
        if fmt is None or fmt[0] != FORMAT:
            raise InputError(f"{path}: store format {fmt and fmt[0]!r} is not {FORMAT!r}")
        return cls(path, conn)

    @classmethod
    def for_run(cls, path, config: CampaignConfig, source: str = "<campaign>") -> "Store":
        """Create the store, or open it for ``config``: refused unless only sizes/samples grew."""
        path = Path(path)
        if path.exists() and not path.is_dir():
            raise InputError(f"{path}: exists and is not a directory", param="store")
        if path.is_dir() and not (path / CATALOG).exists() and any(
                p.name != LOCK for p in path.iterdir()):
            raise InputError(f"{path}: directory is not empty and holds no campaign",
                             param="store")
        path.mkdir(parents=True, exist_ok=True)
        lock = open(path / LOCK, "a+")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            raise InputError(f"{path}: another `campaign run` is writing this store "
                             f"(only one driver at a time)", param="store") from None
        try:
            conn = cls._connect(path)
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
            conn.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            lock.close()
            raise InputError(f"{path}: unreadable catalog {CATALOG} ({exc})",
                             param="store") from None
        store = cls(path, conn)
        store._lock = lock
        try:
            store._adopt(config, source)
        except BaseException:
            store.close()
            raise
        return store

    def _adopt(self, config: CampaignConfig, source: str):
        """Record ``config`` as this store's campaign, or check it is compatible with it."""
        conn, path = self.conn, self.path
        plan = {str(k): v for k, v in config.samples_per_size().items()}
        identity = config.identity()
        wanted = {params_hash(config.model, p): p for p in config.groups()}
        defaults, legacy = model_defaults(config.model)
        with self._write():  # all or nothing: a refused campaign leaves the store as it was
            if "planned" not in _columns(conn, "runs"):  # a store made before the column
                conn.execute("ALTER TABLE runs ADD COLUMN planned INTEGER")
            meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
            if meta and conn.execute("SELECT COUNT(*) FROM samples").fetchone()[0] == 0:
                # nothing recorded yet (e.g. a first run refused by the model): start afresh
                conn.execute("DELETE FROM meta")
                conn.execute("DELETE FROM groups")
                meta = {}
            if not meta:
                rows = [("format", FORMAT), ("identity", _canon(identity)), ("plan", _canon(plan)),
                        ("created", _now()), ("created_version", __version__), ("source", source),
                        ("model_defaults", _canon(normalise(defaults)))]
                conn.executemany("INSERT INTO meta VALUES (?, ?)", rows)
            else:
                if meta.get("format") != FORMAT:
                    raise InputError(f"{path}: store format {meta.get('format')!r} "
                                     f"is not {FORMAT!r}", param="store")
                reason = self._incompatibility(json.loads(meta["identity"]), identity, wanted)
                if not reason:
                    recorded = (json.loads(meta["model_defaults"]) if "model_defaults" in meta
                                else normalise(legacy))
                    reason = self._changed_default(recorded, normalise(defaults), wanted)
                if reason:
                    raise InputError(
                        f"{path} holds a different campaign ({reason}); only adding "
                        f"sizes, samples or sweep values is allowed: use a new store",
                        param="store")
                old_plan = json.loads(meta["plan"])
                for size, n_old in sorted(old_plan.items(), key=lambda kv: int(kv[0])):
                    if size not in plan:
                        raise InputError(f"{path} holds a different campaign (size {size} "
                                         f"was removed); only adding sizes, samples or sweep "
                                         f"values is allowed", param="store")
                    if plan[size] < n_old:
                        raise InputError(f"{path} holds a different campaign (samples at "
                                         f"size {size} went from {n_old} to {plan[size]}); only "
                                         f"adding sizes, samples or sweep values is allowed",
                                         param="store")
                conn.execute("UPDATE meta SET value=? WHERE key='plan'", (_canon(plan),))
                conn.execute("UPDATE meta SET value=? WHERE key='identity'", (_canon(identity),))
            # groups without samples that the file no longer has (e.g. a mistyped sweep value)
            for (grp,) in conn.execute("SELECT params_hash FROM groups WHERE params_hash NOT IN "
                                       "(SELECT DISTINCT params_hash FROM samples)").fetchall():
                if grp not in wanted:
                    conn.execute("DELETE FROM groups WHERE params_hash=?", (grp,))
            for grp, params in wanted.items():
                conn.execute("INSERT OR IGNORE INTO groups VALUES (?, ?, ?)",
                             (grp, config.model, _canon(params)))

    def _changed_default(self, recorded: dict, now: dict, wanted: dict) -> str:
        """The first model default that changed since the store was made and that a group
        with stored samples does not set itself ("" if none): its samples were made with the
        old value and new ones would use the new one."""
        with_samples = {h for (h,) in self.conn.execute(
            "SELECT DISTINCT params_hash FROM samples")}
        for key in sorted(set(recorded) | set(now)):
            if key not in recorded or key not in now:
                continue  # an added option keeps the old behaviour by default; a removed one
                # cannot be set any more (its groups fail validation)
            old, new = recorded[key], now[key]
            if _canon(old) == _canon(new):
                continue
            if all(key in wanted[h] for h in with_samples if h in wanted):
                continue  # every stored group sets it explicitly: its samples are unaffected
            return (f"the model's default {key} was {old!r} when its samples were made and is "
                    f"{new!r} now, so new samples would not match them")
        return ""

    def _incompatibility(self, old_identity: dict, identity: dict, wanted: dict) -> str:
        """Why the campaign ``identity`` with groups ``wanted`` (params hash -> params) cannot
        continue the recorded one ("" if it can): a changed model or seed, or a group with
        stored samples that it no longer has.  Added sweep values (new groups) are fine: every
        stored sample stays valid."""
        kept = {k: old_identity.get(k) for k in ("model", "seed")}
        diff = _first_difference(kept, {k: identity[k] for k in kept})
        if diff:
            return diff
        for grp, n, params in self.conn.execute(
                "SELECT s.params_hash, COUNT(*), g.params FROM samples s JOIN groups g "
                "USING (params_hash) GROUP BY s.params_hash ORDER BY s.params_hash"):
            if grp not in wanted:
                text = ", ".join(f"{k}={v}" for k, v in json.loads(params).items()) or "defaults"
                return (f"{_first_difference(old_identity, identity)}: its group {text} with "
                        f"{n} samples is not in the new file")
        return ""

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<Store {self.path}>"

    def frame(self, include_failed: bool = False) -> pd.DataFrame:
        """The samples as a DataFrame, one row per sample: model, group (a readable label),
        params_hash, size, index, seed, strength, the other scalars, attempts, wall_s,
        version (the rows of ``sizeeffect campaign export``)."""
        from .report import _frame

        return _frame(self, include_failed)

    def fit(self, laws: str = "all", method: str = "mle", bootstrap: int = 0,
            seed: int | None = 0, dim: float = 2.0) -> dict:
        """Fit the size-effect laws to each group's done samples: group label ->
        :class:`~sizeeffect.scaling.report.FitReport` (the keywords as in
        :func:`sizeeffect.fit`)."""
        from .report import fit_frame

        frame = self.frame()
        if frame.empty:
            raise InputError(f"{self.path}: no done samples to fit yet")
        fits = fit_frame(frame, self.groups(), str(self.path), laws, method, bootstrap, seed, dim)
        return {label: report for label, (report, _) in fits.items()}

    def close(self):
        self.conn.close()
        lock = getattr(self, "_lock", None)
        if lock is not None:
            lock.close()  # releases the driver lock
            self._lock = None

    class _Txn:
        def __init__(self, conn):
            self.conn = conn

        def __enter__(self):
            self.conn.execute("BEGIN IMMEDIATE")

        def __exit__(self, exc_type, *_):
            self.conn.execute("ROLLBACK" if exc_type else "COMMIT")

    def _write(self):
        return Store._Txn(self.conn)

    # ------------------------------------------------------------------ reading
    def meta(self) -> dict:
        return dict(self.conn.execute("SELECT key, value FROM meta").fetchall())

    def plan(self) -> dict[int, int]:
        """Samples wanted per size, as last run."""
        return {int(k): v for k, v in json.loads(self.meta()["plan"]).items()}

    def groups(self) -> dict[str, dict]:
        """params hash -> {"model": name, "params": {...}}."""
        rows = self.conn.execute("SELECT params_hash, model, params FROM groups ORDER BY rowid")
        return {h: {"model": m, "params": json.loads(p)} for h, m, p in rows}

    def states(self) -> dict[tuple[str, int, int], tuple[str, int]]:
        """(group, size, index) -> (status, attempts) of every recorded sample."""
        rows = self.conn.execute("SELECT params_hash, size, idx, status, attempts FROM samples")
        return {(h, s, i): (st, a) for h, s, i, st, a in rows}

    def counts(self) -> pd.DataFrame:
        """Per group and size: wanted, done, failed, pending (not yet done nor given up)."""
        plan, groups = self.plan(), self.groups()
        recorded = pd.read_sql_query(
            "SELECT params_hash AS grp, size, SUM(status='done') AS done, "
            "SUM(status='failed') AS failed, AVG(CASE WHEN status='done' THEN strength END) "
            "AS mean_strength FROM samples GROUP BY params_hash, size", self.conn)
        rows = []
        for grp in groups:
            for size in sorted(set(plan) | set(recorded.loc[recorded.grp == grp, "size"])):
                hit = recorded[(recorded.grp == grp) & (recorded["size"] == size)]
                done = int(hit.done.iloc[0]) if len(hit) else 0
                failed = int(hit.failed.iloc[0]) if len(hit) else 0
                wanted = plan.get(size, 0)
                rows.append({"group": grp, "size": size, "wanted": wanted, "done": done,
                             "failed": failed, "pending": max(wanted - done - failed, 0),
                             "mean_strength": float(hit.mean_strength.iloc[0])
                             if len(hit) and done else float("nan")})
        return pd.DataFrame(rows, columns=["group", "size", "wanted", "done", "failed",
                                           "pending", "mean_strength"])

    def last_errors(self, n: int = 5) -> list[dict]:
        rows = self.conn.execute(
            "SELECT params_hash, size, idx, attempts, error, finished FROM samples "
            "WHERE status='failed' ORDER BY finished DESC, rowid DESC LIMIT ?", (n,))
        return [dict(group=h, size=s, index=i, attempts=a, error=e, finished=f)
                for h, s, i, a, e, f in rows]

    def versions(self) -> dict[str, int]:
        """Package version -> number of done samples it produced."""
        rows = self.conn.execute("SELECT version, COUNT(*) FROM samples WHERE status='done' "
                                 "GROUP BY version ORDER BY version")
        return dict(rows.fetchall())

    def done_since(self, started: str) -> tuple[int, str | None]:
        """Samples finished (done or failed) since the ISO time ``started``, and the last time."""
        n, last = self.conn.execute("SELECT COUNT(*), MAX(finished) FROM samples "
                                    "WHERE finished >= ?", (started,)).fetchone()
        return int(n), last

    def runs(self) -> list[dict]:
        """Every run, oldest first (``planned`` is None for runs of older stores)."""
        cols = [c for c in RUN_COLUMNS if c in _columns(self.conn, "runs")]
        rows = self.conn.execute(f"SELECT {', '.join(cols)} FROM runs ORDER BY id")
        return [{c: None for c in RUN_COLUMNS} | dict(zip(cols, r)) for r in rows]

    def samples(self, status: str | None = "done") -> pd.DataFrame:
        """One row per sample: params_hash, model, size, index, seed, strength, other scalars...

        Sorted by group, size, index, so equal campaigns give equal frames.
        """
        query = ("SELECT s.params_hash, g.model, s.size, s.idx AS 'index', s.seed, "
                 "s.status, s.attempts, s.strength, s.scalars, s.wall_s, s.version, s.error "
                 "FROM samples s JOIN groups g USING (params_hash)")
        args = ()
        if status is not None:
            query += " WHERE s.status = ?"
            args = (status,)
        df = pd.read_sql_query(query + " ORDER BY g.rowid, s.size, s.idx", self.conn, params=args)
        extra = pd.DataFrame([json.loads(x) if isinstance(x, str) else {} for x in df.pop("scalars")],
                             index=df.index)
        extra = extra.drop(columns=[c for c in extra.columns if c in df.columns or c == "strength"])
        return pd.concat([df, extra], axis=1)

    def costs(self) -> pd.DataFrame:
        """What the done samples cost: params_hash, size, index, wall_s and cpu_s (CPU seconds
        of the worker; NaN for samples recorded before 17 Dec 2026 or computed in a batch)."""
        query = "SELECT params_hash, size, idx AS 'index', wall_s FROM samples WHERE status='done'"
        df = pd.read_sql_query(query, self.conn)
        has_cpu = self.conn.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND "
                                    "name='sample_cpu'").fetchone()
        if has_cpu:  # a store made before the table (or only read since) has none
            cpu = pd.read_sql_query("SELECT params_hash, size, idx AS 'index', cpu_s "
                                    "FROM sample_cpu", self.conn)
            df = df.merge(cpu, on=["params_hash", "size", "index"], how="left")
        else:
            df["cpu_s"] = np.nan
        return df

    def curves(self, group: str, size: int, index: int) -> pd.DataFrame | None:
        row = self.conn.execute("SELECT curves_file FROM samples WHERE params_hash=? AND size=? "
                                "AND idx=? AND status='done'", (group, size, index)).fetchone()
        if not row or not row[0]:
            return None
        return pd.read_parquet(self.path / row[0])

    def fields(self, group: str, size: int, index: int) -> dict[str, np.ndarray]:
        import h5py

        row = self.conn.execute("SELECT fields_file FROM samples WHERE params_hash=? AND size=? "
                                "AND idx=? AND status='done'", (group, size, index)).fetchone()
        if not row or not row[0]:
            return {}
        with h5py.File(self.path / row[0], "r") as f:
            return {k: f[k][()] for k in f}

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_path(self, task: Task) -> Path:
        """Where a local worker keeps ``task``'s progress (for a model that takes
        ``checkpoint``, which creates the folder when it first saves):
        checkpoints/<group>/L<size>/<index>.h5.  The driver removes it once the sample's
        outcome is recorded."""
        return self.path / "checkpoints" / f"{_sample_part(task.group, task.size, task.index)}.h5"

    def drop_checkpoint(self, task: Task) -> None:
        """Remove the sample's checkpoint (and a half-written one), if any: also one left by
        an earlier local run when this one (Dask, GPU) kept none."""
        path = self.checkpoint_path(task)
        for stale in (path, path.with_name(path.name + ".tmp")):
            stale.unlink(missing_ok=True)

    def _checkpoint_files(self) -> list[tuple[str, Path]]:
        """(catalog status of its sample, "pending" if none; path) of every checkpoint."""
        root = self.path / "checkpoints"
        if not root.is_dir():
            return []
        states = self.states()
        found = []
        for path in root.glob("*/L*/*.h5"):
            try:
                key = (path.parent.parent.name, int(path.parent.name[1:]), int(path.stem))
            except ValueError:  # not a name checkpoint_path gives
                continue
            found.append((states.get(key, ("pending",))[0], path))
        return found

    def resumable(self) -> int:
        """How many samples not yet done have a checkpoint to resume from."""
        return sum(status != "done" for status, _ in self._checkpoint_files())

    def prune_checkpoints(self) -> None:
        """Drop the checkpoints of done samples (left when a driver died between recording
        a sample and dropping its file)."""
        for status, path in self._checkpoint_files():
            if status == "done":
                path.unlink(missing_ok=True)

    # ------------------------------------------------------------------ writing (driver only)
    def _sample_stem(self, task: Task) -> str:
        return f"samples/{_sample_part(task.group, task.size, task.index)}"

    def _write_files(self, task: Task, outcome: Outcome, curves: bool, fields: bool):
        stem = self._sample_stem(task)
        (self.path / stem).parent.mkdir(parents=True, exist_ok=True)
        curves_file = fields_file = None
        if curves and outcome.curves is not None and len(outcome.curves):
            curves_file = stem + ".parquet"
            tmp = self.path / f"{curves_file}.tmp{os.getpid()}"
            outcome.curves.to_parquet(tmp, index=False)
            os.replace(tmp, self.path / curves_file)
        if fields and outcome.fields:
            import h5py

            fields_file = stem + ".h5"
            tmp = self.path / f"{fields_file}.tmp{os.getpid()}"
            with h5py.File(tmp, "w") as f:
                for name, arr in outcome.fields.items():
                    arr = np.asarray(arr)
                    packed = arr.ndim > 0 and arr.size > 0 and arr.dtype.kind in "biuf"
                    f.create_dataset(name, data=arr, **(
                        {"compression": "gzip", "compression_opts": 4} if packed else {}))
            os.replace(tmp, self.path / fields_file)
        return curves_file, fields_file

    def record(self, task: Task, outcome: Outcome, attempts: int, *, curves=True, fields=True):
        """Write one finished task: files first, then its catalog row (one transaction)."""
        curves_file = fields_file = None
        if outcome.ok:
            curves_file, fields_file = self._write_files(task, outcome, curves, fields)
        scalars = _canon(outcome.scalars) if outcome.ok else None
        strength = float(outcome.scalars["strength"]) if outcome.ok else None
        with self._write():
            self.conn.execute(
                "INSERT INTO samples VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?) "
                "ON CONFLICT (params_hash, size, idx) DO UPDATE SET status=excluded.status, "
                "attempts=excluded.attempts, strength=excluded.strength, "
                "scalars=excluded.scalars, wall_s=excluded.wall_s, worker=excluded.worker, "
                "error=excluded.error, version=excluded.version, "
                "curves_file=excluded.curves_file, fields_file=excluded.fields_file, "
                "finished=excluded.finished WHERE samples.status != 'done'",
                (task.group, task.size, task.index, task.seed_text,
                 "done" if outcome.ok else "failed", attempts, strength, scalars, outcome.wall_s,
                 outcome.worker, outcome.error or None, outcome.version or __version__,
                 curves_file, fields_file,
                 _now()))
            if outcome.ok and outcome.cpu_s is not None:
                # as the row above: a sample already done keeps what it recorded
                self.conn.execute("INSERT OR IGNORE INTO sample_cpu VALUES (?,?,?,?)",
                                  (task.group, task.size, task.index, float(outcome.cpu_s)))

    def start_run(self, executor: str, planned: int) -> int:
        """Record a run that sets out to compute ``planned`` samples; its id."""
        with self._write():
            cur = self.conn.execute(
                "INSERT INTO runs (pid, host, executor, started, version, planned) "
                "VALUES (?,?,?,?,?,?)",
                (os.getpid(), socket.gethostname(), executor, _now(), __version__, planned))
        return cur.lastrowid

    def finish_run(self, run_id: int, outcome: str):
        with self._write():
            self.conn.execute("UPDATE runs SET finished=?, outcome=? WHERE id=?",
                              (_now(), outcome, run_id))


def _sample_part(group: str, size: int, index: int) -> str:
    """A sample's path below samples/ or checkpoints/ (without suffix)."""
    return f"{group}/L{size:04d}/{index:06d}"


def run_is_alive(run: dict) -> bool:
    """Whether a run row without ``finished`` still has a live driver on this host."""
    if run.get("finished") or run.get("host") != socket.gethostname():
        return False
    try:
        os.kill(int(run["pid"]), 0)
    except (ProcessLookupError, TypeError, ValueError):
        return False
    except PermissionError:
        return True
    return True


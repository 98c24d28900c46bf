"""Campaign machinery on small test models (tests/campaign_models.py): seeds, store,
resume, refusal of changed campaigns, failures and retries, export -> fit."""

import json
import sqlite3
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from campaign_models import weakest_link
from sizeeffect import __version__
from sizeeffect.campaign.config import params_hash, parse_config
from sizeeffect.campaign.report import export_frame, fit_groups
from sizeeffect.campaign.runner import run_campaign
from sizeeffect.campaign.store import Store
from sizeeffect.campaign.tasks import Outcome, Task, sample_seed
from sizeeffect.errors import InputError

WL = "campaign_models:weakest_link"


def config(**over):
    base = dict(model=WL, sizes=[4, 8], samples=5, seed=11, params={"m": 4.0})
    base.update(over)
    return parse_config(base, "test.toml")


def run(cfg, store, **kw):
    kw.setdefault("workers", 2)
    return run_campaign(cfg, store, progress=False, **kw)


def test_seed_is_seedsequence_of_seed_size_index():
    ss = sample_seed(11, 8, 3)
    assert ss.entropy == [11, 8, 3]
    ref = np.random.SeedSequence([11, 8, 3]).generate_state(4)
    assert np.array_equal(ss.generate_state(4), ref)


def test_run_stores_what_the_model_gives_with_version_and_hash(tmp_path):
    cfg = config()
    summary = run(cfg, tmp_path / "st")
    assert summary.done == 10 and summary.failed == 0
    frame = export_frame(tmp_path / "st")
    assert len(frame) == 10
    for row in frame.itertuples():
        direct = weakest_link(row.size, np.random.SeedSequence([11, row.size, row.index]), m=4.0)
        assert row.strength == direct.strength
        assert row.n_links == row.size
        assert row.seed == f"[11, {row.size}, {row.index}]"
    conn = sqlite3.connect(tmp_path / "st" / "catalog.sqlite")
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    rows = conn.execute("SELECT DISTINCT params_hash, version FROM samples").fetchall()
    assert rows == [(params_hash(WL, {"m": 4.0}), __version__)]
    store = Store.open(tmp_path / "st")
    curves = store.curves(params_hash(WL, {"m": 4.0}), 8, 2)
    fields = store.fields(params_hash(WL, {"m": 4.0}), 8, 2)
    direct = weakest_link(8, sample_seed(11, 8, 2), m=4.0)
    pd.testing.assert_frame_equal(curves, direct.curves)
    assert np.array_equal(fields["links"], direct.fields["links"])


def test_results_do_not_depend_on_worker_count_and_rerun_is_a_no_op(tmp_path):
    cfg = config()
    run(cfg, tmp_path / "a", workers=1)
    run(cfg, tmp_path / "b", workers=2)
    cols = ["size", "index", "seed", "strength"]
    a, b = export_frame(tmp_path / "a")[cols], export_frame(tmp_path / "b")[cols]
    pd.testing.assert_frame_equal(a, b)
    again = run(cfg, tmp_path / "a", workers=1)
    assert again.done == 0
    pd.testing.assert_frame_equal(export_frame(tmp_path / "a")[cols], a)


def test_adding_sizes_and_samples_runs_only_the_new_ones(tmp_path):
    run(config(), tmp_path / "st")
    before = export_frame(tmp_path / "st")
    bigger = config(sizes=[4, 8, 16], samples={"4": 7, "8": 5, "16": 2}, params={"m": 4})
    summary = run(bigger, tmp_path / "st")
    assert summary.done == 2 + 2
    after = export_frame(tmp_path / "st")
    assert len(after) == 14
    old = after.merge(before, on=["size", "index"], suffixes=("", "_old"))
    assert len(old) == 10 and (old.strength == old.strength_old).all()
    counts = Store.open(tmp_path / "st").counts()
    assert counts.set_index("size").wanted.to_dict() == {4: 7, 8: 5, 16: 2}


def test_adding_sweep_values_runs_only_the_new_groups(tmp_path):
    cols = ["params_hash", "size", "index", "seed", "strength"]
    run(config(params={}, sweep={"m": [2.0, 4.0]}), tmp_path / "st")
    before = export_frame(tmp_path / "st")[cols]
    summary = run(config(params={}, sweep={"m": [2.0, 4.0, 8.0]}), tmp_path / "st")
    assert summary.done == 10  # the m = 8 group only
    after = export_frame(tmp_path / "st")[cols]
    assert len(after) == 30
    kept = after[after.params_hash.isin(before.params_hash)].reset_index(drop=True)
    pd.testing.assert_frame_equal(kept, before.reset_index(drop=True))
    run(config(params={"m": 8.0}), tmp_path / "alone")
    alone = export_frame(tmp_path / "alone")[cols].reset_index(drop=True)
    added = after[after.params_hash == params_hash(WL, {"m": 8})].reset_index(drop=True)
    pd.testing.assert_frame_equal(added, alone)
    identity = json.loads(Store.open(tmp_path / "st").meta()["identity"])
    assert identity["sweep"] == {"m": [2, 4, 8]}  # the store now records the larger sweep
    # a fixed parameter that becomes a sweep keeps its group too
    assert run(config(params={}, sweep={"m": [8.0, 16.0]}), tmp_path / "alone").done == 10
    assert Store.open(tmp_path / "alone").counts().done.sum() == 20


def test_a_group_without_samples_can_leave_the_sweep(tmp_path):
    run(config(params={}, sweep={"m": [2.0, 4.0]}), tmp_path / "st")
    typo = config(params={}, sweep={"m": [2.0, 4.0, 400.0]})
    assert run(typo, tmp_path / "st", only={"m": "2"}).done == 0  # 400 recorded, never run
    assert len(Store.open(tmp_path / "st").groups()) == 3
    assert run(config(params={}, sweep={"m": [2.0, 4.0, 8.0]}), tmp_path / "st").done == 10
    groups = Store.open(tmp_path / "st").groups()
    assert sorted(g["params"]["m"] for g in groups.values()) == [2, 4, 8]


def test_a_run_records_how_many_samples_it_planned(tmp_path):
    two = config(params={}, sweep={"m": [2.0, 4.0]})
    run(two, tmp_path / "st", only={"m": "4"})
    run(config(params={}, sweep={"m": [2.0, 4.0]}, sizes=[4, 8, 16]), tmp_path / "st")
    runs = Store.open(tmp_path / "st").runs()
    assert [r["planned"] for r in runs] == [10, 3 * 5 + 5]  # then m = 2 everywhere, m = 4 at 16


def test_status_rate_counts_what_the_run_planned():
    from datetime import datetime, timedelta, timezone

    from sizeeffect.campaign.cli import _rate_text

    class Done:
        def __init__(self, n):
            self.n = n

        def done_since(self, started):
            return self.n, None

    start = datetime(2026, 12, 17, 4, 0, tzinfo=timezone.utc)
    now = start + timedelta(seconds=100)  # 10 samples in 100 s: 6 per minute
    assert _rate_text(Done(10), start.isoformat(), 30, now=now) == \
        ": 10 of 30 samples in this run, 6/min"
    assert _rate_text(Done(10), start.isoformat(), None, now=now) == ": 10 samples in this run, 6/min"
    assert _rate_text(Done(0), start.isoformat(), 30, now=now) == \
        ": 0 of 30 samples done in this run so far"


def test_time_left_charges_each_size_its_own_cost():
    """Samples cost 0.1 L^2 s (plus nothing): timed sizes 10, 20 give p = 2 exactly, the
    pending L = 40 samples are charged 160 s each, L = 14 (between) 19.6 s, and the wall time
    on 2 workers is half the sample time but never below the costliest sample."""
    import pandas as pd
    import pytest

    from sizeeffect.campaign.eta import CostModel, estimate, workers_of

    sizes = [10] * 4 + [20] * 2
    samples = pd.DataFrame({"params_hash": "g", "size": sizes,
                            "wall_s": [0.1 * L * L * f for L, f in zip(sizes, [0.9, 1.1, 1, 1, 0.8, 1.2])]})
    model = CostModel.from_samples(samples["size"], samples["wall_s"])
    assert model.exponent == pytest.approx(2.0, rel=1e-12)
    assert model.seconds(40) == pytest.approx(160.0, rel=1e-12)
    assert model.seconds(14) == pytest.approx(19.6, rel=1e-12)
    assert model.seconds(5) == pytest.approx(2.5, rel=1e-12)
    counts = pd.DataFrame({"group": ["g", "g", "g", "h"], "size": [10, 14, 40, 40],
                           "pending": [0, 10, 3, 1]})
    est = estimate(samples, counts)  # group h has no timed sample: it borrows g's (pooled)
    assert est.pending == 14
    assert est.sample_seconds == pytest.approx(10 * 19.6 + 4 * 160.0, rel=1e-12)
    assert est.wall_seconds(2) == pytest.approx(est.sample_seconds / 2, rel=1e-12)
    assert est.wall_seconds(100) == pytest.approx(160.0, rel=1e-12)  # one L = 40 sample
    assert est.text(2).startswith("14 pending ≈ 13.9 min of sample time, about 7.0 min on 2 workers")
    assert "p = 2" in est.text(2)
    # four timed sizes of 10 + 0.05 L^2.5 s: the start-up cost and the power are recovered,
    # so L = 113 is charged what the law gives (a power law through 28 and 40 would not)
    law = {L: 10 + 0.05 * L ** 2.5 for L in (10, 14, 20, 28, 40)}
    four = CostModel.from_samples(list(law), list(law.values()))
    assert four.exponent == pytest.approx(2.5, rel=1e-6)
    assert four.seconds(113) == pytest.approx(10 + 0.05 * 113 ** 2.5, rel=1e-6)
    assert CostModel(dict(list(law.items())[-2:])).seconds(113) < 0.95 * four.seconds(113)
    assert workers_of("local:2") == 2 and workers_of("dask:tcp://h:8786") is None
    one = estimate(samples[samples["size"] == 10], counts)  # one timed size: p = 2 assumed
    assert one.sample_seconds == pytest.approx(10 * 19.6 + 4 * 160.0, rel=1e-12)
    assert "assumed" in one.text(None) and "workers" not in one.text(None)
    assert estimate(samples.iloc[:0], counts).text(2) == "14 pending, no timed sample yet: no estimate"


def test_a_sample_costs_the_smaller_of_its_wall_and_cpu_time():
    """A single-threaded sample on a loaded machine: wall 3x its CPU time, charged the CPU
    time; one on several threads: CPU 2x the wall time, charged the wall time; none recorded
    (a sample stored before the CPU time was): its wall time."""
    from sizeeffect.campaign.eta import estimate, sample_cost

    samples = pd.DataFrame({"params_hash": "g", "size": [10, 10, 10],
                            "wall_s": [30.0, 10.0, 14.0], "cpu_s": [10.0, 20.0, np.nan]})
    assert list(sample_cost(samples)) == [10.0, 10.0, 14.0]
    assert list(sample_cost(samples.drop(columns="cpu_s"))) == [30.0, 10.0, 14.0]
    counts = pd.DataFrame({"group": ["g"], "size": [10], "pending": [3]})
    assert "samples' CPU times;" in estimate(samples.iloc[:2], counts).text(1)
    assert "samples' wall times;" in estimate(samples.drop(columns="cpu_s"), counts).text(1)
    assert estimate(samples.iloc[2:], counts).sample_seconds == pytest.approx(3 * 14.0, rel=1e-12)
    mixed = estimate(samples, counts)  # the wall-only sample sits at a CPU-timed size: set aside
    assert mixed.sample_seconds == pytest.approx(3 * 10.0, rel=1e-12)
    assert "CPU times (1 older wall times at CPU-timed sizes set aside)" in mixed.text(1)


def test_where_a_size_has_cpu_timed_samples_its_older_wall_times_are_not_read():
    """Size 10: two CPU-timed samples (10 s) and one older, wall-only one read under load
    (80 s): charged 10 s, not the mean 33.3 s.  Size 20 has wall times only (40 s): they are
    read.  So L = 10 costs 10 s, L = 20 40 s, and the basis names the wall-timed remainder."""
    from sizeeffect.campaign.eta import comparable_costs, estimate

    samples = pd.DataFrame({"params_hash": "g", "size": [10, 10, 10, 20],
                            "wall_s": [30.0, 12.0, 80.0, 40.0], "cpu_s": [10.0, 10.0, np.nan, np.nan]})
    assert list(comparable_costs(samples).index) == [0, 1, 3]
    counts = pd.DataFrame({"group": ["g", "g"], "size": [10, 20], "pending": [2, 1]})
    est = estimate(samples, counts)
    assert est.sample_seconds == pytest.approx(2 * 10.0 + 40.0, rel=1e-12)
    assert ("CPU times (wall times for the 1 of the 3 read, at sizes with no CPU-timed "
            "sample; 1 older wall times at CPU-timed sizes set aside)") in est.text(1)
    other = samples.assign(params_hash=["g", "g", "h", "h"])  # per group: h's wall time stays
    assert list(comparable_costs(other).index) == [0, 1, 2, 3]


def test_store_records_each_sample_cpu_time_and_reads_stores_without_it(tmp_path):
    run(config(sizes=[4, 8], samples=3), tmp_path / "st")
    store = Store.open(tmp_path / "st")
    costs = store.costs()
    store.close()
    assert len(costs) == 6 and costs.cpu_s.notna().all() and (costs.cpu_s >= 0).all()
    assert (costs.wall_s > 0).all()
    conn = sqlite3.connect(tmp_path / "st" / "catalog.sqlite")
    conn.execute("DROP TABLE sample_cpu")  # a store written before the table existed
    conn.commit()
    conn.close()
    store = Store.open(tmp_path / "st")
    old = store.costs()
    store.close()
    assert old.cpu_s.isna().all() and list(old.wall_s) == list(costs.wall_s)
    assert run(config(sizes=[4, 8], samples=4), tmp_path / "st").done == 2  # table made again
    store = Store.open(tmp_path / "st")
    again = store.costs()
    store.close()
    assert int(again.cpu_s.notna().sum()) == 2 and again[again["index"] == 3].cpu_s.notna().all()


def test_status_prints_the_time_left_of_a_stopped_store(tmp_path):
    import subprocess
    import sys

    run(config(sizes=[4, 8], samples=3), tmp_path / "st")
    cfg = config(sizes=[4, 8, 16], samples=3)
    from sizeeffect.campaign.store import Store
    with Store.for_run(tmp_path / "st", cfg):
        pass  # the plan grows to L = 16, nothing of it run
    out = subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "status",
                          str(tmp_path / "st")], check=True, capture_output=True, text=True).stdout
    line = next(x for x in out.splitlines() if x.startswith("time left: "))
    assert line.startswith("time left: 3 pending ≈ ") and "L^p" in line


def test_store_from_before_the_planned_column_is_read_and_upgraded(tmp_path):
    run(config(), tmp_path / "st")
    conn = sqlite3.connect(tmp_path / "st" / "catalog.sqlite")
    conn.execute("ALTER TABLE runs DROP COLUMN planned")
    conn.commit()
    conn.close()
    store = Store.open(tmp_path / "st")
    assert store.runs()[0]["planned"] is None
    store.close()

    def run_columns():
        conn = sqlite3.connect(tmp_path / "st" / "catalog.sqlite")
        try:
            return [row[1] for row in conn.execute("PRAGMA table_info(runs)")]
        finally:
            conn.close()

    with pytest.raises(InputError, match="seed was 11, now 12"):
        run(config(seed=12), tmp_path / "st")
    assert "planned" not in run_columns()  # a refused campaign does not upgrade the store
    assert run(config(samples=6), tmp_path / "st").done == 2
    assert [r["planned"] for r in Store.open(tmp_path / "st").runs()] == [None, 2]


@pytest.mark.parametrize("change, words", [
    (dict(params={"m": 5.0}), "params.m was 4.0, now 5.0"),
    (dict(seed=12), "seed was 11, now 12"),
    (dict(model="campaign_models:flaky", params={}), "model was"),
    (dict(sizes=[4]), "size 8 was removed"),
    (dict(samples=3), "went from 5 to 3"),
    (dict(sweep={"dim": [1, 2]}), "sweep.dim was '<absent>', now [1, 2]: its group m=4.0 with "
                                  "10 samples is not in the new file"),
    (dict(params={}, sweep={"m": [5.0, 6.0]}), "its group m=4.0 with 10 samples is not in"),
])
def test_changed_campaign_is_refused(tmp_path, change, words):
    run(config(), tmp_path / "st")
    before = export_frame(tmp_path / "st")
    catalog = (tmp_path / "st" / "catalog.sqlite").read_bytes()
    with pytest.raises(InputError, match="holds a different campaign") as info:
        run(config(**change), tmp_path / "st")
    assert words in str(info.value)
    assert (tmp_path / "st" / "catalog.sqlite").read_bytes() == catalog  # not a byte changed
    pd.testing.assert_frame_equal(export_frame(tmp_path / "st"), before)


def test_unknown_model_refused_naming_the_key(tmp_path):
    with pytest.raises(InputError, match=r"^test.toml: key 'model': model 'granite' is not one of"):
        run(config(model="granite"), tmp_path / "st", source="test.toml")
    with pytest.raises(InputError, match=r"key 'model': .*cannot import no_such_module"):
        run(config(model="no_such_module:simulate"), tmp_path / "st")
    assert not (tmp_path / "st").exists()


def test_unknown_param_refused_before_anything_runs(tmp_path):
    with pytest.raises(InputError, match=r"key 'params.colour': not an option"):
        run(config(params={"colour": 1}), tmp_path / "st")
    assert not (tmp_path / "st").exists()


def test_model_input_error_stops_the_run_and_store_can_be_reused(tmp_path):
    with pytest.raises(InputError, match=r"rejected \[params\].*'m': must be > 0"):
        run(config(params={"m": -1.0}), tmp_path / "st")
    assert len(export_frame(tmp_path / "st", include_failed=True)) == 0
    assert run(config(), tmp_path / "st").done == 10  # nothing was recorded: not "different"


def test_failures_are_recorded_and_retried(tmp_path):
    cfg = parse_config(dict(model="campaign_models:flaky", sizes=[4, 8], samples=4, seed=3,
                            max_attempts=3,
                            params={"always": "2", "once_dir": str(tmp_path)}), "t.toml")
    summary = run(cfg, tmp_path / "st")
    assert summary.done == 6 and summary.failed == 2
    frame = export_frame(tmp_path / "st", include_failed=True).set_index(["size", "index"])
    assert (frame.loc[(slice(None), 2), "status"] == "failed").all()
    assert (frame.loc[(slice(None), 2), "attempts"] == 3).all()
    assert frame.loc[(4, 2), "error"].startswith("RuntimeError: deliberate failure of sample 2")
    ok = frame[frame.status == "done"]
    assert (ok.attempts == 2).all()  # the first attempt failed, the retry worked
    assert ok.error.isna().all()
    # a failed sample with no attempts left is not retried by a new run
    assert run(cfg, tmp_path / "st").done == 0
    # with more attempts allowed it is retried (and still fails: deterministic)
    more = parse_config({**cfg.model_dump(), "max_attempts": 4}, "t.toml")
    assert run(more, tmp_path / "st").failed == 2
    out = subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "status",
                          str(tmp_path / "st")], capture_output=True, text=True, check=True).stdout
    assert "deliberate failure of sample 2" in out and "(attempt 4)" in out
    line = [ln.split() for ln in out.splitlines() if ln.strip().startswith("4 ")][0]
    assert line[:5] == ["4", "4", "3", "1", "0"]  # size wanted done failed pending


@pytest.mark.parametrize("model, params", [
    ("damage", {"friction_angle": 30.0}),
    ("plasticity", {"max_strain": 4.0}),
    ("coulomb", {"control": "stress"}),
])
def test_each_lattice_model_flags_a_run_cut_by_its_event_budget(model, params):
    """``censored`` is true exactly when max_events ended the run before the strength was
    read, and the strength so far is then below the full run's (a lower bound)."""
    from sizeeffect import simulate

    full = simulate(model, 16, seed=4, **params)
    cut = simulate(model, 16, seed=4, max_events=10, **params)
    assert full.scalars["censored"] is False
    assert cut.scalars["censored"] is True and cut.scalars["events"] <= 12
    assert cut.scalars["strength"] < full.scalars["strength"]


def test_a_censored_sample_is_a_final_failure_not_a_strength(tmp_path):
    """A damage run cut by max_events holds only a lower bound of its strength: the campaign
    records it as failed with the reason, spends no retries on it (the same seed is cut
    again) and a new run leaves it; the same samples with the default budget are done."""
    cut = parse_config(dict(model="damage", sizes=[8], samples=3, seed=5, max_attempts=3,
                            params={"friction_angle": 30.0, "max_events": 20}), "t.toml")
    summary = run(cut, tmp_path / "cut")
    assert (summary.done, summary.failed, summary.retried) == (0, 3, 0)
    frame = export_frame(tmp_path / "cut", include_failed=True)
    assert (frame.status == "failed").all() and (frame.attempts == 3).all()
    assert frame.error.str.startswith("censored: the run stopped on max_events after 20 "
                                      "events").all()
    again = run(cut, tmp_path / "cut")
    assert (again.done, again.failed) == (0, 0)
    whole = parse_config(dict(model="damage", sizes=[8], samples=3, seed=5,
                              params={"friction_angle": 30.0}), "t.toml")
    assert run(whole, tmp_path / "whole").done == 3
    assert (export_frame(tmp_path / "whole").events > 20).all()


def test_export_is_read_by_sizeeffect_fit_and_recovers_weibull_modulus(tmp_path):
    cfg = config(sizes=[4, 8, 16, 32], samples=40, params={"dim": 1, "phi": 0.847},
                 sweep={"m": [3.0, 6.0]})
    run(cfg, tmp_path / "st")
    csv = tmp_path / "samples.csv"
    subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "export",
                    str(tmp_path / "st"), "--csv", str(csv)], check=True)
    frame = pd.read_csv(csv)
    assert list(frame.columns[:7]) == ["model", "group", "params_hash", "size", "index", "seed",
                                       "strength"]
    assert sorted(frame.group.unique()) == ["m=3.0", "m=6.0"]
    js = tmp_path / "fit.json"
    subprocess.run([sys.executable, "-m", "sizeeffect.cli", "fit", str(csv), "--group-col", "group",
                    "--law", "weibull", "--dim", "1", "--json", str(js)], check=True,
                   capture_output=True)
    direct = json.loads(js.read_text())["groups"]
    js2 = tmp_path / "cfit.json"
    subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "fit", str(tmp_path / "st"),
                    "--law", "weibull", "--dim", "1", "--json", str(js2)], check=True,
                   capture_output=True)
    camp = json.loads(js2.read_text())["groups"]
    table = subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "fit",
                            str(tmp_path / "st"), "--law", "weibull", "--dim", "1"], check=True,
                           capture_output=True, text=True).stdout
    assert "Initial state of the samples" in table
    phi_line = [ln for ln in table.splitlines() if ln.startswith("m=3.0  160")][-1]
    assert float(phi_line.split()[2]) == pytest.approx(0.847, abs=0.0005)
    for label, m_true in [("m=3.0", 3.0), ("m=6.0", 6.0)]:
        w = camp[label]["laws"]["weibull"]
        assert w["params"]["m"] == pytest.approx(direct[label]["laws"]["weibull"]["params"]["m"])
        # a weakest link of L Weibull(m) links: Weibull law with the same m (160 specimens)
        assert abs(w["params"]["m"] - m_true) < 3 * w["stderr"]["m"]
        assert camp[label]["params"]["m"] == m_true and camp[label]["n_samples"] == 160


def test_fit_groups_needs_samples(tmp_path):
    with pytest.raises(InputError, match="not a campaign store"):
        fit_groups(tmp_path)
    with pytest.raises(InputError, match="rejected"):
        run(config(params={"m": -1.0}), tmp_path / "st")
    with pytest.raises(InputError, match="no done samples"):
        fit_groups(tmp_path / "st")


def test_refuses_foreign_directory(tmp_path):
    (tmp_path / "st").mkdir()
    (tmp_path / "st" / "x.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty and holds no campaign"):
        run(config(), tmp_path / "st")


def test_one_driver_at_a_time(tmp_path):
    first = Store.for_run(tmp_path / "st", config(), "test.toml")
    with pytest.raises(InputError, match="another `campaign run` is writing this store"):
        run(config(), tmp_path / "st")
    first.close()
    assert run(config(), tmp_path / "st").done == 10


def test_report_is_one_self_contained_page(tmp_path):
    import base64
    import re

    cfg = config(sizes=[4, 8, 16], samples=12)
    run(cfg, tmp_path / "st")
    out = tmp_path / "report.html"
    subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "report",
                    str(tmp_path / "st"), "--out", str(out)], check=True, capture_output=True)
    page = out.read_text()
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    # nothing is fetched from elsewhere: every image is embedded, no external resource
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:)""", page)
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) >= 4  # scaling figure, strengths, curves, fields
    assert all(base64.b64decode(b)[:8] == b"\x89PNG\r\n\x1a\n" for b in images)
    assert "Finite-size scaling" in page and "Model comparison" in page
    assert page.count("<td>12</td>") >= 3  # done per size in the samples table


def test_every_command_has_help_and_bad_store_is_one_line(tmp_path, capsys):
    from click.testing import CliRunner

    from sizeeffect.cli import cli, main

    for cmd in ([], ["run"], ["status"], ["export"], ["fit"], ["report"]):
        res = CliRunner().invoke(cli, ["campaign", *cmd, "--help"])
        assert res.exit_code == 0 and "Usage:" in res.output
    for cmd in (["status"], ["fit"], ["export", "--csv", str(tmp_path / "x.csv")],
                ["report", "--out", str(tmp_path / "r.html")]):
        with pytest.raises(SystemExit) as info:
            main(["campaign", cmd[0], str(tmp_path), *cmd[1:]])
        assert info.value.code == 2
        assert capsys.readouterr().err == (f"error: {tmp_path}: not a campaign store "
                                           f"(no catalog.sqlite)\n")
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "r.html").exists()


def test_an_output_in_a_missing_directory_is_one_line_naming_the_flag(tmp_path, capsys):
    from sizeeffect.cli import main

    # checked before the store is read: the store here is not even a store
    missing = tmp_path / "no_such_dir"
    for cmd, flag, name in ((["export", "--csv"], "--csv", "x.csv"),
                            (["fit", "--json"], "--json", "f.json"),
                            (["fit", "--plot"], "--plot", "f.png"),
                            (["report", "--out"], "--out", "r.html")):
        with pytest.raises(SystemExit) as info:
            main(["campaign", cmd[0], str(tmp_path), cmd[1], str(missing / name)])
        assert info.value.code == 2
        assert capsys.readouterr().err == (f"error: option '{flag}': directory "
                                           f"'{missing}' does not exist\n")
    assert not missing.exists()


def test_curves_and_fields_can_be_left_out(tmp_path):
    run(config(store_curves=False, store_fields=False), tmp_path / "st", workers=1)
    assert not list((tmp_path / "st").rglob("*.parquet")) and not list((tmp_path / "st").rglob("*.h5"))
    assert len(export_frame(tmp_path / "st")) == 10


def test_a_crashing_sample_is_charged_alone(tmp_path):
    cfg = parse_config(dict(model="campaign_models:flaky", sizes=[4, 8], samples=6, seed=3,
                            params={"crash": "1", "sleep": 0.05}), "t.toml")
    summary = run(cfg, tmp_path / "st", workers=2)
    frame = export_frame(tmp_path / "st", include_failed=True).set_index(["size", "index"])
    crashed = frame[frame.status == "failed"]
    assert sorted(crashed.index) == [(4, 1), (8, 1)]
    assert (crashed.attempts == 2).all() and crashed.error.str.startswith("worker process died").all()
    assert (frame[frame.status == "done"].attempts == 1).all()  # neighbours were not charged
    assert summary.done == 10 and summary.failed == 2


def test_a_task_cancelled_with_a_broken_pool_is_lost_not_failed():
    # when one worker dies, the pool is discarded and its queued tasks may come back cancelled:
    # they never ran, so they must not be charged an attempt (they are rerun like the others)
    import concurrent.futures as cf

    from sizeeffect.campaign.executors import LocalExecutor

    fut = cf.Future()
    assert fut.cancel()
    outcome = LocalExecutor(workers=1).outcome(fut)
    assert outcome.lost and not outcome.ok and "cancelled" in outcome.error


class _PoolModel:
    """A deterministic stand-in for a process pool of ``capacity`` workers: every task in
    flight finishes at the next wait(); if one of them is a crasher (index in ``crash``), the
    pool dies and every task in flight comes back lost (as with a killed worker process)."""

    name = "model-pool"

    def __init__(self, crash, capacity=2):
        self.crash, self.capacity, self.log = set(crash), capacity, []
        self._flight, self._result, self._n = {}, {}, 0

    def submit(self, task):
        self._n += 1
        self._flight[self._n] = task
        return self._n

    def wait(self, futures):
        running = [f for f in futures if f in self._flight]
        died = any(self._flight[f].index in self.crash for f in running)
        self.log.append(sorted((self._flight[f].size, self._flight[f].index) for f in running))
        for f in running:
            task = self._flight.pop(f)
            self._result[f] = (Outcome(ok=False, error="worker process died", lost=True) if died
                               else Outcome(ok=True, scalars={"strength": float(task.index)}))
        return set(running)

    def outcome(self, fut):
        return self._result.pop(fut)

    def close(self, cancel=False):
        pass


def test_a_sample_rerun_alone_after_a_crash_runs_alone(tmp_path, monkeypatch):
    # sample 1 kills its worker whenever it runs; its neighbours must never be charged for it,
    # so a neighbour rerun alone must not share the pool with queued tasks (sample 1 among them)
    import sizeeffect.campaign.runner as runner

    pool = _PoolModel(crash={1}, capacity=2)
    monkeypatch.setattr(runner, "make_executor", lambda *args: pool)
    cfg = parse_config(dict(model="campaign_models:flaky", sizes=[4], samples=6, seed=3),
                       "t.toml")
    summary = run(cfg, tmp_path / "st", workers=2)
    frame = export_frame(tmp_path / "st", include_failed=True).set_index("index")
    assert list(frame[frame.status == "failed"].index) == [1]
    assert frame.loc[1, "attempts"] == 2
    assert (frame[frame.status == "done"].attempts == 1).all(), frame.attempts.to_dict()
    assert summary.done == 5 and summary.failed == 1
    # every run that held a suspect held only it
    batches_with_crasher = [b for b in pool.log if (4, 1) in b]
    assert [(4, 1)] in batches_with_crasher


def test_only_runs_the_chosen_sweep_group_and_a_full_run_does_the_rest(tmp_path):
    cfg = config(params={}, sweep={"m": [3.0, 5.0], "dim": [1, 2]})
    first = run(cfg, tmp_path / "st", only={"m": "5", "dim": "2"})
    assert first.done == 2 * 5
    assert set(export_frame(tmp_path / "st").group) == {"dim=2,m=5.0"}
    rest = run(cfg, tmp_path / "st")
    assert rest.done == 3 * 2 * 5
    run(cfg, tmp_path / "ref")  # the same campaign in one go: the selection changes nothing
    cols = ["group", "size", "index", "strength"]
    key = ["group", "size", "index"]
    got = export_frame(tmp_path / "st")[cols].sort_values(key).reset_index(drop=True)
    ref = export_frame(tmp_path / "ref")[cols].sort_values(key).reset_index(drop=True)
    pd.testing.assert_frame_equal(got, ref)


@pytest.mark.parametrize("only, words", [
    ({"disorder": "0.2"}, r"^only disorder=0.2: 'disorder' is not a \[sweep\] key of this "
                          r"campaign \(sweep keys: m\)$"),
    ({"m": "4"}, r"^only m=4: not one of the sweep values \[3.0, 5.0\]$"),
])
def test_only_refuses_what_is_not_in_the_sweep_before_anything_runs(tmp_path, only, words):
    with pytest.raises(InputError, match=words):
        run(config(params={}, sweep={"m": [3.0, 5.0]}), tmp_path / "st", only=only)
    assert not (tmp_path / "st").exists()


def test_only_without_equals_sign_is_one_error_line(tmp_path, capsys):
    from sizeeffect.cli import main

    (tmp_path / "c.toml").write_text(f'model = "{WL}"\nsizes = [4]\nsamples = 2\nseed = 1\n'
                                     '[sweep]\nm = [3.0, 5.0]\n')
    with pytest.raises(SystemExit) as info:
        main(["campaign", "run", str(tmp_path / "c.toml"), "--store", str(tmp_path / "st"),
              "--only", "m"])
    assert info.value.code == 2
    assert capsys.readouterr().err == ("error: --only m: expected KEY=VALUE, e.g. --only "
                                       "friction_angle=30\n")
    assert not (tmp_path / "st").exists()


def test_a_changed_model_default_is_refused_naming_it(tmp_path, monkeypatch):
    import campaign_models
    run(config(), tmp_path / "st")
    catalog = (tmp_path / "st" / "catalog.sqlite").read_bytes()
    # the model's default sigma0 changes 1.0 -> 2.0: the stored samples used 1.0
    monkeypatch.setattr(weakest_link, "__defaults__", (5.0, 2.0, 1, 0.0, 0.0))
    with pytest.raises(InputError, match="holds a different campaign") as info:
        run(config(), tmp_path / "st")
    assert "default sigma0 was 1 when its samples were made and is 2 now" in str(info.value)
    assert (tmp_path / "st" / "catalog.sqlite").read_bytes() == catalog
    # a campaign whose groups set sigma0 themselves is not affected by its default
    run(config(params={"m": 4.0, "sigma0": 1.0}), tmp_path / "explicit")
    run(config(params={"m": 4.0, "sigma0": 1.0}, samples=6), tmp_path / "explicit")
    # a store made before defaults were recorded is checked against the module's
    # LEGACY_DEFAULTS (the values of defaults changed since)
    monkeypatch.setattr(weakest_link, "__defaults__", (5.0, 1.0, 1, 0.0, 0.0))
    conn = sqlite3.connect(tmp_path / "st" / "catalog.sqlite")
    conn.execute("DELETE FROM meta WHERE key='model_defaults'")
    conn.commit()
    conn.close()
    run(config(samples=6), tmp_path / "st")  # no legacy change: continues
    monkeypatch.setattr(campaign_models, "LEGACY_DEFAULTS", {"sigma0": 0.5}, raising=False)
    conn = sqlite3.connect(tmp_path / "st" / "catalog.sqlite")
    conn.execute("DELETE FROM meta WHERE key='model_defaults'")
    conn.commit()
    conn.close()
    with pytest.raises(InputError, match="default sigma0 was 0.5"):
        run(config(samples=7), tmp_path / "st")


def test_a_sample_whose_worker_died_resumes_from_its_checkpoint(tmp_path):
    params = {"steps": 6, "crash_at": "1"}
    cfg = parse_config(dict(model="campaign_models:resumable", sizes=[4], samples=3, seed=5,
                            params=params), "t.toml")
    summary = run(cfg, tmp_path / "st", workers=2)
    frame = export_frame(tmp_path / "st").set_index("index")
    assert summary.done == 3 and summary.failed == 0
    # the crashed sample went on from the step its checkpoint held (a neighbour whose pool
    # broke with it may have gone on from its own)
    assert frame.loc[1, "resumed_from"] == 2
    assert frame.had_checkpoint.all()
    unbroken = parse_config(dict(model="campaign_models:resumable", sizes=[4], samples=3, seed=5,
                                 params={"steps": 6}), "t.toml")
    run(unbroken, tmp_path / "ref", workers=1)
    ref = export_frame(tmp_path / "ref").set_index("index")
    assert (frame.strength == ref.strength).all()  # to the bit
    # the resumed sample's recorded cost holds its saved part (2 steps: 200 s wall, 120 s CPU)
    with Store.open(tmp_path / "st") as store:
        cost = store.costs().set_index("index")
    resumed = frame.resumed_from > 0
    assert (cost.wall_s[resumed] >= 100 * frame.resumed_from[resumed]).all()
    assert (cost.cpu_s[resumed] >= 60 * frame.resumed_from[resumed]).all()
    assert (cost.wall_s[~resumed] < 100).all() and (cost.cpu_s[~resumed] < 60).all()
    # recorded samples leave no checkpoint behind; a status of the store says none is left
    assert not list((tmp_path / "st").glob("checkpoints/**/*.h5"))
    assert Store.open(tmp_path / "st").resumable() == 0
    left = tmp_path / "st" / "checkpoints" / "g" / "L0004" / "000007.h5"  # as a killed run
    left.parent.mkdir(parents=True)
    left.write_text("1 0.5")
    out = subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "status",
                          str(tmp_path / "st")], capture_output=True, text=True)
    assert "1 unfinished sample(s) saved part-way" in out.stdout
    # recording that sample from a run that kept no checkpoint (Dask, GPU) drops the file too
    left_by = Task(group="g", model="campaign_models:resumable", size=4, index=7, campaign_seed=5)
    with Store.open(tmp_path / "st") as store:
        assert store.checkpoint_path(left_by) == left
        store.drop_checkpoint(left_by)
        assert not left.exists() and store.resumable() == 0
        group = next(iter(store.groups()))
    # a done sample's file (a driver that died between recording and dropping it) is not
    # counted, and the next run removes it
    done_left = tmp_path / "st" / "checkpoints" / group / "L0004" / "000000.h5"
    done_left.parent.mkdir(parents=True, exist_ok=True)
    done_left.write_text("6 0.5")
    with Store.open(tmp_path / "st") as store:
        assert store.resumable() == 0
    assert run(cfg, tmp_path / "st").done == 0 and not done_left.exists()


def test_a_resumed_sample_whose_saved_part_kept_no_cpu_time_records_none(tmp_path):
    from sizeeffect.campaign.tasks import run_task

    ckpt = tmp_path / "s.ck"
    ckpt.write_text("4 1.5")  # as left by a run stopped after 4 of 6 steps
    task = Task(group="g", model="campaign_models:resumable", size=4, index=0, campaign_seed=5,
                params={"saved_cpu": False}, checkpoint=str(ckpt))
    out = run_task(task)
    assert out.ok and out.scalars["resumed_from"] == 4
    assert out.wall_s >= 400.0 and out.cpu_s is None  # the store then costs it by wall time
    ckpt.write_text("4 1.5")
    out = run_task(Task(group="g", model="campaign_models:resumable", size=4, index=0,
                        campaign_seed=5, checkpoint=str(ckpt)))
    assert 400.0 <= out.wall_s < 401.0 and 240.0 <= out.cpu_s < 241.0


def test_checkpoint_is_not_a_campaign_parameter(tmp_path):
    cfg = parse_config(dict(model="campaign_models:resumable", sizes=[4], samples=1, seed=5,
                            params={"checkpoint": "elsewhere.h5"}), "t.toml")
    with pytest.raises(InputError, match="checkpoint"):
        run(cfg, tmp_path / "st")


def test_a_model_without_a_checkpoint_argument_is_not_given_one(tmp_path):
    from sizeeffect.campaign.models import load_model

    assert load_model("campaign_models:resumable").checkpoints
    assert not load_model(WL).checkpoints
    assert "checkpoint" not in load_model("campaign_models:resumable").defaults
    run(config(), tmp_path / "st")  # weakest_link would refuse an unknown keyword
    assert len(export_frame(tmp_path / "st")) == 10

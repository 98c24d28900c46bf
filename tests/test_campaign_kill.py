"""Crash safety: the driver killed with SIGKILL at random moments, Ctrl-C, status during a run.

The SIGKILL test runs the real lattice damage model at small L: after each kill the
store must be readable, hold no duplicate, no lost and no wrong sample, no worker may
outlive the driver, and the resumed campaign must equal an unbroken run.
"""

import os
import signal
import sqlite3
import time

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from campaign_procs import alive, cli, descendants, done_count, start_run, wait_until
from campaign_models import weakest_link
from sizeeffect.campaign.config import load_config
from sizeeffect.cli import cli as cli_main
from sizeeffect.campaign.report import export_frame
from sizeeffect.campaign.runner import run_campaign
from sizeeffect.campaign.store import Store
from sizeeffect.campaign.tasks import sample_seed

DAMAGE = """
model = "damage"
sizes = [8, 12, 16]
samples = 20
seed = 424242
"""

KEY = ["size", "index"]
SAME = ["seed", "strength"]


def check_store(store, ref: pd.DataFrame):
    """Readable, no duplicate, nothing failed, every done sample equal to the reference."""
    conn = sqlite3.connect(store / "catalog.sqlite")
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
    frame = export_frame(store, include_failed=True)
    assert not frame.duplicated(KEY).any()
    assert (frame.status == "done").all(), frame[frame.status != "done"].error.tolist()
    assert (frame.attempts == 1).all()
    merged = frame.merge(ref, on=KEY, suffixes=("", "_ref"), how="left", validate="1:1")
    for col in SAME:
        assert (merged[col] == merged[col + "_ref"]).all(), col
    st = Store.open(store)
    for row in frame.itertuples():
        assert st.curves(row.params_hash, row.size, row.index) is not None
    st.close()
    return len(frame)


@pytest.fixture(scope="module")
def damage_reference(tmp_path_factory):
    path = tmp_path_factory.mktemp("ref")
    toml = path / "damage.toml"
    toml.write_text(DAMAGE)
    run_campaign(load_config(toml), path / "store", workers=2, progress=False)
    return toml, path / "store"


def test_sigkill_at_random_moments_then_resume_equals_unbroken_run(tmp_path, damage_reference):
    toml, ref_store = damage_reference
    ref = export_frame(ref_store)
    assert len(ref) == 60
    store = tmp_path / "store"
    rng = np.random.default_rng(np.random.SeedSequence(20140414))  # the kill moments
    kills, counts, status_seen = 0, [], False
    while kills < 6:
        before = done_count(store)
        proc = start_run(toml, store, "--workers", "2")
        if kills % 2 == 0:  # after some progress, at a random moment
            wait_until(lambda: done_count(store) > before or proc.poll() is not None, 120)
            time.sleep(rng.uniform(0.0, 0.4))
        else:  # at a random moment from the start (start-up, first tasks...), before 4 more
            end = time.monotonic() + rng.uniform(0.2, 3.0)
            wait_until(lambda: time.monotonic() > end or done_count(store) >= before + 4, 60)
        if not status_seen and proc.poll() is None and done_count(store) > 0:
            res = CliRunner().invoke(cli_main, ["campaign", "status", str(store)])
            assert res.exit_code == 0 and "running now" in res.output, res.output
            status_seen = True
        assert proc.poll() is None, "the campaign ended before it was killed: make it longer"
        family = descendants(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        kills += 1
        assert wait_until(lambda: not any(alive(p) for p in family), 15), "workers outlived the driver"
        counts.append(check_store(store, ref) if (store / "catalog.sqlite").exists() else 0)
    print(f"{kills} SIGKILLs; samples in the store after each: {counts} of {len(ref)}")
    assert status_seen
    assert counts[-1] < len(ref) and counts == sorted(counts) and counts[-1] > 0
    assert "stopped abruptly" in cli("campaign", "status", store).stdout
    proc = start_run(toml, store, "--workers", "2")
    assert proc.wait(timeout=600) == 0, proc.stderr.read()
    assert check_store(store, ref) == len(ref)
    final = export_frame(store)
    scalars = [c for c in ref.columns if c not in ("wall_s", "worker", "params_hash", "group")]
    pd.testing.assert_frame_equal(final[scalars], ref[scalars])
    a, b = Store.open(store), Store.open(ref_store)
    h = ref.params_hash.iloc[0]
    for size in (8, 16):
        pd.testing.assert_frame_equal(a.curves(h, size, 3), b.curves(h, size, 3))
        fa, fb = a.fields(h, size, 3), b.fields(h, size, 3)
        assert fa.keys() == fb.keys() and all(np.array_equal(fa[k], fb[k]) for k in fa)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_cleanly_and_keeps_what_is_done(tmp_path, sig):
    toml = tmp_path / "wl.toml"
    toml.write_text('model = "campaign_models:weakest_link"\nsizes = [4, 8]\nsamples = 12\n'
                    'seed = 5\n[params]\nsleep = 0.25\n')
    store = tmp_path / "store"
    # started with SIGINT ignored, as a non-interactive shell starts a background job
    # (`campaign run ... &`): the signal must stop it all the same
    proc = start_run(toml, store, "--workers", "2", ignore_sigint=True)
    assert wait_until(lambda: done_count(store) >= 3, 60)
    family = descendants(proc.pid)
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == 130
    err = proc.stderr.read()
    assert "interrupted:" in err and "run again to resume" in err and "Traceback" not in err
    assert wait_until(lambda: not any(alive(p) for p in family), 15)
    st = Store.open(store)
    assert st.runs()[-1]["outcome"] == "interrupted"
    kept = len(st.samples())
    st.close()
    assert 3 <= kept < 24
    assert start_run(toml, store, "--workers", "2").wait(timeout=120) == 0
    frame = export_frame(store)
    assert len(frame) == 24 and not frame.duplicated(KEY).any()
    for row in frame.itertuples():
        assert row.strength == weakest_link(row.size, sample_seed(5, row.size, row.index)).strength

"""validation/reproduction.py: a store that adds larger sizes to a section's groups (issue 16's
L = 512) joins them by params hash, keeps complete indices, and enters only the size ranges
that reach it."""

import importlib.util
import re
from pathlib import Path

import pandas as pd
import pytest

from sizeeffect.campaign.config import parse_config
from sizeeffect.campaign.report import export_frame
from sizeeffect.campaign.runner import run_campaign
from sizeeffect.errors import InputError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def repro(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("reproduction",
                                                  ROOT / "validation" / "reproduction.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "RESULTS", tmp_path)
    monkeypatch.setattr(mod, "DATA", tmp_path)
    monkeypatch.setattr(mod, "EXTENSIONS", {"wl": ("wl_big",)})
    monkeypatch.setattr(mod, "DRIFT_RANGES", ((4, 32), (8, 64), (4, 64), (16, 64)))
    return mod


def campaign(path, sizes, samples, m):
    cfg = parse_config(dict(model="campaign_models:weakest_link", sizes=sizes, samples=samples,
                            seed=3, params={"dim": 1}, sweep={"m": m}), "t.toml")
    run_campaign(cfg, path, workers=1, progress=False)


def test_complete_indices_stop_at_the_first_gap_of_any_size(repro):
    frame = pd.DataFrame({"params_hash": "g", "size": [4, 4, 4, 8, 8, 8],
                          "index": [0, 1, 2, 0, 1, 3]})
    kept = repro.complete_indices(frame, {4: 3, 8: 3})
    assert sorted(kept["index"].unique()) == [0, 1]  # index 2 is missing at L = 8
    assert repro.complete_indices(frame[frame["index"] != 1], {4: 3, 8: 3}).empty  # k = 1 < 2


def test_extension_samples_join_their_groups_and_only_the_ranges_that_reach_them(repro, tmp_path):
    campaign(tmp_path / "wl_fss.store", [4, 8, 16, 32], 30, [3.0, 6.0])
    campaign(tmp_path / "wl_big.store", [64], 12, [6.0])
    frame = export_frame(tmp_path / "wl_fss.store")
    extra = repro.extension_frame("wl", frame)
    assert len(extra) == 12 and set(extra.group) == {"m=6.0"}  # the main store's label
    assert (extra["size"] == 64).all()
    with repro.Store.open(tmp_path / "wl_fss.store") as st:
        groups = st.groups()
    fits = repro.fit_frame(frame, groups, "wl", "depinning", "mle", 20, 0)  # a band to test
    drift, checks = repro.drift_rows("wl", frame, extra, fits, bootstrap=0)
    # a range is fitted where a group has both its ends and 4 sizes: (16, 64) has 3 sizes, and
    # m = 3.0 stops at 32; only the ranges reaching 64 hold its 12 samples
    assert [r[:3] for r in drift] == [["m=3.0", "4-32", "30-30"], ["m=6.0", "4-32", "30-30"],
                                      ["m=6.0", "8-64", "12-30"], ["m=6.0", "4-64", "12-30"]]
    (row,) = checks
    assert row[:3] == ["m=6.0", "64", 12]
    assert re.fullmatch(r"[+-]\d+\.\d", row[5]) and re.fullmatch(r"[+-]\d+\.\d", row[8])
    no_band = repro.fit_frame(frame, groups, "wl", "depinning", "mle", 0, 0)
    assert repro.drift_rows("wl", frame, extra, no_band, 0)[1][0][5] == "— (no bootstrap band)"
    few = extra[extra["index"] < 3]  # 3 samples: no z at all
    assert repro.drift_rows("wl", frame, few, fits, 0)[1][0][5] == "— (n < 5)"
    assert (tmp_path / "repro_wl_drift.json").exists()


def test_an_extension_with_a_group_the_section_lacks_is_refused(repro, tmp_path):
    campaign(tmp_path / "wl_fss.store", [4, 8], 3, [3.0, 6.0])
    campaign(tmp_path / "wl_big.store", [64], 3, [9.0])
    with pytest.raises(InputError, match="are not groups of"):
        repro.extension_frame("wl", export_frame(tmp_path / "wl_fss.store"))

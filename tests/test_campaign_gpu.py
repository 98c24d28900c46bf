"""`campaign run --gpu`: the GPU executor batches the pending samples of a size (a small
batched test model, then a tiny DEM campaign against the CPU in numba-cuda's simulator)."""

import os

os.environ["NUMBA_ENABLE_CUDASIM"] = "1"

import numba  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

numba.config.reload_config()
pytest.importorskip("numba.cuda", reason="numba-cuda is not installed (pip install '.[gpu]')")

from campaign_models import weakest_link  # noqa: E402
from sizeeffect.campaign.config import parse_config  # noqa: E402
from sizeeffect.campaign.report import export_frame  # noqa: E402
from sizeeffect.campaign.runner import run_campaign  # noqa: E402
from sizeeffect.campaign.store import Store  # noqa: E402
from sizeeffect.cli import main  # noqa: E402
from sizeeffect.errors import InputError  # noqa: E402

BATCHED = "campaign_models:batched"


def _config(model=BATCHED, **over):
    base = dict(model=model, sizes=[4, 8], samples=3, seed=11, params={"m": 4.0})
    base.update(over)
    return parse_config(base, "test.toml")


def test_gpu_batches_per_size_with_seeds_failures_retries_and_resume(tmp_path):
    log = tmp_path / "batches.txt"
    params = {"m": 4.0, "batch_log": str(log), "fail": "1"}
    summary = run_campaign(_config(params=params), tmp_path / "st", gpu=True, workers=2,
                           progress=False)
    assert summary.executor == "gpu (preparing on local:2)"
    assert summary.done == 4 and summary.failed == 2
    # one batch per size with every pending sample, then the retry of the failed one
    assert log.read_text().splitlines() == ["8: 0,1,2", "4: 0,1,2", "8: 1", "4: 1"]
    frame = export_frame(tmp_path / "st", include_failed=True)
    for row in frame.itertuples():
        if row.index == 1:
            assert row.status == "failed" and "deliberate failure of sample 1" in row.error
            continue
        direct = weakest_link(row.size, np.random.SeedSequence([11, row.size, row.index]),
                              m=4.0)
        assert row.strength == direct.strength and row.seed == f"[11, {row.size}, {row.index}]"
    # resume with one more sample per size: only the new ones run (failed ones used up
    # their attempts)
    log.unlink()
    summary = run_campaign(_config(params=params, samples=4), tmp_path / "st", gpu=True,
                           progress=False)
    assert summary.done == 2 and log.read_text().splitlines() == ["8: 3", "4: 3"]
    with Store.open(tmp_path / "st") as store:
        assert int(store.counts().done.sum()) == 6


def _one_line(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    err = capsys.readouterr().err.strip()
    assert exc.value.code != 0 and "\n" not in err and "Traceback" not in err
    return err


def test_gpu_errors_are_one_line_naming_gpu(tmp_path, capsys, monkeypatch):
    toml = tmp_path / "c.toml"
    toml.write_text('model = "damage"\nsizes = [8]\nsamples = 1\nseed = 1\n')
    err = _one_line(["campaign", "run", toml, "--store", tmp_path / "a", "--gpu"], capsys)
    assert err.startswith("error: --gpu: model 'damage' has no GPU batch")
    with pytest.raises(InputError, match="gpu excludes scheduler"):
        run_campaign(_config(), tmp_path / "b", gpu=True, scheduler="tcp://127.0.0.1:1",
                     progress=False)
    from numba import cuda
    monkeypatch.setattr(cuda, "is_available", lambda: False)
    toml.write_text(f'model = "{BATCHED}"\nsizes = [4]\nsamples = 1\nseed = 1\n')
    err = _one_line(["campaign", "run", toml, "--store", tmp_path / "c", "--gpu"], capsys)
    assert err.startswith("error: --gpu: backend 'cuda': no CUDA device found")
    assert not (tmp_path / "c").exists()            # refused before the store is made


def test_a_tiny_dem_campaign_on_the_gpu_stores_the_cpu_strengths(tmp_path):
    """2 sizes x 2 HC samples, short tests (one row of 20 steps): the strengths stored by
    --gpu (tests batched per size in the simulator) equal those of a CPU run of the same
    campaign to 1e-9 sigma3, with the same seeds, strains at the peak and steps."""
    cfg = dict(model="dem", sizes=[6, 7], samples=2, seed=5,
               params={"protocol": "HC", "inertial_number": 0.05, "max_strain": 0.0007,
                       "record_strain": 1e-3})
    cpu = run_campaign(parse_config(cfg, "dem.toml"), tmp_path / "cpu", workers=1,
                       progress=False)
    dev = run_campaign(parse_config(cfg, "dem.toml"), tmp_path / "gpu", gpu=True, workers=2,
                       progress=False)
    assert cpu.done == dev.done == 4 and dev.executor.startswith("gpu")
    key = ["size", "index"]
    a = export_frame(tmp_path / "cpu").sort_values(key).reset_index(drop=True)
    b = export_frame(tmp_path / "gpu").sort_values(key).reset_index(drop=True)
    assert list(a.seed) == list(b.seed) == ["[5, 6, 0]", "[5, 6, 1]", "[5, 7, 0]", "[5, 7, 1]"]
    assert (a.strength > 0.5).all()
    assert np.abs(b.strength - a.strength).max() <= 1e-9
    for col in ("strain_at_peak", "steps", "phi_ini", "stop_reason", "n_grains"):
        assert list(a[col]) == list(b[col]), col

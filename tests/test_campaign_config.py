"""Campaign files: validation with one-line errors naming the file and the key."""

import subprocess
import sys

import pytest

from sizeeffect.campaign.config import load_config, params_hash, parse_config
from sizeeffect.errors import InputError

GOOD = """
model = "damage"
sizes = [32, 8, 16]
samples = 4
seed = 2014
[params]
friction_angle = 30
disorder = 0.5
"""


def write(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_good_file_parses(tmp_path):
    cfg = load_config(write(tmp_path, GOOD))
    assert cfg.sizes == [8, 16, 32]
    assert cfg.samples_per_size() == {8: 4, 16: 4, 32: 4}
    assert cfg.groups() == [{"friction_angle": 30, "disorder": 0.5}]
    assert cfg.max_attempts == 2


def test_samples_table_and_sweep(tmp_path):
    text = GOOD.replace("samples = 4", "samples = {8 = 40, 16 = 20, 32 = 10}")
    text += '[sweep]\nprotocol = ["HC", "LC1"]\n'
    cfg = load_config(write(tmp_path, text))
    assert cfg.samples_per_size() == {8: 40, 16: 20, 32: 10}
    assert [g["protocol"] for g in cfg.groups()] == ["HC", "LC1"]
    assert all(g["disorder"] == 0.5 for g in cfg.groups())


@pytest.mark.parametrize("change, key, words", [
    (("seed = 2014", "seed = 2014\ncolour = 1"), "colour", "unknown key"),
    (("samples = 4", "samples = 'many'"), "samples", "valid integer"),
    (("samples = 4", "samples = 0"), "samples", "positive"),
    (("sizes = [32, 8, 16]", "sizes = [32, -8]"), "sizes", "positive"),
    (("sizes = [32, 8, 16]", "sizes = [8, 8]"), "sizes", "distinct"),
    (("sizes = [32, 8, 16]", "sizes = []"), "sizes", "at least 1"),
    (("seed = 2014", "seed = 1.5"), "seed", "valid integer"),
    (("seed = 2014", "seed = -1"), "seed", "greater than or equal"),
    (("seed = 2014\n", ""), "seed", "missing"),
    (("samples = 4", "samples = {8 = 1, 16 = 2}"), "samples", "no count for sizes [32]"),
    (("samples = 4", "samples = {8 = 1, 16 = 2, 32 = 0}"), "samples.32", "positive"),
    (("samples = 4", "samples = {8 = 1, 16 = 2, 32 = 1, 64 = 1}"), "samples.64", "not in sizes"),
    (("disorder = 0.5", "disorder = [0.5]"), "params.disorder", "number, a string or a boolean"),
    (("max_attempts", "max_attempts"), None, None),
])
def test_bad_files_name_file_and_key(tmp_path, change, key, words):
    if key is None:  # max_attempts = 0 appended below
        text = GOOD.replace("seed = 2014", "seed = 2014\nmax_attempts = 0")
        key, words = "max_attempts", "greater than or equal to 1"
    else:
        text = GOOD.replace(*change)
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_config(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: key '{key}': "), msg
    assert words in msg, msg


def test_sweep_errors(tmp_path):
    for sweep, words in [('protocol = []', "empty"), ('protocol = ["HC", "HC"]', "repeats"),
                         ('confinement = [1, 1.0]', "repeats"),  # one group
                         ('disorder = [0.1, 0.2]', r"also in \[params\]")]:
        with pytest.raises(InputError, match=words):
            load_config(write(tmp_path, GOOD + "[sweep]\n" + sweep + "\n"))


def test_unreadable_and_invalid_toml(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        load_config(tmp_path / "missing.toml")
    with pytest.raises(InputError, match="not valid TOML"):
        load_config(write(tmp_path, "model = \n"))


def test_params_hash_is_canonical():
    a = params_hash("damage", {"disorder": 0.5, "friction_angle": 30})
    assert a == params_hash("damage", {"friction_angle": 30.0, "disorder": 0.5})
    assert a != params_hash("damage", {"friction_angle": 31, "disorder": 0.5})
    assert a != params_hash("plasticity", {"friction_angle": 30, "disorder": 0.5})
    assert len(a) == 16


def test_cli_prints_one_line_and_exits_2(tmp_path):
    path = write(tmp_path, GOOD.replace("seed = 2014", "seed = 2014\ncolour = 1"))
    proc = subprocess.run([sys.executable, "-m", "sizeeffect.cli", "campaign", "run", str(path),
                           "--store", str(tmp_path / "st")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: {path}: key 'colour': unknown key"
    assert not (tmp_path / "st").exists()


def test_parse_config_source_name():
    with pytest.raises(InputError, match=r"^x.toml: key 'model': "):
        parse_config({"model": 3, "sizes": [4], "samples": 1, "seed": 0}, "x.toml")

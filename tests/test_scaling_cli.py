"""``sizeeffect fit`` and ``sizeeffect predict`` as a user runs them."""

import json
import subprocess
import sys

import numpy as np
import pytest

from sizeeffect.cli import main
from sizeeffect.scaling.synthetic import TABLE_S1, draw, table_s1_specimens


def run(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


@pytest.fixture(scope="module")
def s1_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "s1.csv"
    table_s1_specimens(seed=3, n_per_size=40, n_largest=20).to_csv(path, index=False)
    return path


def test_fit_json_schema_groups_and_prediction(s1_csv, tmp_path, capsys):
    out_json = tmp_path / "fit.json"
    code, out, err = run(["fit", str(s1_csv), "--group-col", "protocol", "--law", "depinning,weibull",
                          "--bootstrap", "30", "--seed", "1", "--json", str(out_json), "--predict", "1000"], capsys)
    assert code == 0, err
    obj = json.loads(out_json.read_text())
    assert obj["group_col"] == "protocol" and set(obj["groups"]) == {"HC", "LC1", "LC2"}
    hc = obj["groups"]["HC"]
    assert hc["n_samples"] == 9 * 40 + 20 and hc["sizes"][0] == 10 and hc["sizes"][-1] == 212
    dep = hc["laws"]["depinning"]
    assert set(dep["params"]) == {"sigma_inf", "A", "B", "nu", "L_A", "L_B"}
    for key in ("stderr", "ci95", "loglik", "aic", "bic", "n_params"):
        assert key in dep
    assert dep["n_params"] == 4 and len(dep["ci95"]["nu"]) == 2
    assert dep["aic"] == pytest.approx(2 * 4 - 2 * dep["loglik"])
    assert set(hc["laws"]["weibull"]["params"]) == {"m", "sigma0"}
    assert set(hc["laws"]["weibull"]["fixed"]) == {"L0", "d"}
    assert hc["preferred"] == "depinning"
    # the design value: finite under depinning, well below under weakest link
    pred = hc["prediction"]
    assert pred["sizes"] == [1000.0]
    q_dep, q_wb = pred["laws"]["depinning"]["q05"][0], pred["laws"]["weibull"]["q05"][0]
    assert q_dep == pytest.approx(TABLE_S1["HC"]["sigma_inf"], rel=0.05)
    assert q_wb < 0.8 * q_dep
    lo, hi = pred["laws"]["depinning"]["q05_ci95"][0]
    assert lo < q_dep < hi
    assert "HC" in out and "nu_FS" in out


def test_predict_from_saved_fit_matches_fit_predict(s1_csv, tmp_path, capsys):
    fit_json = tmp_path / "fit.json"
    code, _, err = run(["fit", str(s1_csv), "--group-col", "protocol", "--law", "depinning",
                        "--bootstrap", "20", "--json", str(fit_json), "--predict", "500"], capsys)
    assert code == 0, err
    pred_json, png = tmp_path / "pred.json", tmp_path / "pred.png"
    code, out, err = run(["predict", str(fit_json), "--size", "500", "2000", "--json", str(pred_json),
                          "--plot", str(png)], capsys)
    assert code == 0, err
    pred = json.loads(pred_json.read_text())["groups"]["LC1"]
    saved = json.loads(fit_json.read_text())["groups"]["LC1"]["prediction"]
    assert pred["sizes"] == [500.0, 2000.0]
    assert pred["laws"]["depinning"]["q05"][0] == pytest.approx(saved["laws"]["depinning"]["q05"][0])
    assert set(pred["laws"]["depinning"]) >= {"mean", "std", "q05", "q01", "q05_ci95"}
    assert png.stat().st_size > 10_000
    assert "design values" in out


@pytest.mark.parametrize("fmt,marker", [("csv", "group,n,sizes"), ("markdown", "| group |"),
                                        ("latex", "\\begin{tabular}"), ("text", "-----")])
def test_table_formats(s1_csv, capsys, fmt, marker):
    code, out, err = run(["fit", str(s1_csv), "--group-col", "protocol", "--law", "depinning",
                          "--table", fmt], capsys)
    assert code == 0, err
    assert marker in out


def test_plot_is_written(s1_csv, tmp_path, capsys):
    png = tmp_path / "fit.png"
    code, _, err = run(["fit", str(s1_csv), "--group-col", "protocol", "--plot", str(png)], capsys)
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_parquet_and_aggregated_input(tmp_path, capsys):
    df = draw("depinning", TABLE_S1["HC"], [10, 20, 40, 80, 160], 30, seed=4)
    pq = tmp_path / "d.parquet"
    df.to_parquet(pq)
    code, out_pq, err = run(["fit", str(pq), "--law", "depinning", "--table", "csv"], capsys)
    assert code == 0, err
    g = df.groupby("size")["strength"]
    agg = tmp_path / "agg.csv"
    g.agg(mean="mean", std="std", n="size").reset_index().to_csv(agg, index=False)
    code, out_agg, err = run(["fit", str(agg), "--law", "depinning", "--table", "csv"], capsys)
    assert code == 0, err
    nu = lambda text: float(text.splitlines()[1].split(",")[3])
    assert nu(out_agg) == pytest.approx(nu(out_pq), rel=1e-3)


BAD = {
    "missing_column": ("size,stress\n10,1\n", ["--law", "weibull"], "no column 'strength'"),
    "non_numeric": ("size,strength\n10,1\n10,1.1\n20,x\n20,1\n", [], "row 4: column 'strength' is not a finite number: 'x'"),
    "nan": ("size,strength\n10,1\n10,\n", [], "row 3: column 'strength' is empty"),
    "inf": ("size,strength\n10,1\n10,inf\n", [], "row 3: column 'strength' is not a finite number"),
    "size_zero": ("size,strength\n0,1\n10,1\n", [], "row 2: size = 0 must be > 0"),
    "strength_negative_weibull": ("size,strength\n10,1\n10,-1\n20,1\n20,0.9\n", ["--law", "weibull"], "needs strength > 0"),
    "too_few_sizes": ("size,strength\n10,1\n10,1.1\n20,1\n20,0.9\n", ["--law", "depinning"], "needs at least 4 distinct sizes"),
    "one_specimen": ("size,strength\n10,1\n20,1\n20,0.9\n40,1\n40,.8\n80,1\n80,.7\n", ["--law", "depinning"], "at least 2 per size"),
    "empty": ("", [], "empty file"),
    "header_only": ("size,strength\n", [], "no data rows"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_clear_line(case, tmp_path, capsys):
    text, extra, message = BAD[case]
    path = tmp_path / "bad.csv"
    path.write_text(text)
    out_json = tmp_path / "out.json"
    code, out, err = run(["fit", str(path), *extra, "--json", str(out_json)], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err, err
    assert not out_json.exists()  # nothing written half-way


def test_missing_and_unreadable_files(tmp_path, capsys):
    code, _, err = run(["fit", str(tmp_path / "nope.csv")], capsys)
    assert code == 2 and "no such file" in err
    bad = tmp_path / "x.parquet"
    bad.write_bytes(b"\x00\x01not parquet")
    code, _, err = run(["fit", str(bad)], capsys)
    assert code == 2 and "unreadable table" in err and err.count("\n") == 1


def test_console_script_prints_no_traceback(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("size,strength\n10,1\n")
    proc = subprocess.run([sys.executable, "-m", "sizeeffect.cli", "fit", str(path), "--size-col", "L"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "no column 'L'" in proc.stderr
    version = subprocess.run([sys.executable, "-m", "sizeeffect.cli", "--version"], capture_output=True, text=True)
    assert version.returncode == 0 and "sizeeffect" in version.stdout


def test_predict_bad_input(tmp_path, capsys):
    code, _, err = run(["predict", str(tmp_path / "none.json"), "--size", "10"], capsys)
    assert code == 2 and "no such file" in err
    f = tmp_path / "f.json"
    f.write_text("{not json")
    code, _, err = run(["predict", str(f), "--size", "10"], capsys)
    assert code == 2 and "not a readable JSON" in err
    f.write_text(json.dumps({"laws": {"depinning": {"params": {"sigma_inf": 1.0}}}}))
    code, _, err = run(["predict", str(f), "--size", "-3"], capsys)
    assert code == 2 and "> 0" in err


def test_output_helpers_refuse_bad_paths_and_never_leave_half_files(tmp_path):
    from sizeeffect.errors import InputError
    from sizeeffect.outputs import atomic_write, jsonable, output_path

    with pytest.raises(InputError, match="does not exist"):
        output_path(tmp_path / "no" / "x.json", "--json")
    with pytest.raises(InputError, match="expected a .png"):
        output_path(tmp_path / "x.jpg", "--plot", ".png")
    target = tmp_path / "x.txt"
    target.write_text("old")

    def failing(tmp):
        open(tmp, "w").write("half")
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        atomic_write(target, failing)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["x.txt"]
    assert jsonable({"a": np.float64("nan"), "b": [np.int64(3), np.inf]}) == {"a": None, "b": [3, None]}


def test_an_output_file_gets_the_mode_of_a_new_file(tmp_path):
    """The temporary file of an atomic write is 0600; the file written gets the mode any new
    file gets under the process's umask (0644 under the usual 022)."""
    import stat

    from sizeeffect.outputs import write_text

    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    write_text(tmp_path / "out.txt", "x")
    mode = stat.S_IMODE((tmp_path / "out.txt").stat().st_mode)
    assert mode == stat.S_IMODE(plain.stat().st_mode)


def test_exit_status_of_a_command_reaches_the_shell(monkeypatch, capsys):
    """A command ending in click's Exit(n) makes the process exit n (not 0)."""
    import click

    from sizeeffect import cli as top

    @click.command()
    def failing():
        raise click.exceptions.Exit(3)

    monkeypatch.setattr(top.cli, "get_command", lambda ctx, name: failing if name == "failing-probe" else None)
    code, _, _ = run(["failing-probe"], capsys)
    assert code == 3


def test_size_axes_are_labelled_at_the_measured_sizes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sizeeffect.scaling.plots import _size_axis

    fig, (a, b) = plt.subplots(1, 2)
    for ax, sizes in ((a, [16, 32, 64, 128, 256]), (b, np.arange(10, 31))):
        ax.plot(sizes, np.ones(len(sizes)))
        _size_axis(ax, sizes)
    fig.canvas.draw()
    labels = [t.get_text() for t in a.get_xticklabels()]
    assert labels == ["16", "32", "64", "128", "256"]
    assert not any(t.get_text() for t in a.get_xticklabels(minor=True))
    many = [t.get_text() for t in b.get_xticklabels()]
    assert len(many) <= 8 and many[0] == "10"
    plt.close(fig)

"""Joint depinning fit with a shared nu_FS across groups (disorders), and the exponents of
L_A, L_B against the disorder, on synthetic data of known L_{A,B} = c (disorder)^nu."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from sizeeffect.errors import InputError
from sizeeffect.scaling import SizeData, fit_law, fit_shared_nu
from sizeeffect.scaling.laws import make_law
from sizeeffect.scaling.synthetic import draw

NU = 1.5
DISORDERS = (0.1, 0.2, 0.35, 0.5, 1.0, 2.0)


def _frame(n=200):
    rows = []
    for i, d in enumerate(DISORDERS):
        la, lb = 2.0 * d**NU, 0.5 * d**NU
        p = {"sigma_inf": 1.0, "A": la ** (1 / NU), "B": lb ** (1 / NU), "nu": NU}
        rows.append(draw("depinning", p, [16, 32, 64, 128], n, [7, i]).assign(disorder=d))
    return pd.concat(rows, ignore_index=True)


def _groups(df):
    return {str(d): SizeData.from_frame(g[["size", "strength"]]) for d, g in df.groupby("disorder")}


def test_three_sizes_per_group_are_enough():
    """Each group fits 3 own parameters; with nu shared, 3 sizes per group identify all."""
    r = fit_shared_nu(_groups(_frame(100).query("size < 128")))
    assert r.nu_ci95[0] < NU < r.nu_ci95[1]


def test_shared_nu_and_disorder_exponents_recover_the_truth():
    groups = _groups(_frame())
    r = fit_shared_nu(groups, {k: float(k) for k in groups}, bootstrap=20, seed=1)
    assert r.nu_ci95[0] < NU < r.nu_ci95[1] and r.nu_ci95[1] - r.nu_ci95[0] < 0.2
    for name in ("L_A", "L_B"):
        value, (lo, hi) = r.exponents[name]
        assert lo < NU < hi and abs(value - NU) < 0.1
    # sigma_inf = 1 and B = L_B^(1/nu) = 0.5^(1/nu) disorder: B/sigma_inf ~ disorder^1 (each B
    # is known to ~2.5 % here, so the slope to ~0.02; its 20-replicate interval is ~0.04 wide)
    value, (lo, hi) = r.exponents["B/sigma_inf"]
    assert abs(value - 1.0) < 0.05 and lo < value < hi and hi - lo < 0.1
    for k, p in r.groups.items():
        assert p["B/sigma_inf"] == pytest.approx(p["B"] / p["sigma_inf"], rel=1e-12)
    for k, p in r.groups.items():
        assert p["sigma_inf"] == pytest.approx(1.0, abs=0.01)
        assert p["L_A"] == pytest.approx(2.0 * float(k) ** NU, rel=0.25)
    assert r.n_params == 3 * len(DISORDERS) + 1


def test_shared_fit_is_the_nested_optimum():
    """At the shared nu each group's (sigma_inf, A, B) is its likelihood maximum (any nudge
    lowers it), and the shared fit, nested in the free per-group fits, is no more likely."""
    groups = _groups(_frame(60))
    r = fit_shared_nu(groups)
    law = make_law("depinning")
    total = 0.0
    for k, g in groups.items():
        x = np.array([r.groups[k][n] for n in ("sigma_inf", "A", "B")] + [r.nu])
        best = law.loglik(x, g)
        total += best
        for i in range(3):
            for h in (-1e-3, 1e-3):
                y = x.copy()
                y[i] *= 1 + h
                assert law.loglik(y, g) < best
    assert total == pytest.approx(r.loglik, rel=1e-10)
    assert r.loglik <= sum(fit_law("depinning", d).loglik for d in groups.values()) + 1e-6


def test_errors_name_the_parameter():
    groups = _groups(_frame(20))
    with pytest.raises(InputError, match="groups"):
        fit_shared_nu({"0.1": groups["0.1"]})
    small = _groups(_frame(20).query("size < 40"))  # two sizes per group: nu not identified
    with pytest.raises(InputError, match="3 distinct sizes"):
        fit_shared_nu(small)
    with pytest.raises(InputError, match="disorder"):
        fit_shared_nu(groups, {k: -1.0 for k in groups})


def test_cli_shared_nu(tmp_path, capsys):
    from sizeeffect.cli import main

    csv, out = tmp_path / "d.csv", tmp_path / "j.json"
    _frame(60).to_csv(csv, index=False)
    with pytest.raises(SystemExit) as e:
        main(["fit", str(csv), "--group-col", "disorder", "--shared-nu", "--json", str(out)])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert "shared nu_FS" in text and "exponent of L_A" in text
    obj = json.loads(out.read_text())["shared_nu"]
    assert set(obj["groups"]) == {str(d) for d in DISORDERS}
    assert obj["nu_ci95"][0] < obj["nu"] < obj["nu_ci95"][1]
    with pytest.raises(SystemExit) as e:
        main(["fit", str(csv), "--shared-nu"])
    assert e.value.code != 0 and "--group-col" in capsys.readouterr().err

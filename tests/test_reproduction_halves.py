"""validation/reproduction.py: nu_FS of each half of the depinning law fitted alone (the scatter
B L^(-1/nu), the mean sigma_inf + A L^(-1/nu)) recovers the exponent each half was drawn with."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from sizeeffect.scaling import SizeData
from sizeeffect.scaling.synthetic import draw

ROOT = Path(__file__).resolve().parents[1]
SIZES = [10, 14, 20, 28, 40, 56, 80, 113]


@pytest.fixture(scope="module")
def repro():
    spec = importlib.util.spec_from_file_location("reproduction",
                                                  ROOT / "validation" / "reproduction.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def split_law(nu_mean, nu_scatter, n, seed, sigma_inf=1.0, a=2.0, b=4.0):
    """Specimens whose mean falls with nu_mean and whose scatter with nu_scatter (Gaussian)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    size = np.repeat(np.asarray(SIZES, float), n)
    mean = sigma_inf + a * size ** (-1 / nu_mean)
    sd = b * size ** (-1 / nu_scatter)
    return SizeData.from_specimens(size, rng.normal(mean, sd))


def test_each_half_recovers_its_own_exponent(repro):
    d = split_law(nu_mean=1.2, nu_scatter=0.8, n=400, seed=1)
    nu_s, b = repro.scatter_half(d)
    nu_m, sig, amp = repro.mean_half(d, nu_s, b)
    assert nu_s == pytest.approx(0.8, abs=0.03) and b == pytest.approx(4.0, rel=0.15)
    assert nu_m == pytest.approx(1.2, abs=0.15)
    assert sig == pytest.approx(1.0, abs=0.02) and amp == pytest.approx(2.0, rel=0.3)


def test_a_depinning_law_gives_both_halves_its_exponent_inside_their_intervals(repro):
    p = {"sigma_inf": 2.17, "A": 3.36, "B": 4.14, "nu": 1.01}
    df = draw("depinning", p, SIZES, 30, seed=[7, 1])
    d = SizeData.from_frame(df, "size", "strength")
    h = repro.nu_halves(d, bootstrap=100)
    for half in ("scatter", "mean"):
        lo, hi = h[half]["ci95"]
        assert lo < 1.01 < hi and not h[half]["at_bound"], (half, h[half])
    # the scatter pins nu far tighter than the mean does at these sizes
    width = {k: np.diff(h[k]["ci95"])[0] for k in h}
    assert width["scatter"] < width["mean"] / 2
    # same seed, same intervals
    assert repro.nu_halves(d, bootstrap=100) == h

"""Strong disorder in the damage lattice model (issue 19): the mean strength against L with the
cohesions renewed after each event (the default) and quenched, Weibull thresholds of relative
scatter ``--disorder`` (mean 1), phi = 30 deg.  Prints one JSON line per (renewal, L): mean and
s.d. of the strength over the seeds, events per site, CPU seconds.  Every sample must end at
failure (the event limit is set far above what they need).

    NUMBA_NUM_THREADS=1 nice -n 15 .venv/bin/python validation/damage_strong_disorder.py \
        [--disorder 2.0] [--sizes 16 32 64] [--seeds 8]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sizeeffect.lattice.damage import simulate


def measure(L: int, seeds: int, disorder: float, renewal: bool) -> dict:
    strengths, per_site = [], []
    start = time.process_time()
    for seed in range(seeds):
        r = simulate(L, seed, friction_angle=30.0, disorder=disorder, distribution="weibull",
                     renewal=renewal, max_events=200 * L * L)
        if r.scalars["stop_reason"] != "failure":
            raise SystemExit(f"L = {L}, seed {seed}: stopped by {r.scalars['stop_reason']}")
        strengths.append(r.scalars["strength"])
        per_site.append(r.scalars["events"] / L**2)
    return dict(renewal=renewal, L=L, mean=float(np.mean(strengths)),
                sd=float(np.std(strengths, ddof=1)), events_per_site=float(np.mean(per_site)),
                cpu_s=round(time.process_time() - start, 1))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disorder", type=float, default=2.0)
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 64])
    ap.add_argument("--seeds", type=int, default=8)
    a = ap.parse_args(argv)
    for renewal in (True, False):
        for L in a.sizes:
            print(json.dumps(measure(L, a.seeds, a.disorder, renewal)), flush=True)


if __name__ == "__main__":
    main()

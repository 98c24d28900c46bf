"""Would a shorter softening stop change the strength?  Read from the stored curves.

The biaxial test stops once q <= (1 - drop) q_peak at least ``strain`` past the peak (defaults
drop 0.2, strain 0.02; ``dem/biaxial.py``).  Everything after the peak is paid for only to be
sure that no later, higher maximum comes.  This replays the rule on every stored curve of a
DEM campaign store (its record rows, the rows the test itself checks the rule on) for shorter
confirmation strains and drops, and prints per rule: how many samples would have stopped
before their true maximum (their strength changes), the worst such strength ratio, and the
fraction of the test's axial strain (= of its steps, at a constant strain rate) still run.

    .venv/bin/python validation/dem_softening_rule.py results/dem_fss.store
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from sizeeffect.campaign.store import Store

RULES = [(s, d) for s in (0.005, 0.01, 0.015, 0.02) for d in (0.1, 0.2)]


def stop_row(q: np.ndarray, ea: np.ndarray, strain: float, drop: float) -> int:
    """Index of the row after which the rule (drop, strain) stops the test (else the last)."""
    peak, at = -np.inf, 0.0
    for k in range(len(q)):
        if q[k] > peak:
            peak, at = q[k], ea[k]
        if q[k] <= (1.0 - drop) * peak and ea[k] >= at + strain:
            return k
    return len(q) - 1


def replay(store: Path) -> pd.DataFrame:
    """One row per (sample, rule): protocol, L, strength ratio, strain fraction run."""
    with Store.open(store) as st:
        protocol = {h: g["params"].get("protocol", "?") for h, g in st.groups().items()}
        rows = []
        for r in st.samples().itertuples():
            d = st.curves(r.params_hash, r.size, r.index)
            if d is None:
                continue
            q, ea = d["q"].to_numpy(), d["axial_strain"].to_numpy()
            for s, dr in RULES:
                k = stop_row(q, ea, s, dr)
                rows.append(dict(protocol=protocol[r.params_hash], L=r.size, index=r.index,
                                 strain=s, drop=dr, ratio=q[:k + 1].max() / q.max(),
                                 run=ea[k] / ea[-1]))
    return pd.DataFrame(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", type=Path)
    a = ap.parse_args(argv)
    df = replay(a.store)
    n = df.groupby(["strain", "drop"]).size().iloc[0]
    print(f"{n} samples with curves in {a.store}\n")
    print("| confirmation strain | drop | strength changed (of the samples): HC | LC1 | LC2 "
          "| worst ratio | strain run: HC | LC1 | LC2 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (s, dr), g in df.groupby(["strain", "drop"]):
        by = g.groupby("protocol")
        changed = " | ".join(f"{int((x.ratio < 1.0).sum())} of {len(x)}" for _, x in by)
        run = " | ".join(f"{x.run.mean():.2f}" for _, x in by)
        print(f"| {s:g} | {dr:g} | {changed} | {g.ratio.min():.3f} | {run} |")


if __name__ == "__main__":
    main()

"""Does the 10 % strain cap cut DEM strengths short?  The capped samples, tested on to 20 %.

A biaxial test of the reproduction campaign (results/dem_fss.toml) ends at 10 % axial strain
when its softening rule has not stopped it first (docs/VALIDATION.md "dem - preparation and
biaxial test").  Its strength is then the largest q up to 10 %, which is the strength of the
whole test only if q does not rise above it later.  This reruns the store's samples that
stopped at the cap (``SeedSequence([seed, L, i])``, same preparation, same test) with a larger
cap and reports, per sample (the seed and parameters are the store's):
- the peak up to the old cap in the rerun (it must equal the stored strength to the bit: the
  same trajectory up to there);
- the peak of the longer test, where it lies and how the longer test ended.

    NUMBA_NUM_THREADS=1 .venv/bin/python validation/dem_strain_cap.py [--max-size 40]
        [--max-strain 0.2] [--store results/dem_fss.store]

Appends one JSON line per sample to docs/data/dem_strain_cap.jsonl (a sample already there is
not rerun) and prints the table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sizeeffect.campaign.report import export_frame
from sizeeffect.campaign.store import Store
from sizeeffect.dem.model import simulate

ROOT = Path(__file__).resolve().parents[1]
STORE = ROOT / "results" / "dem_fss.store"
OUT = ROOT / "docs" / "data" / "dem_strain_cap.jsonl"


def done_rows() -> list[dict]:
    if not OUT.exists():
        return []
    return [json.loads(line) for line in OUT.read_text().splitlines() if line.strip()]


def capped_samples(store: Path, max_size: int):
    """The store's done samples that stopped at their strain cap, smallest first, and
    (campaign seed, {group: its parameters})."""
    frame = export_frame(store)
    capped = frame[(frame.stop_reason == "max_strain") & (frame["size"] <= max_size)]
    with Store.open(store) as st:
        seed = json.loads(st.meta()["identity"])["seed"]
        params = {g: info["params"] for g, info in st.groups().items()}
    return capped.sort_values(["size", "protocol", "index"]), seed, params


def rerun(row, seed: int, params: dict, max_strain: float) -> dict:
    """The sample of ``row`` (its group's parameters, the campaign's seed) tested again to
    ``max_strain``."""
    size, index = int(row["size"]), int(row["index"])
    res = simulate(size, np.random.SeedSequence([seed, size, index]),
                   **{**params, "max_strain": max_strain})
    s, c = res.scalars, res.curves
    if s["phi_ini"] != float(row["phi_ini"]):
        raise SystemExit(f"{row['protocol']} L={size} sample {index}: prepared Phi "
                         f"{s['phi_ini']!r} differs from the store's {row['phi_ini']!r}: "
                         f"not the same sample")
    old_cap = float(row["final_axial_strain"])
    upto = c[c.axial_strain <= old_cap]
    return {"protocol": row["protocol"], "size": size, "index": index,
            "max_strain": max_strain, "stored_strength": float(row["strength"]),
            "stored_strain_at_peak": float(row["strain_at_peak"]),
            "stored_final_strain": old_cap,
            "peak_up_to_stored_end": float(upto.q.max()),
            "q_at_stored_end": float(upto.q.iloc[-1]),
            "strength": s["strength"], "strain_at_peak": s["strain_at_peak"],
            "stop_reason": s["stop_reason"], "final_axial_strain": s["final_axial_strain"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", type=Path, default=STORE)
    ap.add_argument("--max-size", type=int, default=40)
    ap.add_argument("--max-strain", type=float, default=0.2)
    a = ap.parse_args(argv)
    have = {(r["protocol"], r["size"], r["index"], r["max_strain"]) for r in done_rows()}
    capped, seed, params = capped_samples(a.store, a.max_size)
    for _, row in capped.iterrows():
        key = (row["protocol"], int(row["size"]), int(row["index"]), a.max_strain)
        if key in have:
            continue
        out = rerun(row, seed, params[row["params_hash"]], a.max_strain)
        with OUT.open("a") as fh:
            fh.write(json.dumps(out) + "\n")
        print(json.dumps(out), flush=True)
    print("protocol  L  index  stored (peak at)  rerun to the stored end  q at the stored end"
          "  longer test: peak (at), end")
    for r in done_rows():
        if r["max_strain"] != a.max_strain:
            continue
        same = "same bits" if r["peak_up_to_stored_end"] == r["stored_strength"] else "DIFFERS"
        print(f"{r['protocol']:>4} {r['size']:>4} {r['index']:>4}  {r['stored_strength']:.4f} "
              f"({r['stored_strain_at_peak']:.3f})  {r['peak_up_to_stored_end']:.4f} {same}  "
              f"{r['q_at_stored_end']:.4f}  {r['strength']:.4f} ({r['strain_at_peak']:.3f}), "
              f"{r['stop_reason']} at {r['final_axial_strain']:.3f}  "
              f"[{r['strength'] / r['stored_strength'] - 1:+.2%}]")


if __name__ == "__main__":
    main()

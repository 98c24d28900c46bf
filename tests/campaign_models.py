"""Small models for the campaign tests (``model = "campaign_models:weakest_link"``).

``weakest_link``: a chain of L**dim links with Weibull(m) strengths; the sample
strength is the weakest link, so <sigma_f>(L) = sigma0 Gamma(1+1/m) L**(-dim/m)
exactly (a known answer for the pipeline). ``flaky`` fails deterministically
for chosen samples and once (then succeeds) for others, to exercise retries.
"""

import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from sizeeffect.errors import InputError
from sizeeffect.result import SampleResult


def weakest_link(size, seed, m=5.0, sigma0=1.0, dim=1, sleep=0.0, phi=0.0):
    if m <= 0:
        raise InputError(f"parameter 'm': must be > 0, got {m}")
    rng = np.random.default_rng(seed)
    links = sigma0 * rng.weibull(m, size=int(size) ** int(dim))
    if sleep:
        time.sleep(sleep)
    strain = np.linspace(0, 1, 5)
    scalars = {"strength": float(links.min()), "n_links": int(links.size)}
    if phi:  # an "initial packing fraction" around phi, sd 0.001 (like the DEM's phi_ini)
        scalars["phi_ini"] = phi + 0.001 * rng.standard_normal()
    return SampleResult(
        scalars=scalars,
        curves=pd.DataFrame({"strain": strain, "stress": strain * links.min()}),
        fields={"links": links[:16].reshape(4, 4) if links.size >= 16 else links},
    )


def flaky(size, seed, always=(), once_dir="", sleep=0.0, crash=""):
    """Fails for sample indices listed in ``always`` (a comma string); fails on the first
    attempt of every other sample when ``once_dir`` is given (marker files there); kills
    its worker process for the indices in ``crash``."""
    index = int(seed.entropy[2])
    if sleep:
        time.sleep(sleep)
    if str(index) in [s for s in str(crash).split(",") if s]:
        os._exit(3)
    if str(index) in [s for s in str(always).split(",") if s]:
        raise RuntimeError(f"deliberate failure of sample {index}")
    if once_dir:
        marker = Path(once_dir) / f"{size}-{index}"
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            raise RuntimeError(f"first attempt of sample {index} fails")
    rng = np.random.default_rng(seed)
    return SampleResult(scalars={"strength": float(rng.random())})


def batched(size, seed, m=5.0, batch_log="", fail=""):
    """weakest_link with a GPU batch (:func:`simulate_batch`, for ``campaign run --gpu``);
    ``fail``: sample indices (a comma string) that fail, one at a time or in a batch."""
    index = int(seed.entropy[2])
    if str(index) in [s for s in str(fail).split(",") if s]:
        raise RuntimeError(f"deliberate failure of sample {index}")
    return weakest_link(size, seed, m=m)


def _batched_one(job):
    size, seed, m, fail = job
    try:
        return batched(size, seed, m=m, fail=fail)
    except RuntimeError as exc:
        return exc


def simulate_batch(size, seeds, pool_map, m=5.0, batch_log="", fail=""):
    """The batch of :func:`batched` (its samples through ``pool_map``, as the DEM maps its
    preparations): appends "size: i,j,..." (the sample indices) to the file ``batch_log``;
    a failing sample's entry is its exception."""
    if batch_log:
        with open(batch_log, "a") as f:
            f.write(f"{size}: {','.join(str(s.entropy[2]) for s in seeds)}\n")
    return pool_map(_batched_one, [(size, seed, m, fail) for seed in seeds])


def resumable(size, seed, *, checkpoint=None, steps=6, crash_at="", saved_cpu=True):
    """A sample built in ``steps`` steps of random draws, saved to ``checkpoint`` (when the
    campaign gives one) after each step and resumed from it; kills its worker after step 2
    the first time it runs sample indices listed in ``crash_at`` (a comma string), i.e. when
    it started without a checkpoint.  Scalars: the strength (the draws' sum, the same however
    often the run was stopped) and the step it resumed from.  A resumed run reports that its
    saved steps cost 100 wall and 60 CPU seconds each (CPU unknown: ``saved_cpu`` false)."""
    index = int(seed.entropy[2])
    rng = np.random.default_rng(seed)
    draws = rng.random(int(steps))
    done, total = 0, 0.0
    if checkpoint and os.path.exists(checkpoint):
        done, total = (float(x) for x in Path(checkpoint).read_text().split())
        done = int(done)
    resumed_from = done
    while done < int(steps):
        total += draws[done]
        done += 1
        if checkpoint:
            Path(checkpoint).parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(checkpoint + ".tmp")
            tmp.write_text(f"{done} {float(total)!r}")
            os.replace(tmp, checkpoint)
        if done == 2 and resumed_from == 0 and str(index) in str(crash_at).split(","):
            os._exit(3)
    return SampleResult(scalars={"strength": total, "resumed_from": resumed_from,
                                 "had_checkpoint": checkpoint is not None},
                        resumed_wall_s=100.0 * resumed_from,
                        resumed_cpu_s=60.0 * resumed_from if saved_cpu else float("nan"))

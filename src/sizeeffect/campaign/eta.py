"""How long a store's pending samples will take, from what its done samples cost.

A sample's cost grows steeply with its size (a DEM sample at L = 113 costs ~8x one at
L = 40), so the rate of samples per minute of a run says little about the time left.  Here each
pending sample is charged the mean cost of the done samples of its group and size; a size
with none done yet is charged by :class:`CostModel`: beyond the largest timed size by the
growth of a start-up cost plus a power law, ``a + b L^p``, fitted to the per-size means (a
plain power law over all sizes would be flattened by the start-up cost of the small ones), or
with fewer than four timed sizes the power law through the two largest; ``p = 2``, cost in
proportion to the number of sites, when a group has one timed size.  A group with no timed sample borrows the pooled
timings of the store's other groups.

A sample's cost is the smaller of its wall time and its worker's CPU time (:func:`sample_cost`).
Wall times carry the load of the machine at the time: a DEM sample at L = 113 took 62 min on
the shared 2-core box under load and 18 min with the cores to itself.  A single-threaded
worker's CPU time does not (it is what the sample takes on an idle core), and for a sample
that ran on several threads the wall time is the smaller.  Samples stored before the CPU time
was recorded (17 Dec 2026) have their wall time only; at a size of a group where some samples
have a CPU time, those alone set its cost (:func:`comparable_costs`), because the older wall
times were read under loads that overstated the cost up to ~8x (LC2 L = 80 of
``results/dem_fss.store``: 7571 s of wall time against 970-984 s of CPU for the two after it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

#: the exponent of the cost against L when only one size is timed (cost ~ number of sites)
DEFAULT_EXPONENT = 2.0


#: timed sizes needed to fit the start-up cost and the power law together
SIZES_FOR_OVERHEAD = 4


@dataclass(frozen=True)
class CostModel:
    """Wall seconds of one sample of a group against its size L: the mean of the done samples
    at a timed size, log-log interpolation between timed sizes; beyond the largest timed size
    the growth of ``a + b L^p`` (a fixed start-up cost plus a power law, fitted in log space to
    the per-size means) when four or more sizes are timed, else the power law through the two
    largest; below the smallest, the power law through the two smallest."""

    timed: dict[int, float]                       # size -> mean wall seconds of its samples
    overhead_law: tuple[float, float, float] | None = None   # (a, b, p) of a + b L^p

    @property
    def exponent(self) -> float:
        """p of the extrapolation to larger sizes (2 when one size is timed)."""
        if self.overhead_law is not None:
            return self.overhead_law[2]
        return self._slope(sorted(self.timed)[-2:])

    @property
    def fitted(self) -> bool:
        return len(self.timed) >= 2

    def _slope(self, pair) -> float:
        if len(pair) < 2:
            return DEFAULT_EXPONENT
        a, b = pair
        return math.log(self.timed[b] / self.timed[a]) / math.log(b / a)

    def seconds(self, size: int) -> float:
        sizes = sorted(self.timed)
        if size in self.timed:
            return self.timed[size]
        if size > sizes[-1] and self.overhead_law is not None:
            a, b, p = self.overhead_law
            top = sizes[-1]
            return self.timed[top] * (a + b * size ** p) / (a + b * top ** p)
        if size > sizes[-1]:
            pair, ref = sizes[-2:], sizes[-1]
        elif size < sizes[0]:
            pair, ref = sizes[:2], sizes[0]
        else:
            k = int(np.searchsorted(sizes, size))
            pair, ref = sizes[k - 1:k + 1], sizes[k - 1]
        return self.timed[ref] * (size / ref) ** self._slope(pair)

    @classmethod
    def from_samples(cls, sizes, wall_s) -> "CostModel | None":
        """The model of one group's done samples (their sizes and wall seconds); None if none
        has a wall time."""
        df = pd.DataFrame({"size": np.asarray(sizes, int), "wall": np.asarray(wall_s, float)})
        df = df[np.isfinite(df.wall) & (df.wall > 0)]
        if df.empty:
            return None
        timed = {int(k): float(v) for k, v in df.groupby("size").wall.mean().items()}
        law = _overhead_law(timed) if len(timed) >= SIZES_FOR_OVERHEAD else None
        return cls(timed, law)


def _overhead_law(timed: dict[int, float]) -> tuple[float, float, float] | None:
    """(a, b, p) of a + b L^p (a, b >= 0, 0.5 <= p <= 4) fitted to log of the per-size means;
    None if the fit fails."""
    from scipy.optimize import least_squares

    L = np.array(sorted(timed), float)
    y = np.array([timed[int(k)] for k in L])

    def residual(x):
        a, logb, p = x
        return np.log(a + np.exp(logb) * L ** p) - np.log(y)

    p0 = math.log(y[-1] / y[-2]) / math.log(L[-1] / L[-2])
    p0 = min(max(p0, 0.6), 3.9)
    start = (0.5 * y[0], math.log(0.5 * y[-1] / L[-1] ** p0), p0)
    fit = least_squares(residual, start, bounds=([0.0, -np.inf, 0.5], [np.inf, np.inf, 4.0]))
    if not fit.success:
        return None
    a, logb, p = fit.x
    return float(a), float(math.exp(logb)), float(p)


@dataclass(frozen=True)
class Estimate:
    """The pending samples' cost: ``sample_seconds`` summed over them, ``longest`` the
    costliest one, ``exponents`` the fitted p of the groups (empty: p = 2 assumed)."""

    pending: int
    sample_seconds: float
    longest: float
    exponents: tuple[float, ...]
    timed: bool
    basis: str = "wall times"  # what the done samples' costs were read from

    def wall_seconds(self, workers: int) -> float:
        """Time left with ``workers`` samples running at once: the work shared evenly, but
        never less than the costliest single sample."""
        return max(self.sample_seconds / max(1, workers), self.longest)

    def text(self, workers: int | None) -> str:
        """One line: the sample time left, the wall time on ``workers`` (if known) and how
        the untimed sizes were charged."""
        if self.pending == 0:
            return "nothing pending"
        if not self.timed:
            return f"{self.pending} pending, no timed sample yet: no estimate"
        line = f"{self.pending} pending ≈ {_duration(self.sample_seconds)} of sample time"
        if workers:
            line += (f", about {_duration(self.wall_seconds(workers))} on {workers} "
                     f"worker{'s' if workers != 1 else ''}")
        p = ", ".join(f"{e:.2g}" for e in self.exponents) or f"{DEFAULT_EXPONENT:g} (assumed)"
        return (f"{line} (from the done samples' {self.basis}; larger sizes not yet timed "
                f"charged as start-up + L^p, p = {p})")


def sample_cost(samples: pd.DataFrame) -> pd.Series:
    """Seconds each done sample cost: min(wall_s, cpu_s), or wall_s where no CPU time was
    recorded (``cpu_s`` NaN or absent)."""
    wall = samples["wall_s"].astype(float)
    if "cpu_s" not in samples:
        return wall
    cpu = samples["cpu_s"].astype(float)
    return wall.where(~(cpu > 0) | (wall <= cpu), cpu)


def comparable_costs(samples: pd.DataFrame) -> pd.DataFrame:
    """The done samples whose cost the estimate reads: at a group's size where some have a
    CPU time, only those; elsewhere all (wall times only)."""
    if "cpu_s" not in samples or samples.empty:
        return samples
    has_cpu = samples["cpu_s"].astype(float) > 0
    any_cpu = has_cpu.groupby([samples["params_hash"], samples["size"]],
                              dropna=False).transform("any")
    return samples[has_cpu | ~any_cpu]


def estimate(samples: pd.DataFrame, counts: pd.DataFrame) -> Estimate:
    """The cost of the pending samples of ``counts`` (:meth:`Store.counts`) from the done
    ``samples`` (:meth:`Store.costs`: params_hash, size, wall_s and optionally cpu_s), read
    through :func:`comparable_costs`."""
    stored, samples = samples, comparable_costs(samples)
    models = {}
    cost = sample_cost(samples) if len(samples) else pd.Series(dtype=float)
    for grp, g in samples.groupby("params_hash"):
        model = CostModel.from_samples(g["size"], cost.loc[g.index])
        if model is not None:
            models[grp] = model
    pooled = CostModel.from_samples(samples["size"], cost) if len(samples) else None
    total = longest = 0.0
    pending = 0
    used = {}
    for row in counts.itertuples():
        if row.pending <= 0:
            continue
        pending += int(row.pending)
        model = models.get(row.group, pooled)
        if model is None:
            continue
        used[row.group] = model
        cost = model.seconds(int(row.size))
        total += row.pending * cost
        longest = max(longest, cost)
    exponents = tuple(sorted({round(m.exponent, 2) for m in used.values() if m.fitted}))
    return Estimate(pending, total, longest, exponents, bool(used) or pending == 0,
                    _basis(samples, len(stored) - len(samples)))


def _basis(samples: pd.DataFrame, set_aside: int = 0) -> str:
    """'CPU times', 'wall times', or both with the count read from wall times, of the samples
    read; ``set_aside`` older wall times not read (:func:`comparable_costs`) are named too."""
    n = len(samples)
    n_cpu = int((samples["cpu_s"].astype(float) > 0).sum()) if "cpu_s" in samples else 0
    if n_cpu == 0:
        return "wall times"
    notes = []
    if n_cpu < n:
        notes.append(f"wall times for the {n - n_cpu} of the {n} read, at sizes with no "
                     f"CPU-timed sample")
    if set_aside:
        notes.append(f"{set_aside} older wall times at CPU-timed sizes set aside")
    return "CPU times" + (f" ({'; '.join(notes)})" if notes else "")


def workers_of(executor: str | None) -> int | None:
    """The worker count of an executor name ``local:N``; None for a cluster (unknown here)."""
    if executor and executor.startswith("local:"):
        try:
            return int(executor.split(":", 1)[1])
        except ValueError:
            return None
    return None


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 2 * 3600:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"

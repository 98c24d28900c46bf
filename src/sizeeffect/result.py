"""The result of simulating one sample, common to every model.

Every model exposes ``simulate(size, seed, **params) -> SampleResult`` where
``size`` is L (lattice side, or sqrt(N) grains for the DEM), ``seed`` an int or a
:class:`numpy.random.SeedSequence`, and ``params`` the model's command-line
options with underscores (``friction_angle=30``, ``protocol="LC1"``...).
The campaign stores ``scalars`` in its catalog, ``curves`` as Parquet and
``fields`` as HDF5; the single-run CLIs print ``scalars`` with ``--json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

#: scalars shown first by :meth:`SampleResult.summary` when a model gives them
_HEADLINE = ("strength", "peak_deviator", "strain_at_peak", "events", "avalanches", "steps",
             "n_grains", "phi_ini", "z_star_ini", "stop_reason", "stop", "wall_s")


def loading_columns(curves: pd.DataFrame) -> tuple[str, str] | None:
    """The (strain, stress) columns of a model's curves to draw as its loading curve: the
    axial strain (or the first strain column) and q, stress, stress_after, tau_ext, sigma_a
    or load (else the first column naming a stress); None when there is none."""
    cols = [c for c in curves.columns if pd.api.types.is_numeric_dtype(curves[c])]
    xs = [c for c in cols if "strain" in c.lower()]
    if not xs:
        return None
    x = next((c for c in xs if "axial" in c.lower()), xs[0])
    for exact in ("q", "stress", "stress_after", "tau_ext", "sigma_a", "load"):
        if exact in cols and exact != x:
            return x, exact
    for word in ("stress", "sigma", "tau", "load"):
        ys = [c for c in cols if c != x and word in c.lower() and "strain" not in c.lower()]
        if ys:
            return x, ys[0]
    return None


def _text(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


@dataclass
class SampleResult:
    """One simulated sample.

    Attributes
    ----------
    scalars : dict
        JSON-able numbers and strings; always holds ``"strength"`` (the model's
        strength, compression positive, in the model's stress unit).  ``"censored"``:
        True when the run ended on a budget (an event limit) before its strength reading
        was complete; a campaign records such a sample as failed, without retrying it.
    curves : pandas.DataFrame
        One row per recorded state along the loading (stress-strain curve, events...).
    fields : dict of str to numpy.ndarray
        Named arrays at the end of the run (``"damage"``, ``"eps_p"``: L x L).
    model : str
        The model's name, when known (set by :func:`sizeeffect.simulate`).
    resumed_wall_s, resumed_cpu_s : float
        What the sample cost before the call that returned it, in seconds: the parts saved in
        the checkpoint it resumed from (wall time; CPU time, NaN where those parts did not
        measure it).  0 for a sample run in one call.  A campaign adds them to the cost it
        records, so that its time estimates see a resumed sample's whole cost.

    Examples
    --------
    >>> r = SampleResult({"strength": 2.5, "events": 10}, model="toy")
    >>> r
    <SampleResult toy: strength 2.5, events 10; no curves; no fields>
    >>> print(r.summary())
    toy sample
      strength  2.5
      events    10
    """

    scalars: dict
    curves: pd.DataFrame = field(default_factory=pd.DataFrame)
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    model: str = ""
    resumed_wall_s: float = 0.0
    resumed_cpu_s: float = 0.0

    @property
    def strength(self) -> float:
        """The sample's strength (compression positive, the model's stress unit)."""
        return float(self.scalars["strength"])

    def summary(self) -> str:
        """The scalars as aligned text, the headline ones (strength, events...) first."""
        keys = [k for k in _HEADLINE if k in self.scalars]
        keys += [k for k in self.scalars if k not in keys]
        width = max((len(k) for k in keys), default=0)
        lines = [f"{self.model or 'model'} sample"]
        lines += [f"  {k:<{width}}  {_text(self.scalars[k])}" for k in keys]
        if len(self.curves):
            lines.append(f"  curves: {len(self.curves)} rows ({', '.join(map(str, self.curves.columns))})")
        for name, arr in self.fields.items():
            lines.append(f"  field {name}: {' x '.join(map(str, np.shape(arr)))}")
        return "\n".join(lines)

    def plot(self, ax=None):
        """The loading curve (stress against strain from ``curves``) and, without ``ax``, the
        first 2-D field beside it; returns the matplotlib Figure.

        ``ax``: None (a new figure) or one Axes for the loading curve.
        """
        from matplotlib.figure import Figure

        field_name = next((k for k, v in self.fields.items() if np.ndim(v) == 2), None)
        if ax is None:
            n = 2 if field_name is not None else 1
            fig = Figure(figsize=(5.5 * n, 4.2))
            axes = fig.subplots(1, n, squeeze=False)[0]
            ax_curve = axes[0]
        else:
            fig, ax_curve, field_name = ax.figure, ax, None
        cols = loading_columns(self.curves) if len(self.curves) else None
        if cols is not None:
            x, y = cols
            ax_curve.plot(self.curves[x], self.curves[y], lw=1)
            ax_curve.set_xlabel(x)
            ax_curve.set_ylabel(y + " (compression positive)")
        else:
            ax_curve.text(0.5, 0.5, "no loading curve recorded", ha="center", va="center",
                          transform=ax_curve.transAxes)
        ax_curve.axhline(self.strength, color="C3", lw=0.8, ls="--")
        ax_curve.set_title(f"{self.model or 'sample'}: strength {self.strength:.4g}")
        if field_name is not None:
            im = axes[1].imshow(self.fields[field_name], origin="lower", cmap="magma",
                                interpolation="nearest")
            axes[1].set_title(field_name)
            fig.colorbar(im, ax=axes[1], shrink=0.8)
        if ax is None:
            fig.tight_layout()
        return fig

    def __repr__(self) -> str:
        shown = [f"strength {_text(self.scalars.get('strength'))}"]
        shown += [f"{k} {_text(self.scalars[k])}" for k in ("events", "steps", "n_grains")
                  if k in self.scalars]
        curves = (f"curves {len(self.curves)} x {len(self.curves.columns)}" if len(self.curves)
                  else "no curves")
        fields = ("fields " + ", ".join(f"{k} {'x'.join(map(str, np.shape(v)))}"
                                        for k, v in self.fields.items())
                  if self.fields else "no fields")
        return f"<SampleResult {self.model or 'sample'}: {', '.join(shown)}; {curves}; {fields}>"

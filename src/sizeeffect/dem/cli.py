"""``sizeeffect dem prepare|biaxial``: one granular sample from the command line (DESIGN §6)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..errors import InputError
from ..outputs import atomic_write, dumps, output_path, write_json
from .biaxial import BiaxialParams
from .prepare import PrepParams

_CTX = {"help_option_names": ["-h", "--help"]}
#: the defaults every option shows and uses (one home: the parameter dataclasses)
_PREP = PrepParams()
_BIAX = BiaxialParams()


def _require_backend(backend: str) -> None:
    """InputError naming --backend unless the backend "cuda" can run here."""
    if backend == "cuda":
        from .gpu import require
        try:
            require()
        except InputError as exc:
            raise exc.for_option("--backend") from None


def _emit(scalars: dict, json_p: Path | None) -> None:
    if json_p is not None:
        write_json(json_p, scalars)
    else:
        click.echo(dumps(scalars))


@click.group(context_settings=_CTX)
def dem():
    """2D DEM of frictional disks: prepare a sample (HC, LC1, LC2), run its biaxial test.

    Units: length D_max, stress sigma3 (the confinement), mass rho * area (rho = 1);
    compression positive.
    """


@dem.command(context_settings=_CTX)
@click.option("--protocol", required=True, type=str,
              help="HC (frictionless compression), LC1 (expand 1.01, shake, mu = 1) or LC2 "
                   "(expand 1.1, shake, mu = 1).")
@click.option("--size", required=True, type=int, help="L: N = L^2 grains (>= 6).")
@click.option("--seed", default=0, show_default=True, type=int, help="Random seed (>= 0).")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="Sample file (HDF5): state, contacts with springs, parameters, log.")
@click.option("--json", "json_out", type=click.Path(dir_okay=False),
              help="Write the JSON summary here (default: print it).")
@click.option("--stiffness", default=_PREP.stiffness, show_default=True, type=float,
              help="K = k_n / sigma3 (k_t = k_n).")
@click.option("--damping", default=_PREP.damping, show_default=True, type=float,
              help="zeta of the normal dashpot during the compressions, in [0, 1].")
@click.option("--shaking-steps", default=_PREP.shaking_steps, show_default=True, type=int,
              help="Time steps of the LC shaking gas.")
@click.option("--gas-speed", default=_PREP.gas_speed, show_default=True, type=float,
              help="r.m.s. velocity per component of the mixing/shaking gas (sqrt(sigma3/rho)).")
@click.option("--compression-rate", default=_PREP.compression_rate, show_default=True, type=float,
              help="Bound on the isotropic compression strain rate (1/time).")
@click.option("--dt-fraction", default=_PREP.dt_fraction, show_default=True, type=float,
              help="Time step / sqrt(m_min / k_n).")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False),
              help="PNG of the packing with its force chains.")
@click.option("--vtk", "vtk_out", type=click.Path(dir_okay=False),
              help="VTK snapshot stem: STEM_particles.vtk and STEM_contacts.vtk.")
@click.option("--backend", default="cpu", show_default=True,
              type=click.Choice(["cpu", "cuda"]),
              help="Where the runs go: cpu, or cuda (an NVIDIA GPU with numba-cuda; the "
                   "sample then equals a CPU one only statistically).")
def prepare(protocol, size, seed, out, json_out, stiffness, damping, shaking_steps,
            gas_speed, compression_rate, dt_fraction, plot_out, vtk_out, backend):
    """Prepare one sample at isotropic stress sigma3 in equilibrium.

    Prints (or writes with --json) {"phi", "z_star", "rattler_fraction", "n_grains",
    "sigma_xx", "sigma_yy", ...}.
    """
    from .biaxial import save_sample
    from .prepare import check_protocol, check_size
    from .prepare import prepare as run_prepare
    _require_backend(backend)
    protocol = check_protocol(protocol)
    check_size(size)
    if seed < 0:
        raise InputError(f"option '--seed': expected a non-negative integer, got {seed}")
    out_p = output_path(out, "--out", (".h5", ".hdf5"))
    json_p = output_path(json_out, "--json")
    plot_p = output_path(plot_out, "--plot", (".png",))
    vtk_p = output_path(vtk_out, "--vtk")
    params = PrepParams(stiffness=stiffness, damping=damping, shaking_steps=shaking_steps,
                        gas_speed=gas_speed, compression_rate=compression_rate,
                        dt_fraction=dt_fraction)
    import time
    t0 = time.perf_counter()
    sim, summary, log = run_prepare(protocol, size, seed, params, backend=backend)
    summary["seed"] = seed
    summary["wall_s"] = time.perf_counter() - t0
    save_sample(out_p, sim, summary, log, params.as_dict())
    if plot_p is not None:
        from ..outputs import save_figure
        from .plots import plot_packing
        save_figure(plot_packing(sim.state, f"{protocol}, L = {size}, seed {seed}: "
                                            f"Φ = {summary['phi']:.4f}"), plot_p, dpi=130)
    if vtk_p is not None:
        from .vtk import export_vtk
        export_vtk(vtk_p, sim.state)
    _emit(summary, json_p)


class _Progress:
    """One-line progress on stderr (tqdm): axial strain, q, ETA."""

    def __init__(self, total: float, start: float, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=round(100 * total, 3), initial=round(100 * start, 3),
                            unit="%", desc="q=  -   axial strain", file=sys.stderr,
                            bar_format="{desc} {n:.2f}/{total:.2f}% |{bar}| "
                                       "[{elapsed}<{remaining}]")
        self.last = 100 * start

    def __call__(self, strain: float, q: float):
        if self.bar is None:
            return
        now = min(100 * strain, self.bar.total)
        self.bar.set_description_str(f"q={q:.3f} axial strain", refresh=False)
        self.bar.update(now - self.last)
        self.last = now

    def close(self):
        if self.bar is not None:
            self.bar.close()


@dem.command(context_settings=_CTX)
@click.argument("sample", type=click.Path(dir_okay=False))
@click.option("--inertial-number", default=_BIAX.inertial_number, show_default=True, type=float,
              help="I = eps_dot sqrt(m_mean / sigma3): sets the axial strain rate.")
@click.option("--max-strain", default=_BIAX.max_strain, show_default=True, type=float,
              help="Axial strain that ends the test.")
@click.option("--softening-drop", default=_BIAX.softening_drop, show_default=True, type=float,
              help="Stop once q <= (1 - drop) * peak ... (0: never stop on softening).")
@click.option("--softening-strain", default=_BIAX.softening_strain, show_default=True, type=float,
              help="... and the axial strain is this far past the peak.")
@click.option("--damping", default=None, type=float,
              help="zeta of the normal dashpot during the test [default: the sample's].")
@click.option("--dt-fraction", "biax_dt_fraction", default=_BIAX.dt_fraction,
              show_default=True, type=float,
              help="Time step / sqrt(m_min / k_n) during the test (the preparation's is "
                   "'dem prepare --dt-fraction').")
@click.option("--friction", default=_BIAX.friction, show_default=True, type=float,
              help="Coulomb friction mu during the test.")
@click.option("--record-strain", default=_BIAX.record_strain, show_default=True, type=float,
              help="Axial strain per recorded (window-averaged) curve point.")
@click.option("--out", "out", type=click.Path(dir_okay=False),
              help="Run file (HDF5: curves + checkpoint) [default: SAMPLE stem + "
                   "'_biaxial.h5'].")
@click.option("--json", "json_out", type=click.Path(dir_okay=False),
              help="Write the JSON summary here (default: print it).")
@click.option("--csv", "csv_out", type=click.Path(dir_okay=False),
              help="Write the curves as CSV.")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False),
              help="PNG of the stress-strain, volumetric and Z* curves.")
@click.option("--vtk", "vtk_out", type=click.Path(dir_okay=False),
              help="VTK snapshot stem of the final state.")
@click.option("--resume", is_flag=True,
              help="Continue the unfinished run in the run file (--out) where its last "
                   "checkpoint left it; with --max-strain, extend a test that stopped at "
                   "its cap.")
@click.option("--checkpoint-minutes", default=_BIAX.checkpoint_interval_s / 60.0, show_default=True, type=float,
              help="Wall minutes between checkpoints to the run file.")
@click.option("--max-steps", default=None, type=int,
              help="Stop after this many steps with a checkpoint (continue with --resume).")
@click.option("--progress/--no-progress", default=None,
              help="Progress bar on stderr [default: when stderr is a terminal].")
@click.option("--backend", default="cpu", show_default=True,
              type=click.Choice(["cpu", "cuda"]),
              help="Where the test runs: cpu, or cuda (an NVIDIA GPU with numba-cuda, "
                   "pip install 'sizeeffect[gpu]'; NUMBA_ENABLE_CUDASIM=1: its simulator).")
def biaxial(sample, inertial_number, max_strain, softening_drop, softening_strain, damping,
            biax_dt_fraction, friction, record_strain, out, json_out, csv_out, plot_out, vtk_out, resume,
            checkpoint_minutes, max_steps, progress, backend):
    """Biaxial test of a prepared SAMPLE: axial strain rate from I, lateral stress sigma3.

    Prints (or writes with --json) {"strength" (peak (sigma1 - sigma3)/sigma3),
    "strain_at_peak", "phi_ini", "z_star_ini", "n_grains", "steps", "wall_s", ...}.
    With --backend cuda the steps, stress samples and window sums run on the GPU and only
    each record row's data comes back to the host.
    """
    from .biaxial import BiaxialTest, load_sample
    _require_backend(backend)
    if max_steps is not None and max_steps < 1:
        raise InputError(f"option '--max-steps': expected a positive integer, got {max_steps}")
    if not (checkpoint_minutes >= 0):
        raise InputError(f"option '--checkpoint-minutes': expected >= 0, got "
                         f"{checkpoint_minutes}")
    out_p = output_path(out or str(Path(sample).with_suffix("")) + "_biaxial.h5", "--out",
                       (".h5", ".hdf5"))
    json_p = output_path(json_out, "--json")
    csv_p = output_path(csv_out, "--csv", (".csv",))
    plot_p = output_path(plot_out, "--plot", (".png",))
    vtk_p = output_path(vtk_out, "--vtk")
    if resume:
        if not out_p.exists():
            raise InputError(f"option '--resume': no run file '{out_p}' to continue")
        test = BiaxialTest.from_file(out_p)
        ctx = click.get_current_context()
        if ctx.get_parameter_source("max_strain") is not click.core.ParameterSource.DEFAULT:
            try:
                test.extend(max_strain)
            except InputError as exc:
                raise InputError(f"option '--max-strain' with '--resume': {exc}") from None
    else:
        if out_p.exists():
            try:
                previous = BiaxialTest.from_file(out_p).status
            except InputError:
                previous = None
            if previous == "running":
                raise InputError(f"option '--out': '{out_p}' holds an unfinished run; continue "
                                 f"it with --resume or remove it")
        params = BiaxialParams(inertial_number=inertial_number, max_strain=max_strain,
                               friction=friction, damping=damping,
                               dt_fraction=biax_dt_fraction,
                               record_strain=record_strain, softening_drop=softening_drop,
                               softening_strain=softening_strain,
                               checkpoint_interval_s=60.0 * checkpoint_minutes)
        sim, summary, _ = load_sample(sample)
        test = BiaxialTest.start(sim, params, summary)
    test.sim.backend = backend
    enabled = sys.stderr.isatty() if progress is None else progress
    bar = _Progress(test.params.max_strain, test.rows["axial_strain"][-1], enabled)
    try:
        test.run(out_p, max_steps=max_steps, progress=bar)
    finally:
        bar.close()
    if csv_p is not None:
        curves = test.curves()
        atomic_write(csv_p, lambda tmp: curves.to_csv(tmp, index=False))
    if plot_p is not None:
        from ..outputs import save_figure
        from .plots import plot_curves
        s = test.sample
        save_figure(plot_curves([(f"{s.get('protocol', '')} L={s.get('size', '')}", test.rows)],
                                f"strength {test.summary()['strength']:.3f}, "
                                f"I = {test.params.inertial_number:g}"), plot_p, dpi=130)
    if vtk_p is not None:
        from .vtk import export_vtk
        export_vtk(vtk_p, test.sim.state)
    _emit(test.summary(), json_p)

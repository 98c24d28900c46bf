"""Writing user-facing output files: checked paths, atomic writes, JSON-safe values.

Every command checks its output paths *before* computing (a bad ``--json``
directory fails at once, not after an hour), and writes each file through a
temporary file in the same directory renamed into place, so that an
interrupted run never leaves half a file.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from .errors import InputError


def output_path(path, option: str, suffixes: str | tuple[str, ...] | None = None) -> Path | None:
    """Validate an output path given to ``option``: its directory exists, it is not a
    directory, and (optionally) it ends in one of ``suffixes``; ``None`` passes through."""
    if path is None:
        return None
    p = Path(path)
    if isinstance(suffixes, str):
        suffixes = (suffixes,)
    if suffixes and p.suffix.lower() not in suffixes:
        raise InputError(f"option '{option}': expected a {' or '.join(suffixes)} file name, got '{path}'")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"option '{option}': directory '{parent}' does not exist")
    if p.is_dir():
        raise InputError(f"option '{option}': '{path}' is a directory")
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()


def atomic_write(path, write) -> None:
    """Call ``write(tmp_name)`` on a temporary file beside ``path``, then rename it to
    ``path``; on any failure the temporary file is removed and ``path`` is untouched."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".",
                               prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes it 0600: give it a new file's mode
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def jsonable(value):
    """JSON-safe copy: numpy scalars and arrays to Python, NaN and inf to None, recursively."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def dumps(obj) -> str:
    """Indented strict JSON of ``jsonable(obj)``."""
    return json.dumps(jsonable(obj), indent=2, allow_nan=False)


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (see :func:`atomic_write`)."""
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def write_json(path, obj) -> None:
    """Write ``obj`` as strict JSON, atomically."""
    write_text(path, dumps(obj) + "\n")


def save_figure(fig, path, dpi: int = 110) -> None:
    """Save a matplotlib Figure to ``path`` (format from its suffix), atomically; a pyplot
    figure is closed afterwards."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt))
    if getattr(fig.canvas, "manager", None) is not None:  # made by pyplot: release it
        import matplotlib.pyplot as plt

        plt.close(fig)


def write_sample_outputs(result, *, json_path=None, fields_path=None, table_path=None,
                         plot_path=None, plot=None) -> None:
    """Write one simulated sample (:class:`sizeeffect.result.SampleResult`): its fields as
    ``.npz``, its curves as CSV, the Figure ``plot(result)``, and its scalars as JSON
    (printed on stdout when no JSON path is given); every file atomically."""
    if fields_path is not None:
        atomic_write(fields_path, lambda t: np.savez_compressed(t, **result.fields))
    if table_path is not None:
        atomic_write(table_path, lambda t: result.curves.to_csv(t, index=False))
    if plot_path is not None:
        save_figure(plot(result), plot_path)
    if json_path is not None:
        write_json(json_path, result.scalars)
    else:
        sys.stdout.write(dumps(result.scalars) + "\n")

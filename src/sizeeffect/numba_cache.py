"""Keep numba's on-disk cache of machine code honest across edits and upgrades.

numba (``cache=True``) keys a cached function on the source of *its own* file only: a kernel
compiled together with a jitted helper imported from another module keeps the old helper after
that module changes (numba's documented limitation), and ``pip install`` of a new version leaves
the old ``__pycache__/*.nbi|nbc`` files in place.  :func:`refresh` is called by each subpackage
that holds numba kernels (``dem``, ``lattice``) before they are imported: when any ``.py`` file
of the subpackage differs from what the cache was built from, the subpackage's cached machine
code is dropped and numba recompiles on first use.

Only the in-tree cache (``<package>/__pycache__``) is handled; with ``NUMBA_CACHE_DIR`` set, or
for a read-only install where numba falls back to its user-wide cache, clear that directory by
hand after an upgrade.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

STAMP = "sizeeffect-numba-sources.sha256"


def sources_digest(package_dir: Path) -> str:
    """SHA-256 over the names and bytes of the ``.py`` files of ``package_dir``."""
    h = hashlib.sha256()
    for path in sorted(Path(package_dir).glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def refresh(package_init) -> bool:
    """Drop the cached numba code of the subpackage whose ``__init__.py`` is ``package_init``
    if its sources changed; True if dropped."""
    package_dir = Path(package_init).parent
    cache = package_dir / "__pycache__"
    digest = sources_digest(package_dir)
    stamp = cache / STAMP
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:  # no stamp yet (first use, or a cache written before this check existed)
        pass
    try:
        cache.mkdir(exist_ok=True)
        for pattern in ("*.nbi", "*.nbc"):
            for f in cache.glob(pattern):
                f.unlink(missing_ok=True)
        tmp = cache / f"{STAMP}.{os.getpid()}.tmp"
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:  # read-only install: numba caches elsewhere (see the module docstring)
        return False
    return True

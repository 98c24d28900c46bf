"""Mesoscopic depinning models on an L x L periodic lattice (DESIGN section 4).

``effective_modulus(D, nu)``: self-consistent E_bar/E0 of a damage field.
Modules: kernels (Fourier multipliers), elasticity (exact FFT solver), damage (model),
plasticity (amorphous plasticity).
"""

from ..numba_cache import refresh as _refresh_numba_cache

_refresh_numba_cache(__file__)  # before any kernel is loaded from the cache

from .damage_fields import effective_modulus

__all__ = ["effective_modulus"]

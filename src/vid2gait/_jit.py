"""Optional Numba compilation of the tracker's per-pixel and per-point loops.

The tracker's inner loops (support-map rasterisation, the Gauss-Newton moments of the template points)
are written twice: in NumPy (the reference, always available) and as plain loops that Numba compiles.
:func:`compiled` returns the compiled loop, compiled once per process and cached on disk, or None where
Numba is not installed or ``VID2GAIT_NO_JIT=1`` is set; callers then take the NumPy path. Tests check
that both give the same results.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

__all__ = ["compiled", "enabled"]

logger = logging.getLogger(__name__)

_COMPILED: dict[Callable, Callable | None] = {}


def enabled() -> bool:
    """Whether compiled loops are used (Numba installed and ``VID2GAIT_NO_JIT`` unset)."""
    if os.environ.get("VID2GAIT_NO_JIT"):
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def compiled(fn: Callable) -> Callable | None:
    """``fn`` compiled by Numba (``njit(cache=True, nogil=True)``), or None (see the module docstring)."""
    if fn in _COMPILED:
        return _COMPILED[fn]
    out = None
    if enabled():
        import numba

        out = numba.njit(cache=True, nogil=True)(fn)
    _COMPILED[fn] = out
    return out

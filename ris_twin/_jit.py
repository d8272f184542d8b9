"""The numba decorator of the compiled kernels (``ris_twin.model._kernels``, ``ris_twin.sensors._kernels``).

numba is optional: without it (or with ``NUMBA_DISABLE_JIT=1``, which numba itself honours) the
kernels run as plain Python, with the same results, slowly. Compiled code is cached on disk
(``cache=True``), kept exact (``fastmath=False``) and raises no Python exceptions on float errors
(``error_model="numpy"``: division by zero gives inf/nan as in NumPy). Imports nothing of ours.
"""
from __future__ import annotations

from typing import Any

__all__ = ["HAVE_NUMBA", "njit"]

try:  # numba is optional: the kernels stay correct (but slow) without it.
    from numba import njit as _numba_njit

    def njit(fn: Any) -> Any:
        """Compile ``fn`` with the project's numba options."""
        return _numba_njit(cache=True, nogil=True, fastmath=False, error_model="numpy")(fn)

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    def njit(fn: Any) -> Any:
        """No numba: ``fn`` itself."""
        return fn

    HAVE_NUMBA = False

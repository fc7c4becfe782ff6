"""Optional just-in-time compilation of the per-step kernels (Numba).

The reduced impact model spends its time in a few scalar kernels that run once per time step
(the cup contacts of :mod:`cupmech.model.cup`, the implicit pneumatic step of
:mod:`cupmech.model.pneumatics`). They are written once, as plain Python over float64 NumPy
arrays and scalars, and compiled by Numba when it is installed (a core dependency). Without
Numba, or with the environment variable ``CUPMECH_NO_JIT=1``, the very same functions run as
Python: the results are the same, only slower (tests/test_jit.py checks both).

Compiled code is cached on disk next to the sources (``cache=True``, ``__pycache__``), so only
the first process on a machine pays the compilation (measured: 10 s before the first impact);
later processes load it (< 1 s with the imports). Where the package directory is read-only, set
``NUMBA_CACHE_DIR`` to a writable one, or every process compiles again.
"""

from __future__ import annotations

import os

__all__ = ["njit", "JIT_ENABLED"]


def _numba_njit():
    if os.environ.get("CUPMECH_NO_JIT", "").strip() not in ("", "0"):
        return None
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a core dependency
        return None
    return numba.njit


_NJIT = _numba_njit()

#: True when the kernels are compiled by Numba
JIT_ENABLED = _NJIT is not None


def njit(fn):
    """Compile ``fn`` with ``numba.njit(cache=True, fastmath=False)`` when available, else return it."""
    if _NJIT is None:
        return fn
    return _NJIT(cache=True, nogil=True)(fn)

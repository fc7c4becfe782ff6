"""Optional just-in-time compilation of the per-step kernels (Numba).

The reduced impact model spends its time in a few scalar kernels that run once per time step
(the cup contacts of :mod:`cupmech.model.cup`, the implicit pneumatic step of
:mod:`cupmech.model.pneumatics.kernels`). They are written once, as plain Python over float64 NumPy
arrays and scalars, and compiled by Numba when it is installed (a core dependency). Without
Numba, or with the environment variable ``CUPMECH_NO_JIT=1``, the very same functions run as
Python: the results are the same, only slower (tests/test_jit.py checks both).

Compiled code is cached on disk next to the sources (``cache=True``, ``__pycache__``), so only
the first process on a machine pays the compilation (measured: 10 s before the first impact);
later processes load it (< 1 s with the imports). Where the package directory is read-only, set
``NUMBA_CACHE_DIR`` to a writable one, or every process compiles again.

Numba keys a cached kernel on its own source file only: a cached caller (``prestep_kernel`` in
``impact.py``) is *not* recompiled when a callee in another module (``cup/evaluate.py``,
``pneumatics/kernels.py``) or a slot index it reads (``cup/slots.py``) changes, and would silently run the old callee. So the cache is keyed here on
a SHA-256 of all kernel modules (:data:`KERNEL_MODULES`): at the first decoration in a process,
before any kernel has run, a cache whose stamp does not match the sources is emptied and
restamped (tests/test_jit.py).
"""

from __future__ import annotations

import glob
import hashlib
import os

__all__ = ["njit", "JIT_ENABLED", "KERNEL_MODULES", "kernel_source_hash"]

#: the modules (in this package directory) whose functions are compiled by :func:`njit`
#: (paths relative to it; every module of the cup package, whose slot indices are compiled in, and
#: the orifice law whose constants the pneumatic kernels compile in)
KERNEL_MODULES = ("cup/__init__.py", "cup/slots.py", "cup/packing.py", "cup/table.py", "cup/chamber.py",
                  "cup/contact.py", "cup/lips.py", "cup/swing.py", "cup/constants.py", "cup/state.py",
                  "cup/evaluate.py", "cup/step.py", "airframe.py", "pneumatics/__init__.py",
                  "pneumatics/kernels.py", "../physics/pneumatic_laws.py", "impact.py",
                  "impact_full.py", "lip_loads.py", "_jit.py")

_STAMP = "cupmech-kernels.sha256"
_checked: set = set()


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


def kernel_source_hash() -> str:
    """SHA-256 (hex) of the sources of :data:`KERNEL_MODULES`, in that order."""
    here = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha256()
    for name in KERNEL_MODULES:
        h.update(name.encode())
        with open(os.path.join(here, name), "rb") as f:
            h.update(f.read())
    return h.hexdigest()


def _validate_cache(cache_path: str) -> None:
    """Empty the kernels' cache in ``cache_path`` unless it is stamped with the current sources."""
    if cache_path in _checked:
        return
    _checked.add(cache_path)
    digest = kernel_source_hash()
    stamp = os.path.join(cache_path, _STAMP)
    try:
        with open(stamp) as f:
            if f.read().strip() == digest:
                return
    except OSError:
        pass
    try:
        for name in KERNEL_MODULES:
            stem = os.path.splitext(os.path.basename(name))[0]
            for ext in ("nbi", "nbc"):
                for old in glob.glob(os.path.join(cache_path, f"{stem}.*.{ext}")):
                    os.remove(old)
        os.makedirs(cache_path, exist_ok=True)
        tmp = f"{stamp}.{os.getpid()}"
        with open(tmp, "w") as f:
            f.write(digest + "\n")
        os.replace(tmp, stamp)
    except OSError:  # read-only cache: Numba cannot write there either and compiles in memory
        pass


def njit(fn):
    """Compile ``fn`` with ``numba.njit(cache=True, fastmath=False)`` when available, else return it.

    The on-disk cache is validated against :func:`kernel_source_hash` before the first kernel of
    the process is decorated (compilation itself is lazy, at the first call).
    """
    if _NJIT is None:
        return fn
    disp = _NJIT(cache=True, nogil=True)(fn)
    cache_path = getattr(getattr(disp, "_cache", None), "_cache_path", None)
    if cache_path:
        _validate_cache(cache_path)
    return disp

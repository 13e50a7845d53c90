"""One place for the numba options of the simulator's kernels (``JIT_FLAGS``) and the
decorator that applies them.

:func:`jit` caches compiled kernels on disk when it can; where numba finds no writable cache
directory (read-only install, no writable HOME, an unwritable ``NUMBA_CACHE_DIR``) it raises
"cannot cache function" when the function is decorated. Then the kernel is compiled without
a cache instead: slower to start, same results. ``NUMBA_DISABLE_JIT=1`` runs everything as
plain Python (the coverage run).

:func:`inline_copy` inlines a shared step into its callers at numba's IR level; the
kernels paste their steps at the source level instead (:mod:`dfiglab.emt.splice`).
"""

from __future__ import annotations

import warnings

from numba import njit

__all__ = ["JIT_FLAGS", "jit", "inline_copy", "CACHE_FALLBACKS"]

JIT_FLAGS = {"cache": True, "nogil": True, "error_model": "numpy"}

CACHE_FALLBACKS: list[str] = []
"""Qualified names of the kernels compiled without a disk cache in this process."""


def jit(signature=None):
    """``numba.njit`` with :data:`JIT_FLAGS` (eager when ``signature`` is given), falling
    back to ``cache=False`` when numba cannot cache."""
    def decorate(fn):
        args = () if signature is None else (signature,)
        try:
            return njit(*args, **JIT_FLAGS)(fn)
        except RuntimeError as exc:
            if "cannot cache" not in str(exc):
                raise
            CACHE_FALLBACKS.append(fn.__qualname__)
            flags = dict(JIT_FLAGS, cache=False)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return njit(*args, **flags)(fn)
    return decorate


def inline_copy(fn):
    """A copy of the numba function (or plain function) ``fn`` that numba inlines into its
    callers (``inline="always"``, at the IR level; the same operations, so the same
    results): a call between separately compiled functions with array arguments costs
    ~70 ns. Not cached on its own (its callers are)."""
    py = getattr(fn, "py_func", fn)
    return njit(**dict(JIT_FLAGS, cache=False), inline="always")(py)

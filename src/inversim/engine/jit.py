"""How the numba kernels are compiled: inner kernels inline, entry points cached.

A call into a function that numba loaded from its on-disk cache cannot be inlined (only its
object code is there) and costs a reference-count round trip per array argument: with the
dozens of arrays of ``Model``, ``Data`` and ``Work`` that is about a microsecond per call,
measured, more than a whole revolute joint.  So every kernel used *inside* the right-hand side
is a plain ``@njit`` function, compiled into the entry point that calls it, where LLVM inlines
it; only the functions Python calls (``integrate``, ``evaluate_outputs``, ``project_entry``
...) are ``@entry``: ``njit(cache=True)``, compiled once per machine and loaded from the cache
afterwards.  A function needed in both roles has a plain version and an ``_entry`` twin.
numba keys each cache on its own source file: after editing an inner kernel, clear the caches
(``make clean-cache``) so the entry points that inline it are rebuilt.
"""

from __future__ import annotations

from numba import njit


def entry(fn):
    """Compile ``fn`` (a Python function or a numba dispatcher) as a cached entry point."""
    return njit(cache=True)(getattr(fn, "py_func", fn))

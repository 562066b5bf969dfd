"""How the numba kernels are compiled and cached.

Every kernel is ``njit(cache=True)``: compiled once per machine, loaded from numba's on-disk
cache afterwards.  Python calls a few of them (``integrate``, ``evaluate_outputs``, the
``*_entry`` names); :func:`entry` marks those.

Measured trade-off (``benchmarks/README.md``): a call between separately cached kernels
cannot be inlined and costs a reference-count round trip per array argument, so the
right-hand side pays a few microseconds of call overhead; compiling the inner kernels into
each entry point instead (so LLVM may inline them) made the cached objects ten times larger
(4.5 MB), a fresh process then took 4 s instead of 0.5 s to load them, and the kernels did
not get faster because the dispatchers are too large to be inlined.  The next step is a
model-specific right-hand side generated as one kernel (see the issue notes).

numba keys each cache on its own source file: after editing a kernel, clear the caches
(``make clean-cache``) so that the kernels calling it are rebuilt.
"""

from __future__ import annotations

from numba import njit


def entry(fn):
    """A cached kernel for calls from Python (the kernel itself when it already is one)."""
    if hasattr(fn, "py_func"):
        return fn
    return njit(cache=True)(fn)

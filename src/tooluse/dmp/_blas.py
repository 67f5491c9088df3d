"""Run a small LAPACK call single-threaded (numpy's bundled OpenBLAS, found through ctypes).

The fit operator's pseudo-inverse is an SVD of a tall ``(n, n_basis)`` matrix. With
multi-threaded OpenBLAS on a small machine whose cores are busy, that SVD is measured at
0.2-0.7 s instead of 1.5-4 ms single-threaded (the threads wait for each other; see
``docs/model.md``). :func:`single_threaded` sets OpenBLAS to one thread for the duration of
the block and restores the previous count. When the library or its functions cannot be
found (another BLAS, another build), it does nothing.

The thread count is process-wide: BLAS calls made by other threads during the block also
run on one thread.
"""

from __future__ import annotations

import ctypes
import glob
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import Any

import numpy as np

#: (getter, setter) names tried, in order: numpy's scipy-openblas builds (64-bit ints), then
#: a plain OpenBLAS.
_SYMBOLS = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)

_LOCK = threading.Lock()


@lru_cache(maxsize=1)
def _openblas() -> tuple[Any, Any] | None:
    """The getter and setter of numpy's OpenBLAS thread count, or None."""
    folder = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    for path in sorted(glob.glob(os.path.join(folder, "*openblas*.so*"))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get_name, set_name in _SYMBOLS:
            getter = getattr(lib, get_name, None)
            setter = getattr(lib, set_name, None)
            if getter is not None and setter is not None:
                getter.restype = ctypes.c_int
                getter.argtypes = []
                setter.restype = None
                setter.argtypes = [ctypes.c_int]
                return getter, setter
    return None


@contextmanager
def single_threaded() -> Iterator[None]:
    """Run the block with OpenBLAS on one thread (a no-op when it cannot be controlled)."""
    funcs = _openblas()
    if funcs is None:
        yield
        return
    getter, setter = funcs
    with _LOCK:
        previous = int(getter())
        if previous > 1:
            setter(1)
        try:
            yield
        finally:
            if previous > 1:
                setter(previous)

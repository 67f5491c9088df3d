"""The compiled pair queries: the IK's hottest loops in C, bit for bit the Python ones.

:class:`tooluse.sim.ik._PairLimit` asks MuJoCo's ``mj_geomDistance`` for every
pre-filtered pair and builds one damper row per pair in reach, every IK iteration; the
clearance query (:meth:`tooluse.sim.collision.CollisionModel.clearances`: the plan check's
scan, the transit planner, the teacher) looks for the closest pair of each class. In
Python these loops were about a third of an episode's time. ``_native/pair_rows.c`` runs the
same floating-point operations in the same order (``tests/sim/test_native_rows.py`` compares
them bit for bit in random poses); the rows' pre-filter is tighter (each geom's box against
the other's bounding sphere) and drops only pairs out of reach, which give no row
(``tests/sim/test_prefilter_identity.py``: whole episodes with every pair asked in Python).

The C file is compiled on first use with the machine's C compiler (``$CC``, else ``cc``,
``gcc`` or ``clang``) into a cache folder (``$TOOLUSE_CACHE``, else
``$XDG_CACHE_HOME/tooluse``, else ``~/.cache/tooluse``), named by a digest of the source and
the flags, and written atomically, so concurrent workers never load a half-written file.
It needs no MuJoCo header: MuJoCo's functions are passed in as pointers, taken from the
``libmujoco`` that the ``mujoco`` package loaded. Where no compiler works, or with
``TOOLUSE_NATIVE=0``, the Python code runs instead, with the same results; :func:`status`
says which is in use and why.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np

log = logging.getLogger(__name__)

SOURCE = Path(__file__).parent / "_native" / "pair_rows.c"
#: no fused multiply-adds and no fast maths: the C code must round as Python does
CFLAGS = ("-O2", "-fPIC", "-shared", "-std=c99", "-ffp-contract=off", "-fno-fast-math")

GEOM_DISTANCE = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p,
                                 ctypes.c_int, ctypes.c_int, ctypes.c_double,
                                 ctypes.POINTER(ctypes.c_double))


class PairSetup(ctypes.Structure):
    """``pair_setup`` of pair_rows.c: the pairs' constant arrays."""

    _fields_ = [("npairs", ctypes.c_int), ("nv", ctypes.c_int)] + [
        (name, ctypes.c_void_p) for name in (
            "g1", "g2", "b1", "b2", "mv1", "mv2", "kind", "reach", "cut", "margin", "rsum2",
            "plane_reach", "far", "h1", "h2", "rb1", "rb2")
    ]


def cache_dir() -> Path:
    """Where the compiled library is kept (see the module docstring)."""
    if os.environ.get("TOOLUSE_CACHE"):
        return Path(os.environ["TOOLUSE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tooluse"


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def _libmujoco() -> ctypes.CDLL:
    folder = os.path.dirname(mujoco.__file__)
    patterns = {"darwin": "libmujoco*.dylib", "win32": "mujoco*.dll"}
    found = sorted(glob.glob(os.path.join(folder, patterns.get(sys.platform, "libmujoco.so*"))))
    if not found:
        raise OSError(f"no libmujoco next to the mujoco package in {folder}")
    return ctypes.CDLL(found[0])


def _build() -> tuple[ctypes.CDLL, int, int]:
    """The compiled library and the addresses of mj_geomDistance and mj_jac."""
    if not hasattr(mujoco.MjModel, "_address") or not hasattr(mujoco.MjData, "_address"):
        raise OSError(f"mujoco {mujoco.__version__} does not expose its structs' addresses")
    source = SOURCE.read_bytes()
    cc = _compiler()
    if cc is None:
        raise OSError("no C compiler found (set CC, or install cc/gcc/clang)")
    machine = (sys.platform, platform.machine(), sys.implementation.cache_tag)
    tag = hashlib.sha256(source + " ".join((cc, *CFLAGS, *machine)).encode()).hexdigest()
    folder = cache_dir()
    target = folder / f"pair_rows-{tag[:16]}.so"
    if not target.exists():
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".pair_rows-", suffix=".so")
        os.close(fd)
        try:
            done = subprocess.run([cc, *CFLAGS, str(SOURCE), "-o", tmp, "-lm"],
                                  capture_output=True, text=True, timeout=120)
            if done.returncode != 0:
                raise OSError(f"{cc} failed: {done.stderr.strip()[-500:]}")
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    lib = ctypes.CDLL(str(target))
    fn = lib.tooluse_pair_rows
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.POINTER(PairSetup), ctypes.c_void_p, ctypes.c_void_p,
                   ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                   ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_void_p,
                   ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    closest = lib.tooluse_closest
    closest.restype = None
    closest.argtypes = [ctypes.POINTER(PairSetup), ctypes.c_void_p, ctypes.c_void_p,
                        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int,
                        ctypes.c_void_p, ctypes.c_void_p]
    mj = _libmujoco()
    addresses = [ctypes.cast(getattr(mj, name), ctypes.c_void_p).value
                 for name in ("mj_geomDistance", "mj_jac")]
    if not all(addresses):
        raise OSError("libmujoco has no mj_geomDistance or mj_jac")
    return lib, int(addresses[0] or 0), int(addresses[1] or 0)


@functools.lru_cache(maxsize=1)
def _loaded() -> tuple[tuple[ctypes.CDLL, int, int] | None, str]:
    if os.environ.get("TOOLUSE_NATIVE", "1").strip().lower() in ("0", "false", "no", "off"):
        return None, "off (TOOLUSE_NATIVE=0)"
    try:
        return _build(), "compiled"
    except (OSError, subprocess.SubprocessError, AttributeError) as exc:
        log.info("compiled collision rows unavailable, using Python: %s", exc)
        return None, f"unavailable ({exc})"


def available() -> bool:
    """Whether the compiled rows are in use in this process."""
    return _loaded()[0] is not None


def status() -> str:
    """``"compiled"``, or why the Python code runs instead."""
    return _loaded()[1]


class NativePairs:
    """The compiled queries of one pair set: the damper rows (:meth:`rows`) and the closest
    pair per class (:meth:`closest`)."""

    def __init__(self, model: mujoco.MjModel, arrays: dict[str, np.ndarray],
                 pair_class: np.ndarray | None = None) -> None:
        loaded = _loaded()[0]
        if loaded is None:
            raise OSError(f"the compiled rows are {status()}")
        self._fn = loaded[0].tooluse_pair_rows
        self._closest = loaded[0].tooluse_closest
        self.geom_distance, self._jac = loaded[1], loaded[2]
        self.model = model
        self._m = int(model._address)
        self._keep = arrays  # the setup points into these
        n = len(arrays["g1"])
        self._setup = PairSetup(n, int(model.nv), *(
            int(arrays[field[0]].ctypes.data) for field in PairSetup._fields_[2:]))
        self._rows = np.zeros((max(1, n), model.nv))
        self._bounds = np.zeros(max(1, n))
        self._jac1 = np.zeros((3, model.nv))
        self._jac2 = np.zeros((3, model.nv))
        self._out = tuple(int(a.ctypes.data) for a in (self._jac1, self._jac2, self._rows,
                                                        self._bounds))
        self._data: mujoco.MjData | None = None
        self._data_ptrs = (0, 0, 0)
        self.prefilter = True
        # the closest-pair query: each pair's class index (0..nclass-1) and the results
        self._class = np.ascontiguousarray(
            np.zeros(n) if pair_class is None else pair_class, dtype=np.int32)
        self.nclass = int(self._class.max()) + 1 if n else 0
        self._best_dist = np.zeros(max(1, self.nclass))
        self._best_pair = np.zeros(max(1, self.nclass), dtype=np.int32)

    def _pointers(self, data: mujoco.MjData) -> tuple[int, int, int]:
        if data is not self._data:
            # MjData's arrays live as long as it does: their addresses, once
            self._data = data
            self._data_ptrs = (int(data._address), int(data.geom_xpos.ctypes.data),
                               int(data.geom_xmat.ctypes.data))
        return self._data_ptrs

    def closest(self, data: mujoco.MjData, near: np.ndarray,
                geom_distance: int | None = None) -> list[tuple[int, float, int]]:
        """``(class index, distance, pair index)`` of the closest pair of each class, the
        pairs ``near`` (bool, per pair: the caller's pre-filter) asked (the loop of
        :meth:`tooluse.sim.collision.CollisionModel.clearances`)."""
        d = self._pointers(data)[0]
        # a bool array is one byte per pair already: its bytes as the uint8 mask, no copy
        mask = np.ascontiguousarray(near, dtype=np.bool_).view(np.uint8)
        self._closest(ctypes.byref(self._setup), self._m, d,
                      geom_distance or self.geom_distance, mask.ctypes.data,
                      self._class.ctypes.data, self.nclass, self._best_dist.ctypes.data,
                      self._best_pair.ctypes.data)
        return [(c, float(self._best_dist[c]), int(self._best_pair[c]))
                for c in range(self.nclass) if self._best_pair[c] >= 0]

    def rows(self, data: mujoco.MjData, gain: float, push: float,
             geom_distance: int | None = None) -> tuple[np.ndarray | None, np.ndarray]:
        """``G`` and ``h`` of the damper rows in ``data``'s pose (None: no pair in reach);
        ``geom_distance``: another function's address in place of ``mj_geomDistance``
        (tests)."""
        d, xpos, xmat = self._pointers(data)
        j1, j2, rows, bounds = self._out
        n = self._fn(ctypes.byref(self._setup), self._m, d,
                     geom_distance or self.geom_distance, self._jac, xpos, xmat, gain, push,
                     1 if self.prefilter else 0, j1, j2, rows, bounds)
        if n == 0:
            return None, np.zeros(0)
        return self._rows[:n].copy(), self._bounds[:n].copy()

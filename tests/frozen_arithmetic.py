"""Values frozen bit for bit, per machine arithmetic.

Bit-identical results hold on one machine, not across machines: numpy picks its SIMD
kernels (AVX2, AVX-512, their vector sin/cos/exp) and OpenBLAS its core kernels by CPU at
run time, so the same code gives results a few ulps apart on another CPU, and a simulated
episode amplifies those into other digests. A frozen value is therefore stored with the
*probe* of the machine that froze it: a digest of the numerical kernels the simulator
uses (numpy's reductions, vector maths and small dense linear algebra, scipy's rotations,
MuJoCo's physics and distances, DAQP), none of which the speed work touches.

:func:`check_frozen` compares with the set frozen on a machine of the same probe. On a
machine of another probe it accepts a value equal to some frozen set's (the machine
computes as that one did) and otherwise skips, saying so: there the frozen values say
nothing, and the fast paths' own tests (``tests/sim/test_ik_fast_paths.py``,
``tests/sim/test_prefilter_identity.py``) still compare them with the straightforward code
on that machine. A new machine's set is added (:func:`add_set`) by running the frozen
*code* (the commit the set names) there, never the code under test.
"""

from __future__ import annotations

import hashlib
import json
import platform
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest


def probe() -> str:
    """sha256 of what this machine's numerical kernels compute for fixed inputs."""
    import daqp
    import mujoco
    from scipy.spatial.transform import Rotation

    h = hashlib.sha256()

    def add(value: Any) -> None:
        arr = np.ascontiguousarray(value)
        h.update(f"{arr.dtype.str}:{arr.shape}".encode())
        h.update(arr.tobytes())

    rng = np.random.default_rng(20261223)
    x = rng.uniform(-3.0, 3.0, 4099)
    for fn in (np.sin, np.cos, np.tan, np.exp, np.log1p, np.arctan, np.arccos, np.sqrt):
        add(fn(np.abs(x) / 3.0 if fn in (np.arccos, np.sqrt, np.log1p) else x))
    add(np.arctan2(x, x[::-1]))
    add(np.sum(x))
    add(np.cumsum(x))
    a = rng.normal(size=(19, 19))
    b = rng.normal(size=(19, 45))
    add(a @ b)
    add(b.T @ a @ b)
    add(np.einsum("ij,ij->i", b.T, b.T))
    add(np.linalg.norm(b, axis=0))
    add(np.linalg.solve(a @ a.T + np.eye(19), b))
    add(np.linalg.eigh(a + a.T)[0])
    add(np.linalg.svd(b, compute_uv=False))
    add(Rotation.from_rotvec(b[:3].T).as_quat())
    add((Rotation.from_rotvec(b[:3].T) * Rotation.from_rotvec(b[3:6].T)).as_rotvec())
    # a small QP as the IK poses them
    hess = a @ a.T + np.eye(19)
    res = daqp.solve(hess, b[:, 0], b[:, 1:20].T.copy(), np.ones(19), np.full(19, -1e30),
                     np.zeros(19, dtype=np.int32), primal_start=None)
    add(np.asarray(res[0]))
    # MuJoCo: a chain of capsules and boxes falling and colliding, and their distances
    model = mujoco.MjModel.from_xml_string(_MJCF)
    data = mujoco.MjData(model)
    fromto = np.zeros(6)
    for step in range(400):
        data.ctrl[:] = np.sin(0.01 * step * np.arange(1, model.nu + 1))
        mujoco.mj_step(model, data)
        if step % 50 == 0:
            for g1 in range(model.ngeom):
                for g2 in range(g1 + 1, model.ngeom):
                    add(mujoco.mj_geomDistance(model, data, g1, g2, 0.5, fromto))
                    add(fromto)
    add(data.qpos)
    add(data.qvel)
    return h.hexdigest()


_MJCF = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <geom type="plane" size="2 2 0.1"/>
    <geom type="box" size="0.3 0.2 0.1" pos="0.4 0 0.1" euler="0 0 0.3"/>
    <body pos="0 0 0.6">
      <joint name="a" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>
      <body pos="0.4 0 0">
        <joint name="b" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" fromto="0 0 0 0.3 0 0" size="0.035"/>
        <body pos="0.3 0 0">
          <joint name="c" type="hinge" axis="1 0 0"/>
          <geom type="box" size="0.05 0.03 0.02"/>
          <geom type="sphere" size="0.03" pos="0.06 0 0"/>
        </body>
      </body>
    </body>
    <body pos="0.2 0.3 0.5">
      <freejoint/>
      <geom type="box" size="0.04 0.05 0.06" euler="0.2 0.4 0.1"/>
    </body>
  </worldbody>
  <actuator>
    <position joint="a" kp="50"/>
    <position joint="b" kp="30"/>
    <position joint="c" kp="10"/>
  </actuator>
</mujoco>
"""


def machine() -> str:
    """What the frozen set says of the machine it was frozen on (informative only)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import mujoco

    return f"{cpu}, {platform.machine()}, numpy {np.__version__}, mujoco {mujoco.__version__}"


def frozen_here(sets: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The set frozen on a machine of this machine's probe, or None."""
    mine = probe()
    return next((s for s in sets if s.get("probe") == mine), None)


def check_frozen(got: Any, sets: list[dict[str, Any]], field: str, what: str,
                 compare: Callable[[Any, Any], None] | None = None) -> None:
    """Assert ``got`` equals the ``field`` of the set frozen on a machine of this probe
    (with ``compare(got, frozen)``, which raises with a diagnosis, if given); skip where no
    set applies (see the module docstring)."""
    here = frozen_here(sets)
    if here is not None:
        if compare is not None:
            compare(got, here[field])
        assert got == here[field], f"{what} differs from the set frozen on this machine"
        return
    if any(got == s[field] for s in sets):
        return
    pytest.skip(
        f"{what}: this machine's arithmetic (probe {probe()[:12]}, {machine()}) is not that "
        f"of any of the {len(sets)} machines the values were frozen on; the fast paths' own "
        "tests compare them with the straightforward code here (tests/frozen_arithmetic.py)"
    )


def add_set(path: Path, field: str, value: Any, frozen_from: str) -> None:
    """Store ``value`` as this machine's set in the sets file ``path`` (replacing an earlier
    set of this probe)."""
    doc = json.loads(path.read_text())
    mine = probe()
    doc["sets"] = [s for s in doc["sets"] if s.get("probe") != mine]
    doc["sets"].append({"probe": mine, "machine": machine(), "frozen_from": frozen_from,
                        field: value})
    path.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")

"""The compiled collision rows (tooluse.sim.native) are the Python rows bit for bit, in
random poses, with and without their box pre-filter, for touching pairs too; where they
cannot be built the Python rows run, and the reason is told."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tooluse.sim import native
from tooluse.sim.collision import INTERACTION_PHASES, build_collision_model
from tooluse.sim.ik import COLLISION_PUSH, COLLISION_TIME_CONSTANT, ArmIK
from tooluse.sim.scene import build_scene

from .test_ik_fast_paths import _random_pose

HAVE_CC = any(shutil.which(c) for c in ("cc", "gcc", "clang"))
needs_native = pytest.mark.skipif(not native.available(),
                                  reason=f"compiled rows: {native.status()}")
SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def scene():
    return build_scene("tacker", "left")


def _limit(scene, arm: str, phase: str):  # type: ignore[no-untyped-def]
    ik = ArmIK(arm, collision=build_collision_model(scene))
    ik.set_interaction(phase)
    return ik, ik._limits(with_velocity=True)[-1]


def _same(a: tuple, b: tuple) -> None:  # type: ignore[type-arg]
    (ga, ha), (gb, hb) = a, b
    assert (ga is None) == (gb is None)
    if ga is not None:
        assert ga.shape == gb.shape
        assert ga.tobytes() == gb.tobytes()
        assert ha.tobytes() == hb.tobytes()


@pytest.mark.skipif(not HAVE_CC or os.environ.get("TOOLUSE_NATIVE") == "0",
                    reason="no C compiler here, or TOOLUSE_NATIVE=0")
def test_the_rows_compile_where_there_is_a_compiler() -> None:
    assert native.available(), native.status()
    assert native.status() == "compiled"


@needs_native
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), phase=st.sampled_from(INTERACTION_PHASES),
       arm=st.sampled_from(["left", "right"]), prefilter=st.booleans())
def test_compiled_rows_are_the_python_rows(scene, seed, phase, arm, prefilter) -> None:
    rng = np.random.default_rng(seed)
    ik, limit = _limit(scene, arm, phase)
    assert limit.native is not None
    limit.native.prefilter = prefilter
    for _ in range(4):
        _random_pose(ik, rng)
        data = ik.configuration.data
        _same(limit.rows(data, 0.01), limit.python_rows(data, 0.01))
        _same(limit.rows(data, 0.002), limit.python_rows(data, 0.002))


@needs_native
@pytest.mark.parametrize("phase", INTERACTION_PHASES)
@pytest.mark.parametrize("arm", ["left", "right"])
def test_compiled_rows_in_many_poses(scene, arm: str, phase: str) -> None:
    """150 random poses per arm and phase, several hundred rows: a one-ulp difference in
    any pair's normal or bound shows (a reordered sum in the normal's length does, in
    about one pose in twenty)."""
    rng = np.random.default_rng(7)
    ik, limit = _limit(scene, arm, phase)
    rows = 0
    for _ in range(150):
        _random_pose(ik, rng)
        data = ik.configuration.data
        got = limit.rows(data, 0.01)
        _same(got, limit.python_rows(data, 0.01))
        rows += 0 if got[0] is None else len(got[0])
    assert rows >= 100


@needs_native
def test_compiled_rows_of_touching_pairs_are_the_python_ones(scene, monkeypatch) -> None:
    """Pairs whose closest points coincide (no normal: the centres' line is used): a
    distance function that makes every other pair in reach touch, given to both."""
    import mujoco

    real_c = ctypes.cast(ctypes.c_void_p(native._loaded()[0][1]), native.GEOM_DISTANCE)
    touched = []

    @native.GEOM_DISTANCE
    def touching_c(m, d, g1, g2, distmax, fromto):  # type: ignore[no-untyped-def]
        dist = real_c(m, d, g1, g2, distmax, fromto)
        if (g1 + g2) % 2 == 0 and dist < distmax:
            for i in range(3):
                fromto[3 + i] = fromto[i]
            touched.append((g1, g2))
            return 0.0
        return dist

    real_py = mujoco.mj_geomDistance

    def touching_py(model, data, g1, g2, distmax, fromto):  # type: ignore[no-untyped-def]
        dist = real_py(model, data, g1, g2, distmax, fromto)
        if (g1 + g2) % 2 == 0 and dist < distmax:
            fromto[3:] = fromto[:3]
            return 0.0
        return dist

    monkeypatch.setattr(mujoco, "mj_geomDistance", touching_py)
    address = ctypes.cast(touching_c, ctypes.c_void_p).value
    rng = np.random.default_rng(5)
    ik, limit = _limit(scene, "left", "free")
    compared = 0
    for _ in range(20):
        _random_pose(ik, rng)
        data = ik.configuration.data
        got = limit.native.rows(data, min(1.0, 0.01 / COLLISION_TIME_CONSTANT),
                                COLLISION_PUSH, geom_distance=address)
        want = limit.python_rows(data, 0.01)
        _same(got, want)
        compared += 0 if want[0] is None else len(want[0])
    assert compared >= 3
    assert len(touched) >= 4


def _status_in_subprocess(env: dict[str, str]) -> str:
    code = "from tooluse.sim import native; print(native.status())"
    src = str(Path(__file__).resolve().parents[2] / "src")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": src, **env}, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_the_python_rows_run_when_told_to_or_when_nothing_compiles(tmp_path: Path) -> None:
    assert _status_in_subprocess({"TOOLUSE_NATIVE": "0"}) == "off (TOOLUSE_NATIVE=0)"
    broken = _status_in_subprocess({"TOOLUSE_NATIVE": "1", "CC": "/bin/false",
                                    "TOOLUSE_CACHE": str(tmp_path / "cache"), "PATH": ""})
    assert broken.startswith("unavailable ("), broken
    assert not any((tmp_path / "cache").glob("*.so"))  # nothing half-written left behind


@needs_native
@pytest.mark.parametrize("phase", INTERACTION_PHASES)
@pytest.mark.parametrize("arm", [None, "left", "right"])
def test_compiled_closest_pairs_are_the_python_ones(scene, arm, phase) -> None:
    """The clearance query's closest pair per class (distance and pair), in 200 random
    poses, for every class and for a subset of them."""
    rng = np.random.default_rng(11)
    cm = build_collision_model(scene)
    ik = ArmIK("left", collision=cm)
    compared = 0
    for i in range(200):
        _random_pose(ik, rng)
        cm.set_state({a: ik._full[cm.arm_qpos[a]] for a in ("left", "right")},
                     {"left": float(rng.uniform()), "right": float(rng.uniform())})
        classes = None if i % 3 else ("arm", "tool")
        got = cm.clearances(arm, phase, classes)
        key = next(k for k in cm._arrays
                   if k[1] == phase and k[2] == (None if classes is None else tuple(classes))
                   and k[0] == (("left", "right") if arm is None else (arm,)))
        arrays = cm._arrays[key]
        compiled = arrays.native_pairs(cm.model)
        assert compiled is not None
        python = cm._closest_python(arrays)
        want = [(c, python[c]) for c in dict.fromkeys(arrays.pair_class) if c in python]
        mine = compiled.closest(cm.data, arrays.candidates(cm.data))
        assert [(arrays.pair_class[k], d, k) for _c, d, k in mine] == [
            (c, d, k) for c, (d, k) in want]
        assert {c.pair_class: c.distance for c in got} == {c: d for c, (d, _k) in want}
        compared += sum(d < arrays.reach[k] for _c, (d, k) in want)
    assert compared >= 8  # classes with a pair in reach, not only at their bound

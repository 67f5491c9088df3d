"""The IK's fast paths compute exactly what the straightforward code computes: the
collision rows of all pairs at once against one pair at a time, the direct DAQP solve
against ``mink.solve_ik``, the clearance query against a loop over every pair; bit for
bit, in random poses (joints anywhere in their range, fingers anywhere, every phase)."""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.frames import Pose
from tooluse.sim.collision import INTERACTION_PHASES, PAIR_CLASSES, build_collision_model
from tooluse.sim.ik import (
    COLLISION_PUSH,
    COLLISION_TIME_CONSTANT,
    VELOCITY_LIMITS,
    ArmIK,
    _unit_quat,
    solve_ik_daqp,
)
from tooluse.sim.robot import ARM_JOINTS
from tooluse.sim.scene import build_scene

SEEDS = st.integers(0, 2**32 - 1)
SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def scene():
    return build_scene("drill", "right")


def _random_pose(ik: ArmIK, rng: np.random.Generator) -> None:
    cm = ik.collision
    assert cm is not None
    lo, hi = cm.model.jnt_range[:, 0], cm.model.jnt_range[:, 1]
    q = {}
    for arm in ("left", "right"):
        ids = [cm.model.joint(int(j)).id for j in range(cm.model.njnt)
               if int(cm.model.jnt_qposadr[j]) in set(cm.arm_qpos[arm].tolist())]
        q[arm] = rng.uniform(lo[ids], hi[ids]) * 0.6
    ik.set_world(q, {"left": float(rng.uniform()), "right": float(rng.uniform())})
    ik._set_q(q[ik.arm])


def _reference_rows(limit, data: mujoco.MjData, dt: float):  # type: ignore[no-untyped-def]
    """The rows one pair at a time (the code before the speed work)."""
    model, pairs = limit.model, limit._pairs
    xpos, body = data.geom_xpos, model.geom_bodyid
    near = pairs.candidates(data)
    rows, bounds = [], []
    fromto, jac1, jac2 = np.empty(6), np.empty((3, model.nv)), np.empty((3, model.nv))
    gain = min(1.0, dt / COLLISION_TIME_CONSTANT)
    for k in np.flatnonzero(near).tolist():
        g1, g2 = int(pairs.g1[k]), int(pairs.g2[k])
        reach = float(pairs.reach[k])
        dist = mujoco.mj_geomDistance(model, data, g1, g2, reach, fromto)
        if dist >= reach - 1e-12:
            continue
        normal = fromto[3:] - fromto[:3]
        norm = float(np.linalg.norm(normal))
        sign = -1.0 if dist >= 0 else 1.0
        if norm < 1e-12:
            normal = xpos[g2] - xpos[g1]
            norm = float(np.linalg.norm(normal))
            sign = -1.0
            if norm < 1e-12:
                continue
        normal = normal / norm
        b1, b2 = int(body[g1]), int(body[g2])
        row = np.zeros(model.nv)
        if limit._moves[b2]:
            mujoco.mj_jac(model, data, jac2, None, fromto[3:], b2)
            row += normal @ jac2
        if limit._moves[b1]:
            mujoco.mj_jac(model, data, jac1, None, fromto[:3], b1)
            row -= normal @ jac1
        rows.append(sign * row)
        bounds.append(max(gain * (dist - float(pairs.margin[k])), -COLLISION_PUSH))
    return (np.array(rows), np.array(bounds)) if rows else (None, np.zeros(0))


@SETTINGS
@given(seed=SEEDS, phase=st.sampled_from(INTERACTION_PHASES),
       arm=st.sampled_from(["left", "right"]))
def test_collision_rows_are_bit_identical_to_one_pair_at_a_time(scene, seed, phase, arm) -> None:
    rng = np.random.default_rng(seed)
    ik = ArmIK(arm, collision=build_collision_model(scene))
    ik.set_interaction(phase)
    limit = ik._limits(with_velocity=True)[-1]
    for _ in range(4):
        _random_pose(ik, rng)
        data = ik.configuration.data
        got, got_h = limit.rows(data, 0.01)
        want, want_h = _reference_rows(limit, data, 0.01)
        if want is None:
            assert got is None
            continue
        assert got is not None
        assert got.tobytes() == want.tobytes()
        assert got_h.tobytes() == want_h.tobytes()


@SETTINGS
@given(seed=SEEDS, aware=st.booleans())
def test_direct_daqp_solve_is_bit_identical_to_mink(scene, seed, aware) -> None:
    rng = np.random.default_rng(seed)
    ik = ArmIK("right", collision=build_collision_model(scene)) if aware else ArmIK("right")
    if aware:
        _random_pose(ik, rng)
    else:
        lo, hi = ik.model.jnt_range[:, 0], ik.model.jnt_range[:, 1]
        ik._set_q(rng.uniform(lo, hi) * 0.6)
    pose = ik._site_pose()
    ik.frame_task.set_target(mink.SE3(np.concatenate(
        [[pose.quaternion[3], *pose.quaternion[:3]], pose.position + rng.normal(0, 0.03, 3)])))
    tasks = [ik.frame_task, ik.posture_task]
    limits = ik._limits(with_velocity=True)
    constraints = ik._constraints or None
    try:
        want = mink.solve_ik(ik.configuration, tasks, 0.01, solver="daqp", damping=ik.damping,
                             limits=limits, constraints=constraints)
    except mink.NoSolutionFound:
        with pytest.raises(mink.NoSolutionFound):
            solve_ik_daqp(ik.configuration, tasks, 0.01, damping=ik.damping, limits=limits,
                          constraints=constraints)
        return
    got = solve_ik_daqp(ik.configuration, tasks, 0.01, damping=ik.damping, limits=limits,
                        constraints=constraints)
    assert got.tobytes() == want.tobytes()


def _reference_clearances(cm, arrays):  # type: ignore[no-untyped-def]
    best: dict[str, tuple[float, int]] = {}
    fromto = np.empty(6)
    near = arrays.candidates(cm.data)
    for k in range(len(arrays)):
        cls, cap = arrays.pair_class[k], float(arrays.reach[k])
        if near[k]:
            dist = float(mujoco.mj_geomDistance(cm.model, cm.data, int(arrays.g1[k]),
                                                int(arrays.g2[k]), cap, fromto))
        elif cls in best:
            continue
        else:
            dist = cap
        if cls not in best or dist < best[cls][0]:
            best[cls] = (dist, k)
    return [(c, best[c][0], int(arrays.g1[best[c][1]]), int(arrays.g2[best[c][1]]))
            for c in PAIR_CLASSES if c in best]


@SETTINGS
@given(seed=SEEDS, phase=st.sampled_from(INTERACTION_PHASES))
def test_clearances_equal_a_loop_over_every_pair(scene, seed, phase) -> None:
    rng = np.random.default_rng(seed)
    cm = build_collision_model(scene)
    ik = ArmIK("left", collision=cm)
    for _ in range(3):
        _random_pose(ik, rng)
        cm.set_state({a: ik._full[cm.arm_qpos[a]] for a in ("left", "right")},
                     {"left": float(rng.uniform()), "right": float(rng.uniform())})
        got = cm.clearances(None, phase)
        arrays = next(a for key, a in cm._arrays.items() if key[1] == phase and key[2] is None
                      and len(key[0]) == 2)
        want = _reference_clearances(cm, arrays)
        assert [(c.pair_class, c.distance) for c in got] == [(w[0], w[1]) for w in want]
        assert [(c.body_a, c.body_b) for c in got] == [
            (cm._body_name(w[2]), cm._body_name(w[3])) for w in want]


def test_rows_in_poses_with_many_pairs_in_reach(scene) -> None:
    """Fixed poses where several pairs are in reach (so rows, not only empty sets, are
    compared)."""
    rng = np.random.default_rng(7)
    ik = ArmIK("right", collision=build_collision_model(scene))
    limit = ik._limits(with_velocity=True)[-1]
    counts = []
    for _ in range(20):
        _random_pose(ik, rng)
        got, got_h = limit.rows(ik.configuration.data, 0.01)
        want, want_h = _reference_rows(limit, ik.configuration.data, 0.01)
        counts.append(0 if want is None else len(want))
        if want is not None:
            assert got is not None
            assert (got.tobytes(), got_h.tobytes()) == (want.tobytes(), want_h.tobytes())
    assert max(counts) >= 3


def _random_unit_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def test_unit_quat_is_scipys_normalisation() -> None:
    """``_unit_quat`` is what ``Rotation.from_quat`` stores (and numpy's norm of 4 values
    sums in the order it assumes), for quaternions of any norm near 1."""
    rng = np.random.default_rng(3)
    q = _random_unit_quaternions(rng, 20000) * (1 + rng.uniform(-1e-3, 1e-3, (20000, 1)))
    for row in q:
        want = Rotation.from_quat(row.copy()).as_quat(canonical=False)
        assert np.array(_unit_quat(row)).tobytes() == want.tobytes()
        x, y, z, w = row.tolist()
        assert float(np.linalg.norm(row, axis=-1)) == math.sqrt(x * x + y * y + z * z + w * w)


@pytest.mark.parametrize("aware", [False, True])
def test_site_errors_are_bit_identical_to_pose_distance(scene, aware) -> None:
    """``ArmIK._errors`` (plain floats) against ``Pose.distance_to`` (the code before the
    speed work) in random joint poses, towards random targets far and near (down to a few
    micrometres and microradians, where the IK's tolerances decide)."""
    rng = np.random.default_rng(11 if aware else 12)
    ik = ArmIK("left", collision=build_collision_model(scene)) if aware else ArmIK("left")
    lo, hi = ik._joint_range()
    scales = [1.0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6]
    for i in range(1500):
        ik._set_q(rng.uniform(lo, hi))
        site = ik._site_pose()
        scale = scales[i % len(scales)]
        if i % 2:
            quat = _random_unit_quaternions(rng, 1)[0]
            position = rng.uniform(-1.5, 1.5, 3)
        else:  # near the site: a small rotation and offset
            small = Rotation.from_rotvec(rng.normal(0, scale, 3))
            quat = (site.rotation * small).as_quat()
            position = site.position + rng.normal(0, scale, 3)
        target = Pose(position, quat)
        want = site.distance_to(target)
        got = ik._errors(target)
        assert np.array(got).tobytes() == np.array(want).tobytes(), (i, got, want)
        assert ik.current_error(target) == want
        # the identical pose: zero or a few ulps, as before
        assert ik._errors(site) == site.distance_to(site)


def _reference_candidates(pairs, data: mujoco.MjData) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The pre-filter as it was before the speed work (fresh arrays every call)."""
    xpos = data.geom_xpos
    diff = xpos[pairs.g1] - xpos[pairs.g2]
    near = ~pairs._bounded | (np.einsum("ij,ij->i", diff, diff) <= pairs._rsum**2)
    if len(pairs._plane_k):
        normal = data.geom_xmat[pairs._plane_geom][:, [2, 5, 8]]
        rel = xpos[pairs._plane_other] - xpos[pairs._plane_geom]
        near[pairs._plane_k] = np.einsum("ij,ij->i", normal, rel) <= pairs._plane_reach
    return np.asarray(near)


@SETTINGS
@given(seed=SEEDS, phase=st.sampled_from(INTERACTION_PHASES),
       arm=st.sampled_from(["left", "right"]))
def test_candidates_are_the_plain_pre_filter(scene, seed, phase, arm) -> None:
    rng = np.random.default_rng(seed)
    ik = ArmIK(arm, collision=build_collision_model(scene))
    ik.set_interaction(phase)
    pairs = ik._limits(with_velocity=True)[-1]._pairs
    assert len(pairs._plane_k) > 0  # the floor's pairs take the plane branch
    counts = []
    for _ in range(4):
        _random_pose(ik, rng)
        data = ik.configuration.data
        got = pairs.candidates(data)
        assert got.dtype == bool
        assert np.array_equal(got, _reference_candidates(pairs, data))
        counts.append(int(got.sum()))
    assert 0 < max(counts) < len(pairs)  # some pairs in, some out


def test_rows_of_touching_pairs_are_the_one_pair_at_a_time_ones(scene, monkeypatch) -> None:
    """Pairs whose closest points coincide (no normal: the centres' line is used) give
    the same rows as the code one pair at a time (the Python rows; the compiled ones:
    tests/sim/test_native_rows.py)."""
    real = mujoco.mj_geomDistance
    touched = []

    def touching(model, data, g1, g2, distmax, fromto):  # type: ignore[no-untyped-def]
        dist = real(model, data, g1, g2, distmax, fromto)
        if (g1 + g2) % 2 == 0 and dist < distmax:
            fromto[3:] = fromto[:3]
            touched.append((g1, g2))
            return 0.0
        return dist

    monkeypatch.setattr(mujoco, "mj_geomDistance", touching)
    rng = np.random.default_rng(5)
    ik = ArmIK("right", collision=build_collision_model(scene))
    limit = ik._limits(with_velocity=True)[-1]
    compared = 0
    for _ in range(20):
        _random_pose(ik, rng)
        got, got_h = limit.python_rows(ik.configuration.data, 0.01)
        want, want_h = _reference_rows(limit, ik.configuration.data, 0.01)
        if want is None:
            assert got is None
            continue
        assert got is not None
        assert (got.tobytes(), got_h.tobytes()) == (want.tobytes(), want_h.tobytes())
        compared += len(want)
    assert compared >= 3
    assert len(touched) >= 4


@pytest.mark.parametrize("aware", [False, True])
def test_limits_are_minks_bit_for_bit(scene, aware) -> None:
    """The configuration limit (constant G stacked once) and the velocity limit (rows
    kept per dt) give mink's own rows, in random configurations (some beyond the joint
    limits) and for several dt."""
    rng = np.random.default_rng(21)
    ik = ArmIK("right", collision=build_collision_model(scene)) if aware else ArmIK("right")
    model = ik.model
    plain_config = mink.ConfigurationLimit(model)
    plain_velocity = mink.VelocityLimit(
        model, {j: float(v) for j, v in zip(ARM_JOINTS["right"], VELOCITY_LIMITS, strict=True)})
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    assert model.nq == model.njnt  # one coordinate per joint (hinges and slides)
    for i in range(60):
        q = np.empty(model.nq)
        q[model.jnt_qposadr] = rng.uniform(lo - 0.3, hi + 0.3)
        ik.configuration.update(q)
        got = ik.config_limit.compute_qp_inequalities(ik.configuration, 0.01)
        want = plain_config.compute_qp_inequalities(ik.configuration, 0.01)
        assert (got.G.tobytes(), got.h.tobytes()) == (want.G.tobytes(), want.h.tobytes())
        dt = [0.01, 1.0, 0.002][i % 3]
        got = ik.velocity_limit.compute_qp_inequalities(ik.configuration, dt)
        want = plain_velocity.compute_qp_inequalities(ik.configuration, dt)
        assert (got.G.tobytes(), got.h.tobytes()) == (want.G.tobytes(), want.h.tobytes())

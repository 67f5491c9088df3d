"""Property tests of the DMP engine over random smooth demonstrations."""

from __future__ import annotations

import numpy as np
from dmp_helpers import dims, durations, rotation_angle, seeds, sizes, smooth_demo, smooth_rotations
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.dmp import OrientationDMP, PoseDMP, PositionDMP
from tooluse.frames import Pose

FEW = settings(max_examples=25)


def _extent(x: np.ndarray) -> float:
    return float(np.max(np.ptp(x, axis=0)))


@FEW
@given(seed=seeds, d=dims, n=sizes, duration=durations, basis=st.sampled_from(["fourier", "rbf"]))
def test_reproduces_the_demo(seed: int, d: int, n: int, duration: float, basis: str) -> None:
    t, x = smooth_demo(seed, d, n, duration)
    dmp = PositionDMP(basis=basis).fit(t, x)
    traj = dmp.rollout()
    assert traj.positions.shape == x.shape
    np.testing.assert_allclose(traj.times, t, atol=1e-12)
    rms = float(np.sqrt(np.mean((traj.positions - x) ** 2)))
    assert rms <= 1e-4 * _extent(x)


@FEW
@given(seed=seeds, d=dims, n=sizes, duration=durations, goal_seed=seeds)
def test_reaches_a_new_goal_at_the_end(
    seed: int, d: int, n: int, duration: float, goal_seed: int
) -> None:
    t, x = smooth_demo(seed, d, n, duration)
    dmp = PositionDMP().fit(t, x)
    goal = dmp.goal_ + np.random.default_rng(goal_seed).normal(size=d) * 0.3
    traj = dmp.rollout(goal=goal)
    extent = _extent(np.vstack([traj.positions, x]))
    assert np.max(np.abs(traj.positions[-1] - goal)) <= 1e-4 * extent
    # the demonstrated goal too
    assert np.max(np.abs(dmp.rollout().positions[-1] - x[-1])) <= 1e-4 * _extent(x)


@FEW
@given(seed=seeds, d=dims, n=sizes, shift_seed=seeds)
def test_translation_invariance(seed: int, d: int, n: int, shift_seed: int) -> None:
    t, x = smooth_demo(seed, d, n)
    dmp = PositionDMP().fit(t, x)
    c = np.random.default_rng(shift_seed).normal(size=d) * 2.0
    base = dmp.rollout()
    moved = dmp.rollout(start=dmp.start_ + c, goal=dmp.goal_ + c)
    np.testing.assert_allclose(
        moved.positions, base.positions + c, atol=1e-11 * (1 + np.abs(c).max())
    )
    np.testing.assert_allclose(moved.velocities, base.velocities, atol=1e-9)


@FEW
@given(seed=seeds, d=dims, n=sizes, factor=st.floats(min_value=0.25, max_value=4.0))
def test_temporal_scaling_keeps_the_path(seed: int, d: int, n: int, factor: float) -> None:
    t, x = smooth_demo(seed, d, n)
    dmp = PositionDMP().fit(t, x)
    base = dmp.rollout()
    slow = dmp.rollout(duration=dmp.duration_ * factor, dt=dmp.dt_ * factor)
    # same samples in normalised time: the very same path, velocities scaled by 1/factor
    np.testing.assert_allclose(slow.positions, base.positions, atol=1e-10)
    np.testing.assert_allclose(slow.velocities * factor, base.velocities, atol=1e-8)
    # a finer step: the same path at the shared sample times
    fine = dmp.rollout(duration=dmp.duration_ * factor, dt=dmp.dt_ * factor / 3.0)
    assert len(fine.times) == 3 * (len(base.times) - 1) + 1
    # (different internal steps: agreement to the O(h^2) first-order-hold error)
    assert np.max(np.abs(fine.positions[::3] - base.positions)) <= 1e-4 * _extent(x)
    # a coarser step only thins the output
    coarse = dmp.rollout(duration=dmp.duration_ * factor, dt=dmp.duration_ * factor / 7.0)
    idx = np.searchsorted(fine.times, coarse.times - 1e-12)
    assert (
        np.max(np.abs(coarse.positions - fine.positions[idx])) <= 1e-4 * _extent(x)
        or (len(fine.times) - 1) % 7 != 0
    )


@FEW
@given(seed=seeds, d=dims, n=sizes, duration=durations, goal_seed=seeds)
def test_step_equals_rollout(seed: int, d: int, n: int, duration: float, goal_seed: int) -> None:
    t, x = smooth_demo(seed, d, n, duration)
    dmp = PositionDMP().fit(t, x)
    goal = dmp.goal_ + np.random.default_rng(goal_seed).normal(size=d) * 0.3
    traj = dmp.rollout(goal=goal, duration=1.5 * duration)
    state = dmp.start_state(goal=goal, duration=1.5 * duration)
    xs, vs, acc = [state.position], [state.velocity], [state.acceleration]
    for _ in range(len(traj.times) - 1):
        state = dmp.step(state, traj.dt)
        xs.append(state.position)
        vs.append(state.velocity)
        acc.append(state.acceleration)
    scale = max(1.0, _extent(traj.positions))
    np.testing.assert_allclose(np.array(xs), traj.positions, rtol=0, atol=1e-12 * scale)
    vscale = max(1.0, float(np.abs(traj.velocities).max()))
    np.testing.assert_allclose(np.array(vs), traj.velocities, rtol=0, atol=1e-11 * vscale)
    # accelerations are K / tau^2 (u - x): rounding in u (weights ~1e3) is amplified
    ascale = max(1.0, float(np.abs(traj.accelerations).max()))
    np.testing.assert_allclose(np.array(acc), traj.accelerations, rtol=0, atol=1e-10 * ascale)
    assert abs(state.t - traj.times[-1]) < 1e-9


@FEW
@given(seed=seeds, n=sizes, duration=durations, goal_seed=seeds)
def test_orientation_unit_norm_reproduction_goal_and_step(
    seed: int, n: int, duration: float, goal_seed: int
) -> None:
    t, q = smooth_rotations(seed, n, duration)
    dmp = OrientationDMP().fit(t, q)
    traj = dmp.rollout()
    assert np.max(np.abs(np.linalg.norm(traj.quaternions, axis=1) - 1.0)) <= 1e-12
    err = rotation_angle(traj.quaternions, q)
    assert float(np.sqrt(np.mean(err**2))) <= 1e-5
    # new goal: reached at the end
    rng = np.random.default_rng(goal_seed)
    from scipy.spatial.transform import Rotation

    goal = (
        Rotation.from_rotvec(rng.normal(size=3) * 0.4) * Rotation.from_quat(dmp.goal_.copy())
    ).as_quat()
    moved = dmp.rollout(goal=goal)
    assert np.max(np.abs(np.linalg.norm(moved.quaternions, axis=1) - 1.0)) <= 1e-12
    extent = float(
        np.max(rotation_angle(moved.quaternions, np.broadcast_to(goal, moved.quaternions.shape)))
    )
    assert float(rotation_angle(moved.quaternions[-1:], goal[None])[0]) <= 1e-4 * max(extent, 1e-3)
    # step == rollout, and unit norm throughout
    state = dmp.start_state(goal=goal)
    qs = [state.quaternion]
    for _ in range(len(moved.times) - 1):
        state = dmp.step(state, float(moved.times[1] - moved.times[0]))
        qs.append(state.quaternion)
    qs_arr = np.array(qs)
    assert np.max(np.abs(np.linalg.norm(qs_arr, axis=1) - 1.0)) <= 1e-12
    np.testing.assert_allclose(qs_arr, moved.quaternions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(state.angular_velocity, moved.angular_velocities[-1], atol=1e-10)


@settings(max_examples=10)
@given(seed=seeds, n=sizes, shift_seed=seeds)
def test_pose_step_equals_rollout_and_parts(seed: int, n: int, shift_seed: int) -> None:
    t, x = smooth_demo(seed, 3, n)
    _, q = smooth_rotations(seed + 1, n)
    dmp = PoseDMP().fit(t, x, q)
    rng = np.random.default_rng(shift_seed)
    goal = Pose(dmp.goal_.position + rng.normal(size=3) * 0.2, dmp.goal_.quaternion)
    traj = dmp.rollout(goal=goal)
    pos = dmp.position.rollout(goal=goal.position)
    ori = dmp.orientation.rollout(goal=goal.quaternion)
    np.testing.assert_allclose(traj.positions, pos.positions, atol=1e-13)
    np.testing.assert_allclose(traj.quaternions, ori.quaternions, atol=1e-13)
    np.testing.assert_allclose(traj.angular_velocities, ori.angular_velocities, atol=1e-10)
    state = dmp.start_state(goal=goal)
    for _ in range(len(traj.times) - 1):
        state = dmp.step(state, float(traj.times[1] - traj.times[0]))
    np.testing.assert_allclose(state.position, traj.positions[-1], atol=1e-12)
    np.testing.assert_allclose(state.quaternion, traj.quaternions[-1], atol=1e-12)
    assert np.max(np.abs(traj.positions[-1] - goal.position)) <= 1e-4 * _extent(traj.positions)

"""Regression tests: degenerate inputs, bad inputs, goal changes, serialisation."""

from __future__ import annotations

import json

import numpy as np
import pytest
from dmp_helpers import rotation_angle, smooth_demo, smooth_rotations
from scipy.spatial.transform import Rotation

from tooluse.dmp import OrientationDMP, PoseDMP, PositionDMP
from tooluse.dmp.orientation import angular_kinematics, right_jacobian
from tooluse.errors import (
    FileFormatError,
    ModelError,
    SchemaVersionError,
    ToolUseError,
    ValidationError,
)
from tooluse.frames import Pose


@pytest.fixture(scope="module")
def demo3() -> tuple[np.ndarray, np.ndarray]:
    return smooth_demo(7, 3, 300, 1.2)


@pytest.fixture(scope="module")
def dmp3(demo3: tuple[np.ndarray, np.ndarray]) -> PositionDMP:
    return PositionDMP().fit(*demo3)


# -- degenerate geometry --------------------------------------------------------------
def test_goal_equal_to_start_in_the_demo_does_not_blow_up() -> None:
    t = np.linspace(0.0, 1.0, 200)
    x = np.stack([np.sin(np.pi * t) ** 2, np.sin(2 * np.pi * t) * 0.3], axis=1)  # a loop
    dmp = PositionDMP().fit(t, x)
    np.testing.assert_allclose(dmp.start_, dmp.goal_, atol=1e-15)
    traj = dmp.rollout()
    assert np.all(np.isfinite(traj.positions))
    assert np.sqrt(np.mean((traj.positions - x) ** 2)) < 1e-5
    moved = dmp.rollout(start=[1.0, 1.0], goal=[1.0, 1.0])
    np.testing.assert_allclose(moved.positions, traj.positions + 1.0, atol=1e-12)


def test_rollout_with_goal_equal_to_start(dmp3: PositionDMP) -> None:
    traj = dmp3.rollout(goal=dmp3.start_)
    assert np.all(np.isfinite(traj.positions))
    assert np.max(np.abs(traj.positions[-1] - dmp3.start_)) < 1e-4


def test_goal_on_the_opposite_side_does_not_mirror_the_shape() -> None:
    t = np.linspace(0.0, 1.0, 300)
    x = (t**2 * (3 - 2 * t) + 0.5 * np.sin(np.pi * t) ** 2)[:, None]  # overshoots above 1
    dmp = PositionDMP().fit(t, x)
    base = dmp.rollout()
    flipped = dmp.rollout(goal=[-1.0])
    assert abs(flipped.positions[-1, 0] + 1.0) < 1e-4
    # Pastor's formulation: the new rollout is the old one plus the response to the goal
    # change, which is monotone; Ijspeert's (scaled by g - x0) would mirror the bump.
    diff = flipped.positions[:, 0] - base.positions[:, 0]
    assert np.all(np.diff(diff) <= 1e-12)
    mirrored = -base.positions[:, 0]  # what scaling f by (g - x0) would give
    assert np.max(np.abs(flipped.positions[:, 0] - mirrored)) > 0.3


# -- velocities at the boundaries ---------------------------------------------------------
def test_start_and_goal_velocities(dmp3: PositionDMP) -> None:
    v0 = np.array([0.3, -0.2, 0.1])
    vg = np.array([0.05, 0.0, -0.05])
    traj = dmp3.rollout(start_velocity=v0, goal_velocity=vg)
    np.testing.assert_allclose(traj.velocities[0], v0, atol=1e-14)
    np.testing.assert_allclose(traj.velocities[-1], vg, atol=1e-4)
    np.testing.assert_allclose(traj.positions[-1], dmp3.goal_, atol=1e-4)


def test_demo_ending_in_motion_is_reproduced() -> None:
    t = np.linspace(0.0, 1.0, 400)
    x = np.stack([t + 0.2 * np.sin(np.pi * t) ** 2, t**2], axis=1)  # ends at 1 m/s and 2 m/s
    dmp = PositionDMP().fit(t, x)
    # the spring pulls to a fixed goal, so ending at speed needs large late forcing: the
    # end velocity is reproduced to ~0.5 % (documented in docs/dmp.md)
    np.testing.assert_allclose(dmp.goal_velocity_, [1.0, 2.0], rtol=1e-2)
    traj = dmp.rollout()
    assert np.sqrt(np.mean((traj.positions - x) ** 2)) < 1e-5
    np.testing.assert_allclose(traj.velocities[-1], dmp.goal_velocity_, atol=1e-4)
    faster = dmp.rollout(goal_velocity=[1.0, 2.0])
    np.testing.assert_allclose(faster.velocities[-1], [1.0, 2.0], atol=1e-4)


# -- online goal change ----------------------------------------------------------------------
def test_goal_change_during_rollout_has_no_acceleration_jump(dmp3: PositionDMP) -> None:
    dt = 0.001
    state = dmp3.start_state()
    acc = [state.acceleration]
    new_goal = dmp3.goal_ + np.array([0.2, -0.1, 0.15])
    for k in range(round(2.0 * dmp3.duration_ / dt)):
        state = dmp3.step(state, dt, goal=new_goal if k == 500 else None)
        acc.append(state.acceleration)
    jumps = np.abs(np.diff(np.array(acc), axis=0)).max(axis=1)
    # the step after the switch is as smooth as the steps around it
    assert jumps[500] < 3.0 * max(jumps[480:500].max(), jumps[502:520].max())
    np.testing.assert_allclose(state.position, new_goal, atol=1e-4)
    np.testing.assert_allclose(state.goal, new_goal, atol=1e-6)


def test_step_with_a_coarse_dt_matches_rollout(dmp3: PositionDMP) -> None:
    traj = dmp3.rollout(dt=0.1)
    state = dmp3.start_state()
    for _ in range(len(traj.times) - 1):
        state = dmp3.step(state, traj.dt)
    np.testing.assert_allclose(state.position, traj.positions[-1], atol=1e-12)


# -- input validation ----------------------------------------------------------------------
def _message(exc: pytest.ExceptionInfo[BaseException]) -> str:
    return str(exc.value)


def test_too_few_samples() -> None:
    with pytest.raises(ValidationError) as exc:
        PositionDMP().fit(np.arange(4.0), np.zeros((4, 2)))
    assert "4 samples" in _message(exc) and "at least 5" in _message(exc)


def test_five_samples_are_enough() -> None:
    t = np.linspace(0, 1, 5)
    x = np.stack([t, t**2], axis=1)
    traj = PositionDMP().fit(t, x).rollout()
    np.testing.assert_allclose(traj.positions, x, atol=1e-4)


@pytest.mark.parametrize(
    ("times", "word"),
    [
        (np.array([0.0, 0.2, 0.1, 0.3, 0.4, 0.5]), "unsorted"),
        (np.array([0.0, 0.1, 0.1, 0.3, 0.4, 0.5]), "duplicate"),
    ],
)
def test_bad_timestamps(times: np.ndarray, word: str) -> None:
    with pytest.raises(ValidationError) as exc:
        PositionDMP().fit(times, np.zeros((6, 1)))
    msg = _message(exc)
    assert word in msg and "index 1" in msg and "sort" in msg


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_values(bad: float) -> None:
    t = np.linspace(0, 1, 10)
    x = np.zeros((10, 2))
    x[3, 1] = bad
    with pytest.raises(ValidationError) as exc:
        PositionDMP().fit(t, x)
    assert "positions" in _message(exc) and "(3, 1)" in _message(exc)
    t2 = t.copy()
    t2[4] = bad
    with pytest.raises(ValidationError) as exc:
        PositionDMP().fit(t2, np.zeros((10, 2)))
    assert "times" in _message(exc) and "index 4" in _message(exc)


def test_wrong_shapes() -> None:
    t = np.linspace(0, 1, 10)
    with pytest.raises(ValidationError, match=r"reshape\(-1, 1\)"):
        PositionDMP().fit(t, np.zeros(10))
    with pytest.raises(ValidationError, match=r"shape \(N, D\)|\(10, N\)"):
        PositionDMP().fit(t, np.zeros((9, 2)))
    with pytest.raises(ValidationError, match=r"times must have shape \(N,\)"):
        PositionDMP().fit(np.zeros((10, 1)), np.zeros((10, 2)))
    dmp = PositionDMP().fit(t, np.stack([t, t], axis=1))
    with pytest.raises(ValidationError, match=r"goal must have shape \(2,\)"):
        dmp.rollout(goal=[1.0, 2.0, 3.0])
    with pytest.raises(ValidationError, match="duration"):
        dmp.rollout(duration=0.0)
    with pytest.raises(ValidationError, match="dt"):
        dmp.rollout(dt=-1.0)
    with pytest.raises(ValidationError, match="dt"):
        dmp.step(dmp.start_state(), 0.0)


def test_bad_hyperparameters() -> None:
    with pytest.raises(ValidationError, match="basis must be one of"):
        PositionDMP(basis="gaussian")
    with pytest.raises(ValidationError, match="n_basis"):
        PositionDMP(n_basis=0)
    with pytest.raises(ValidationError, match="K"):
        PositionDMP(K=-1.0)
    with pytest.raises(ValidationError, match="alpha"):
        PositionDMP(alpha=float("nan"))


def test_unfitted_use_is_a_model_error() -> None:
    with pytest.raises(ModelError, match="not fitted"):
        PositionDMP().rollout()
    with pytest.raises(ModelError, match="not fitted"):
        OrientationDMP().start_state()
    assert issubclass(ModelError, ToolUseError)


def test_non_unit_quaternions_are_rejected() -> None:
    t, q = smooth_rotations(1, 50)
    q = q.copy()
    q[10] *= 1.1
    with pytest.raises(ValidationError) as exc:
        OrientationDMP().fit(t, q)
    assert "index (10,)" in _message(exc) and "unit quaternion" in _message(exc)
    with pytest.raises(ValidationError, match="4"):
        OrientationDMP().fit(t, q[:, :3])


def test_orientation_demo_through_the_far_side_is_rejected() -> None:
    t = np.linspace(0, 1, 50)
    q = Rotation.from_rotvec(np.outer(np.linspace(0.0, 1.5 * np.pi, 50), [0, 0, 1])).as_quat()
    with pytest.raises(ValidationError, match="180 deg"):
        OrientationDMP().fit(t, q)


def test_sign_flips_are_made_continuous() -> None:
    t, q = smooth_rotations(3, 120)
    clean = q * np.sign(q[:, 3:4])
    a = OrientationDMP().fit(t, q).rollout()
    b = OrientationDMP().fit(t, clean).rollout()
    np.testing.assert_allclose(
        np.abs(np.sum(a.quaternions * b.quaternions, axis=1)), 1.0, atol=1e-12
    )
    assert np.all(np.sum(a.quaternions[1:] * a.quaternions[:-1], axis=1) > 0)


# -- orientation kinematics -----------------------------------------------------------------
def test_angular_velocity_and_acceleration_match_finite_differences() -> None:
    t, q = smooth_rotations(5, 400)
    traj = OrientationDMP().fit(t, q).rollout(dt=1e-4)
    r = Rotation.from_quat(traj.quaternions.copy())
    h = traj.times[1] - traj.times[0]
    w_fd = (r[2:] * r[:-2].inv()).as_rotvec() / (2 * h)
    np.testing.assert_allclose(w_fd[100:-100], traj.angular_velocities[1:-1][100:-100], atol=1e-5)
    a_fd = (traj.angular_velocities[2:] - traj.angular_velocities[:-2]) / (2 * h)
    np.testing.assert_allclose(
        a_fd[100:-100], traj.angular_accelerations[1:-1][100:-100], atol=1e-3
    )


def test_start_angular_velocity_is_honoured() -> None:
    t, q = smooth_rotations(6, 200)
    dmp = OrientationDMP().fit(t, q)
    w0 = np.array([0.5, -0.3, 0.2])
    traj = dmp.rollout(start_angular_velocity=w0, goal_angular_velocity=[0.0, 0.0, 0.1])
    np.testing.assert_allclose(traj.angular_velocities[0], w0, atol=1e-12)
    np.testing.assert_allclose(traj.angular_velocities[-1], [0.0, 0.0, 0.1], atol=1e-4)
    e = np.array([0.3, -0.2, 0.9])
    j = right_jacobian(e)
    w, _ = angular_kinematics(e[None], np.array([[0.1, 0.2, 0.3]]), np.zeros((1, 3)))
    np.testing.assert_allclose(w[0], -j @ [0.1, 0.2, 0.3], atol=1e-15)


def test_orientation_goal_change_online() -> None:
    t, q = smooth_rotations(8, 200)
    dmp = OrientationDMP().fit(t, q)
    new_goal = (
        Rotation.from_rotvec([0.0, 0.4, 0.0]) * Rotation.from_quat(dmp.goal_.copy())
    ).as_quat()
    state = dmp.start_state()
    for k in range(2000):
        state = dmp.step(state, 0.001, goal=new_goal if k == 300 else None)
        assert abs(np.linalg.norm(state.quaternion) - 1.0) < 1e-12
    assert rotation_angle(state.quaternion[None], new_goal[None])[0] < 1e-4


# -- pose ------------------------------------------------------------------------------------
def test_pose_dmp_uses_pose_objects() -> None:
    t, x = smooth_demo(9, 3, 200)
    _, q = smooth_rotations(9, 200)
    dmp = PoseDMP().fit(t, x, q)
    assert isinstance(dmp.start_, Pose) and isinstance(dmp.goal_, Pose)
    goal = Pose(np.array([0.5, 0.1, 0.2]), Rotation.from_rotvec([0.1, 0.2, 0.3]).as_quat())
    traj = dmp.rollout(start=dmp.start_, goal=goal, duration=2.0, dt=0.01)
    dp, da = traj.pose(-1).distance_to(goal)
    assert dp < 1e-4 and da < 1e-4
    assert traj.quaternions.shape == (201, 4) and traj.angular_velocities.shape == (201, 3)
    with pytest.raises(ValidationError, match="Pose"):
        dmp.rollout(goal=[0.5, 0.1, 0.2])  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"\(N, 3\)"):
        PoseDMP().fit(t, x[:, :2], q)
    state = dmp.step(dmp.start_state(goal=goal, duration=2.0), 0.01, goal=goal)
    assert isinstance(state.pose, Pose)


# -- serialisation ------------------------------------------------------------------------------
def test_round_trip_through_json(tmp_path: object, demo3: tuple[np.ndarray, np.ndarray]) -> None:
    t, x = demo3
    _, q = smooth_rotations(2, len(t))
    models = [
        PositionDMP(basis="rbf", n_basis=30).fit(t, x),
        OrientationDMP().fit(t, q),
        PoseDMP().fit(t, x, q),
        PositionDMP(),
    ]
    for m in models:
        text = json.dumps(m.to_dict())
        back = type(m).from_dict(json.loads(text))
        assert back.to_dict() == m.to_dict()
        if m is not models[-1]:
            a, b = m.rollout(), back.rollout()  # type: ignore[attr-defined]
            for name in ("positions", "quaternions"):
                if hasattr(a, name):
                    np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_unknown_schema_version_and_wrong_kind(dmp3: PositionDMP) -> None:
    d = dmp3.to_dict()
    d["schema_version"] = 99
    with pytest.raises(SchemaVersionError, match="99"):
        PositionDMP.from_dict(d)
    with pytest.raises(FileFormatError, match="PositionDMP"):
        OrientationDMP.from_dict(dmp3.to_dict())
    broken = dmp3.to_dict()
    broken["learned"]["weights"] = [[1.0]]
    with pytest.raises(FileFormatError, match="inconsistent shapes"):
        PositionDMP.from_dict(broken)


# -- noise and sampling ---------------------------------------------------------------
def test_fit_is_exact_on_noisy_demos() -> None:
    t, x = smooth_demo(11, 3, 1000)
    noisy = x + np.random.default_rng(0).normal(scale=1e-4, size=x.shape)
    traj = PositionDMP().fit(t, noisy).rollout()
    assert np.sqrt(np.mean((traj.positions - x) ** 2)) < 5e-5  # closer to the truth than the data


def test_non_uniform_timestamps() -> None:
    t, x = smooth_demo(12, 2, 300)
    rng = np.random.default_rng(1)
    tj = t + rng.uniform(-0.3, 0.3, size=t.shape) * (t[1] - t[0])
    tj[0], tj[-1] = t[0], t[-1]
    from scipy.interpolate import CubicSpline

    xj = CubicSpline(t, x)(tj)
    traj = PositionDMP().fit(tj, xj).rollout()
    assert np.sqrt(np.mean((traj.positions - x) ** 2)) < 1e-5


def test_any_number_of_dimensions() -> None:
    for d in (1, 2, 7):
        t, x = smooth_demo(d, d, 100)
        traj = PositionDMP().fit(t, x).rollout()
        assert traj.positions.shape == (100, d)
        assert np.sqrt(np.mean((traj.positions - x) ** 2)) < 1e-5


def test_noisy_demo_still_ends_exactly_at_the_goal() -> None:
    t, x = smooth_demo(13, 3, 200, 2.0)
    noisy = x + np.random.default_rng(2).normal(scale=2e-4, size=x.shape)
    dmp = PositionDMP().fit(t, noisy)
    goal = dmp.goal_ + np.array([0.0, 0.12, 0.0])
    traj = dmp.rollout(goal=goal, duration=3.0)
    assert np.max(np.abs(traj.positions[-1] - goal)) < 1e-4 * float(
        np.ptp(traj.positions, axis=0).max()
    )


def test_stepping_past_the_duration_settles_at_the_goal(dmp3: PositionDMP) -> None:
    state = dmp3.start_state()
    for _ in range(round(3 * dmp3.duration_ / 0.002)):
        state = dmp3.step(state, 0.002)
    np.testing.assert_allclose(state.position, dmp3.goal_, atol=1e-9)
    np.testing.assert_allclose(state.velocity, 0.0, atol=1e-8)


def test_package_docstring_example_runs() -> None:
    import doctest

    import tooluse.dmp

    result = doctest.testmod(tooluse.dmp, verbose=False)
    assert result.attempted > 0 and result.failed == 0


def test_rbf_step_equals_rollout() -> None:
    t, x = smooth_demo(14, 2, 150)
    dmp = PositionDMP(basis="rbf", n_basis=40).fit(t, x)
    goal = dmp.goal_ + 0.1
    traj = dmp.rollout(goal=goal)
    state = dmp.start_state(goal=goal)
    for _ in range(len(traj.times) - 1):
        state = dmp.step(state, traj.dt)
    np.testing.assert_allclose(state.position, traj.positions[-1], atol=1e-12)
    assert np.sqrt(np.mean((dmp.rollout().positions - x) ** 2)) < 1e-5

"""Regression tests of issue 11 at the DMP boundary: sizes bounded before allocating, wrong
types refused, and no NaN out of finite input (each reproducer of the issue is one test)."""

from __future__ import annotations

import numpy as np
import pytest

from tooluse import _validate
from tooluse.dmp import OrientationDMP, PoseDMP, PositionDMP
from tooluse.errors import FileFormatError, ValidationError
from tooluse.frames import Pose

T = np.linspace(0.0, 1.0, 50)
X = np.stack([T, np.sin(3.0 * T)], axis=1)
Q = np.stack([np.zeros(50), np.zeros(50), np.sin(0.3 * T), np.cos(0.3 * T)], axis=1)


@pytest.fixture(scope="module")
def dmp() -> PositionDMP:
    return PositionDMP(n_basis=20).fit(T, X)


@pytest.fixture(scope="module")
def pose_dmp() -> PoseDMP:
    return PoseDMP(n_basis=20).fit(T, np.column_stack([X, T]), Q)


def test_sizes_are_bounded_before_allocating(dmp: PositionDMP) -> None:
    with pytest.raises(ValidationError, match=r"n_basis must be an integer in \[1, 1000\]"):
        PositionDMP(n_basis=10**7)
    with pytest.raises(ValidationError, match="duration must be a number in"):
        dmp.rollout(duration=1e12)
    with pytest.raises(ValidationError, match="dt must be a number in"):
        dmp.rollout(dt=1e-9)
    with pytest.raises(ValidationError, match="samples"):  # duration / dt beyond the limit
        dmp.rollout(duration=3000.0, dt=1e-4)
    with pytest.raises(ValidationError, match="samples"):
        dmp.times_for(duration=3000.0, dt=1e-4)
    n = int(_validate.MAX_FIT_SAMPLES) + 1
    with pytest.raises(ValidationError, match="downsample"):
        PositionDMP().fit(np.linspace(0, 10, n), np.zeros((n, 1)))


def test_step_dt_is_bounded(dmp: PositionDMP, pose_dmp: PoseDMP) -> None:
    """step(state, 1e6) looped ~1e9 times."""
    with pytest.raises(ValidationError, match="dt must be a number in"):
        dmp.step(dmp.start_state(), 1e6)
    with pytest.raises(ValidationError, match="dt must be a number in"):
        pose_dmp.step(pose_dmp.start_state(), 1e6)
    short = dmp.start_state(duration=0.001)
    with pytest.raises(ValidationError, match="substeps"):
        dmp.step(short, 5.0)  # 5,000 durations in one step
    state = dmp.step(dmp.start_state(), 0.01)  # an ordinary step still works
    assert np.all(np.isfinite(state.zu))


def test_wrong_types_are_validation_errors(dmp: PositionDMP, pose_dmp: PoseDMP) -> None:
    with pytest.raises(ValidationError, match="times must be an array of numbers"):
        PositionDMP().fit("abc", X)
    with pytest.raises(ValidationError, match="rectangular"):
        PositionDMP().fit(T, [[1.0, 2.0], [3.0]] * 25)
    with pytest.raises(ValidationError, match="hold numbers"):
        PositionDMP().fit(T, X.astype(str))
    with pytest.raises(ValidationError, match="goal must be an array of numbers"):
        dmp.rollout(goal="abc")
    with pytest.raises(ValidationError, match="dt must be a number"):
        dmp.rollout(dt="0.01")
    with pytest.raises(ValidationError, match="state must be"):
        dmp.step("state", 0.01)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="state must be"):
        pose_dmp.step("state", 0.01)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="state must be"):
        OrientationDMP().fit(T, Q).step(dmp.start_state(), 0.01)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="does not belong to this DMP"):
        PositionDMP(n_basis=30).fit(T, X).step(dmp.start_state(), 0.01)
    with pytest.raises(ValidationError, match="K must be a number"):
        PositionDMP(K="625")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="n_basis"):
        PositionDMP(n_basis=True)  # type: ignore[arg-type]


def test_no_nan_out_of_finite_input(dmp: PositionDMP, pose_dmp: PoseDMP) -> None:
    """Each of these rolled out NaN or inf before; now the input is refused."""
    with pytest.raises(ValidationError, match="span"):
        PositionDMP().fit(T * 1e-300, X)
    with pytest.raises(ValidationError, match="span"):
        PositionDMP().fit(T * 1e300, X)
    with pytest.raises(ValidationError, match="duration must be a number in"):
        dmp.rollout(duration=1e-300)
    near = T.copy()
    near[1] = near[0] + 1e-300  # a timestamp glitch: the spline through it gave NaN
    with pytest.raises(ValidationError, match="near-duplicate timestamp"):
        PositionDMP().fit(near, X)
    with pytest.raises(ValidationError, match="start_angular_velocity"):
        pose_dmp.rollout(start_angular_velocity=[1e300, 0.0, 0.0])
    with pytest.raises(ValidationError, match="goal_angular_velocity"):
        pose_dmp.rollout(goal_angular_velocity=[0.0, 2e3, 0.0])
    with pytest.raises(ValidationError, match="beyond the limit"):
        dmp.rollout(goal=[1e300, 0.0])
    with pytest.raises(ValidationError, match="beyond the limit"):
        PositionDMP().fit(T, X * 1e300)
    with pytest.raises(ValidationError, match="K must be a number in"):
        PositionDMP(K=1e300)
    with pytest.raises(ValidationError, match="alpha must be a number in"):
        PositionDMP(alpha=1e-300)
    with pytest.raises(ValidationError, match=r"Pose\.position"):
        Pose(np.array([1e300, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))


def test_at_the_limits_the_rollout_is_finite(pose_dmp: PoseDMP) -> None:
    """The documented extremes still give finite numbers and unit quaternions."""
    for duration in (_validate.MIN_DURATION, _validate.MAX_DURATION):
        dt = max(duration / 1000, _validate.MIN_DT)
        traj = pose_dmp.rollout(
            goal=Pose(np.full(3, _validate.MAX_MAGNITUDE), Q[-1]), duration=duration, dt=dt,
            start_velocity=np.full(3, _validate.MAX_MAGNITUDE),
            start_angular_velocity=[_validate.MAX_ANGULAR_VELOCITY, 0.0, 0.0])
        for name in ("positions", "velocities", "accelerations", "quaternions",
                     "angular_velocities", "angular_accelerations"):
            assert np.all(np.isfinite(getattr(traj, name))), (duration, name)
        assert np.allclose(np.linalg.norm(traj.quaternions, axis=1), 1.0)
    for k, d, alpha in ((_validate.GAIN_RANGE[1], _validate.DAMPING_RANGE[0],
                         _validate.DECAY_RANGE[1]),
                        (_validate.GAIN_RANGE[0], _validate.DAMPING_RANGE[1],
                         _validate.DECAY_RANGE[0])):
        traj2 = PositionDMP(n_basis=20, K=k, D=d, alpha=alpha).fit(T, X).rollout()
        assert np.all(np.isfinite(traj2.accelerations))


def test_stored_dmps_are_validated_like_fitted_ones(pose_dmp: PoseDMP) -> None:
    d = pose_dmp.to_dict()
    for key, value in (("duration", float("nan")), ("duration", 1e9), ("dt", 0.0),
                       ("weights", [[float("inf")] * 3] * 20), ("goal", [1e300, 0.0, 0.0]),
                       ("duration", 10**5000)):
        bad = {**d, "position": {**d["position"],
                                 "learned": {**d["position"]["learned"], key: value}}}
        with pytest.raises((ValidationError, FileFormatError)):
            PoseDMP.from_dict(bad)
    for version in (10**5000, True, 1.0, "1"):
        with pytest.raises(FileFormatError, match="schema_version"):
            PoseDMP.from_dict({**d, "schema_version": version})


def test_valid_input_is_bit_identical(dmp: PositionDMP) -> None:
    """Validation changes nothing for valid input: the same numbers as the unvalidated core."""
    from tooluse.dmp import _linear

    traj = dmp.rollout(goal=[2.0, 0.5], duration=1.5, dt=0.01)
    m = dmp.model_
    ref = _linear.rollout(dmp._p, m.weights, m.start, np.array([2.0, 0.5]), 1.5, 0.01,
                          m.start_velocity * (m.duration / 1.5), np.zeros(2))
    assert np.array_equal(traj.positions, ref[1])
    assert np.array_equal(traj.accelerations, ref[3])

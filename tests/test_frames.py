import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.errors import ToolUseError, ValidationError
from tooluse.frames import (
    Pose,
    check_quaternions,
    check_shape,
    compose,
    invert,
    make_quaternions_continuous,
)

coords = st.floats(-2.0, 2.0, allow_nan=False)
vec3 = st.tuples(coords, coords, coords).map(np.array)
seeds = st.integers(0, 2**32 - 1)


def random_pose(seed: int) -> Pose:
    rng = np.random.default_rng(seed)
    return Pose(rng.uniform(-1, 1, 3), Rotation.random(random_state=seed).as_quat())


@given(seeds, seeds, seeds)
@settings(max_examples=50)
def test_composition_is_associative_and_inverse_cancels(a: int, b: int, c: int) -> None:
    pa, pb, pc = random_pose(a), random_pose(b), random_pose(c)
    left = (pa @ pb) @ pc
    right = pa @ (pb @ pc)
    dp, da = left.distance_to(right)
    assert dp < 1e-12 and da < 1e-9
    ident = pa @ pa.inverse()
    assert np.allclose(ident.position, 0, atol=1e-12)
    assert ident.rotation.magnitude() < 1e-9


@given(seeds, vec3)
def test_matrix_round_trip_and_apply(seed: int, point: np.ndarray) -> None:
    pose = random_pose(seed)
    back = Pose.from_matrix(pose.as_matrix())
    assert np.allclose(back.as_matrix(), pose.as_matrix(), atol=1e-12)
    homog = pose.as_matrix() @ np.append(point, 1.0)
    assert np.allclose(pose.apply(point), homog[:3], atol=1e-12)


def test_batched_compose_and_invert_match_pose() -> None:
    poses = [random_pose(s) for s in range(5)]
    pos = np.array([p.position for p in poses])
    quat = np.array([p.quaternion for p in poses])
    ip, iq = invert(pos, quat)
    cp, cq = compose(pos, quat, ip, iq)
    assert np.allclose(cp, 0, atol=1e-12)
    assert np.allclose(np.abs(cq[:, 3]), 1, atol=1e-12)


def test_continuity_removes_sign_flips() -> None:
    q = Rotation.from_euler("z", np.linspace(0, 2, 50)[:, None]).as_quat()
    flipped = q.copy()
    flipped[10:20] *= -1
    flipped[30] *= -1
    fixed = make_quaternions_continuous(flipped)
    assert np.allclose(fixed, q)


def test_bad_inputs_raise_clear_errors() -> None:
    with pytest.raises(ValidationError, match="non-finite"):
        check_shape("x", [1.0, np.nan, 2.0], (3,))
    with pytest.raises(ValidationError, match=r"shape \(3,\)"):
        check_shape("x", [1.0, 2.0], (3,))
    with pytest.raises(ValidationError, match="not a unit quaternion"):
        check_quaternions("q", [[0, 0, 0, 2.0]])
    with pytest.raises(ToolUseError):
        Pose(np.zeros(3), np.zeros(4))
    with pytest.raises(ValidationError, match="quaternion_xyzw"):
        Pose.from_dict({"position": [0, 0, 0]})


def test_apply_accepts_read_only_arrays() -> None:
    # regression: scipy 1.17 Rotation.apply raised on the read-only arrays a Pose stores
    pose = random_pose(3)
    other = random_pose(4)
    assert np.allclose(pose.apply(other.position), (pose @ other).position, atol=1e-12)

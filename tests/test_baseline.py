import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from tooluse.baseline import min_jerk, straight_line
from tooluse.frames import Pose

seeds = st.integers(0, 2**32 - 1)


def random_pose(seed: int) -> Pose:
    rng = np.random.default_rng(seed)
    return Pose(rng.uniform(-1, 1, 3), Rotation.random(random_state=seed).as_quat())


def test_min_jerk_profile() -> None:
    s, ds = min_jerk(np.array([0.0, 0.5, 1.0]))
    assert np.allclose(s, [0.0, 0.5, 1.0]) and np.allclose(ds[[0, 2]], 0.0)
    assert np.isclose(ds[1], 1.875)


@given(seeds, seeds, st.floats(0.2, 5.0))
@settings(max_examples=40)
def test_straight_line_is_slerp_with_consistent_velocities(a: int, b: int, duration: float):
    start, goal = random_pose(a), random_pose(b)
    t = np.linspace(0.0, duration, 401)
    pos, quat, vel, omega = straight_line(start, goal, t)
    s, _ = min_jerk(t / duration)
    ref = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([start.quaternion, goal.quaternion])))(s)
    assert (Rotation.from_quat(quat).inv() * ref).magnitude().max() < 1e-9
    assert np.allclose(pos[0], start.position) and np.allclose(pos[-1], goal.position)
    assert np.allclose(np.gradient(pos, t, axis=0)[1:-1], vel[1:-1], atol=1e-3 * (1 + 1 / duration))
    # angular velocity (world frame) from finite differences of the orientation
    r = Rotation.from_quat(quat)
    fd = (r[2:] * r[:-2].inv()).as_rotvec() / (t[2:] - t[:-2])[:, None]
    assert np.allclose(fd, omega[1:-1], atol=5e-3 * (1 + 1 / duration))

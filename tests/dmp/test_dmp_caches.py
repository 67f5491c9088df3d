"""The rollout and fit caches give what the uncached computation gives."""

from __future__ import annotations

import numpy as np
from dmp_helpers import seeds, smooth_demo, smooth_rotations
from hypothesis import given, settings
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from tooluse.dmp import PoseDMP, PositionDMP, _linear
from tooluse.dmp.orientation import chart, chart_one, orientation_outputs
from tooluse.frames import Pose


def test_cached_rollout_equals_a_fresh_dmps() -> None:
    t, x = smooth_demo(3, 3, 250, 1.4)
    dmp = PositionDMP().fit(t, x)
    dmp.rollout()  # fills the cache for this grid
    goal = dmp.goal_ + 0.2
    cached = dmp.rollout(start=dmp.start_ - 0.1, goal=goal)
    fresh = PositionDMP.from_dict(dmp.to_dict()).rollout(start=dmp.start_ - 0.1, goal=goal)
    np.testing.assert_array_equal(cached.positions, fresh.positions)
    np.testing.assert_array_equal(cached.accelerations, fresh.accelerations)


def test_a_refit_empties_the_rollout_cache() -> None:
    t, x = smooth_demo(4, 2, 200)
    _, y = smooth_demo(5, 2, 200)
    dmp = PositionDMP().fit(t, x)
    before = dmp.rollout().positions
    dmp.fit(t, y)
    after = dmp.rollout().positions
    np.testing.assert_array_equal(after, PositionDMP().fit(t, y).rollout().positions)
    assert np.max(np.abs(after - before)) > 1e-3


def test_a_pose_refit_empties_the_rollout_cache() -> None:
    t, x = smooth_demo(6, 3, 200)
    _, q = smooth_rotations(7, 200)
    dmp = PoseDMP().fit(t, x, q)
    dmp.rollout()
    dmp.fit(t, x[::-1].copy(), q)
    np.testing.assert_array_equal(
        dmp.rollout().positions, PoseDMP().fit(t, x[::-1].copy(), q).rollout().positions
    )


def test_superposition_equals_one_filter_pass() -> None:
    """The boundary operator + forced response equal simulating the whole input at once."""
    t, x = smooth_demo(8, 3, 300, 2.0)
    dmp = PositionDMP().fit(t, x)
    p, m = dmp._p, dmp.model_
    goal, gd, v0, tau = m.goal + 0.3, np.array([0.1, -0.2, 0.05]), m.start_velocity, 2.5
    times, xs, vs, accs = _linear.rollout(p, m.weights, m.start, goal, tau, 0.01, v0, gd)
    n = len(times) - 1
    k = _linear.substeps_for(n)
    grid = np.linspace(0.0, tau, n * k + 1)
    s = np.exp(-p.alpha * grid / tau)
    basis = _linear._basis.grid_matrix(p.basis, p.n_basis, len(grid))
    u = (goal + np.outer(grid - tau + p.D * tau / p.K, gd) - np.outer(s, goal - m.start)
         + s[:, None] * (basis @ m.weights))  # fmt: skip
    disc = _linear.discretise(p.K, p.D, tau, float(grid[1]))
    ref_x, ref_v = _linear.simulate(disc, u, m.start, v0)
    np.testing.assert_allclose(xs, ref_x[::k], rtol=0, atol=1e-12)
    np.testing.assert_allclose(vs, ref_v[::k], rtol=0, atol=1e-11)
    ref_a = (p.K * (u[::k] - ref_x[::k]) - p.D * tau * ref_v[::k]) / tau**2
    np.testing.assert_allclose(accs, ref_a, rtol=0, atol=1e-9)


def test_fit_operator_equals_the_explicit_least_squares() -> None:
    """The folded operator (end row in the last column, unforced response precomputed in
    normalised time) gives the weights of the plain formulation: simulate the unforced
    system in seconds, then the pseudo-inverse of the stacked design."""
    t, x = smooth_demo(9, 3, 180, 1.7)
    p = PositionDMP()._p
    m = _linear.fit(p, t, x)
    n = _linear.FIT_SAMPLES
    tau = float(t[-1])
    grid = np.linspace(0.0, tau, n)
    target = CubicSpline(t, x, axis=0)(grid)
    s = np.exp(-p.alpha * grid / tau)
    u = x[-1] + np.outer(grid - tau + p.D * tau / p.K, np.zeros(3)) - np.outer(s, x[-1] - x[0])
    x_fixed, _ = _linear.simulate(_linear.discretise(p.K, p.D, tau, tau / (n - 1)), u, x[0],
                                  m.start_velocity)  # fmt: skip
    cols = s[:, None] * _linear._basis.grid_matrix(p.basis, p.n_basis, n)
    design, _ = _linear.simulate(
        _linear.discretise(p.K, p.D, 1.0, 1.0 / (n - 1)), cols, np.zeros(p.n_basis),
        np.zeros(p.n_basis),
    )  # fmt: skip
    w_end = _linear.end_weight(n)
    pinv = np.linalg.pinv(np.vstack([design, w_end * design[-1:]]), rcond=_linear.RCOND)
    residual = target - x_fixed
    weights = pinv @ np.vstack([residual, w_end * residual[-1:]])
    np.testing.assert_allclose(m.weights, weights, rtol=0, atol=1e-8 * np.abs(weights).max())


@settings(max_examples=40)
@given(a=seeds, b=seeds)
def test_chart_one_equals_chart(a: int, b: int) -> None:
    r = Rotation.random(random_state=a).as_quat()
    q = Rotation.random(random_state=b).as_quat()
    for qq in (q, -q, r, -r):
        np.testing.assert_allclose(chart_one(r, qq), chart(r, qq), rtol=0, atol=1e-14)


def test_rollout_linear_equals_rollout() -> None:
    t, x = smooth_demo(10, 3, 220)
    _, q = smooth_rotations(11, 220)
    dmp = PoseDMP().fit(t, x, q)
    goal = Pose(dmp.goal_.position + 0.1, dmp.goal_.quaternion)
    start = Pose(dmp.start_.position - 0.05, dmp.start_.quaternion)
    traj = dmp.rollout(start=start, goal=goal, duration=1.3, dt=0.01)
    times, z, zd, zdd = dmp.rollout_linear(
        start.position, start.quaternion, goal.position, goal.quaternion, 1.3, 0.01
    )
    quat, omega, omega_dot = orientation_outputs(
        goal.quaternion, start.quaternion, z[:, 3:], zd[:, 3:], zdd[:, 3:]
    )
    np.testing.assert_array_equal(times, traj.times)
    np.testing.assert_allclose(z[:, :3], traj.positions, rtol=0, atol=1e-13)
    np.testing.assert_allclose(quat, traj.quaternions, rtol=0, atol=1e-13)
    np.testing.assert_allclose(omega, traj.angular_velocities, rtol=0, atol=1e-11)
    np.testing.assert_allclose(omega_dot, traj.angular_accelerations, rtol=0, atol=1e-9)


@settings(max_examples=20)
@given(seed=seeds)
def test_angular_velocity_is_angular_kinematics_omega(seed: int) -> None:
    from tooluse.dmp.orientation import angular_kinematics, angular_velocity

    rng = np.random.default_rng(seed)
    e = rng.normal(size=(50, 3)) * rng.choice([1e-5, 0.3, 2.0], size=(50, 1))
    ed, edd = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    np.testing.assert_array_equal(angular_velocity(e, ed), angular_kinematics(e, ed, edd)[0])

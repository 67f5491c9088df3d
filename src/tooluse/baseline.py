"""The paper's "Sequential MPs" baseline (Fig. 15 right): only start and goal per primitive.

Each motion keeps the segmentation, frames, goals and durations of the DMP model, but not
the demonstrated path: it is what a planner gives between the two poses.

* ``sequential-cartesian``: a straight line in position and a slerp in orientation,
  both timed by the minimum-jerk profile ``s(u) = 10u^3 - 15u^4 + 6u^5`` (``u = t / T``),
  so it starts and stops at rest like the DMP.
* ``sequential-joint``: the executor interpolates in joint space between the IK
  solutions of the step's first and last pose (``PlanStep.interpolation == "joint"``).
  The poses this module writes into the plan for such a step are the Cartesian
  minimum-jerk ones, only as a reference (a joint-space path has no closed form in
  Cartesian space without the robot's kinematics).
"""

from __future__ import annotations

import math

import numpy as np

from tooluse import _validate as _v
from tooluse.errors import ValidationError
from tooluse.frames import FloatArray, Pose


def min_jerk(u: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Minimum-jerk phase ``s(u)`` and its derivative ``ds/du`` for ``u`` in [0, 1]."""
    uu = np.clip(u if isinstance(u, np.ndarray) and u.dtype == np.float64
                 else _v.as_array("u", u), 0.0, 1.0)
    u2 = uu * uu
    s = u2 * uu * (10.0 + uu * (6.0 * uu - 15.0))  # 10u^3 - 15u^4 + 6u^5 (Horner)
    rest = 1.0 - uu
    ds = 30.0 * u2 * rest * rest  # 30u^2 - 60u^3 + 30u^4
    return s, ds


def straight_line(
    start: Pose, goal: Pose, times: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Positions, quaternions, linear and angular (world-frame) velocities on ``times``.

    ``times`` run from 0 to the duration ``T = times[-1]``; ``T`` must be > 0.
    """
    _v.check_instance("start", start, Pose, "build one with Pose(position, quaternion_xyzw)")
    _v.check_instance("goal", goal, Pose, "build one with Pose(position, quaternion_xyzw)")
    t = _v.as_array("times", times, (None,))
    _v.check_size("the number of times", len(t), _v.MAX_ROLLOUT_SAMPLES,
                  "sample the line more coarsely")
    if len(t) < 1 or t[0] < 0.0 or np.any(np.diff(t) < 0.0):
        raise ValidationError(
            f"times must be a non-empty, non-decreasing array from 0 (s), got {_v.seen(t)}"
        )
    _v.check_duration("times[-1] (the duration)", t[-1])
    return straight_line_arrays(
        start.position, start.quaternion, goal.position, goal.quaternion, t
    )


def straight_line_arrays(
    start_position: FloatArray,
    start_quaternion: FloatArray,
    goal_position: FloatArray,
    goal_quaternion: FloatArray,
    times: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`straight_line` for poses given as (validated) position and unit quaternion arrays."""
    t = np.asarray(times, dtype=np.float64)
    duration = float(t[-1])
    s, ds = min_jerk(t / duration)
    sdot = ds / duration
    delta = goal_position - start_position
    pos = np.multiply.outer(s, delta)
    pos += start_position
    vel = np.multiply.outer(sdot, delta)
    x, y, z, w = (float(v) for v in start_quaternion)
    left = np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])
    # relative rotation q0^-1 q1 (the transpose of q0's left product is q0^-1's), short way
    rel_q = left.T @ goal_quaternion
    if rel_q[3] < 0:
        rel_q = -rel_q
    sin_half = float(np.linalg.norm(rel_q[:3]))
    angle = 2.0 * math.atan2(sin_half, float(rel_q[3]))
    axis = rel_q[:3] / sin_half if sin_half > 0 else np.zeros(3)
    half = 0.5 * angle * s
    # slerp: q(s) = q0 * exp(s * angle * axis / 2), one matrix product with q0's left product
    dq = np.empty((len(t), 4))
    np.multiply.outer(np.sin(half), axis, out=dq[:, :3])
    np.cos(half, out=dq[:, 3])
    quat = dq @ left.T
    # rotation about a fixed axis: omega_world = R0 axis * angle * ds/dt
    world_axis = _rotate(start_quaternion, axis)
    omega = np.multiply.outer(sdot * angle, world_axis)
    return pos, quat, vel, omega


def _rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Rotate vector ``v`` by unit quaternion ``q`` (xyzw)."""
    x, y, z, w = (float(c) for c in q)
    vx, vy, vz = (float(c) for c in v)
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return np.array([vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz),
                     vz + w * tz + (x * ty - y * tx)])


__all__ = ["min_jerk", "straight_line", "straight_line_arrays"]

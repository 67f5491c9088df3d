"""Differential inverse kinematics for one Baxter arm with mink.

Each arm has its own small kinematic model (the robot with only that arm's 7 joints free,
no meshes, no tool), so one IK problem has 7 variables. The QP per iteration is mink's:
a :class:`mink.FrameTask` on the arm's grip site, a small :class:`mink.PostureTask`
towards the neutral pose, :class:`mink.ConfigurationLimit` and (for control ticks)
:class:`mink.VelocityLimit`, solved with daqp.

* :meth:`ArmIK.solve` iterates to a tolerance (default 1 mm / 1 deg) from a seed; it is
  what the reachability check and joint-space steps use. The posture task is dropped for
  the last iterations so it does not bias the pose error.
* :meth:`ArmIK.track` does a few warm-started iterations per control tick with joint
  velocity limits (the executor's controller).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from tooluse._schema import ARMS, check_arm
from tooluse.errors import ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.sim.robot import ARM_JOINTS, GRIP_SITE, NEUTRAL_Q, build_robot_spec

#: Baxter's joint velocity limits (rad/s), s0..w2.
VELOCITY_LIMITS = np.array([2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0])
#: Tolerances for "reached": 1 mm and 1 degree.
POSITION_TOLERANCE = 1e-3
ORIENTATION_TOLERANCE = float(np.deg2rad(1.0))


@dataclass(frozen=True)
class IKResult:
    """Joint solution and the remaining grip-site pose error."""

    q: FloatArray  #: (7,) joint angles s0..w2 (rad)
    position_error: float  #: m
    orientation_error: float  #: rad
    iterations: int

    @property
    def converged(self) -> bool:
        return (
            self.position_error <= POSITION_TOLERANCE
            and self.orientation_error <= ORIENTATION_TOLERANCE
        )


@functools.lru_cache(maxsize=2)
def arm_model(arm: str) -> mujoco.MjModel:
    """Kinematic model of Baxter with only ``arm``'s 7 joints free (no meshes, no tool)."""
    check_arm("arm", arm)
    spec = build_robot_spec()
    keep = set(ARM_JOINTS[arm])
    for joint in list(spec.joints):
        if joint.name not in keep:
            spec.delete(joint)
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    for exclude in list(spec.excludes):
        spec.delete(exclude)
    model = spec.compile()
    names = [model.joint(i).name for i in range(model.njnt)]
    if tuple(names) != ARM_JOINTS[arm]:
        raise AssertionError(f"IK model joints {names} are not {ARM_JOINTS[arm]}")
    return model


def _to_se3(pose: Pose) -> mink.SE3:
    q = pose.quaternion
    return mink.SE3(np.concatenate([[q[3], q[0], q[1], q[2]], pose.position]))


class ArmIK:
    """mink IK for one arm: grip-site pose targets -> 7 joint angles."""

    def __init__(
        self,
        arm: str,
        *,
        position_cost: float = 1.0,
        orientation_cost: float = 0.5,
        posture_cost: float = 1e-2,
        damping: float = 1e-6,
        velocity_limits: FloatArray | None = None,
    ) -> None:
        self.arm = check_arm("arm", arm)
        self.model = arm_model(arm)
        self.configuration = mink.Configuration(self.model)
        self.frame_task = mink.FrameTask(
            GRIP_SITE[arm],
            "site",
            position_cost=position_cost,
            orientation_cost=orientation_cost,
            lm_damping=1e-6,
        )
        self.posture_task = mink.PostureTask(self.model, cost=posture_cost)
        self.posture_task.set_target(np.asarray(NEUTRAL_Q[arm], dtype=np.float64))
        self.damping = damping
        self.config_limit = mink.ConfigurationLimit(self.model)
        vel = VELOCITY_LIMITS if velocity_limits is None else np.asarray(velocity_limits)
        self.velocity_limit = mink.VelocityLimit(
            self.model, {j: float(v) for j, v in zip(ARM_JOINTS[arm], vel, strict=True)}
        )
        self._site_id = self.model.site(GRIP_SITE[arm]).id

    # ---------------------------------------------------------------- kinematics
    def fk(self, q: FloatArray) -> Pose:
        """Grip-site pose (base frame) for joint angles ``q`` (7,)."""
        self.configuration.update(np.asarray(q, dtype=np.float64))
        return self._site_pose()

    def _site_pose(self) -> Pose:
        data = self.configuration.data
        mat = data.site_xmat[self._site_id].reshape(3, 3)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, mat.ravel())
        return Pose(data.site_xpos[self._site_id].copy(), np.roll(quat, -1))

    def _errors(self, target: Pose) -> tuple[float, float]:
        return self._site_pose().distance_to(target)

    def _iterate(self, dt: float, limits: list, with_posture: bool) -> None:
        tasks = [self.frame_task, self.posture_task] if with_posture else [self.frame_task]
        v = mink.solve_ik(
            self.configuration, tasks, dt, solver="daqp", damping=self.damping, limits=limits
        )
        self.configuration.integrate_inplace(v, dt)

    # ---------------------------------------------------------------- solving
    def solve(
        self,
        target: Pose,
        seed: FloatArray | None = None,
        *,
        max_iterations: int = 60,
        position_tolerance: float = POSITION_TOLERANCE,
        orientation_tolerance: float = ORIENTATION_TOLERANCE,
    ) -> IKResult:
        """Iterate from ``seed`` (default: neutral) until within tolerance or out of iterations.

        Joint limits are respected; velocity limits are not (this is a position query).
        """
        q0 = NEUTRAL_Q[self.arm] if seed is None else np.asarray(seed, dtype=np.float64)
        if q0.shape != (7,):
            raise ValidationError(f"IK seed must have shape (7,), got {q0.shape}")
        lo, hi = self.model.jnt_range[:, 0], self.model.jnt_range[:, 1]
        self.configuration.update(np.clip(q0, lo, hi))
        self.frame_task.set_target(_to_se3(target))
        limits = [self.config_limit]
        best_q, best = self.configuration.q.copy(), self._errors(target)
        it = 0
        for it in range(1, max_iterations + 1):
            # the posture task keeps the arm near neutral while far from the goal, then
            # steps aside so it cannot bias the final pose error
            self._iterate(1.0, limits, with_posture=it <= max_iterations // 2 and best[0] > 0.02)
            err = self._errors(target)
            if err[0] + 0.05 * err[1] < best[0] + 0.05 * best[1]:
                best_q, best = self.configuration.q.copy(), err
            if err[0] <= position_tolerance and err[1] <= orientation_tolerance:
                break
        return IKResult(best_q, best[0], best[1], it)

    def solve_robust(
        self, target: Pose, seed: FloatArray | None = None, restarts: int = 6
    ) -> IKResult:
        """:meth:`solve` from ``seed``, then from neutral and from ``restarts`` fixed
        perturbations of neutral (deterministic) until one converges; the best result."""
        best = self.solve(target, seed)
        if best.converged:
            return best
        lo, hi = self.model.jnt_range[:, 0], self.model.jnt_range[:, 1]
        seeds = [NEUTRAL_Q[self.arm]] if seed is not None else []
        rng = np.random.default_rng(12345)  # fixed: the same restarts every time
        seeds += [
            np.clip(NEUTRAL_Q[self.arm] + rng.uniform(-1.0, 1.0, 7) * 0.6 * (hi - lo) / 2, lo, hi)
            for _ in range(restarts)
        ]
        for start in seeds:
            result = self.solve(target, start)
            if _score(result) < _score(best):
                best = result
            if best.converged:
                break
        return best

    def track(self, target: Pose, q: FloatArray, dt: float, iterations: int = 2) -> FloatArray:
        """A few warm-started IK iterations from ``q`` towards ``target`` within one tick.

        The joint motion is bounded by the velocity limits over ``dt`` seconds and by the
        joint limits; the returned angles are the next joint command.
        """
        return self.track_arrays(target.position, target.quaternion, q, dt, iterations)

    def track_arrays(
        self, position: FloatArray, quat_xyzw: FloatArray, q: FloatArray, dt: float,
        iterations: int = 1,
    ) -> FloatArray:
        """:meth:`track` for a target given as arrays (no Pose validation: the hot path)."""
        self.configuration.update(np.asarray(q, dtype=np.float64))
        w = quat_xyzw
        self.frame_task.set_target(
            mink.SE3(np.array([w[3], w[0], w[1], w[2], position[0], position[1], position[2]]))
        )
        limits = [self.config_limit, self.velocity_limit]
        start = self.configuration.q.copy()
        bound = VELOCITY_LIMITS * dt
        for _ in range(iterations):
            v = mink.solve_ik(
                self.configuration,
                [self.frame_task, self.posture_task],
                dt,
                solver="daqp",
                damping=self.damping,
                limits=limits,
            )
            q_next = self.configuration.q + v * dt  # hinge joints only: nq == nv
            self.configuration.update(start + np.clip(q_next - start, -bound, bound))
        return self.configuration.q.copy()

    def site_arrays(self) -> tuple[FloatArray, FloatArray]:
        """Grip-site position (3,) and rotation matrix (3, 3) of the current configuration."""
        data = self.configuration.data
        return data.site_xpos[self._site_id].copy(), data.site_xmat[self._site_id].reshape(3, 3)

    def current_error(self, target: Pose) -> tuple[float, float]:
        """Pose error (m, rad) of the configuration left by the last solve/track call."""
        return self._errors(target)


def _score(result: IKResult) -> float:
    return result.position_error + 0.05 * result.orientation_error


@functools.lru_cache(maxsize=2)
def _shared_solver(arm: str) -> ArmIK:
    return ArmIK(arm)


def solve(
    scene: object | None, arm: str, target: Pose, seed: FloatArray | None = None
) -> tuple[FloatArray, float, float]:
    """Joint angles reaching ``target`` with ``arm``'s grip site: ``(q, pos_err, rot_err)``.

    ``scene`` is accepted for the agreed interface (the arm kinematics do not depend on the
    scene); errors are in m and rad. It never raises for unreachable targets: check the
    errors, or use :func:`reachability`.
    """
    del scene
    result = _shared_solver(check_arm("arm", arm)).solve_robust(target, seed)
    return result.q, result.position_error, result.orientation_error


def reachability(
    scene: object | None, arm: str, target: Pose, seed: FloatArray | None = None
) -> tuple[float, float]:
    """Best reachable position (m) and orientation (rad) error of ``arm`` for ``target``.

    Tries ``seed`` (or neutral) first, then neutral and fixed restarts
    (:meth:`ArmIK.solve_robust`).
    """
    del scene
    result = _shared_solver(check_arm("arm", arm)).solve_robust(target, seed)
    return result.position_error, result.orientation_error


__all__ = [
    "ARMS",
    "ORIENTATION_TOLERANCE",
    "POSITION_TOLERANCE",
    "VELOCITY_LIMITS",
    "ArmIK",
    "IKResult",
    "arm_model",
    "reachability",
    "solve",
]

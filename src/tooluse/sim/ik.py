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

Collision-aware IK (``ArmIK(arm, collision=build_collision_model(scene))``): the problem is
posed on the scene's collision model (:mod:`tooluse.sim.collision`: both arms, both
grippers, the held tool, head, torso, table and workpiece as primitives) with every degree
of freedom but the arm's 7 frozen exactly (:class:`mink.DofFreezingTask` as an equality
constraint), so the QP still has the arm's 7 free variables. One
limit keeps every pair's margin (a velocity damper like mink's
:class:`~mink.CollisionAvoidanceLimit`: pairs within ``margin + DETECTION_DISTANCE`` may
close their clearance beyond the margin at most at ``clearance / COLLISION_TIME_CONSTANT``).
:meth:`ArmIK.set_world` poses the other arm and the fingers;
:meth:`ArmIK.set_interaction` switches to the pairs of an interaction phase;
:meth:`ArmIK.set_posture` sets the posture target (the demonstrated joints, else neutral).
An infeasible QP raises :class:`IKInfeasible`; the executor holds the arm and records it.
"""

from __future__ import annotations

import ctypes
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import daqp
import mink
import mujoco
import numpy as np

# mink's own objective assembly (the same H and c as mink.solve_ik builds)
from mink.solve_ik import _compute_qp_objective as _mink_objective

from tooluse._schema import ARMS, check_arm
from tooluse.errors import SimulationError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.sim import native
from tooluse.sim.collision import CollisionModel, PairArrays, PairSet
from tooluse.sim.robot import (
    ARM_JOINTS,
    GRIP_SITE,
    NEUTRAL_Q,
    build_robot_spec,
    finger_positions,
)

#: Baxter's joint velocity limits (rad/s), s0..w2.
VELOCITY_LIMITS = np.array([2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0])
#: s, time constant of the collision velocity damper: a pair may close the clearance
#: beyond its margin at most at ``(distance - margin) / COLLISION_TIME_CONSTANT``, so an
#: arm slows down exponentially as it nears a margin instead of stopping dead at it (a
#: dead stop at 2 rad/s is more than the position servos follow).
COLLISION_TIME_CONSTANT = 0.2
#: rad, the largest joint step of one iteration of a collision-aware position query, and
#: how many more iterations it gets than a plain one.
SOLVE_STEP = 0.05
SOLVE_ITERATION_FACTOR = 4
#: m, the most a pair inside its margin is pushed apart in one step.
COLLISION_PUSH = 0.002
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


class IKInfeasible(SimulationError):
    """The collision-aware IK problem has no solution (the constraints contradict)."""


class ArmIK:
    """mink IK for one arm: grip-site pose targets -> 7 joint angles.

    With ``collision`` (a :class:`~tooluse.sim.collision.CollisionModel`) the IK avoids
    collisions (see the module docstring); without it, it is the plain 7-joint IK.
    """

    def __init__(
        self,
        arm: str,
        *,
        position_cost: float = 1.0,
        orientation_cost: float = 0.5,
        posture_cost: float = 1e-2,
        damping: float = 1e-6,
        velocity_limits: FloatArray | None = None,
        collision: CollisionModel | None = None,
        joint_limit_margin: float = 0.0,
    ) -> None:
        self.arm = check_arm("arm", arm)
        self.collision = collision
        self.model = arm_model(arm) if collision is None else collision.model
        self.configuration = mink.Configuration(self.model)
        self.frame_task = mink.FrameTask(
            GRIP_SITE[arm],
            "site",
            position_cost=position_cost,
            orientation_cost=orientation_cost,
            lm_damping=1e-6,
        )
        self.posture_task = mink.PostureTask(self.model, cost=posture_cost)
        self.damping = damping
        if not (np.isfinite(joint_limit_margin) and 0.0 <= joint_limit_margin < 0.5):
            raise ValidationError(
                f"joint_limit_margin must be between 0 and 0.5 rad, got {joint_limit_margin!r}"
            )
        self.config_limit = _ConfigurationLimit(self.model)
        self.joint_limit_margin = float(joint_limit_margin)
        vel = VELOCITY_LIMITS if velocity_limits is None else np.asarray(velocity_limits)
        self.velocity_limit = _VelocityLimit(
            self.model, {j: float(v) for j, v in zip(ARM_JOINTS[arm], vel, strict=True)}
        )
        self._site_id = self.model.site(GRIP_SITE[arm]).id
        self._quat_buf = np.empty(4)
        # joint angles of the whole model; this arm's 7 are the variables
        if collision is None:
            self._idx = np.arange(7)
            self._full = NEUTRAL_Q[arm].astype(np.float64)
            self._constraints: list[mink.Task] = []
        else:
            self._idx = np.asarray(collision.arm_qpos[arm])
            self._full = collision.data.qpos.copy()
            dofs = set(int(d) for d in collision.arm_dof[arm])
            frozen = [d for d in range(self.model.nv) if d not in dofs]
            self._constraints = [mink.DofFreezingTask(self.model, dof_indices=frozen)]
        self._collision_limits: dict[str, list[mink.Limit]] = {}
        self._openings: dict[str, float] = {}  # the openings set_world last posed
        self._interaction = "free"
        self.set_posture(None)

    # ---------------------------------------------------------------- the world
    def set_world(
        self, q: Mapping[str, FloatArray], openings: Mapping[str, float] | None = None
    ) -> None:
        """Pose what does not move in this arm's problem: the other arm's joints (and this
        arm's, used as the default seed) and the gripper openings (collision IK only)."""
        if self.collision is None:
            return
        cm = self.collision
        for arm, qa in q.items():
            self._full[cm.arm_qpos[arm]] = qa
        if openings:
            last = self._openings
            for arm, o in openings.items():
                o = float(o)
                if last.get(arm) != o:  # the fingers stand where the last call put them
                    self._full[cm.finger_qpos[arm]] = finger_positions(o)
                    last[arm] = o

    def set_interaction(self, phase: str) -> None:
        """Use the pairs of an interaction phase (``"free"``, ``"approach"``, ``"press"``;
        see :meth:`~tooluse.sim.collision.CollisionModel.pair_sets`)."""
        self._interaction = phase

    def set_posture(self, q_ref: FloatArray | None) -> None:
        """Posture target of the arm's 7 joints (None or NaN: neutral)."""
        ref = NEUTRAL_Q[self.arm] if q_ref is None else np.asarray(q_ref, dtype=np.float64)
        if ref.shape != (7,):
            raise ValidationError(f"posture target must have shape (7,), got {ref.shape}")
        if not np.all(np.isfinite(ref)):
            ref = NEUTRAL_Q[self.arm]
        full = self._full.copy()
        full[self._idx] = ref
        self.posture_task.set_target(full)

    def _limits(self, with_velocity: bool) -> list[mink.Limit]:
        out: list[mink.Limit] = [self.config_limit]
        if self.joint_limit_margin > 0 and self.collision is not None:
            lo, hi = self._joint_range()
            out.append(_JointMarginLimit(self.model.nv, self.collision.arm_dof[self.arm],
                                         self._idx, lo + self.joint_limit_margin,
                                         hi - self.joint_limit_margin))
        if with_velocity:
            out.append(self.velocity_limit)
        if self.collision is not None:
            key = self._interaction
            if key not in self._collision_limits:
                self._collision_limits[key] = [_PairLimit(
                    self.model, self.collision.pair_sets(self.arm, key),
                    self.collision.arm_dof[self.arm],
                )]
            out.extend(self._collision_limits[key])
        return out

    def _set_q(self, q: FloatArray) -> None:
        self._full[self._idx] = q
        self.configuration.update(self._full)

    def _q(self) -> FloatArray:
        return np.asarray(self.configuration.q[self._idx]).copy()

    def _solve_qp(self, tasks: list[mink.Task], dt: float, limits: list[mink.Limit]) -> FloatArray:
        try:
            v = solve_ik_daqp(self.configuration, tasks, dt, damping=self.damping,
                              limits=limits, constraints=self._constraints or None)
        except mink.NoSolutionFound as exc:
            raise IKInfeasible(
                f"the {self.arm} arm's collision-aware IK has no solution ({exc}): its "
                "margins contradict its joint or velocity limits in this pose"
            ) from exc
        return np.asarray(v)

    # ---------------------------------------------------------------- kinematics
    def fk(self, q: FloatArray) -> Pose:
        """Grip-site pose (base frame) for joint angles ``q`` (7,)."""
        self._set_q(np.asarray(q, dtype=np.float64))
        return self._site_pose()

    def _site_pose(self) -> Pose:
        data = self.configuration.data
        mat = data.site_xmat[self._site_id].reshape(3, 3)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, mat.ravel())
        return Pose(data.site_xpos[self._site_id].copy(), np.roll(quat, -1))

    def _errors(self, target: Pose) -> tuple[float, float]:
        return self._errors_to(target.position, _unit_quat(target.quaternion))

    def _errors_to(self, position: FloatArray,
                   quat: tuple[float, float, float, float]) -> tuple[float, float]:
        """``self._site_pose().distance_to(target)`` bit for bit, without the Pose and
        Rotation objects (:func:`_site_errors`); ``quat`` is ``_unit_quat(target.quaternion)``."""
        data = self.configuration.data
        sid = self._site_id
        return _site_errors(data.site_xpos[sid], data.site_xmat[sid], self._quat_buf,
                            position, quat)

    def _iterate(self, dt: float, limits: list, with_posture: bool) -> None:
        tasks: list[mink.Task] = (
            [self.frame_task, self.posture_task] if with_posture else [self.frame_task]
        )
        if self.collision is None:
            v = solve_ik_daqp(self.configuration, tasks, dt, damping=self.damping,
                              limits=limits)
        else:
            v = self._solve_qp(tasks, dt, limits)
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
        lo, hi = self._joint_range()
        self._set_q(np.clip(q0, lo, hi))
        self.frame_task.set_target(_to_se3(target))
        limits = self._limits(with_velocity=False)
        if self.collision is not None:
            # a position query with margins walks there in small steps: a full Gauss-Newton
            # step would jump across an obstacle before its pair is even detected
            dofs = self.collision.arm_dof[self.arm]
            step = np.full(7, SOLVE_STEP)
            limits = [*limits, _BoxLimit(self.model.nv, dofs, -step, step)]
            max_iterations = max_iterations * SOLVE_ITERATION_FACTOR
        target_position, target_quat = target.position, _unit_quat(target.quaternion)
        best_q, best = self._q(), self._errors_to(target_position, target_quat)
        it = 0
        for it in range(1, max_iterations + 1):
            # the posture task keeps the arm near neutral while far from the goal, then
            # steps aside so it cannot bias the final pose error
            try:
                self._iterate(1.0, limits,
                              with_posture=it <= max_iterations // 2 and best[0] > 0.02)
            except IKInfeasible:
                break  # the best so far stands; its error says how far off it is
            err = self._errors_to(target_position, target_quat)
            if err[0] + 0.05 * err[1] < best[0] + 0.05 * best[1]:
                best_q, best = self._q(), err
            if err[0] <= position_tolerance and err[1] <= orientation_tolerance:
                break
        return IKResult(best_q, best[0], best[1], it)

    def _joint_range(self) -> tuple[FloatArray, FloatArray]:
        rng = self.model.jnt_range
        if self.collision is None:
            return rng[:, 0], rng[:, 1]
        ids = [self.model.joint(j).id for j in ARM_JOINTS[self.arm]]
        return rng[ids, 0], rng[ids, 1]

    def solve_robust(
        self, target: Pose, seed: FloatArray | None = None, restarts: int = 6
    ) -> IKResult:
        """:meth:`solve` from ``seed``, then from neutral and from ``restarts`` fixed
        perturbations of neutral (deterministic) until one converges; the best result."""
        best = self.solve(target, seed)
        if best.converged:
            return best
        lo, hi = self._joint_range()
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
        w = quat_xyzw
        self.frame_task.set_target(
            mink.SE3(np.array([w[3], w[0], w[1], w[2], position[0], position[1], position[2]]))
        )
        bound = VELOCITY_LIMITS * dt
        if self.collision is None:
            self.configuration.update(np.asarray(q, dtype=np.float64))
            limits = [self.config_limit, self.velocity_limit]
            start = self.configuration.q.copy()
            for _ in range(iterations):
                v = solve_ik_daqp(self.configuration, [self.frame_task, self.posture_task],
                                  dt, damping=self.damping, limits=limits)
                q_next = self.configuration.q + v * dt  # hinge joints only: nq == nv
                self.configuration.update(start + np.clip(q_next - start, -bound, bound))
            return self.configuration.q.copy()
        start = np.asarray(q, dtype=np.float64).copy()
        self._set_q(start)
        limits = self._limits(with_velocity=True)
        dofs = self.collision.arm_dof[self.arm]
        for _ in range(iterations):
            v = self._solve_qp([self.frame_task, self.posture_task], dt, limits)
            q_next = self._q() + v[dofs] * dt
            self._set_q(start + np.clip(q_next - start, -bound, bound))
        return self._q()

    def site_arrays(self) -> tuple[FloatArray, FloatArray]:
        """Grip-site position (3,) and rotation matrix (3, 3) of the current configuration."""
        data = self.configuration.data
        return data.site_xpos[self._site_id].copy(), data.site_xmat[self._site_id].reshape(3, 3)

    def fk_arrays(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Grip-site position (3,) and rotation matrix (3, 3) for joint angles ``q`` (7,)."""
        self._set_q(np.asarray(q, dtype=np.float64))
        return self.site_arrays()

    def current_error(self, target: Pose) -> tuple[float, float]:
        """Pose error (m, rad) of the configuration left by the last solve/track call."""
        return self._errors(target)


def _unit_quat(q: FloatArray) -> tuple[float, float, float, float]:
    """``q`` (xyzw) normalised as :meth:`scipy.spatial.transform.Rotation.from_quat` does
    it (each component divided by ``sqrt(x*x + y*y + z*z + w*w)``, summed in that order)."""
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


def _site_errors(
    xpos: FloatArray, xmat: FloatArray, buf: FloatArray, position: FloatArray,
    quat: tuple[float, float, float, float],
) -> tuple[float, float]:
    """Position (m) and rotation angle (rad) from a site (``xpos``, flat ``xmat``) to a
    target (``position``, ``quat`` = :func:`_unit_quat` of its quaternion), equal bit for
    bit to ``Pose(xpos, quat_of(xmat)).distance_to(target)`` (tests/sim/test_ik_fast_paths.py).

    The same floating-point operations in the same order as that path, on Python floats
    (IEEE doubles, like scipy's compiled rotation code, which does not fuse
    multiply-adds): the matrix to quaternion conversion is MuJoCo's; the Pose normalises
    it (numpy's norm of 4 values, summed in order); scipy normalises both rotations
    again, composes ``site.inv() * target`` (Hamilton product, the cross product's terms
    added last) and normalises the product once more; the angle is
    ``2 atan2(|xyz|, |w|)``. The position error is numpy's ``norm`` of the difference
    (``sqrt(d.dot(d))``, the same BLAS call).
    """
    d = xpos - position
    dp = math.sqrt(float(d.dot(d)))
    mujoco.mju_mat2Quat(buf, xmat)
    w, x, y, z = buf.tolist()
    # the Pose: check_quaternions divides by numpy's norm
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    # Rotation.from_quat of it: normalised again; inv() negates the vector part
    n = math.sqrt(x * x + y * y + z * z + w * w)
    px, py, pz, pw = -(x / n), -(y / n), -(z / n), w / n
    tx, ty, tz, tw = quat
    cx = py * tz - pz * ty
    cy = pz * tx - px * tz
    cz = px * ty - py * tx
    rx = pw * tx + tw * px + cx
    ry = pw * ty + tw * py + cy
    rz = pw * tz + tw * pz + cz
    rw = pw * tw - px * tx - py * ty - pz * tz
    n = math.sqrt(rx * rx + ry * ry + rz * rz + rw * rw)
    rx, ry, rz, rw = rx / n, ry / n, rz / n, rw / n
    da = 2.0 * math.atan2(math.sqrt(rx * rx + ry * ry + rz * rz), abs(rw))
    if not (math.isfinite(dp) and math.isfinite(da)):
        # the Pose path refuses a non-finite pose: let it say so
        return Pose(xpos.copy(), np.roll(buf, -1)).distance_to(Pose(position, np.array(quat)))
    return dp, da


_SENSE_DTYPE = np.dtype(ctypes.c_int)


def solve_ik_daqp(
    configuration: mink.Configuration,
    tasks: list[mink.Task],
    dt: float,
    *,
    damping: float,
    limits: list[mink.Limit],
    constraints: list[mink.Task] | None = None,
) -> FloatArray:
    """``mink.solve_ik(..., solver="daqp")`` without its per-call overhead, bit for bit.

    The objective, the limits' rows and the equality rows come from mink's own functions;
    they are stacked into DAQP's one constraint matrix (inequalities, then equalities with
    sense 5) exactly as qpsolvers' DAQP interface stacks them, and DAQP solves the same
    problem. Left out: mink's configuration-limit *warning* (``check_limits`` with
    ``safety_break=False`` only logs) and qpsolvers' problem and solution objects.
    Raises :class:`mink.NoSolutionFound` as ``mink.solve_ik`` does.
    """
    H, c = _mink_objective(configuration, tasks, damping)
    blocks: list[tuple[np.ndarray, np.ndarray]] = []
    for limit in limits:
        inequality = limit.compute_qp_inequalities(configuration, dt)
        if not inequality.inactive:
            assert inequality.G is not None and inequality.h is not None
            blocks.append((np.asarray(inequality.G), np.asarray(inequality.h)))
    eq: list[tuple[np.ndarray, np.ndarray]] = []
    for task in constraints or ():
        eq.append((np.asarray(task.compute_jacobian(configuration)),
                   np.asarray(-task.gain * task.compute_error(configuration))))
    mineq = sum(int(h.shape[0]) for _, h in blocks)
    meq = sum(int(b.shape[0]) for _, b in eq)
    n = c.size
    a_tot = np.empty((mineq + meq, n))
    upper = np.empty(mineq + meq)
    row = 0
    for g, h in (*blocks, *eq):
        m = len(h)
        a_tot[row:row + m] = g
        upper[row:row + m] = h
        row += m
    lower = np.full(mineq + meq, -1e30)
    sense = np.zeros(mineq + meq, dtype=_SENSE_DTYPE)
    sense[mineq:] = 5
    x, _obj, exitflag, _info = daqp.solve(H, c, a_tot, upper, lower, sense, primal_start=None)
    if exitflag <= 0:
        raise mink.NoSolutionFound("daqp")
    return np.asarray(x) / dt


class _ConfigurationLimit(mink.ConfigurationLimit):
    """:class:`mink.ConfigurationLimit` with its constant ``G`` stacked once: ``h`` is
    mink's (``mj_differentiatePos`` to both bounds, times the gain), bit for bit
    (tests/sim/test_ik_fast_paths.py). Models with ball joints take mink's own path."""

    def __init__(self, model: mujoco.MjModel) -> None:
        super().__init__(model)
        self._fast = self.projection_matrix is not None and len(self._ball_qposadr) == 0
        if self._fast:
            assert self.projection_matrix is not None
            self._g = np.vstack([self.projection_matrix, -self.projection_matrix])
            self._up = np.empty(model.nv)
            self._down = np.empty(model.nv)

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        if not self._fast:
            return super().compute_qp_inequalities(configuration, dt)
        q = configuration.data.qpos
        mujoco.mj_differentiatePos(self.model, self._up, 1.0, q, self.upper)
        mujoco.mj_differentiatePos(self.model, self._down, 1.0, self.lower, q)
        h = np.concatenate([self.gain * self._up[self.indices],
                            self.gain * self._down[self.indices]])
        return mink.Constraint(G=self._g, h=h)


class _VelocityLimit(mink.VelocityLimit):
    """:class:`mink.VelocityLimit` whose rows (constant for a given ``dt``) are made once
    per ``dt`` by mink itself and then reused."""

    _cached: tuple[float, mink.Constraint] | None = None

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        cached = self._cached
        if cached is None or cached[0] != dt:
            cached = self._cached = (dt, super().compute_qp_inequalities(configuration, dt))
        return cached[1]


def _box_rows(nv: int, dofs: np.ndarray) -> FloatArray:
    """``G`` of ``dq[dofs] <= upper`` stacked on ``-dq[dofs] <= -lower``."""
    n = len(dofs)
    g = np.zeros((2 * n, nv))
    g[np.arange(n), dofs] = 1.0
    g[n + np.arange(n), dofs] = -1.0
    return g


class _BoxLimit(mink.Limit):
    """``lower <= dq[dofs] <= upper`` for some DOFs of the QP's step."""

    def __init__(self, nv: int, dofs: np.ndarray, lower: FloatArray, upper: FloatArray) -> None:
        self._constraint = mink.Constraint(G=_box_rows(nv, dofs),
                                           h=np.concatenate([upper, -lower]))

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        return self._constraint


class _JointMarginLimit(mink.Limit):
    """Keep the arm's joints within ``[lower, upper]`` (its range less a margin), with the
    collision margins' damping; a joint inside the margin band may not move further
    towards its limit."""

    def __init__(self, nv: int, dofs: np.ndarray, qpos: np.ndarray, lower: FloatArray,
                 upper: FloatArray) -> None:
        self._g = _box_rows(nv, dofs)
        self._qpos, self._lower, self._upper = qpos, lower, upper

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        q = configuration.q[self._qpos]
        # damped like the collision margins: a joint slows down as it nears its band
        gain = min(1.0, dt / COLLISION_TIME_CONSTANT)
        up = np.maximum(self._upper - q, 0.0) * gain
        down = np.maximum(q - self._lower, 0.0) * gain
        return mink.Constraint(G=self._g, h=np.concatenate([up, down]))


class _PairLimit(mink.Limit):
    """Collision avoidance on explicit geom pairs, each with its own margin.

    A velocity damper like :class:`mink.CollisionAvoidanceLimit`'s (the same rows: the
    closest points may close at most ``gain`` of the clearance beyond the margin in one
    step), for all pair classes in one limit. The bound is on the QP's variable, the step
    ``dq`` (mink 1.3's limit divides it by ``dt`` as if it were a velocity, which at 100 Hz
    lets a pair close 100x its clearance per step). One bounding-sphere
    pre-filter over every pair, then ``mj_geomDistance`` for the pairs that may be within
    ``margin + DETECTION_DISTANCE``, and one row per such pair only.
    """

    def __init__(self, model: mujoco.MjModel, pair_sets: tuple[PairSet, ...],
                 free_dofs: np.ndarray) -> None:
        self.model = model
        self._pairs = PairArrays(model, pair_sets)
        # which bodies the free DOFs move (the subtree below them); every other body has a
        # zero Jacobian on them, as the other DOFs are frozen by an equality constraint
        free = {int(d) for d in free_dofs}
        moves = np.zeros(model.nbody, dtype=bool)
        for b in range(1, model.nbody):
            first, n = int(model.body_dofadr[b]), int(model.body_dofnum[b])
            own = any(d in free for d in range(first, first + n))
            moves[b] = own or bool(moves[int(model.body_parentid[b])])
        self._moves = moves
        # the pairs as Python lists (the per-pair loop reads them without numpy scalars)
        pairs = self._pairs
        body = model.geom_bodyid
        self._g1, self._g2 = pairs.g1.tolist(), pairs.g2.tolist()
        self._reach = pairs.reach.tolist()
        self._cut = pairs.cut.tolist()
        self._b1 = [int(body[g]) for g in self._g1]
        self._b2 = [int(body[g]) for g in self._g2]
        self._mv1 = moves[np.asarray(self._b1, dtype=np.int64)].tolist()
        self._mv2 = moves[np.asarray(self._b2, dtype=np.int64)].tolist()
        self._margin = pairs.margin.tolist()
        n = max(1, len(pairs))
        self._fromto_buf = np.empty((n, 6))
        self._jac1_buf = np.zeros((n, 3, model.nv))
        self._jac2_buf = np.zeros((n, 3, model.nv))
        # the compiled rows (bit for bit these; tooluse.sim.native), where they build
        self.native = (native.NativePairs(model, pairs.native_arrays(model, moves))
                       if native.available() and len(pairs) else None)

    def compute_qp_inequalities(self, configuration: mink.Configuration,
                                dt: float) -> mink.Constraint:
        """One row per pair within its reach (:meth:`rows`)."""
        rows, bounds = self.rows(configuration.data, dt)
        if rows is None:
            return mink.Constraint()
        return mink.Constraint(G=rows, h=bounds)

    def rows(self, data: mujoco.MjData, dt: float) -> tuple[FloatArray | None, FloatArray]:
        """``G`` and ``h`` of the damper rows in ``data``'s pose (None: no pair in reach):
        compiled where :mod:`tooluse.sim.native` builds, else :meth:`python_rows`, bit for
        bit the same (tests/sim/test_native_rows.py)."""
        if self.native is not None:
            return self.native.rows(data, min(1.0, dt / COLLISION_TIME_CONSTANT),
                                    COLLISION_PUSH)
        return self.python_rows(data, dt)

    def python_rows(self, data: mujoco.MjData,
                    dt: float) -> tuple[FloatArray | None, FloatArray]:
        """:meth:`rows` in Python.

        One ``mj_geomDistance`` per pre-filtered pair and one ``mj_jac`` per moving body
        of a pair in reach; the normals, signs and bounds per pair in plain floats, the
        rows (normal times Jacobian) for all pairs in reach at once; the same
        floating-point operations, in the same order, as one pair at a time with numpy
        (tests/sim/test_ik_fast_paths.py).
        """
        model = self.model
        near = self._pairs.candidates(data)
        g1, g2, reach, cut = self._g1, self._g2, self._reach, self._cut
        buf = self._fromto_buf
        geom_distance = mujoco.mj_geomDistance
        hits: list[int] = []
        dists: list[float] = []
        j = 0
        for k in np.flatnonzero(near).tolist():
            dist = geom_distance(model, data, g1[k], g2[k], reach[k], buf[j])
            if dist >= cut[k]:
                continue
            hits.append(k)
            dists.append(dist)
            j += 1
        if not hits:
            return None, np.zeros(0)
        # per pair in plain floats (the same operations as numpy's, elementwise and summed
        # in order): the unit normal from g1's closest point to g2's, its sign, the bound
        gain = min(1.0, dt / COLLISION_TIME_CONSTANT)
        margin, mv1, mv2, b1, b2 = self._margin, self._mv1, self._mv2, self._b1, self._b2
        normals: list[tuple[float, float, float]] = []
        signs: list[float] = []
        bounds_l: list[float] = []
        kept: list[int] = []
        for i, (k, ft) in enumerate(zip(hits, buf[:j].tolist(), strict=True)):
            dist = dists[i]
            nx, ny, nz = ft[3] - ft[0], ft[4] - ft[1], ft[5] - ft[2]
            norm = math.sqrt(nx * nx + ny * ny + nz * nz)
            sign = -1.0 if dist >= 0 else 1.0
            if norm < 1e-12:
                # touching exactly: no closest-point direction; push along the line between
                # the geoms' centres so the pair is never left unconstrained
                c1, c2 = data.geom_xpos[g1[k]].tolist(), data.geom_xpos[g2[k]].tolist()
                nx, ny, nz = c2[0] - c1[0], c2[1] - c1[1], c2[2] - c1[2]
                norm = math.sqrt(nx * nx + ny * ny + nz * nz)
                sign = -1.0
                if norm < 1e-12:
                    continue
            kept.append(i)
            normals.append((nx / norm, ny / norm, nz / norm))
            signs.append(sign)
            # the QP's variable is the step dq (mink: v = dq / dt), so the damper bounds
            # the closing distance of one step, whatever dt is; inside the margin the bound
            # turns negative: the pair must separate again (by at most COLLISION_PUSH per
            # step), so the curvature of the surfaces cannot let a pair creep in step by
            # step along the constraint
            bounds_l.append(max(gain * (dist - margin[k]), -COLLISION_PUSH))
        if not kept:
            return None, np.zeros(0)
        n = len(kept)
        jac1, jac2 = self._jac1_buf, self._jac2_buf
        jac = mujoco.mj_jac
        use1: list[bool] = []
        use2: list[bool] = []
        for r, i in enumerate(kept):
            k = hits[i]
            use2.append(mv2[k])
            use1.append(mv1[k])
            if mv2[k]:
                jac(model, data, jac2[r], None, buf[i, 3:], b2[k])
            if mv1[k]:
                jac(model, data, jac1[r], None, buf[i, :3], b1[k])
        normal = np.array(normals)
        rows = np.zeros((n, model.nv))
        # = rows[m] += normal[m] @ jac[m] for each pair, x, then y, then z (as before)
        if all(use2):
            rows += _matvec(normal, jac2[:n])
        elif any(use2):
            m2 = np.array(use2)
            rows[m2] += _matvec(normal[m2], jac2[:n][m2])
        if all(use1):
            rows -= _matvec(normal, jac1[:n])
        elif any(use1):
            m1 = np.array(use1)
            rows[m1] -= _matvec(normal[m1], jac1[:n][m1])
        rows = np.array(signs)[:, None] * rows
        return rows, np.array(bounds_l)


def _matvec(normal: FloatArray, jac: FloatArray) -> FloatArray:
    """``normal[i] @ jac[i]`` for every i: (n, 3) x (n, 3, nv) -> (n, nv), summed in the
    order ``normal @ jac`` sums one pair's (x, then y, then z)."""
    return (normal[:, 0, None] * jac[:, 0, :] + normal[:, 1, None] * jac[:, 1, :]
            + normal[:, 2, None] * jac[:, 2, :])


def _score(result: IKResult) -> float:
    return result.position_error + 0.05 * result.orientation_error


@functools.lru_cache(maxsize=2)
def shared_solver(arm: str) -> ArmIK:
    """One plain :class:`ArmIK` per arm for the process (reach queries; its posture stays
    neutral)."""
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
    result = shared_solver(check_arm("arm", arm)).solve_robust(target, seed)
    return result.q, result.position_error, result.orientation_error


def reachability(
    scene: object | None, arm: str, target: Pose, seed: FloatArray | None = None
) -> tuple[float, float]:
    """Best reachable position (m) and orientation (rad) error of ``arm`` for ``target``.

    Tries ``seed`` (or neutral) first, then neutral and fixed restarts
    (:meth:`ArmIK.solve_robust`).
    """
    del scene
    result = shared_solver(check_arm("arm", arm)).solve_robust(target, seed)
    return result.position_error, result.orientation_error


__all__ = [
    "ARMS",
    "COLLISION_PUSH",
    "COLLISION_TIME_CONSTANT",
    "ORIENTATION_TOLERANCE",
    "POSITION_TOLERANCE",
    "VELOCITY_LIMITS",
    "ArmIK",
    "IKInfeasible",
    "IKResult",
    "arm_model",
    "reachability",
    "shared_solver",
    "solve",
]

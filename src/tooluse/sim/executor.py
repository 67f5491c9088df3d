"""Execute a :class:`~tooluse.plan.Plan` on the simulated Baxter and record an Episode.

Control runs at 100 Hz over 500 Hz physics (5 substeps per tick). Every tick, for each arm:

* in a ``"cartesian"`` step (or while holding), the plan's grip-site target at that time is
  tracked by a few warm-started mink IK iterations (:meth:`ArmIK.track`) within the
  joint and velocity limits; an arm whose target has not moved and is already reached
  is not re-solved (it holds its joints);
* in a ``"joint"`` step, the joints follow a minimum-jerk interpolation from the joint
  command at the step's start to the IK solution of the step's last pose;
* the joint command goes to the position servos with velocity feed-forward
  (``ctrl = q + kv/kp * qdot``, so the servo's damping does not lag the motion);
* the plan's gripper command (0 closed .. 1 open) becomes finger servo targets. Opening
  the tool arm's gripper (command > 0.5) releases the tool's weld: the tool is dropped.

Before any motion, :func:`check_reachable` solves IK for every step's first and last pose
and raises :class:`~tooluse.errors.UnreachableError` naming the arm, step, pose and error.

After the plan's last target the controller keeps the final targets until both arms are
settled (within 5 mm / 3 deg of their targets and nearly at rest); if that does not happen
within the time budget (plan duration + ``settle_time``, or ``timeout``) the episode is
marked ``timed_out``. Same scene, plan and seed give a bit-identical episode.

Contacts: every contact the solver acts on between bodies of different collision groups
is recorded, including those still inside the geoms' margin (depth 0), so an arm held
off the head or the tool by a contact force shows up in ``Episode.collisions``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from tooluse._schema import ARMS
from tooluse.errors import UnreachableError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.plan import Plan, PlanStep
from tooluse.sim.episode import Collision, Episode
from tooluse.sim.ik import ArmIK
from tooluse.sim.robot import ARM_KP, ARM_KV, finger_positions, opening_from_fingers
from tooluse.sim.scene import TIMESTEP, Scene


@dataclass(frozen=True)
class ExecutorOptions:
    control_rate: float = 100.0  #: Hz
    settle_time: float = 1.5  #: s allowed after the plan's end to come to rest
    ik_iterations: int = 1  #: mink iterations per control tick and arm (warm-started)
    #: key poses farther than this from their best IK solution are unreachable
    reach_position_tolerance: float = 5e-3  #: m
    reach_orientation_tolerance: float = float(np.deg2rad(3.0))  #: rad
    #: "finished": both arms this close to their final targets and slower than
    settle_position_tolerance: float = 5e-3
    settle_orientation_tolerance: float = float(np.deg2rad(3.0))
    settle_joint_speed: float = 0.05  #: rad/s
    #: std (rad) of a seeded perturbation of the start joints (0: start exactly neutral)
    initial_joint_noise: float = 0.0


@dataclass(frozen=True)
class KeyPose:
    """One pose checked before motion."""

    arm: str
    step: int  #: index into plan.steps
    label: str
    which: str  #: "start" or "end"
    time: float
    pose: Pose
    q: FloatArray
    position_error: float
    orientation_error: float


def _key_poses(plan: Plan) -> list[tuple[float, str, int, str, str]]:
    keys = []
    for i, step in enumerate(plan.steps):
        keys.append((step.t_start, step.arm, i, step.label, "start"))
        keys.append((step.t_end, step.arm, i, step.label, "end"))
    keys.sort(key=lambda k: (k[0], k[2], k[4] != "start"))
    return keys


def _pose_at(plan: Plan, arm: str, t: float) -> Pose:
    pos, quat, _ = plan.sample(arm, t)
    return Pose(np.asarray(pos), np.asarray(quat))


def check_reachable(
    scene: Scene | None,
    plan: Plan,
    options: ExecutorOptions | None = None,
    solvers: Mapping[str, ArmIK] | None = None,
) -> list[KeyPose]:
    """Solve IK for every step's start and end pose; raise if one is out of reach.

    Poses are visited in time order and each arm's IK is seeded with its previous key
    pose's solution (starting from neutral), so the solutions form one consistent branch.
    Raises :class:`UnreachableError` for the first pose whose best solution is more than
    ``reach_position_tolerance`` / ``reach_orientation_tolerance`` off.
    """
    del scene  # the arm kinematics do not depend on the scene
    opt = options or ExecutorOptions()
    iks = solvers or {arm: ArmIK(arm) for arm in ARMS}
    seeds: dict[str, FloatArray | None] = {arm: None for arm in ARMS}
    out = []
    for t, arm, index, label, which in _key_poses(plan):
        pose = _pose_at(plan, arm, t)
        result = iks[arm].solve_robust(pose, seeds[arm])
        if (
            result.position_error > opt.reach_position_tolerance
            or result.orientation_error > opt.reach_orientation_tolerance
        ):
            p = np.round(pose.position, 3).tolist()
            q = np.round(pose.quaternion, 3).tolist()
            raise UnreachableError(
                f"the {arm} arm cannot reach the {which} pose of step {index} ({label!r}, "
                f"t={t:.2f} s): position {p} m, quaternion xyzw {q} in the base frame; the "
                f"best IK solution is {result.position_error * 1000:.1f} mm and "
                f"{np.rad2deg(result.orientation_error):.1f} deg off (limits "
                f"{opt.reach_position_tolerance * 1000:.0f} mm, "
                f"{np.rad2deg(opt.reach_orientation_tolerance):.0f} deg); move the action "
                "point towards the robot or re-plan"
            )
        seeds[arm] = result.q
        out.append(
            KeyPose(arm, index, label, which, t, pose, result.q, result.position_error,
                    result.orientation_error)
        )
    return out


def _min_jerk(tau: float) -> float:
    s = float(np.clip(tau, 0.0, 1.0))
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def _mat_to_xyzw(mat: FloatArray) -> FloatArray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, mat)
    return np.roll(quat, -1)


class _Recorder:
    """Collects the episode signals tick by tick."""

    def __init__(self, scene: Scene, n_max: int) -> None:
        self.scene = scene
        self.n = 0
        self.times = np.zeros(n_max)
        self.ee_p = {a: np.zeros((n_max, 3)) for a in ARMS}
        self.ee_q = {a: np.zeros((n_max, 4)) for a in ARMS}
        self.joints = {a: np.zeros((n_max, 7)) for a in ARMS}
        self.opening = {a: np.zeros(n_max) for a in ARMS}
        self.button = np.zeros(n_max)
        self.tip_p = np.zeros((n_max, 3))
        self.tip_q = np.zeros((n_max, 4))
        self.slip = np.zeros(n_max)
        self.collisions: list[Collision] = []
        self._active: dict[tuple[int, int], int] = {}
        m = scene.model
        self._body_names = [m.body(i).name for i in range(m.nbody)]
        self._groups = scene.body_groups
        codes = {g: i for i, g in enumerate(sorted({g for g in self._groups if g is not None}))}
        self._group_code = np.array(
            [codes[g] if g is not None else -1 for g in self._groups], dtype=np.int64
        )
        self._geom_body = np.asarray(m.geom_bodyid, dtype=np.int64)
        self._grip_from_tool = (
            scene.tool_spec.grip_from_tool.position.copy() if scene.tool_spec is not None else None
        )

    def record(self, t: float) -> None:
        sc, d, k = self.scene, self.scene.data, self.n
        names = sc.names
        self.times[k] = t
        for arm in ARMS:
            sid = names.grip_site[arm]
            self.ee_p[arm][k] = d.site_xpos[sid]
            self.ee_q[arm][k] = _mat_to_xyzw(d.site_xmat[sid])
            self.joints[arm][k] = d.qpos[names.arm_qpos[arm]]
            ql, qr = d.qpos[names.finger_qpos[arm]]
            self.opening[arm][k] = opening_from_fingers(float(ql), float(qr))
        if names.tool_body >= 0 and self._grip_from_tool is not None:
            self.button[k] = d.qpos[names.button_qpos]
            tip = names.tool_tip_site
            self.tip_p[k] = d.site_xpos[tip]
            self.tip_q[k] = _mat_to_xyzw(d.site_xmat[tip])
            grip = names.grip_site[sc.tool_arm]
            rot = d.site_xmat[grip].reshape(3, 3)
            want = d.site_xpos[grip] + rot @ self._grip_from_tool
            self.slip[k] = float(np.linalg.norm(d.xpos[names.tool_body] - want))
        else:
            self.tip_p[k] = self.ee_p[sc.tool_arm][k]
            self.tip_q[k] = self.ee_q[sc.tool_arm][k]
        self._contacts(t)
        self.n += 1

    def _contacts(self, t: float) -> None:
        d = self.scene.data
        pairs: dict[tuple[int, int], float] = {}
        if d.ncon:
            geoms = np.asarray(d.contact.geom)[: d.ncon]
            dist = np.asarray(d.contact.dist)[: d.ncon]
            # every contact the solver acts on (exclude == 0), also those still inside the
            # geoms' margin (dist > 0): the arm links and the head have a 1 mm margin each,
            # so such a contact pushes (tens of N m) before the surfaces touch. Dropping
            # dist > 0 hid e.g. an elbow held off the head; depth stays the geometric
            # penetration (0 inside the margin).
            active = np.asarray(d.contact.exclude)[: d.ncon] == 0
            bodies = self._geom_body[geoms]
            codes = self._group_code[bodies]
            keep = active & (codes[:, 0] >= 0) & (codes[:, 1] >= 0) & (
                codes[:, 0] != codes[:, 1]
            )
            for (b1, b2), dd in zip(bodies[keep].tolist(), dist[keep].tolist(), strict=True):
                key = (b1, b2) if b1 < b2 else (b2, b1)
                pairs[key] = max(pairs.get(key, 0.0), max(-dd, 0.0))
        for key, depth in sorted(pairs.items()):
            if key in self._active:
                i = self._active[key]
                c = self.collisions[i]
                if depth > c.depth:
                    self.collisions[i] = Collision(c.time, c.body_a, c.body_b, c.group_a,
                                                   c.group_b, depth)
            else:
                a, b = key
                self._active[key] = len(self.collisions)
                self.collisions.append(Collision(
                    float(t), self._body_names[a], self._body_names[b],
                    str(self._groups[a]), str(self._groups[b]), depth,
                ))
        for key in [k for k in self._active if k not in pairs]:
            del self._active[key]

    def episode(
        self,
        plan: Plan,
        timed_out: bool,
        metadata: dict,
        targets: Mapping[str, tuple[FloatArray, FloatArray, FloatArray]],
        step_index: np.ndarray,
    ) -> Episode:
        n, sc = self.n, self.scene
        return Episode(
            times=self.times[:n].copy(),
            ee_positions={a: self.ee_p[a][:n].copy() for a in ARMS},
            ee_quaternions={a: self.ee_q[a][:n].copy() for a in ARMS},
            joint_positions={a: self.joints[a][:n].copy() for a in ARMS},
            gripper_opening={a: self.opening[a][:n].copy() for a in ARMS},
            gripper_command={a: targets[a][2][:n].copy() for a in ARMS},
            button_travel=self.button[:n].copy(),
            tip_positions=self.tip_p[:n].copy(),
            tip_quaternions=self.tip_q[:n].copy(),
            tool_slip=self.slip[:n].copy(),
            collisions=list(self.collisions),
            step_index=step_index[:n].copy(),
            action_point=sc.action_point,
            neutral={a: sc.neutral_pose(a) for a in ARMS},
            tool=plan.tool,
            tool_arm=plan.tool_arm,
            timed_out=timed_out,
            plan_method=plan.method,
            target_positions={a: targets[a][0][:n].copy() for a in ARMS},
            target_quaternions={a: targets[a][1][:n].copy() for a in ARMS},
            metadata=metadata,
        )


def _rotation_angle(mat_a: FloatArray, mat_b: FloatArray) -> float:
    """Angle (rad) of the rotation between two 3x3 rotation matrices (flattened ok)."""
    a = np.asarray(mat_a).reshape(3, 3)
    b = np.asarray(mat_b).reshape(3, 3)
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def _quat_to_mat(quat_xyzw: FloatArray) -> FloatArray:
    mat = np.empty(9)
    q = quat_xyzw
    mujoco.mju_quat2Mat(mat, np.array([q[3], q[0], q[1], q[2]]))
    return mat.reshape(3, 3)


def _compensate_payload(scene: Scene, jacp: FloatArray) -> None:
    """Payload gravity compensation: the tool arm's joints carry the held tool's weight.

    Baxter's controller compensates a configured payload; here the torques
    ``J(com)^T (-m g)`` of the tool's weight at its centre of mass (through the grip body)
    are applied to the tool arm's joints, so the tool does not make the arm sag.
    """
    model, data, names = scene.model, scene.data, scene.names
    body = names.tool_body
    mass = float(model.body_subtreemass[body])
    grip_body = int(model.site_bodyid[names.grip_site[scene.tool_arm]])
    mujoco.mj_jac(model, data, jacp, None, data.subtree_com[body], grip_body)
    dofs = names.arm_dof[scene.tool_arm]
    data.qfrc_applied[dofs] = jacp[:, dofs].T @ (-mass * model.opt.gravity)


def _step_at(steps: tuple[PlanStep, ...], t: float) -> int:
    for i, step in enumerate(steps):
        if step.t_start <= t < step.t_end:
            return i
    return -1


def execute(
    scene: Scene,
    plan: Plan,
    *,
    seed: int = 0,
    timeout: float | None = None,
    options: ExecutorOptions | None = None,
) -> Episode:
    """Run ``plan`` on ``scene`` (reset first) and return the recorded :class:`Episode`.

    Raises :class:`UnreachableError` before any motion if a key pose is out of reach.
    ``timeout`` is the total time budget (s); default: plan duration + settle time.
    """
    opt = options or ExecutorOptions()
    if scene.tool is not None and plan.tool != scene.tool:
        raise ValidationError(
            f"the plan is for tool {plan.tool!r} but the scene holds {scene.tool!r}; build "
            f"the scene with build_scene({plan.tool!r}, ...)"
        )
    if plan.tool_arm != scene.tool_arm:
        raise ValidationError(
            f"the plan's tool arm is {plan.tool_arm!r} but the scene's is {scene.tool_arm!r}; "
            "build the scene with the plan's tool_arm"
        )
    dt = 1.0 / opt.control_rate
    n_sub = round(dt / TIMESTEP)
    if n_sub < 1 or abs(n_sub * TIMESTEP - dt) > 1e-9:
        raise ValidationError(
            f"control_rate {opt.control_rate} Hz must divide the physics rate "
            f"{1 / TIMESTEP:.0f} Hz; use e.g. 100 Hz"
        )
    iks = {arm: ArmIK(arm) for arm in ARMS}
    keys = check_reachable(scene, plan, opt, iks)
    del keys

    budget = plan.duration + opt.settle_time if timeout is None else float(timeout)
    if budget <= 0:
        raise ValidationError(f"timeout must be positive, got {budget}")
    n_max = int(np.floor(budget / dt + 1e-9)) + 1
    t0 = float(plan.times[0])

    scene.reset()
    model, data, names = scene.model, scene.data, scene.names
    rng = np.random.default_rng(seed)
    q_cmd = {arm: data.qpos[names.arm_qpos[arm]].copy() for arm in ARMS}
    if opt.initial_joint_noise > 0:
        for arm in ARMS:
            q_cmd[arm] = q_cmd[arm] + rng.normal(0.0, opt.initial_joint_noise, 7)
            data.qpos[names.arm_qpos[arm]] = q_cmd[arm]
    _, _, g0 = plan.sample(scene.button_arm, t0)
    data.qpos[names.finger_qpos[scene.button_arm]] = finger_positions(float(g0))
    mujoco.mj_forward(model, data)

    ff = ARM_KV / ARM_KP
    ctrl_lo, ctrl_hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    # every tick's targets at once (one slerp per arm), and the schedule per tick
    tick_times: FloatArray = t0 + dt * np.arange(n_max, dtype=np.float64)
    targets = {}
    for arm in ARMS:
        pos, quat, grip = plan.sample(arm, tick_times)
        targets[arm] = (np.asarray(pos), np.asarray(quat), np.asarray(grip))
    target_mats = {
        arm: np.stack([_quat_to_mat(q) for q in targets[arm][1]]) for arm in ARMS
    }
    step_index = np.array([_step_at(plan.steps, float(tp)) for tp in tick_times], dtype=np.int64)
    joint_step = {arm: np.full(n_max, -1, dtype=np.int64) for arm in ARMS}
    for i, s in enumerate(plan.steps):
        if s.interpolation == "joint":
            inside = (tick_times >= s.t_start) & (tick_times < s.t_end)
            joint_step[s.arm][inside] = i
    t_last = float(plan.times[-1])
    final = {arm: plan.sample(arm, t_last) for arm in ARMS}
    final_p = {arm: np.asarray(final[arm][0]) for arm in ARMS}
    final_m = {arm: _quat_to_mat(np.asarray(final[arm][1])) for arm in ARMS}

    weld_on = names.weld >= 0
    jacp = np.zeros((3, model.nv))
    if weld_on:
        _compensate_payload(scene, jacp)
    reached = {arm: False for arm in ARMS}
    joint_segments: dict[int, tuple[FloatArray, FloatArray]] = {}
    recorder = _Recorder(scene, n_max)
    weld_on = names.weld >= 0
    timed_out = True
    for k in range(n_max):
        tp = float(tick_times[k])
        q_new: dict[str, FloatArray] = {}
        for arm in ARMS:
            pos, quat = targets[arm][0][k], targets[arm][1][k]
            js = int(joint_step[arm][k])
            if js >= 0:
                s = plan.steps[js]
                if js not in joint_segments:
                    end = iks[arm].solve_robust(_pose_at(plan, arm, s.t_end), q_cmd[arm])
                    joint_segments[js] = (q_cmd[arm].copy(), end.q)
                q_from, q_to = joint_segments[js]
                tau = (tp - s.t_start) / max(s.t_end - s.t_start, 1e-9)
                q_new[arm] = q_from + _min_jerk(tau) * (q_to - q_from)
                reached[arm] = False
                continue
            unchanged = k > 0 and joint_step[arm][k - 1] < 0 and (
                float(np.max(np.abs(targets[arm][0][k - 1] - pos))) < 1e-12
                and float(np.max(np.abs(targets[arm][1][k - 1] - quat))) < 1e-12
            )
            if unchanged and reached[arm]:
                q_new[arm] = q_cmd[arm]
                continue
            ik = iks[arm]
            q_new[arm] = ik.track_arrays(pos, quat, q_cmd[arm], dt, opt.ik_iterations)
            cur_p, cur_m = ik.site_arrays()
            reached[arm] = (
                float(np.linalg.norm(cur_p - pos)) < 1e-4
                and _rotation_angle(cur_m, target_mats[arm][k]) < 1e-3
            )

        recorder.record(tp - t0)

        # finished? (after the plan's end: settled at the final targets)
        if tp >= t_last - 1e-9:
            settled = True
            for arm in ARMS:
                sid = names.grip_site[arm]
                dp = float(np.linalg.norm(data.site_xpos[sid] - final_p[arm]))
                da = _rotation_angle(data.site_xmat[sid], final_m[arm])
                speed = float(np.max(np.abs(data.qvel[names.arm_dof[arm]])))
                if (dp > opt.settle_position_tolerance
                        or da > opt.settle_orientation_tolerance
                        or speed > opt.settle_joint_speed):
                    settled = False
                    break
            if settled:
                timed_out = False
                break

        for arm in ARMS:
            qd = (q_new[arm] - q_cmd[arm]) / dt
            acts = names.arm_actuators[arm]
            data.ctrl[acts] = np.clip(q_new[arm] + ff * qd, ctrl_lo[acts], ctrl_hi[acts])
            data.ctrl[names.finger_actuators[arm]] = finger_positions(targets[arm][2][k])
            q_cmd[arm] = q_new[arm]
        if weld_on and targets[scene.tool_arm][2][k] > 0.5:
            data.eq_active[names.weld] = 0  # the tool arm let go of the tool
            weld_on = False
            data.qfrc_applied[names.arm_dof[scene.tool_arm]] = 0.0
        if weld_on:
            _compensate_payload(scene, jacp)
        for _ in range(n_sub):
            mujoco.mj_step(model, data)

    metadata = {
        "seed": int(seed),
        "control_rate": opt.control_rate,
        "physics_rate": 1.0 / TIMESTEP,
        "time_budget": budget,
        "tool_released": not weld_on and names.weld >= 0,
        "warnings": scene.warnings(),
    }
    return recorder.episode(plan, timed_out, metadata, targets, step_index)


__all__ = ["ExecutorOptions", "KeyPose", "check_reachable", "execute"]

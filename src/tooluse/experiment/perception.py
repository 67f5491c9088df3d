"""``--perception camera``: the robot looks, the head camera finds the marker, P is planned.

At Baxter's neutral pose the right arm (and a held tool) hides part of the table from the
head camera (docs/perception.md), so before the task the simulated robot executes a short
*look motion*: both arms move in joint space from neutral to the grip poses of
:func:`tooluse.perception.look_joint_positions` (each shoulder swung outwards), hold,
and move back to neutral. It is an ordinary :class:`~tooluse.plan.Plan` of ``"joint"``
steps run through :func:`tooluse.sim.executor.execute` on the run's own scene (same
tool, same workpiece). The picture is rendered with the arm joints the simulation
measured at the end of the hold (the held tool is carried along with its grasp);
:func:`tooluse.perception.perceive_action_point` detects the marker in it, with image
noise drawn from the run's perception seed (shared by both methods of a pair).

The executor resets the scene at the start of every ``execute``, so the task episode
starts from the reset neutral state, not from the state the look motion ended in; the
look episode's return error to neutral is recorded (``look_neutral_error_m``/``_rad``)
so that this difference is visible (it is sub-millimetre in practice).

Any :class:`~tooluse.errors.PerceptionError` (marker not found, occluded, ambiguous,
behind the camera) is raised to the trial, which records the run as failed with reason
``perception``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from tooluse._schema import ARMS
from tooluse.errors import PerceptionError
from tooluse.frames import Pose

#: Duration (s) of each look move (out and back) and of the hold at the look pose.
LOOK_MOVE_TIME = 1.5
LOOK_HOLD_TIME = 0.5
#: Fraction of the hold after which the picture is taken (the arms have settled).
LOOK_PICTURE_FRACTION = 0.8
#: Control period of the look plan (the executor's 100 Hz).
_DT = 0.01


@dataclass(frozen=True)
class CameraPerception:
    """What the camera run saw: the detected P and plain facts about how it was seen."""

    pose: Pose
    info: dict[str, Any]


def _site_pose(model: Any, data: Any, name: str) -> Pose:
    import mujoco

    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    matrix = np.eye(4)
    matrix[:3, :3] = np.asarray(data.site_xmat[sid]).reshape(3, 3)
    matrix[:3, 3] = data.site_xpos[sid]
    return Pose.from_matrix(matrix)


def look_poses(scene: Any) -> dict[str, Pose]:
    """Grip-site pose of each arm at :func:`~tooluse.perception.look_joint_positions`."""
    from tooluse.perception import look_joint_positions
    from tooluse.perception.perceive import view_state

    view = view_state(scene, look_joint_positions())
    return {arm: _site_pose(scene.model, view, f"{arm}_gripper/grip_site") for arm in ARMS}


def look_plan(
    scene: Any,
    action_point: Pose,
    *,
    move_time: float = LOOK_MOVE_TIME,
    hold_time: float = LOOK_HOLD_TIME,
) -> Any:
    """Both arms: neutral -> look pose (joint space), hold, -> neutral (joint space).

    The grippers keep their neutral command (the tool arm closed on the tool, the button
    arm at its opening for the scene's tool: open for a "close" press mode).
    """
    from tooluse.plan import ArmPlan, Plan, PlanStep

    look = look_poses(scene)
    neutral = {arm: scene.neutral_pose(arm) for arm in ARMS}
    t_back = move_time + hold_time
    times = np.arange(0.0, 2 * move_time + hold_time + 0.5 * _DT, _DT)
    at_look = (times >= move_time) & (times <= t_back)
    grips = _neutral_grips(scene)
    arms = {}
    for arm in ARMS:
        pos = np.where(at_look[:, None], look[arm].position, neutral[arm].position)
        quat = np.where(at_look[:, None], look[arm].quaternion, neutral[arm].quaternion)
        zeros = np.zeros((len(times), 3))
        arms[arm] = ArmPlan(
            positions=pos, quaternions=quat, linear_velocities=zeros,
            angular_velocities=zeros.copy(), gripper_command=np.full(len(times), grips[arm]),
        )
    steps = []
    for arm in ARMS:
        g = grips[arm]
        steps += [
            PlanStep(arm, "motion", "look.out", 0.0, move_time, g, "joint", "base"),
            PlanStep(arm, "hold", "look.hold", move_time, t_back, g, "joint", "base"),
            PlanStep(arm, "motion", "look.back", t_back, float(times[-1]), g, "joint", "base"),
        ]
    return Plan(
        times=times, arms=arms, steps=tuple(steps), action_point=action_point,
        tool=scene.tool, tool_arm=scene.tool_arm, method="sequential-joint",
        metadata={"purpose": "look"},
    )


def _neutral_grips(scene: Any) -> dict[str, float]:
    """The gripper commands the task plans start with: tool arm closed, button arm ready."""
    spec = getattr(scene, "tool_spec", None)
    press_mode = getattr(spec, "press_mode", "close")
    opening = getattr(getattr(scene, "options", None), "button_arm_opening", None)
    button = float(opening) if opening is not None else (1.0 if press_mode == "close" else 0.0)
    return {arm: (0.0 if arm == scene.tool_arm else button) for arm in ARMS}


def look_and_perceive(
    scene: Any,
    *,
    rng: np.random.Generator,
    seed: int = 0,
    marker_id: int | None = None,
    look: str = "simulated",
) -> CameraPerception:
    """Look (``"simulated"``: the look motion executed; ``"kinematic"``: the arms posed for
    the picture only; ``"none"``: from neutral), render the head camera, detect the marker.

    Raises :class:`PerceptionError` subclasses when the marker is not seen.
    """
    from tooluse.perception import DEFAULT_MARKER_ID, look_joint_positions, perceive_action_point

    if look not in ("simulated", "kinematic", "none"):
        from tooluse.errors import ValidationError

        raise ValidationError(
            f"look must be 'simulated', 'kinematic' or 'none', got {look!r}"
        )
    info: dict[str, Any] = {"look": look}
    joints: dict[str, float] | None = None
    if look == "kinematic":
        joints = look_joint_positions()
    elif look == "simulated":
        executor = importlib.import_module("tooluse.sim.executor")
        robot = importlib.import_module("tooluse.sim.robot")
        plan = look_plan(scene, scene.action_point)
        episode = executor.execute(scene, plan, seed=seed)
        t_pic = LOOK_MOVE_TIME + LOOK_PICTURE_FRACTION * LOOK_HOLD_TIME
        k = min(int(np.searchsorted(episode.times, t_pic)), len(episode.times) - 1)
        joints = {
            name: float(episode.joint_positions[arm][k][i])
            for arm in ARMS for i, name in enumerate(robot.ARM_JOINTS[arm])
        }
        pos_err = rot_err = 0.0
        for arm in ARMS:
            end = Pose(episode.ee_positions[arm][-1], episode.ee_quaternions[arm][-1])
            dp, dr = end.distance_to(scene.neutral_pose(arm))
            pos_err, rot_err = max(pos_err, float(dp)), max(rot_err, float(dr))
        info.update(
            look_neutral_error_m=pos_err,
            look_neutral_error_rad=rot_err,
            look_collisions=len(getattr(episode, "collisions", ())),
            look_duration_s=float(episode.times[-1] - episode.times[0]),
        )
        scene.reset()
    pose, seen = perceive_action_point(
        scene, DEFAULT_MARKER_ID if marker_id is None else marker_id, rng,
        joint_positions=joints,
    )
    # only deterministic facts (no timings): rows must be identical between executions
    info["reprojection_error_px"] = float(seen["reprojection_error_px"])
    return CameraPerception(pose, info)


def scene_action_point(scene: Any) -> Pose:
    """The true P of the scene (its ``action_point`` site)."""
    from tooluse.perception import true_action_point

    return true_action_point(scene)


def perceive_run(spec: Any, scene: Any, *, look: str = "simulated") -> CameraPerception:
    """The camera's P for run ``spec`` on ``scene`` (built with the marker options).

    Image noise comes from ``spec.perception_seed_sequence()`` and the look motion runs
    with the run's executor seed, so both methods of a pair see the very same P.
    """
    rng = np.random.default_rng(spec.perception_seed_sequence())
    return look_and_perceive(scene, rng=rng, seed=spec.executor_seed(), look=look)


def perception_errors(detected: Pose, true: Pose) -> tuple[float, float]:
    """(position error m, orientation error rad) of the detected P against the true P."""
    dp, dr = detected.distance_to(true)
    return float(dp), float(dr)


__all__ = [
    "LOOK_HOLD_TIME",
    "LOOK_MOVE_TIME",
    "CameraPerception",
    "PerceptionError",
    "look_and_perceive",
    "look_plan",
    "look_poses",
    "perceive_run",
    "perception_errors",
    "scene_action_point",
]

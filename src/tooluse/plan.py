"""Plan: what is executed, arm by arm, in order.

A :class:`Plan` is what a learned model (or the Sequential-MPs baseline) produces for
one action point P'. Both arms are given on one common time base (s from the start of
the plan): end-effector pose, linear and angular velocity, and the commanded gripper
opening (0 closed .. 1 open). The arm that is not moving holds its pose. ``steps`` is
the schedule: which arm does what, when, in the learned temporal order.

A step with ``interpolation == "joint"`` asks the executor to move in joint space
between IK solutions of the step's first and last poses (the joint-space baseline);
``"cartesian"`` steps are tracked pose by pose.

``ArmPlan.joint_reference`` (optional, ``(M, 7)`` rad in Baxter's order s0, s1, e0, e1,
w0, w1, w2) is the demonstrated joint configuration at the same phase of the segment the
arm executes: a posture target for the executor's IK, not a command. NaN rows mean "no
reference" (the arm has not had a segment yet); ``None`` means the plan carries none.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from tooluse._parquet import float_column, read_columns, write_columns
from tooluse._schema import ARMS, check_arm, check_tool
from tooluse._validate import seen
from tooluse.errors import FileFormatError, ValidationError
from tooluse.frames import (
    QUATERNION_NORM_TOLERANCE,
    FloatArray,
    Pose,
    check_quaternions,
    check_shape,
)

PLAN_SCHEMA_VERSION = 1
StepKind = Literal["motion", "hold"]
Interpolation = Literal["cartesian", "joint"]
_COLS = ("x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz", "gripper")
#: Baxter's arm joints in the SDK's order; a joint is named ``{arm}_{suffix}`` (``left_s0``).
JOINT_SUFFIXES: tuple[str, ...] = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
#: Parquet columns of the joint reference: ``{arm}_ref_s0`` .. ``{arm}_ref_w2``.
_REF_COLS = tuple(f"ref_{j}" for j in JOINT_SUFFIXES)


def _unit_quaternions(name: str, q: FloatArray) -> FloatArray:
    """Validate unit quaternions; rows already unit to 1e-12 are kept bit for bit."""
    with np.errstate(over="ignore", invalid="ignore"):  # huge rows: refused below, silently
        n = np.sqrt(np.einsum("ij,ij->i", q, q))
        off = np.abs(n - 1.0)
        if not np.all(off <= QUATERNION_NORM_TOLERANCE):
            check_quaternions(name, q)  # raises with the index and the fix
    renorm = off > 1e-12
    if not np.any(renorm):  # the usual case (plans from a model): nothing to divide
        return q
    return np.asarray(q / np.where(renorm, n, 1.0)[:, None])


@dataclass(frozen=True)
class PlanStep:
    """One entry of the schedule: ``arm`` does ``label`` from ``t_start`` to ``t_end``."""

    arm: str
    kind: StepKind
    label: str  #: e.g. "mp0", "mp1.before", "mp1.during", "mp1.after"
    t_start: float
    t_end: float
    gripper_command: float  #: commanded opening at the end of the step
    interpolation: Interpolation = "cartesian"
    frame: str = "action"  #: where the step's goal was expressed: "action" or "base"
    segment_index: int = -1  #: index of the learned segment this step replays

    def to_dict(self) -> dict[str, Any]:
        return {
            "arm": self.arm,
            "kind": self.kind,
            "label": self.label,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "gripper_command": self.gripper_command,
            "interpolation": self.interpolation,
            "frame": self.frame,
            "segment_index": self.segment_index,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "plan step") -> PlanStep:
        """From :meth:`to_dict`, every field checked (FileFormatError naming the field)."""
        from tooluse._fields import Fields

        return _step_from_dict(Fields(source, "write the plan again"), "step", data)


#: Most steps a plan file may list (a tool use has a handful per arm).
MAX_PLAN_STEPS = 10_000
_STEP_KEYS = ("arm", "kind", "label", "t_start", "t_end", "gripper_command", "interpolation",
              "frame", "segment_index")


def _step_from_dict(f: Any, path: str, data: object) -> PlanStep:
    d = f.mapping(path, data)
    unknown = sorted(str(k) for k in d if k not in _STEP_KEYS)
    if unknown:
        f.fail(path, f"has unknown keys {unknown}; a step has {list(_STEP_KEYS)}")
    t_start = f.number(f"{path}.t_start", f.get(path, d, "t_start"))
    t_end = f.number(f"{path}.t_end", f.get(path, d, "t_end"))
    if t_end < t_start:
        f.fail(f"{path}.t_end", f"is {t_end!r}, before t_start {t_start!r}")
    return PlanStep(
        arm=f.string(f"{path}.arm", f.get(path, d, "arm"), ARMS),
        kind=f.string(f"{path}.kind", f.get(path, d, "kind"), ("motion", "hold")),
        label=f.string(f"{path}.label", f.get(path, d, "label")),
        t_start=t_start,
        t_end=t_end,
        gripper_command=f.number(f"{path}.gripper_command", f.get(path, d, "gripper_command"),
                                 low=0.0, high=1.0),
        interpolation=f.string(f"{path}.interpolation",
                               f.get(path, d, "interpolation", "cartesian"),
                               ("cartesian", "joint")),
        frame=f.string(f"{path}.frame", f.get(path, d, "frame", "action"), ("action", "base")),
        segment_index=f.integer(f"{path}.segment_index", f.get(path, d, "segment_index", -1),
                                low=-1),
    )


@dataclass(frozen=True)
class ArmPlan:
    """One arm's targets on the plan's time base."""

    positions: FloatArray  #: (M, 3) m, base frame
    quaternions: FloatArray  #: (M, 4) xyzw
    linear_velocities: FloatArray  #: (M, 3) m/s
    angular_velocities: FloatArray  #: (M, 3) rad/s, base frame
    gripper_command: FloatArray  #: (M,) commanded opening 0..1
    #: (M, 7) rad, demonstrated joints s0..w2 at the same phase (NaN rows: no reference),
    #: or None when the plan carries no joint reference
    joint_reference: FloatArray | None = None

    def pose(self, index: int) -> Pose:
        return Pose(self.positions[index], self.quaternions[index])


def _joint_reference(name: str, values: object, m: int) -> FloatArray | None:
    """Validate an optional ``(m, 7)`` joint reference: finite or NaN (no reference)."""
    if values is None:
        return None
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (m, len(JOINT_SUFFIXES)):
        raise ValidationError(
            f"{name} must have shape ({m}, {len(JOINT_SUFFIXES)}) (one row of joints "
            f"{list(JOINT_SUFFIXES)} per plan sample) or be None, got {arr.shape}"
        )
    if np.any(np.isinf(arr)):
        row = int(np.argwhere(np.isinf(arr))[0][0])
        raise ValidationError(
            f"{name} has an infinite value at row {row}; use NaN for 'no reference'"
        )
    return arr


@dataclass(frozen=True)
class Plan:
    """Dual-arm targets for one action point, on one time base."""

    times: FloatArray
    arms: Mapping[str, ArmPlan]
    steps: tuple[PlanStep, ...]
    action_point: Pose
    tool: str
    tool_arm: str
    method: str = "dmp"  #: "dmp", "sequential-cartesian" or "sequential-joint"
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.arms, Mapping):
            raise ValidationError(f"Plan.arms must be a mapping of ArmPlan, got {seen(self.arms)}")
        if not isinstance(self.action_point, Pose):
            raise ValidationError(
                f"Plan.action_point must be a Pose, got {seen(self.action_point)}"
            )
        try:
            steps = tuple(self.steps) if not isinstance(self.steps, str | bytes) else None
        except TypeError:
            steps = None
        if steps is None or not all(isinstance(s, PlanStep) for s in steps):
            raise ValidationError(
                f"Plan.steps must be a sequence of PlanStep, got {seen(self.steps)}"
            )
        if not isinstance(self.method, str):
            raise ValidationError(f"Plan.method must be a string, got {seen(self.method)}")
        if not isinstance(self.metadata, Mapping):
            raise ValidationError(f"Plan.metadata must be a mapping, got {seen(self.metadata)}")
        times = check_shape("Plan.times", self.times, (None,))
        m = len(times)
        if m < 1 or np.any(np.diff(times) <= 0):
            raise ValidationError("Plan.times must be non-empty and strictly increasing")
        check_tool("Plan.tool", self.tool)
        check_arm("Plan.tool_arm", self.tool_arm)
        arms: dict[str, ArmPlan] = {}
        for arm in ARMS:
            if arm not in self.arms:
                raise ValidationError(f"Plan.arms is missing {arm!r}; a plan gives both arms")
            a = self.arms[arm]
            if not isinstance(a, ArmPlan):
                raise ValidationError(f"Plan.arms[{arm!r}] must be an ArmPlan, got {seen(a)}")
            arms[arm] = ArmPlan(
                positions=check_shape(f"Plan.{arm}.positions", a.positions, (m, 3)),
                quaternions=_unit_quaternions(
                    f"Plan.{arm}.quaternions",
                    check_shape(f"Plan.{arm}.quaternions", a.quaternions, (m, 4)),
                ),
                linear_velocities=check_shape(
                    f"Plan.{arm}.linear_velocities", a.linear_velocities, (m, 3)
                ),
                angular_velocities=check_shape(
                    f"Plan.{arm}.angular_velocities", a.angular_velocities, (m, 3)
                ),
                gripper_command=np.clip(
                    check_shape(f"Plan.{arm}.gripper_command", a.gripper_command, (m,)), 0, 1
                ),
                joint_reference=_joint_reference(
                    f"Plan.{arm}.joint_reference", a.joint_reference, m
                ),
            )
        for step in self.steps:
            check_arm("PlanStep.arm", step.arm)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "arms", arms)
        object.__setattr__(self, "steps", steps)
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    @property
    def button_arm(self) -> str:
        return ARMS[1] if self.tool_arm == ARMS[0] else ARMS[0]

    def active_arm(self, t: float) -> str | None:
        """The arm scheduled to act at time ``t`` (None between steps)."""
        for step in self.steps:
            if step.t_start <= t < step.t_end:
                return step.arm
        return None

    def sample(
        self, arm: str, t: float | NDArray[np.float64]
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, quaternion and gripper command of ``arm`` at time(s) ``t``.

        Positions and gripper are interpolated linearly, orientations by slerp; times
        outside the plan hold the first or last target.
        """
        a = self.arms[check_arm("arm", arm)]
        tt = np.clip(np.asarray(t, dtype=np.float64), self.times[0], self.times[-1])
        pos = np.stack([np.interp(tt, self.times, a.positions[:, k]) for k in range(3)], axis=-1)
        grip = np.interp(tt, self.times, a.gripper_command)
        if len(self.times) == 1:
            quat = np.broadcast_to(a.quaternions[0], (*np.shape(tt), 4)).copy()
        else:
            quat = Slerp(self.times, Rotation.from_quat(a.quaternions.copy()))(tt).as_quat()
        return pos, quat, grip

    @property
    def has_joint_reference(self) -> bool:
        """Whether the plan carries a demonstrated joint reference (for either arm)."""
        return any(a.joint_reference is not None for a in self.arms.values())

    def sample_joint_reference(self, arm: str, times: float | NDArray[np.float64]) -> FloatArray:
        """The joint reference of ``arm`` at ``times``: ``(M, 7)`` rad (``(7,)`` for a scalar).

        Linear interpolation between plan samples; a time that falls on a sample gives that
        row exactly; NaN (no reference) is kept: a time next to a NaN row gives NaN. Times
        outside the plan hold the first or last row.
        """
        a = self.arms[check_arm("arm", arm)]
        if a.joint_reference is None:
            raise ValidationError(
                f"the plan has no joint reference for arm {arm!r} (its model was learned from "
                "a demonstration without joint positions); re-learn from one with joint states"
            )
        tt = np.clip(np.asarray(times, dtype=np.float64), self.times[0], self.times[-1])
        flat = np.atleast_1d(tt)
        ref = a.joint_reference
        if len(self.times) == 1:
            out = np.repeat(ref[:1], len(flat), axis=0)
        else:
            i = np.clip(np.searchsorted(self.times, flat, side="right") - 1, 0,
                        len(self.times) - 2)
            f = ((flat - self.times[i]) / (self.times[i + 1] - self.times[i]))[:, None]
            # (1 - f) a + f b: exact at both samples; NaN at either side stays NaN in between
            out = np.where(f == 0.0, ref[i], np.where(f == 1.0, ref[i + 1],
                                                       (1.0 - f) * ref[i] + f * ref[i + 1]))
        return out[0] if np.ndim(tt) == 0 else out.reshape(*np.shape(tt), len(JOINT_SUFFIXES))

    # ------------------------------------------------------------------ files
    def _header(self) -> dict[str, Any]:
        return {
            "kind": "plan",
            "schema_version": PLAN_SCHEMA_VERSION,
            "tool": self.tool,
            "tool_arm": self.tool_arm,
            "method": self.method,
            "action_point": self.action_point.to_dict(),
            "steps": [s.to_dict() for s in self.steps],
            "metadata": dict(self.metadata),
        }

    def to_columns(self) -> dict[str, FloatArray]:
        cols: dict[str, FloatArray] = {"time": self.times}
        for arm in ARMS:
            a = self.arms[arm]
            block = np.column_stack(
                [a.positions, a.quaternions, a.linear_velocities, a.angular_velocities,
                 a.gripper_command]
            )
            for k, name in enumerate(_COLS):
                cols[f"{arm}_{name}"] = block[:, k]
            if a.joint_reference is not None:
                for k, name in enumerate(_REF_COLS):
                    cols[f"{arm}_{name}"] = a.joint_reference[:, k]
        return cols

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        return write_columns(path, self.to_columns(), self._header())

    @classmethod
    def from_parquet(cls, path: str | os.PathLike[str]) -> Plan:
        from tooluse._fields import Fields
        from tooluse._paths import input_path

        p = input_path(path, "plan file")
        header, table = read_columns(
            p, "plan", PLAN_SCHEMA_VERSION, required=("steps", "action_point", "tool", "tool_arm")
        )
        f = Fields(repr(str(p)), "write the plan again (tooluse plan)")
        steps = tuple(
            _step_from_dict(f, f"steps[{i}]", s)
            for i, s in enumerate(f.sequence("steps", header["steps"], max_len=MAX_PLAN_STEPS))
        )
        action_point = f.pose("action_point", header["action_point"])
        tool = f.tool("tool", header["tool"])
        tool_arm = f.string("tool_arm", header["tool_arm"], ARMS)
        method = f.string("method", header.get("method", "dmp"))
        metadata = f.mapping("metadata", header.get("metadata", {}))
        try:
            times = float_column(p, "plan", "time", table["time"])
            arms = {}
            for arm in ARMS:
                c = {k: float_column(p, "plan", f"{arm}_{k}", table[f"{arm}_{k}"])
                     for k in _COLS}
                arms[arm] = ArmPlan(
                    positions=np.column_stack([c["x"], c["y"], c["z"]]),
                    quaternions=np.column_stack([c["qx"], c["qy"], c["qz"], c["qw"]]),
                    linear_velocities=np.column_stack([c["vx"], c["vy"], c["vz"]]),
                    angular_velocities=np.column_stack([c["wx"], c["wy"], c["wz"]]),
                    gripper_command=c["gripper"],
                    joint_reference=_read_joint_reference(p, table, arm),
                )
        except KeyError as exc:
            raise FileFormatError(f"{str(p)!r} lacks plan column {exc}") from exc
        return f.wrap("plan", lambda: cls(
            times=times,
            arms=arms,
            steps=steps,
            action_point=action_point,
            tool=tool,
            tool_arm=tool_arm,
            method=method,
            metadata=metadata,
        ))


def _read_joint_reference(
    path: Path, table: Mapping[str, NDArray[Any]], arm: str
) -> FloatArray | None:
    """The ``{arm}_ref_*`` columns as ``(M, 7)``, None when the file has none (older plans)."""
    names = [f"{arm}_{k}" for k in _REF_COLS]
    present = [n for n in names if n in table]
    if not present:
        return None
    if len(present) != len(names):
        missing = [n for n in names if n not in table]
        raise FileFormatError(
            f"{str(path)!r} has part of the joint reference of the {arm} arm: {missing} are "
            "missing; write the plan again"
        )
    return np.column_stack([float_column(path, "plan", n, table[n]) for n in names])


__all__ = ["JOINT_SUFFIXES", "PLAN_SCHEMA_VERSION", "ArmPlan", "Plan", "PlanStep"]

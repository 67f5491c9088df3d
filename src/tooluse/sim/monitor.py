"""Success monitor: the paper's four stages of a tool use, checked on a recorded Episode.

A run succeeds when, in this order,

1. ``positioned``: at the press (the first control tick at which the button travel reaches
   the tool's ``press_threshold``) the tool tip is at the action point P: laterally within
   :attr:`Tolerances.tip_lateral` of P (in P's x-y plane), at a height above P (along P's
   z) within ``[tip_height_min, tip_height_max]``, and its working axis within
   :attr:`Tolerances.tip_tilt` of P's -z. If the button is never pressed, the stage holds
   when the tip met these tolerances at any tick (so a missed button is told apart from a
   tool that never got there);
2. ``pressed``: the button travel reached ``press_threshold``;
3. ``released``: after the press the travel fell below ``release_threshold`` and is below
   it at the end;
4. ``neutral``: at the end both grip sites are within :attr:`Tolerances.neutral_position`
   and :attr:`Tolerances.neutral_rotation` of their neutral poses.

Failure reasons, in the order they are reported (the first that applies):
``collision`` (see :func:`find_collisions`), ``tool_dropped`` (the tool drifted from its
grasp by more than :attr:`Tolerances.slip`), ``timeout`` (the executor ran out of time),
then the first failed stage: ``not_positioned``, ``button_missed``, ``not_released``,
``not_neutral``. ``unreachable`` and ``predicted_collision`` are for plans rejected
before any motion (:meth:`Outcome.unreachable`; the second by the collision-aware plan
check, :func:`tooluse.sim.executor.check_plan`).

All tolerances are fixed here, before any experiment, and documented in ``docs/tools.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from tooluse._schema import ARMS, other_arm
from tooluse.errors import ValidationError
from tooluse.frames import Pose

STAGES = ("positioned", "pressed", "released", "neutral")
FAILURE_REASONS = (
    "unreachable",
    "predicted_collision",
    "collision",
    "tool_dropped",
    "timeout",
    "not_positioned",
    "button_missed",
    "not_released",
    "not_neutral",
)
_STAGE_FAILURE = {
    "positioned": "not_positioned",
    "pressed": "button_missed",
    "released": "not_released",
    "neutral": "not_neutral",
}


@dataclass(frozen=True)
class Tolerances:
    """Success tolerances (SI units), fixed before any experiment."""

    tip_lateral: float = 0.015  #: m, tip distance from P in P's x-y plane at the press
    tip_height_min: float = -0.005  #: m, lowest tip height above P (5 mm into the marker)
    tip_height_max: float = 0.050  #: m, highest tip height above P
    tip_tilt: float = float(np.deg2rad(20.0))  #: rad, tip axis from P's -z
    neutral_position: float = 0.03  #: m, grip site from its neutral position at the end
    neutral_rotation: float = float(np.deg2rad(10.0))  #: rad, from the neutral orientation
    slip: float = 0.005  #: m, largest tool drift from its grasp
    #: m, a contact deeper than this between bodies that must not touch is a collision
    contact_depth: float = 0.001
    #: m, the button arm's gripper may touch the tool (it must, to press) up to this depth
    press_contact_depth: float = 0.004
    #: m, the tool touching the table or workpiece counts beyond this depth
    tool_surface_depth: float = 0.003

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value):
                raise ValidationError(f"Tolerances.{name} is {value!r}; pass a finite number")
            if name != "tip_height_min" and value <= 0:
                raise ValidationError(
                    f"Tolerances.{name} must be positive, got {value!r}; tolerances are "
                    "distances (m) or angles (rad)"
                )
        if self.tip_height_min >= self.tip_height_max:
            raise ValidationError(
                f"Tolerances.tip_height_min ({self.tip_height_min}) must be below "
                f"tip_height_max ({self.tip_height_max})"
            )


@dataclass(frozen=True)
class Outcome:
    """Result of one run: per-stage success, the failure reason and measured errors."""

    success: bool
    stages: Mapping[str, bool]
    failure_reason: str | None
    details: Mapping[str, float] = field(default_factory=dict)
    message: str = ""

    def __post_init__(self) -> None:
        if self.failure_reason is not None and self.failure_reason not in FAILURE_REASONS:
            raise ValidationError(
                f"Outcome.failure_reason must be one of {list(FAILURE_REASONS)} or None, "
                f"got {self.failure_reason!r}"
            )
        if self.success != (self.failure_reason is None):
            raise ValidationError("an Outcome succeeds exactly when it has no failure_reason")
        object.__setattr__(self, "stages", {k: bool(self.stages.get(k, False)) for k in STAGES})
        object.__setattr__(self, "details", {k: float(v) for k, v in self.details.items()})

    @classmethod
    def unreachable(cls, message: str = "", reason: str = "unreachable") -> Outcome:
        """A plan rejected before any motion (no stage reached): ``reason`` is
        ``"unreachable"`` or ``"predicted_collision"``."""
        if reason not in ("unreachable", "predicted_collision"):
            raise ValidationError(
                f"a plan rejected before motion fails as 'unreachable' or "
                f"'predicted_collision', got {reason!r}"
            )
        return cls(False, dict.fromkeys(STAGES, False), reason, {}, message)

    def to_dict(self) -> dict[str, Any]:
        return {
            "success": self.success,
            "stages": dict(self.stages),
            "failure_reason": self.failure_reason,
            "details": dict(self.details),
            "message": self.message,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Outcome:
        return cls(
            success=bool(data["success"]),
            stages=dict(data["stages"]),
            failure_reason=data.get("failure_reason"),
            details=dict(data.get("details", {})),
            message=str(data.get("message", "")),
        )


# ----------------------------------------------------------------------------- collisions
def _side(group: str) -> str | None:
    for arm in ARMS:
        if group.startswith(f"{arm}_"):
            return arm
    return None


def is_collision(
    group_a: str, group_b: str, depth: float, tool_arm: str, tolerances: Tolerances
) -> bool:
    """Whether a contact between two collision groups counts as a collision.

    * Contacts within one group, and between an arm and its own gripper: never.
    * The tool with the tool arm's gripper: never (that is the grasp).
    * The tool with the button arm's gripper: only deeper than ``press_contact_depth``
      (pressing needs contact; jamming a finger into the tool from the wrong side does not).
    * The tool with the table or the workpiece: deeper than ``tool_surface_depth``.
    * Anything else that involves the robot or the tool (an arm or gripper with the
      other arm, the torso, the table, the workpiece; the tool with an arm link or the
      torso): deeper than ``contact_depth``.
    * Table and workpiece with each other: never.
    """
    if group_a == group_b:
        return False
    pair = {group_a, group_b}
    env = {"table", "workpiece"}
    if pair <= env:
        return False
    side_a, side_b = _side(group_a), _side(group_b)
    if side_a is not None and side_a == side_b:
        return False  # an arm and its own gripper
    if "tool" in pair:
        other = group_b if group_a == "tool" else group_a
        if other == f"{tool_arm}_gripper":
            return False
        if other == f"{other_arm(tool_arm)}_gripper":
            return depth > tolerances.press_contact_depth
        if other in env:
            return depth > tolerances.tool_surface_depth
        return depth > tolerances.contact_depth
    return depth > tolerances.contact_depth


def find_collisions(
    collisions: Iterable[Any], tool_arm: str, tolerances: Tolerances = Tolerances()
) -> list[Any]:
    """The recorded contacts that count as collisions (see :func:`is_collision`)."""
    return [
        c
        for c in collisions
        if is_collision(str(c.group_a), str(c.group_b), float(c.depth), tool_arm, tolerances)
    ]


#: m, a contact holds an arm off when its grip site is this far from the target.
BLOCKED_DISTANCE = 0.005
#: s, how long after a contact starts the arm's error is looked at.
BLOCKED_WINDOW = 0.25


def blocked_contacts(
    episode: Any, tolerances: Tolerances = Tolerances()
) -> list[dict[str, Any]]:
    """Contacts that do not count as collisions but hold an arm off its target.

    A diagnostic (success does not depend on it): every recorded contact between bodies
    that must not touch (:func:`is_collision` would count it if it were deeper) during
    which, within :data:`BLOCKED_WINDOW` of its start, the grip site of an arm involved is
    more than :data:`BLOCKED_DISTANCE` from its target. An elbow resting on the head under
    the 1 mm threshold shows up here.
    """
    targets = getattr(episode, "target_positions", None)
    if not targets:
        return []
    times = np.asarray(episode.times, dtype=np.float64)
    out = []
    for c in getattr(episode, "collisions", ()):
        ga, gb = str(c.group_a), str(c.group_b)
        if not is_collision(ga, gb, float("inf"), episode.tool_arm, tolerances):
            continue
        if is_collision(ga, gb, float(c.depth), episode.tool_arm, tolerances):
            continue
        arms = {a for a in (_side(ga), _side(gb)) if a is not None}
        if "tool" in (ga, gb):
            arms.add(episode.tool_arm)
        window = (times >= float(c.time)) & (times <= float(c.time) + BLOCKED_WINDOW)
        for arm in sorted(arms):
            err = np.linalg.norm(np.asarray(episode.ee_positions[arm])[window]
                                 - np.asarray(targets[arm])[window], axis=1)
            if err.size and float(err.max()) > BLOCKED_DISTANCE:
                out.append({"time": float(c.time), "body_a": c.body_a, "body_b": c.body_b,
                            "depth": float(c.depth), "arm": arm,
                            "held_off": float(err.max())})
    return out


# ----------------------------------------------------------------------------- evaluation
def _tip_errors(
    tip_positions: np.ndarray, tip_quaternions: np.ndarray, action_point: Pose
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lateral distance, height above P and tilt (rad) of the tip, per sample."""
    inv = action_point.rotation.inv()
    rel = inv.apply(np.asarray(tip_positions, dtype=np.float64) - action_point.position)
    lateral = np.linalg.norm(rel[:, :2], axis=1)
    height = rel[:, 2]
    axes = Rotation.from_quat(np.asarray(tip_quaternions, dtype=np.float64)).apply([0.0, 0.0, 1.0])
    down = -action_point.rotation.apply([0.0, 0.0, 1.0])
    tilt = np.arccos(np.clip(axes @ down, -1.0, 1.0))
    return lateral, height, tilt


def _tool_for(spec: Any, episode: Any) -> Any:
    if spec is None or isinstance(spec, str):
        from tooluse.sim.tools import resolve_tool

        return resolve_tool(spec if spec is not None else episode.tool)
    return spec


def evaluate(
    episode: Any, spec: Any = None, tolerances: Tolerances | None = None
) -> Outcome:
    """Check a recorded episode against the four stages; see the module docstring.

    ``episode`` is a :class:`tooluse.sim.episode.Episode` (anything with its fields);
    ``spec`` the tool's :class:`~tooluse.sim.toolspec.ToolSpec` (pass ``scene.tool_spec``;
    default: the built-in tool named ``episode.tool``). ``tolerances`` default to the
    spec's (its ``[monitor]`` table over :class:`Tolerances`' defaults).
    """
    spec = _tool_for(spec, episode)
    press_at, release_at = float(spec.press_threshold), float(spec.release_threshold)
    if tolerances is None:
        make = getattr(spec, "monitor_tolerances", None)
        tolerances = make() if make is not None else Tolerances()
    times = np.asarray(episode.times, dtype=np.float64)
    n = len(times)
    if n == 0:
        raise ValidationError("the episode has no samples; run the executor first")
    travel = np.asarray(episode.button_travel, dtype=np.float64)
    details: dict[str, float] = {
        "max_travel": float(travel.max()),
        "final_travel": float(travel[-1]),
        "duration": float(times[-1] - times[0]),
    }

    lateral, height, tilt = _tip_errors(
        episode.tip_positions, episode.tip_quaternions, episode.action_point
    )
    tol = tolerances
    tip_ok = (
        (lateral <= tol.tip_lateral)
        & (height >= tol.tip_height_min)
        & (height <= tol.tip_height_max)
        & (tilt <= tol.tip_tilt)
    )
    pressed_idx = np.flatnonzero(travel >= press_at)
    pressed = pressed_idx.size > 0
    if pressed:
        k = int(pressed_idx[0])
        details["press_time"] = float(times[k])
        positioned = bool(tip_ok[k])
    else:
        k = int(np.argmin(lateral + np.where(tip_ok, 0.0, 1.0)))
        positioned = bool(tip_ok.any())
    details.update(
        tip_lateral_error=float(lateral[k]),
        tip_height=float(height[k]),
        tip_tilt=float(tilt[k]),
    )
    released = False
    if pressed:
        after = travel[int(pressed_idx[0]):]
        released = bool((after < release_at).any() and travel[-1] < release_at)

    neutral = True
    for arm in ARMS:
        end = Pose(np.asarray(episode.ee_positions[arm])[-1],
                   np.asarray(episode.ee_quaternions[arm])[-1])
        dp, da = end.distance_to(episode.neutral[arm])
        details[f"{arm}_neutral_position_error"] = dp
        details[f"{arm}_neutral_rotation_error"] = da
        neutral &= dp <= tol.neutral_position and da <= tol.neutral_rotation

    slip = np.asarray(getattr(episode, "tool_slip", np.zeros(n)), dtype=np.float64)
    details["max_slip"] = float(slip.max()) if slip.size else 0.0
    hits = find_collisions(getattr(episode, "collisions", ()), episode.tool_arm, tol)
    details["collisions"] = float(len(hits))
    details["blocked_contacts"] = float(len(blocked_contacts(episode, tol)))
    if hits:
        details["max_collision_depth"] = float(max(float(c.depth) for c in hits))

    stages = {"positioned": positioned, "pressed": pressed, "released": released,
              "neutral": bool(neutral)}
    reason: str | None = None
    message = ""
    if hits:
        first = hits[0]
        reason = "collision"
        message = (f"{first.body_a} ({first.group_a}) hit {first.body_b} ({first.group_b}) "
                   f"at t={float(first.time):.2f} s, {float(first.depth) * 1000:.1f} mm deep")
    elif details["max_slip"] > tol.slip:
        reason = "tool_dropped"
        message = f"the tool slipped {details['max_slip'] * 1000:.1f} mm from its grasp"
    elif bool(getattr(episode, "timed_out", False)):
        reason = "timeout"
        message = "the executor ran out of time before the plan finished"
    else:
        for stage in STAGES:
            if not stages[stage]:
                reason = _STAGE_FAILURE[stage]
                message = f"stage {stage!r} failed"
                break
    return Outcome(reason is None, stages, reason, details, message)


__all__ = [
    "BLOCKED_DISTANCE",
    "BLOCKED_WINDOW",
    "FAILURE_REASONS",
    "STAGES",
    "Outcome",
    "Tolerances",
    "blocked_contacts",
    "evaluate",
    "find_collisions",
    "is_collision",
]

"""The frame policy: in which frame each learned segment lives, and why.

* a motion whose goal is within ``return_tolerance`` (default 3 cm and 10 deg) of its
  arm's demonstrated start pose (where the arm's first segment begins), and whose own
  start is not, *returns the arm to its starting (neutral) pose*: it is learned in the
  robot base frame and on replay goes to the arm's start pose of the plan
  (``frame="start"``);
* every other motion (and every hold) is learned in the action-point frame
  (``action_from_ee`` with the demonstrated P), so on replay for P' its goal is
  ``P' @ action_from_ee`` in full SE(3) and its path turns and moves with P'.

Overrides (``learn(..., frames={"mp1.after": "action", 0: "base"})``): ``"action"``,
``"base"`` (goal fixed in the base frame where it was demonstrated) and ``"start"`` (base
frame, goal = the arm's start pose of the plan); with several demonstrations also
``"tool"`` (the other arm's hand where the segment starts). With several demonstrations the
frame of every motion is chosen from the data (:mod:`tooluse.model.frame_choice`); the rule
here is the fallback when the data has no clear winner.

A retreat after an interaction (``phase == "after"``) that is not learned in the action
frame also gets a second DMP in the action frame, for the ``"follow-tool"`` return rule
(:mod:`tooluse.model.return_rule`): :func:`follows_tool` says which segments.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

from tooluse._validate import seen
from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.model._kernels import _compose, _distance
from tooluse.segment import Segmentation

FrameName = Literal["action", "base", "start", "tool"]
#: ``"tool"`` (the goal and path relative to the other arm's hand, which holds the tool) is
#: chosen only from several demonstrations (:mod:`tooluse.model.frame_choice`).
FRAMES: tuple[str, ...] = ("action", "base", "start", "tool")


#: Frames a one-demonstration model can be learned in (``"tool"`` needs several).
SINGLE_DEMO_FRAMES: tuple[str, ...] = ("action", "base", "start")


def check_overrides(
    frames: Mapping[str | int, str] | None,
    seg: Segmentation,
    allowed: tuple[str, ...] = SINGLE_DEMO_FRAMES,
) -> dict[str | int, str]:
    """Validated per-segment frame overrides (by label or index)."""
    if frames is not None and not isinstance(frames, Mapping):
        raise ValidationError(
            f"frames must be a mapping from segment labels or indices to frame names, got "
            f"{seen(frames)}"
        )
    overrides = dict(frames or {})
    labels = {s.label for s in seg.segments}
    for key, value in overrides.items():
        if not isinstance(value, str) or value not in allowed:
            extra = " ('tool' needs several demonstrations)" if value in FRAMES else ""
            raise ValidationError(
                f"frames[{seen(key)}] is {seen(value)}; use one of {list(allowed)}{extra}"
            )
        is_index = isinstance(key, int) and not isinstance(key, bool) and (
            0 <= key < len(seg.segments)
        )
        if not (key in labels or is_index):
            raise ValidationError(
                f"frames names segment {seen(key)}, which does not exist; the segments are "
                f"{[s.label for s in seg.segments]}"
            )
    return overrides


def choose_frame(
    kind: str,
    label: str,
    index: int,
    home: Pose,
    rec: Any,
    i0: int,
    i1: int,
    return_tolerance: tuple[float, float],
    overrides: Mapping[str | int, str],
    final_return: bool = False,
) -> tuple[str, str]:
    """(frame, reason) of a segment from its samples ``i0..i1`` of recording ``rec``.

    ``final_return`` (the robust configuration of a one-demonstration model, for the arm's
    last motion when it is not its first; with several demonstrations the data choose):
    the motion returns the arm to rest (``"start"``) when its goal is within
    :data:`REST_TOLERANCE` of where the arm started, even if farther than
    ``return_tolerance``: a person may start a demonstration away from the rest pose
    (several cm, up to 15 deg) and still end it there."""
    pos_tol, ang_tol = return_tolerance
    if kind == "hold":
        frame, reason = "action", "hold: the arm stays where the previous motion left it"
    else:
        dg = _distance(home.position, home.quaternion, rec.positions[i1], rec.quaternions[i1])
        d0 = _distance(home.position, home.quaternion, rec.positions[i0], rec.quaternions[i0])
        returns = dg[0] <= pos_tol and dg[1] <= ang_tol and not (
            d0[0] <= pos_tol and d0[1] <= ang_tol
        )
        if returns:
            frame = "start"
            reason = (f"goal within {dg[0] * 1000:.1f} mm / {math.degrees(dg[1]):.1f} deg "
                      "of the arm's start pose: returns to start (base frame)")
        elif (final_return and dg[0] <= REST_TOLERANCE[0] and dg[1] <= REST_TOLERANCE[1]):
            frame = "start"
            reason = (f"the arm's last motion: returns it to rest (robust; its goal is "
                      f"{dg[0] * 1000:.1f} mm / {math.degrees(dg[1]):.1f} deg from where the "
                      "arm started)")
        else:
            frame, reason = "action", "goal relative to the action point"
    for key in (label, index):
        if key in overrides:
            frame, reason = overrides[key], "set by the user"
    return frame, reason


#: (m, rad) how far from where an arm started its last motion may end and still be taken
#: for a return to rest by the robust configuration (rule 6; people start demonstrations
#: several cm and up to 15 deg off the rest pose: twice that)
REST_TOLERANCE = (0.15, math.radians(30.0))


def last_motions(seg: Segmentation) -> set[int]:
    """The index of each arm's last motion segment, for arms with two motions or more (the
    robust configuration's returns: an arm's only motion is not a return)."""
    motions: dict[str, list[int]] = {}
    for x in seg.segments:
        if x.kind == "motion":
            motions.setdefault(x.arm, []).append(x.index)
    return {m[-1] for m in motions.values() if len(m) > 1}


def in_frame(frame: str, ap_inv: Pose, rec: Any, i: int) -> Pose:
    """Sample ``i`` of ``rec`` in ``frame`` (the action frame, or the base frame)."""
    p, q = rec.positions[i], rec.quaternions[i]
    if frame == "action":
        p, q = _compose(ap_inv.position, ap_inv.quaternion, p, q)
    return Pose(p, q)


def plan_frame(frame: str) -> str:
    """The PlanStep frame of a segment frame: ``"action"`` or ``"base"`` (a ``"tool"``
    segment moves with the tool, hence with P': ``"action"``)."""
    return "action" if frame in ("action", "tool") else "base"


def follows_tool(kind: str, phase: str, frame: str) -> bool:
    """Whether a segment gets the action-frame DMP of the ``"follow-tool"`` return rule:
    a retreat after an interaction (``phase == "after"``) not already in the action frame
    (one that is follows the tool by construction; so does one in the tool frame)."""
    return kind == "motion" and phase == "after" and frame not in ("action", "tool")

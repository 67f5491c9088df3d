"""Can this model be a tool use? Plausibility checks of a learned model.

A model is learned from whatever the segmentation gives; a recording spoiled by a
chattering cuff button, or an ``overlap="split"`` that cut the wrong activation, still
gives a model, but not one of a tool use. :func:`check_tool_use` says so:

- ``no-press``: the button arm has no press cycle (no ``during`` hold), so the tool is
  never operated;
- ``still``: a motion primitive along which the arm barely moves (less than
  ``min_travel`` m and ``min_rotation`` rad from where it starts), e.g. the tool arm
  standing still for seconds;
- ``long``: a motion primitive much longer (``max_duration_ratio`` times, and at least
  ``min_long_duration`` s) than the median of the other motions;

and :func:`fit_issues` (printed as warnings by ``tooluse learn``, never refused by
``--strict``: the model is still a tool use):

- ``fit``: a motion whose automatic basis size (``n_basis="auto"``) stopped at the
  largest size without reproducing it within the fit tolerance (the error reached is in
  ``model.metadata["fit"]``).

``tooluse learn`` prints the issues as warnings in its summary, and refuses the model
with ``--strict`` (:func:`raise_for_issues`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tooluse._validate import as_float
from tooluse.errors import ModelError

if TYPE_CHECKING:
    from tooluse.demo import Demonstration
    from tooluse.model.core import ToolUseModel

#: Defaults of :func:`check_tool_use`.
MIN_TRAVEL = 0.01  #: m
MIN_ROTATION = float(np.deg2rad(5.0))  #: rad
MAX_DURATION_RATIO = 4.0
MIN_LONG_DURATION = 2.0  #: s


@dataclass(frozen=True)
class ToolUseIssue:
    """One reason why a model may not be a tool use."""

    kind: str  #: "no-press", "still", "long" or "fit"
    segment: str  #: the segment's label ("" for the whole model)
    message: str

    def __str__(self) -> str:
        return self.message


def _travel(seg: Any, demo: Demonstration | None) -> tuple[float, float]:
    """Largest distance (m) and rotation (rad) of the arm from the segment's start pose."""
    if demo is not None:
        t = demo.times
        lo = int(np.searchsorted(t, seg.demo_t_start - 1e-9))
        hi = int(np.searchsorted(t, seg.demo_t_end + 1e-9))
        if hi - lo >= 2:
            rec = demo.arms[seg.arm]
            pos = rec.positions[lo:hi]
            quat = rec.quaternions[lo:hi]
            dist = float(np.max(np.linalg.norm(pos - pos[0], axis=1)))
            dots = np.clip(np.abs(quat @ quat[0]), 0.0, 1.0)
            return dist, float(np.max(2.0 * np.arccos(dots)))
    return seg.start.distance_to(seg.goal)


def check_tool_use(
    model: ToolUseModel,
    demo: Demonstration | None = None,
    *,
    min_travel: float = MIN_TRAVEL,
    min_rotation: float = MIN_ROTATION,
    max_duration_ratio: float = MAX_DURATION_RATIO,
    min_long_duration: float = MIN_LONG_DURATION,
) -> list[ToolUseIssue]:
    """The reasons why ``model`` may not be a tool use (empty when it looks like one).

    With the ``demo`` it was learned from, a motion's travel is measured along the
    demonstrated path; without it, between the segment's start and goal poses.
    """
    from tooluse.demo import Demonstration
    from tooluse.model.core import ToolUseModel

    if not isinstance(model, ToolUseModel):
        raise ModelError(f"check_tool_use needs a ToolUseModel, got {type(model).__name__}")
    if demo is not None and not isinstance(demo, Demonstration):
        raise ModelError(f"demo must be a Demonstration or None, got {type(demo).__name__}")
    min_travel = as_float("min_travel", min_travel, low=0.0, unit="m")
    min_rotation = as_float("min_rotation", min_rotation, low=0.0, unit="rad")
    max_duration_ratio = as_float("max_duration_ratio", max_duration_ratio, low=1.0)
    min_long_duration = as_float("min_long_duration", min_long_duration, low=0.0, unit="s")

    issues: list[ToolUseIssue] = []
    button = model.button_arm
    if not any(s.arm == button and s.kind == "hold" and s.phase == "during"
               for s in model.segments):
        issues.append(ToolUseIssue(
            "no-press", "",
            f"the button arm ({button}) has no press cycle (no gripper close-open while it "
            "is active), so the tool is never operated; check the activation and gripper "
            "signals (a bouncing cuff button? see `tooluse import --min-press`)",
        ))
    motions = [s for s in model.segments if s.kind == "motion"]
    for s in motions:
        dist, angle = _travel(s, demo)
        if dist < min_travel and angle < min_rotation:
            issues.append(ToolUseIssue(
                "still", s.label,
                f"{s.label} ({s.arm} arm, {s.duration:.2f} s) barely moves: "
                f"{1000 * dist:.1f} mm and {np.rad2deg(angle):.1f} deg at most from its start "
                f"(less than {1000 * min_travel:g} mm and {np.rad2deg(min_rotation):g} deg)",
            ))
    if len(motions) >= 2:
        durations = np.array([s.duration for s in motions])
        for k, s in enumerate(motions):
            others = float(np.median(np.delete(durations, k)))
            if s.duration >= min_long_duration and s.duration > max_duration_ratio * others:
                issues.append(ToolUseIssue(
                    "long", s.label,
                    f"{s.label} ({s.arm} arm) lasts {s.duration:.2f} s, "
                    f"{s.duration / max(others, 1e-9):.1f} times the median of the other "
                    f"motions ({others:.2f} s)",
                ))
    return issues


def fit_issues(model: ToolUseModel) -> list[ToolUseIssue]:
    """``fit`` issues: motions whose automatic basis size missed its tolerance."""
    fits = model.metadata.get("fit")
    tol = model.dmp_params.get("fit_tolerance")
    out: list[ToolUseIssue] = []
    if not isinstance(fits, dict):
        return out
    for label, rec in fits.items():
        if not isinstance(rec, dict) or rec.get("tolerance_met", True):
            continue
        try:
            err = (f"{float(rec['position_error_m']) * 1000:.2f} mm / "
                   f"{np.rad2deg(float(rec['angle_error_rad'])):.2f} deg")
            want = "" if tol is None else (f" (tolerance {float(tol[0]) * 1000:g} mm / "
                                           f"{np.rad2deg(float(tol[1])):g} deg)")
        except (KeyError, TypeError, ValueError, IndexError):
            continue
        out.append(ToolUseIssue(
            "fit", str(label),
            f"{label}: the automatic basis size stopped at {rec.get('n_basis')} functions "
            f"with a reproduction error of {err}{want}; the DMP follows the demonstration "
            "less closely (pass a larger --n-basis, or --robust to smooth a trembling hand)",
        ))
    return out


def raise_for_issues(issues: list[ToolUseIssue]) -> None:
    """Raise :class:`ModelError` listing ``issues`` (one line), if there are any."""
    if issues:
        listed = "; ".join(str(i) for i in issues)
        raise ModelError(
            f"the model does not look like a tool use: {listed}; fix the recording, or learn "
            "without --strict to keep it anyway"
        )


__all__ = [
    "MAX_DURATION_RATIO",
    "MIN_LONG_DURATION",
    "MIN_ROTATION",
    "MIN_TRAVEL",
    "ToolUseIssue",
    "check_tool_use",
    "fit_issues",
    "raise_for_issues",
]

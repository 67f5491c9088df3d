"""Learning a model from one demonstration: segmentation, frames, one pose DMP per motion.

Each motion segment gets a :class:`~tooluse.dmp.PoseDMP` fitted to its poses in its frame
(:mod:`tooluse.model.frames`) on its own time base (t = 0 at the segment start); with
``n_basis="auto"`` the smallest of :data:`AUTO_N_BASIS` basis sizes that reproduces it within
``fit_tolerance``. A retreat after an interaction that is not in the action frame is fitted
a second time in the action frame, with the same basis size, for the ``"follow-tool"`` return
rule, together with its hand's distance profile; every segment keeps its arm's demonstrated
joints on the phase grid when the demonstration has them (:mod:`tooluse.model.joints`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from tooluse import _validate
from tooluse._schema import ARMS
from tooluse.demo import Demonstration
from tooluse.dmp import PoseDMP
from tooluse.dmp._params import DEFAULT_ALPHA_GOAL, make_params
from tooluse.dmp.orientation import unchart_near
from tooluse.errors import ModelError, ToolUseError, ValidationError
from tooluse.frames import FloatArray, Pose, make_quaternions_continuous
from tooluse.model._kernels import _CONJ, _compose_rows, _qmul_rows
from tooluse.model.frames import (
    check_overrides,
    choose_frame,
    follows_tool,
    in_frame,
    last_motions,
)
from tooluse.model.joints import arm_joint_columns, segment_joints
from tooluse.model.methods import check_method
from tooluse.model.return_rule import release_profile, resolve_release_clearance
from tooluse.model.robust import SegmentCleaning, clean, describe, segment_piece
from tooluse.model.segments import LearnedSegment, ReturnFollow
from tooluse.segment import Segment, Segmentation, SegmentOptions, segment

if TYPE_CHECKING:
    from tooluse.model.core import ToolUseModel

#: A DMP needs this many samples; shorter motions are resampled (linear/slerp) to it.
_MIN_FIT_SAMPLES = 5
#: Basis sizes tried, in order, by ``n_basis="auto"``.
AUTO_N_BASIS: tuple[int, ...] = (50, 100, 200, 400)
#: Reproduction tolerance of ``n_basis="auto"``: max position error (m), max angle (rad).
DEFAULT_FIT_TOLERANCE: tuple[float, float] = (0.5e-3, math.radians(0.25))
#: (m, rad) within which a motion's goal counts as its arm's start pose.
DEFAULT_RETURN_TOLERANCE: tuple[float, float] = (0.03, math.radians(10.0))


def reproduction_error(
    dmp: PoseDMP, times: FloatArray, positions: FloatArray, quaternions: FloatArray
) -> tuple[float, float]:
    """Max position (m) and angle (rad) error of ``dmp``'s rollout against the demo it fit.

    The rollout (at the demo's mean step) is interpolated to the demo's times: linearly in
    position, by slerp in orientation. A uniformly sampled demo is rolled out at its own
    times, so nothing needs interpolating.
    """
    start, goal = dmp.position.model_, dmp.orientation
    t_out, z, _, _ = dmp.rollout_linear(
        start.start, goal.start_, start.goal, goal.goal_, start.duration, start.dt
    )
    tt = times - times[0]
    q_out = unchart_near(goal.goal_, goal.start_, z[:, 3:])
    if len(t_out) == len(tt) and bool(np.max(np.abs(t_out - tt)) <= 1e-9 * t_out[-1]):
        pos, quat = z[:, :3], q_out
    else:
        pos = np.stack([np.interp(tt, t_out, z[:, k]) for k in range(3)], axis=1)
        quat = Slerp(t_out, Rotation.from_quat(q_out))(
            np.clip(tt, t_out[0], t_out[-1])
        ).as_quat()
    dpos = float(np.max(np.linalg.norm(pos - positions, axis=1)))
    # angle of quat^-1 (x) q, robust near 0: 2 atan2(|vector part|, |scalar part|)
    rx, ry, rz, rw = _qmul_rows(quat * _CONJ, quaternions).T
    dang = float(np.max(2.0 * np.arctan2(np.sqrt(rx * rx + ry * ry + rz * rz), np.abs(rw))))
    return dpos, dang


def _fit_pose_dmp(
    t: FloatArray,
    pos: FloatArray,
    quat: FloatArray,
    n_basis: int | str,
    tolerance: tuple[float, float],
    report: dict[str, Any] | None = None,
    **params: Any,
) -> PoseDMP:
    """The DMP of one segment; with ``n_basis="auto"`` the smallest of
    :data:`AUTO_N_BASIS` within ``tolerance`` (the largest when none is). ``report`` (a
    dict) receives :func:`fit_record`'s fields for an automatic size."""
    if n_basis != "auto":
        return PoseDMP(n_basis=int(n_basis), **params).fit(t, pos, quat)
    dmp = None
    continuous = make_quaternions_continuous(quat)
    met = False
    for n in AUTO_N_BASIS:
        dmp = PoseDMP(n_basis=n, **params).fit(t, pos, quat)
        dpos, dang = reproduction_error(dmp, t, pos, continuous)
        if dpos <= tolerance[0] and dang <= tolerance[1]:
            met = True
            break
    assert dmp is not None
    if report is not None:
        report.update(fit_record(n, met, dpos, dang))
    return dmp


def fit_record(n_basis: int, met: bool, position_error: float, angle_error: float
               ) -> dict[str, Any]:
    """What the automatic basis size reached for one segment (``model.metadata["fit"]``):
    the size, whether the tolerance was met, the rollout's max errors (m, rad)."""
    return {"n_basis": int(n_basis), "tolerance_met": bool(met),
            "position_error_m": float(position_error), "angle_error_rad": float(angle_error)}


def _resample(times: FloatArray, pos: FloatArray, quat: FloatArray, n: int) -> tuple[
    FloatArray, FloatArray, FloatArray
]:
    t = np.linspace(times[0], times[-1], n)
    p = np.stack([np.interp(t, times, pos[:, k]) for k in range(3)], axis=1)
    q = Slerp(times, Rotation.from_quat(quat.copy()))(t).as_quat()
    return t, p, q


def _fit(
    label: str, t: FloatArray, pos: FloatArray, quat: FloatArray, n_basis: int | str,
    fit_tolerance: tuple[float, float], params: dict[str, Any],
    report: dict[str, Any] | None = None,
) -> PoseDMP:
    if len(t) < _MIN_FIT_SAMPLES:
        t, pos, quat = _resample(t, pos, quat, _MIN_FIT_SAMPLES)
    try:
        return _fit_pose_dmp(t, pos, quat, n_basis, fit_tolerance, report, **params)
    except ToolUseError as exc:
        raise ModelError(f"cannot learn a DMP for segment {label}: {exc}") from exc


def _tolerance(name: str, value: object) -> tuple[float, float]:
    """A (metres, radians) pair of positive tolerances."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence) or len(value) != 2:
        raise ValidationError(
            f"{name} must be a pair (metres, radians) of numbers > 0, got "
            f"{_validate.seen(value)}"
        )
    return (
        _validate.as_float(f"{name}[0]", value[0], low=0.0, low_open=True, unit="m"),
        _validate.as_float(f"{name}[1]", value[1], low=0.0, low_open=True, unit="rad"),
    )


def check_learn_arguments(
    method: str,
    segment_options: SegmentOptions | None,
    return_tolerance: Any,
    fit_tolerance: Any,
    n_basis: Any,
    basis: str,
    K: float,
    alpha: float,
) -> tuple[tuple[float, float], tuple[float, float], Any]:
    """Validate the learning options shared by one and several demonstrations, before any
    fit; returns the tolerances and ``n_basis`` as they are used."""
    check_method(method)
    if segment_options is not None:
        _validate.check_instance("segment_options", segment_options, SegmentOptions,
                                 "pass tooluse.segment.SegmentOptions(...) or None")
    return_tolerance = _tolerance("return_tolerance", return_tolerance)
    fit_tolerance = _tolerance("fit_tolerance", fit_tolerance)
    if not (isinstance(n_basis, str) and n_basis == "auto"):
        n_basis = _validate.as_int(
            "n_basis", n_basis, low=1, high=_validate.MAX_N_BASIS,
            fix="or 'auto' (the smallest basis that reproduces each segment)",
        )
    # the pose DMPs' hyperparameters, validated once before any fit
    make_params(AUTO_N_BASIS[0] if n_basis == "auto" else n_basis, basis, K, None, alpha,
                DEFAULT_ALPHA_GOAL)
    return return_tolerance, fit_tolerance, n_basis


def check_segmentation(name: str, seg: object, demo: Demonstration) -> Segmentation:
    """``seg`` if it is a :class:`~tooluse.segment.Segmentation` of ``demo``: a sequence of
    segments whose samples lie inside the demonstration at the demonstration's own times.
    A segmentation of another recording is a :class:`ValidationError` here, not an
    ``IndexError`` (or a silently wrong model) later."""
    fix = "pass tooluse.segment.segment(demo) of this demonstration, or None"
    checked: Segmentation = _validate.check_instance(name, seg, Segmentation, fix)
    segments = checked.segments
    if isinstance(segments, str | bytes) or not isinstance(segments, Sequence):
        raise ValidationError(f"{name}.segments must be a sequence of tooluse.segment.Segment, "
                              f"got {_validate.seen(segments)}; {fix}")
    times = demo.times
    n = len(times)
    for i, s in enumerate(segments):
        _validate.check_instance(f"{name}.segments[{i}]", s, Segment, fix)
        i0, i1 = s.start_index, s.end_index
        if not all(isinstance(v, int | np.integer) and not isinstance(v, bool)
                   for v in (i0, i1)) or not 0 <= i0 <= i1 < n:
            raise ValidationError(
                f"{name}.segments[{i}] spans the samples {_validate.seen(i0)}.."
                f"{_validate.seen(i1)}, but the demonstration has {n} (0..{n - 1}); {fix}"
            )
        for which, t, k in (("starts", s.t_start, i0), ("ends", s.t_end, i1)):
            if not _validate.is_number(t) or not abs(float(t) - float(times[k])) <= 1e-9:
                raise ValidationError(
                    f"{name} is not a segmentation of this demonstration: its segment {i} "
                    f"{which} at {_validate.seen(t)} s, the demonstration's sample {k} is at "
                    f"{float(times[k]):.6g} s; {fix}"
                )
    return checked


def learn_model(
    cls: type[ToolUseModel],
    demo: Demonstration,
    *,
    method: str,
    segmentation: Segmentation | None,
    segment_options: SegmentOptions | None,
    frames: Any,
    return_tolerance: tuple[float, float],
    n_basis: Any,
    fit_tolerance: tuple[float, float],
    basis: str,
    K: float,
    alpha: float,
    release_clearance: float | None,
    robust: bool = False,
) -> ToolUseModel:
    """:meth:`ToolUseModel.learn` (see there for the arguments)."""
    _validate.check_instance("demo", demo, Demonstration,
                             "load one with tooluse.demo.load_demonstration(path)")
    if segmentation is not None:
        check_segmentation("segmentation", segmentation, demo)
    return_tolerance, fit_tolerance, n_basis = check_learn_arguments(
        method, segment_options, return_tolerance, fit_tolerance, n_basis, basis, K, alpha)
    clearance = resolve_release_clearance(release_clearance, demo.metadata)
    seg = segmentation if segmentation is not None else segment(demo, segment_options)
    cleaned = None
    if robust:  # smoothed poses, corrections merged, still ends trimmed (tooluse.model.robust)
        cleaned = clean(demo, seg)
        demo, seg = cleaned.demo, cleaned.segmentation
    overrides = check_overrides(frames, seg)
    ap = demo.action_point()
    ap_inv = ap.inverse()
    # each arm's demonstrated start: where its first segment begins (an arm may settle
    # or sag a little while the other one is taught), sample 0 for an arm never active
    first_index = {a: next((x.start_index for x in seg.segments if x.arm == a), 0)
                   for a in ARMS}
    start_poses = {a: demo.arms[a].pose(first_index[a]) for a in ARMS}
    params: dict[str, Any] = {"n_basis": n_basis, "basis": basis, "K": K, "alpha": alpha}
    if n_basis == "auto":
        params["fit_tolerance"] = [float(fit_tolerance[0]), float(fit_tolerance[1])]
    hyper = {"basis": basis, "K": K, "alpha": alpha}
    joint_columns = {a: arm_joint_columns(demo, a) for a in ARMS}
    learned: list[LearnedSegment] = []
    fits: dict[str, Any] = {}
    finals = last_motions(seg) if robust else set()
    for s in seg.segments:
        rec = demo.arms[s.arm]
        i0, i1 = s.start_index, s.end_index
        frame, reason = choose_frame(s.kind, s.label, s.index, start_poses[s.arm], rec, i0, i1,
                                     return_tolerance, overrides,
                                     final_return=s.index in finals)
        dmp, follow = None, None
        start_f, goal_f = None, None
        if s.kind == "motion" and method == "dmp":
            t, base_pos, base_quat = (segment_piece(demo, s, None) if cleaned is None
                                      else cleaned.piece(s))
            pos, quat = base_pos, base_quat
            if frame == "action":
                pos, quat = _compose_rows(ap_inv.position, ap_inv.quaternion, pos, quat)
            start_f, goal_f = Pose(pos[0], quat[0]), Pose(pos[-1], quat[-1])
            report: dict[str, Any] = {}
            dmp = _fit(s.label, t, pos, quat, n_basis, fit_tolerance, hyper, report)
            if report:
                fits[s.label] = report
            if follows_tool(s.kind, s.phase, frame):
                # the same motion in the action frame, with the same basis (at P' = P both
                # DMPs then give the same rollout to round-off: the DMP is SE(3)-equivariant)
                pa, qa = _compose_rows(ap_inv.position, ap_inv.quaternion, base_pos,
                                       base_quat)
                follow = ReturnFollow(
                    dmp=_fit(s.label, t, pa, qa, dmp.position.n_basis, fit_tolerance, hyper),
                    start=Pose(pa[0], qa[0]),
                    goal=Pose(pa[-1], qa[-1]),
                    distance=release_profile(t, pa),
                )
        learned.append(LearnedSegment(
            index=len(learned),
            label=s.label,
            arm=s.arm,
            kind=s.kind,
            phase=s.phase,
            primitive=s.primitive,
            duration=s.duration if cleaned is None else cleaned.duration(s),
            gripper_command=s.gripper_command,
            frame=frame,
            frame_reason=reason,
            start=start_f if start_f is not None else in_frame(frame, ap_inv, rec, i0),
            goal=goal_f if goal_f is not None else in_frame(frame, ap_inv, rec, i1),
            demo_t_start=s.t_start,
            demo_t_end=s.t_end,
            dmp=dmp,
            follow=follow,
            joints=segment_joints(demo, joint_columns[s.arm], i0, i1),
        ))
    return cls(
        tool=demo.tool,
        tool_arm=demo.tool_arm,
        method=method,
        segments=tuple(learned),
        action_point=ap,
        start_poses=start_poses,
        initial_gripper=dict(seg.initial_gripper),
        dmp_params=params if method == "dmp" else {},
        segmentation={
            "options": {k: getattr(seg.options, k) for k in seg.options.__dataclass_fields__},
            "gripper_source": dict(seg.gripper_source),
            "notes": list(seg.notes),
        },
        source=demo.source,
        metadata=learn_metadata(
            {"demo_duration": demo.duration, "demo_samples": demo.n_samples}, fits,
            None if cleaned is None else cleaned.info),
        release_clearance=clearance,
    )


def learn_metadata(base: dict[str, Any], fits: dict[str, Any],
                   cleaning: Sequence[SegmentCleaning] | None,
                   per_demo: Sequence[Sequence[SegmentCleaning]] = ()) -> dict[str, Any]:
    """A model's metadata: ``base``, the automatic basis sizes' records (``"fit"``) and,
    for the robust configuration, ``"learn": "robust"`` and what it did (``"robust"``)."""
    out = dict(base)
    if fits:
        out["fit"] = fits
    if cleaning is not None:
        out["learn"] = "robust"
        out["robust"] = describe(cleaning, per_demo)
    return out

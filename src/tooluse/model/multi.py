"""Learning one model from several demonstrations.

1. **Structure.** Every demonstration is segmented on its own; all must give the same
   sequence of primitives (per segment: label, arm, kind, phase and gripper command -- the
   labels carry the primitive and the press cycle), else :class:`~tooluse.errors.ModelError`
   names the first demonstration and segment that differ and shows both segment tables.
2. **Frames.** For every motion the frame in which its goal varies least across the
   demonstrations (:mod:`tooluse.model.frame_choice`); no clear winner: the rule of
   :mod:`tooluse.model.frames` applied to the first demonstration. User overrides win.
3. **Shape.** Each demonstration's segment is expressed in the chosen frame (its own P, tool
   pose or start pose) and *phase-normalised*: its samples are mapped to the phase
   ``u = (t - t_start) / (t_end - t_start)`` and resampled on one uniform grid (cubic spline in
   position, slerp in orientation) of ``max(FIT_SAMPLES, longest segment)`` points, spanning
   the mean duration. Phase rather than dynamic time warping: the segment boundaries already
   align the events (grasp, press, release), and within a segment the teacher's motions
   differ mainly by their speed, which a linear map of time takes out without DTW's
   non-smooth time maps (a DMP needs a smooth demonstration).
   The DMP fit is linear least squares in the targets and the boundary terms on a fixed
   operator (docs/dmp.md): the stacked problem over D demonstrations, ``min sum_d |M W + B c_d
   - y_d|^2``, is solved by ``W = pinv(M) (mean y - B mean c)``, the fit of the mean
   trajectory; the orientation is averaged in the log chart at the mean goal. So the joint
   fit is one fit, of the phase-normalised mean (positions and log charts). Each
   demonstration is also fitted on its own with the same basis: the mean and deviations of
   these weights are kept (:class:`~tooluse.model.segments.SegmentVariation`, ProMP-style);
   with ``n_basis="auto"`` the basis is the largest that any demonstration needs.
4. Holds keep the mean duration; durations of motions are the mean too; the demonstrated
   joints are averaged on the phase grid.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from tooluse._schema import ARMS, other_arm
from tooluse._validate import seen
from tooluse.demo import Demonstration
from tooluse.dmp import PoseDMP
from tooluse.dmp._linear import FIT_SAMPLES
from tooluse.dmp.orientation import chart, unchart
from tooluse.errors import ModelError, ToolUseError, ValidationError
from tooluse.frames import FloatArray, Pose, make_quaternions_continuous
from tooluse.model._kernels import _CONJ, _compose, _compose_rows, _rotation_matrix
from tooluse.model.frame_choice import FrameChoice, choose, mean_quaternion, spread
from tooluse.model.frames import FRAMES, check_overrides, choose_frame, follows_tool
from tooluse.model.joints import arm_joint_columns, segment_joints
from tooluse.model.learn import (
    AUTO_N_BASIS,
    check_learn_arguments,
    check_segmentation,
    fit_record,
    learn_metadata,
    reproduction_error,
)
from tooluse.model.methods import check_method
from tooluse.model.phase import PHASE_SAMPLES, phase_grid
from tooluse.model.return_rule import release_profile, resolve_release_clearance
from tooluse.model.robust import Cleaned, clean, segment_piece
from tooluse.model.segments import LearnedSegment, ReturnFollow, SegmentVariation
from tooluse.segment import Segmentation, SegmentOptions, segment

if TYPE_CHECKING:
    from tooluse.model.core import ToolUseModel


#: Most demonstrations one model is learned from (each is segmented and resampled on the
#: phase grid; a few to a few tens are what the method is for).
MAX_DEMONSTRATIONS = 1000


def check_inputs(
    demo: object, segmentation: object
) -> tuple[list[Demonstration], list[Segmentation] | None]:
    """The demonstrations of :meth:`ToolUseModel.learn` given a sequence of them, and their
    segmentations (None: each is segmented): a non-empty sequence of at most
    :data:`MAX_DEMONSTRATIONS` Demonstrations, and None, one Segmentation (one
    demonstration) or a sequence of Segmentations, one per demonstration and of it;
    anything else is a :class:`ValidationError` (an empty sequence a :class:`ModelError`)
    before any work."""
    if isinstance(demo, str | bytes | Mapping) or not isinstance(demo, Sequence):
        raise ValidationError(
            "demo must be a tooluse.demo.Demonstration or a non-empty sequence of them "
            f"(load a file with Demonstration.from_parquet), got {seen(demo)}"
        )
    if not len(demo):
        raise ModelError("learn() needs a Demonstration or a non-empty sequence of them, got "
                         "an empty sequence")
    if len(demo) > MAX_DEMONSTRATIONS:
        raise ValidationError(f"demo holds {len(demo)} demonstrations, more than the limit of "
                              f"{MAX_DEMONSTRATIONS}; learn from fewer")
    demos = list(demo)
    for k, d in enumerate(demos):
        if not isinstance(d, Demonstration):
            raise ValidationError(f"demos[{k}] must be a tooluse.demo.Demonstration, got "
                                  f"{type(d).__name__} {seen(d)}")
    if segmentation is None:
        return demos, None
    if isinstance(segmentation, Segmentation):
        segmentation = [segmentation]
    if isinstance(segmentation, str | bytes | Mapping) or not isinstance(segmentation, Sequence):
        raise ValidationError(
            "segmentation must be None, a Segmentation or a sequence of them (one per "
            f"demonstration), got {seen(segmentation)}"
        )
    if len(segmentation) != len(demos):
        raise ValidationError(
            f"segmentation gives {len(segmentation)} segmentations for {len(demos)} "
            "demonstrations; give one per demonstration (in the same order) or None"
        )
    segs = [check_segmentation(f"segmentation[{k}]", s, d)
            for k, (s, d) in enumerate(zip(segmentation, demos, strict=True))]
    return demos, segs


def _signature(seg: Segmentation) -> list[tuple[str, str, str, str, str]]:
    return [(s.label, s.arm, s.kind, s.phase, "open" if s.gripper_command > 0.5 else "closed")
            for s in seg.segments]


def _name(k: int, demo: Demonstration) -> str:
    return f"demonstration {k}" + (f" ({demo.source!r})" if demo.source else "")


def check_structure(demos: Sequence[Demonstration], segs: Sequence[Segmentation]) -> None:
    """Raise :class:`ModelError` unless every segmentation has the first one's primitives."""
    ref = _signature(segs[0])
    for k in range(1, len(segs)):
        sig = _signature(segs[k])
        if sig == ref:
            continue
        i = next((j for j, (a, b) in enumerate(zip(ref, sig, strict=False)) if a != b),
                 min(len(ref), len(sig)))
        a = " ".join(ref[i]) if i < len(ref) else "(none: it ends here)"
        b = " ".join(sig[i]) if i < len(sig) else "(none: it ends here)"
        raise ModelError(
            f"{_name(k, demos[k])} does not segment like {_name(0, demos[0])}: the first "
            f"difference is segment {i}: {b} in demonstration {k}, {a} in demonstration 0 "
            f"({len(sig)} vs {len(ref)} segments). All "
            "demonstrations must show the same primitives (arm, kind, press cycles) in the same "
            "order; drop or re-record that one, or adjust the segmentation options. "
            f"--- {_name(0, demos[0])}: {_one_line(segs[0].summary())} "
            f"--- {_name(k, demos[k])}: {_one_line(segs[k].summary())}"
        )


def _one_line(table: str) -> str:
    """A plain-text table in one line (a message stays one line): rows joined by " | "."""
    return " | ".join(" ".join(row.split()) for row in table.splitlines())


def _inverse(pose: Pose) -> tuple[FloatArray, FloatArray]:
    """``pose^-1`` as (position, quaternion) arrays (no Pose validation: the hot path)."""
    q = pose.quaternion
    return -(_rotation_matrix(q).T @ pose.position), q * _CONJ


def _mean_pose(poses: Sequence[Pose]) -> Pose:
    return Pose(np.mean([p.position for p in poses], axis=0),
                mean_quaternion(np.array([p.quaternion for p in poses])))


def _normalise(
    t: FloatArray, pos: FloatArray, quat: FloatArray, n: int
) -> tuple[FloatArray, FloatArray]:
    """Positions and quaternions resampled at ``n`` equally spaced phases (0 .. 1).

    Linear between samples (quaternions: normalised linear interpolation of sign-continuous
    neighbours): at the 100 Hz of a recording the chord of a step is ~1e-5 m off the arc
    and nlerp ~1e-9 rad off slerp, far below any tolerance here, at a fraction of the
    cost of a spline and scipy's Slerp.
    """
    u = (t - t[0]) / (t[-1] - t[0])
    u[-1] = 1.0
    x = np.interp(np.linspace(0.0, 1.0, n), u, np.arange(len(u), dtype=np.float64))
    i = np.minimum(x.astype(np.intp), len(u) - 2)
    f = (x - i)[:, None]
    q = make_quaternions_continuous(np.asarray(quat, dtype=np.float64))
    p = (1.0 - f) * pos[i] + f * pos[i + 1]
    qq = (1.0 - f) * q[i] + f * q[i + 1]
    qq /= np.linalg.norm(qq, axis=1)[:, None]
    return np.asarray(p), qq


def _fit_at(t: FloatArray, p: FloatArray, q: FloatArray, n_basis: int,
            hyper: Mapping[str, Any]) -> PoseDMP:
    return PoseDMP(n_basis=n_basis, **hyper).fit(t, p, q)


def _auto_size(t: FloatArray, p: FloatArray, q: FloatArray, tolerance: tuple[float, float],
               hyper: Mapping[str, Any], report: dict[str, Any] | None = None
               ) -> tuple[int, PoseDMP]:
    dmp = None
    for n in AUTO_N_BASIS:
        dmp = _fit_at(t, p, q, n, hyper)
        dpos, dang = reproduction_error(dmp, t, p, q)
        if dpos <= tolerance[0] and dang <= tolerance[1]:
            if report is not None:
                report.update(fit_record(n, True, dpos, dang))
            return n, dmp
    assert dmp is not None
    if report is not None:
        report.update(fit_record(AUTO_N_BASIS[-1], False, dpos, dang))
    return AUTO_N_BASIS[-1], dmp


def joint_fit(
    label: str,
    pieces: Sequence[tuple[FloatArray, FloatArray, FloatArray]],
    n_basis: int | str,
    fit_tolerance: tuple[float, float],
    hyper: Mapping[str, Any],
    stats: bool = True,
    report: dict[str, Any] | None = None,
) -> tuple[PoseDMP, SegmentVariation | None]:
    """One DMP fitted to all demonstrations' ``(t, positions, quaternions)`` of a segment
    (each in the segment's frame), and (``stats``) the per-demonstration statistics.

    ``n_basis="auto"``: the smallest of :data:`AUTO_N_BASIS` with which the joint DMP
    reproduces the phase-normalised mean within ``fit_tolerance``; the per-demonstration
    fits use the same size."""
    durations = np.array([float(t[-1] - t[0]) for t, _, _ in pieces])
    if np.any(durations <= 0.0):
        k = int(np.argmin(durations))
        raise ModelError(f"segment {label} of demonstration {k} lasts {durations[k]} s; a "
                         "motion needs a positive duration")
    n = max(FIT_SAMPLES, max(len(t) for t, _, _ in pieces))
    tt = np.linspace(0.0, float(durations.mean()), n)
    normal = [_normalise(t, p, q, n) for t, p, q in pieces]
    try:
        # the stacked least squares: the fit of the mean (positions; log charts at the
        # mean goal)
        g = mean_quaternion(np.array([q[-1] for _, q in normal]))
        e_mean = np.mean([chart(g, q) for _, q in normal], axis=0)
        p_mean = np.mean([p for p, _ in normal], axis=0)
        q_mean = unchart(g, e_mean)
        if n_basis == "auto":
            size, joint = _auto_size(tt, p_mean, q_mean, fit_tolerance, hyper, report)
        else:
            size = int(n_basis)
            joint = _fit_at(tt, p_mean, q_mean, size, hyper)
        if not stats:
            return joint, None
        dmps = [_fit_at(tt, p, q, size, hyper) for p, q in normal]
    except ToolUseError as exc:
        raise ModelError(f"cannot learn a DMP for segment {label}: {exc}") from exc
    w = np.array([d.weights_ for d in dmps])
    w_mean = w.mean(axis=0)
    # the paths' spread on the phase grid (in the segment's frame)
    idx = np.round(phase_grid(PHASE_SAMPLES) * (n - 1)).astype(int)
    paths = np.array([p[idx] for p, _ in normal])
    path_spread = float(np.max(np.sqrt(np.mean(
        np.sum((paths - paths.mean(axis=0)) ** 2, axis=2), axis=0))))
    goal = spread(np.array([p[-1] for p, _ in normal]), np.array([q[-1] for _, q in normal]))
    variation = SegmentVariation(
        n_demos=len(pieces),
        durations=durations,
        goal_spread=(goal.position, goal.angle),
        path_spread=path_spread,
        weight_mean=w_mean,
        weight_deviations=w - w_mean,
    )
    return joint, variation


def learn_many(
    cls: type[ToolUseModel],
    demos: Sequence[Demonstration],
    *,
    method: str,
    segmentation: Sequence[Segmentation] | None,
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
    """:meth:`ToolUseModel.learn` for two or more demonstrations (see the module doc)."""
    check_method(method)
    demos, checked = check_inputs(demos, segmentation)
    for k, d in enumerate(demos):
        if (d.tool, d.tool_arm) != (demos[0].tool, demos[0].tool_arm):
            raise ModelError(
                f"{_name(k, d)} shows the {d.tool} with the tool in the {d.tool_arm} arm, "
                f"{_name(0, demos[0])} the {demos[0].tool} in the {demos[0].tool_arm} arm; "
                "learn one model per tool and tool arm"
            )
    return_tolerance, fit_tolerance, n_basis = check_learn_arguments(
        method, segment_options, return_tolerance, fit_tolerance, n_basis, basis, K, alpha)
    clearance = resolve_release_clearance(release_clearance, demos[0].metadata)
    segs = checked if checked is not None else [segment(d, segment_options) for d in demos]
    cleaned: list[Cleaned] | None = None
    if robust:  # each demonstration cleaned on its own (tooluse.model.robust)
        cleaned = [clean(d, sg) for d, sg in zip(demos, segs, strict=True)]
        demos = [c.demo for c in cleaned]
        segs = [c.segmentation for c in cleaned]
    check_structure(demos, segs)
    overrides = check_overrides(frames, segs[0], FRAMES)
    tool_arm = demos[0].tool_arm
    aps = [d.action_point() for d in demos]
    ap_invs = [ap.inverse() for ap in aps]
    starts_d = []
    for d, seg in zip(demos, segs, strict=True):
        first = {a: next((x.start_index for x in seg.segments if x.arm == a), 0) for a in ARMS}
        starts_d.append({a: d.arms[a].pose(first[a]) for a in ARMS})
    start_poses = {a: _mean_pose([s[a] for s in starts_d]) for a in ARMS}
    params: dict[str, Any] = {"n_basis": n_basis, "basis": basis, "K": K, "alpha": alpha}
    if n_basis == "auto":
        params["fit_tolerance"] = [float(fit_tolerance[0]), float(fit_tolerance[1])]
    hyper = {"basis": basis, "K": K, "alpha": alpha}
    columns = [{a: arm_joint_columns(d, a) for a in ARMS} for d in demos]
    learned: list[LearnedSegment] = []
    fits: dict[str, Any] = {}

    def piece(j: int, x: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        return segment_piece(demos[j], x, None) if cleaned is None else cleaned[j].piece(x)

    for k, s0 in enumerate(segs[0].segments):
        per = [seg.segments[k] for seg in segs]
        arm = s0.arm
        recs = [d.arms[arm] for d in demos]
        rule, rule_reason = choose_frame(s0.kind, s0.label, s0.index, starts_d[0][arm], recs[0],
                                         s0.start_index, s0.end_index, return_tolerance, {})
        choice: FrameChoice | None = None
        offset: Pose | None = None
        if s0.kind == "motion":
            goals = [(r.positions[x.end_index], r.quaternions[x.end_index])
                     for r, x in zip(recs, per, strict=True)]
            frames_d = _candidate_frames(arm, tool_arm, aps, starts_d, demos, per)
            cands = {}
            for name, poses in frames_d.items():
                rel = [_compose(*_inverse(f), gp, gq)
                       for f, (gp, gq) in zip(poses, goals, strict=True)]
                cands[name] = (np.array([r[0] for r in rel]), np.array([r[1] for r in rel]))
            choice = choose(cands, rule, prefer_best=robust)
            frame, reason = choice.frame, choice.reason
            if frame == "start" and (choice.clear or choice.frame != choice.rule):
                offset = Pose(choice.spreads["start"].mean_position,
                              choice.spreads["start"].mean_quaternion)
            if not choice.clear and choice.frame == choice.rule:
                reason = f"{reason} ({rule_reason})"
        else:
            frame, reason = rule, rule_reason
        for key in (s0.label, s0.index):
            if key in overrides:
                frame = overrides[key]
                offset = None
                reason = "set by the user" + (f" (data: {choice.reason})" if choice else "")
        path_frames = _path_frames(frame, arm, tool_arm, aps, demos, per)
        pieces, base_pieces = [], []
        for j, (x, f) in enumerate(zip(per, path_frames, strict=True)):
            t, pos, quat = piece(j, x)
            base_pieces.append((t, pos, quat))
            if f is not None:
                pos, quat = _compose_rows(*_inverse(f), pos, quat)
            pieces.append((t, pos, quat))
        dmp, follow, variation = None, None, None
        if s0.kind == "motion" and method == "dmp":
            report: dict[str, Any] = {}
            dmp, variation = joint_fit(s0.label, pieces, n_basis, fit_tolerance, hyper,
                                       report=report)
            if report:
                fits[s0.label] = report
            start_f, goal_f = dmp.start_, dmp.goal_
            if follows_tool(s0.kind, s0.phase, frame):
                follow = _follow(s0.label, base_pieces, ap_invs, dmp.position.n_basis,
                                 fit_tolerance, hyper)
        else:
            start_f = _mean_pose([Pose(p[0], q[0]) for _, p, q in pieces])
            goal_f = _mean_pose([Pose(p[-1], q[-1]) for _, p, q in pieces])
        joints_d = [segment_joints(d, c[arm], x.start_index, x.end_index)
                    for d, c, x in zip(demos, columns, per, strict=True)]
        joints = [j for j in joints_d if j is not None]
        learned.append(LearnedSegment(
            index=len(learned),
            label=s0.label,
            arm=arm,
            kind=s0.kind,
            phase=s0.phase,
            primitive=s0.primitive,
            duration=float(np.mean([x.duration if cleaned is None else cleaned[j].duration(x)
                                    for j, x in enumerate(per)])),
            gripper_command=s0.gripper_command,
            frame=frame,
            frame_reason=reason,
            start=start_f,
            goal=goal_f,
            demo_t_start=s0.t_start,
            demo_t_end=s0.t_end,
            dmp=dmp,
            follow=follow,
            joints=np.mean(joints, axis=0) if len(joints) == len(demos) else None,
            start_offset=offset,
            frame_choice=None if choice is None else choice.to_dict(),
            variation=variation,
        ))
    seg0 = segs[0]
    return cls(
        tool=demos[0].tool,
        tool_arm=tool_arm,
        method=method,
        segments=tuple(learned),
        action_point=_mean_pose(aps),
        start_poses=start_poses,
        initial_gripper=dict(seg0.initial_gripper),
        dmp_params=params if method == "dmp" else {},
        segmentation={
            "options": {k: getattr(seg0.options, k) for k in seg0.options.__dataclass_fields__},
            "gripper_source": dict(seg0.gripper_source),
            "notes": [f"demonstration {k}: {n}" for k, seg in enumerate(segs) for n in seg.notes],
        },
        source=" + ".join(d.source for d in demos),
        metadata=learn_metadata(
            {"demo_duration": demos[0].duration, "demo_samples": demos[0].n_samples,
             "n_demos": len(demos)}, fits, None if cleaned is None else cleaned[0].info,
            () if cleaned is None else [c.info for c in cleaned]),
        release_clearance=clearance,
        demonstrations=tuple(
            {"source": d.source, "duration": d.duration, "samples": d.n_samples,
             "action_point": ap.to_dict()}
            for d, ap in zip(demos, aps, strict=True)
        ),
    )


def _other_pose(demo: Demonstration, arm: str, index: int) -> Pose:
    return demo.arms[other_arm(arm)].pose(index)


def _candidate_frames(
    arm: str, tool_arm: str, aps: Sequence[Pose], starts: Sequence[Mapping[str, Pose]],
    demos: Sequence[Demonstration], per: Sequence[Any],
) -> dict[str, list[Pose]]:
    """Per candidate frame, its pose in every demonstration (base frame)."""
    out: dict[str, list[Pose]] = {"action": list(aps)}
    if arm != tool_arm:  # the other arm holds the tool
        out["tool"] = [_other_pose(d, arm, x.start_index) for d, x in zip(demos, per,
                                                                            strict=True)]
    out["base"] = [Pose.identity() for _ in demos]
    out["start"] = [s[arm] for s in starts]
    return out


def _path_frames(
    frame: str, arm: str, tool_arm: str, aps: Sequence[Pose], demos: Sequence[Demonstration],
    per: Sequence[Any],
) -> list[Pose | None]:
    """The frame each demonstration's segment path is learned in (None: the base frame)."""
    if frame == "action":
        return list(aps)
    if frame == "tool":
        if arm == tool_arm:
            raise ValidationError(f"segment {per[0].label} is the tool arm's: it cannot be "
                                  "learned in the tool frame (the other arm holds no tool)")
        return [_other_pose(d, arm, x.start_index) for d, x in zip(demos, per, strict=True)]
    return [None for _ in demos]


def _follow(
    label: str, base_pieces: Sequence[tuple[FloatArray, FloatArray, FloatArray]],
    ap_invs: Sequence[Pose], n_basis: int, fit_tolerance: tuple[float, float],
    hyper: Mapping[str, Any],
) -> ReturnFollow:
    """The follow-tool rule's data from all demonstrations (action frame, joint fit) from
    each one's ``(t, positions, quaternions)`` in the base frame."""
    pieces, profiles = [], []
    for (t, p, q), inv in zip(base_pieces, ap_invs, strict=True):
        pa, qa = _compose_rows(inv.position, inv.quaternion, p, q)
        pieces.append((t, pa, qa))
        profiles.append(release_profile(t, pa))
    dmp, _ = joint_fit(label, pieces, n_basis, fit_tolerance, hyper, stats=False)
    return ReturnFollow(dmp=dmp, start=dmp.start_, goal=dmp.goal_,
                        distance=np.maximum.accumulate(np.mean(profiles, axis=0)))


def demonstrated_spread(model: ToolUseModel) -> dict[str, Any]:
    """Per motion segment: frame, goal spread (mm, deg), path spread (mm); for reports."""
    out: dict[str, Any] = {}
    for s in model.segments:
        if s.variation is not None:
            out[s.label] = {
                "frame": s.frame,
                "goal_spread_mm": s.variation.goal_spread[0] * 1000.0,
                "goal_spread_deg": math.degrees(s.variation.goal_spread[1]),
                "path_spread_mm": s.variation.path_spread * 1000.0,
            }
    return out

"""The ``robust`` learning configuration: demonstrations as people give them.

A person's kinesthetic demonstration differs from the scripted teacher's: the cuff is
pressed a little before the arm moves and released after it stopped, a pose is corrected
with a second short activation, a target is overshot and corrected, the hand trembles.
``ToolUseModel.learn(demo, robust=True)`` (``tooluse learn --robust``, ``tooluse
experiment --learn robust``) cleans the demonstration before the per-segment fits, by five
fixed rules (constants below, chosen before any held-out result; docs/model.md):

1. **Smoothing.** Each arm's hand positions and orientations are low-passed over the whole
   recording (not per segment: no edge effects at segment boundaries) with a zero-phase
   Butterworth filter (:data:`SMOOTH_ORDER` = 4 designed, run forwards and backwards) at
   :data:`SMOOTH_CUTOFF` = 4 Hz: voluntary arm motion lies mostly below ~3 Hz,
   physiological tremor at 6-12 Hz. Orientations: the sign-continuous quaternions are
   filtered component-wise and renormalised (a quaternion-safe approximation, exact to
   second order in the rotation within the filter's ~0.25 s window). Activation and
   grippers, which the segmentation uses, are unchanged.
2. **Merging corrections.** An activation of an arm that starts within
   :data:`MERGE_GAP` = 3 s after the same arm's previous activation ended, with no
   activation of the other arm and no gripper change of either arm in between, without a
   gripper change of its own, and whose net hand displacement (start to end) is below
   :data:`MERGE_DISPLACEMENT` = 5 cm, is merged into the previous primitive: its last
   segment then spans to the correction's end (the inactive gap included) and keeps its
   label and role. Later primitives are numbered as if the correction had not been
   given, so labels match the demonstration without it.
3. **Trimming still ends.** In each motion (not the ``during`` holds) the samples before
   the hand first moved more than :data:`TRIM_DISTANCE` = 3 mm or :data:`TRIM_ANGLE` =
   2 deg from the motion's first pose are dropped, and those after it last came within
   those of its last pose; the one still sample next to the motion is kept on each side,
   so the kept part starts and ends within the thresholds. A motion that never leaves
   them, or whose trimmed part would be shorter than :data:`MIN_TRIMMED_DURATION`, is
   kept whole.
4. **First arrival.** In each motion, the first sample within :data:`ARRIVAL_DISTANCE` =
   5 mm and :data:`ARRIVAL_ANGLE` = 3 deg of the motion's final pose; if the hand leaves
   that tolerance again later (an overshoot, a correction), the samples after the first
   arrival are dropped and a :data:`BLEND_DURATION` = 0.3 s minimum-jerk blend from the
   first-arrival pose to the final pose is appended: the goal stays the final
   demonstrated pose, the overshoot is not learned.
5. **Frame ties** (several demonstrations, :func:`tooluse.model.frame_choice.choose`):
   without a clear winner, when the rule's frame scores more than
   :data:`~tooluse.model.frame_choice.RULE_FAR_RATIO` = 3 times the best and more than
   :data:`~tooluse.model.frame_choice.RULE_FAR_MARGIN` = 5 mm above it, the best-scoring
   of the tied frames is used instead of the rule's.

Rules 2-4 run in this order on the smoothed poses. Trimmed and cut time is not replayed;
the plan keeps the primitives' order. What each rule did is recorded per segment
(:class:`SegmentCleaning`, ``model.metadata["robust"]``) and shown by ``tooluse learn``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt
from scipy.spatial.transform import Rotation, Slerp

from tooluse._schema import ARMS
from tooluse._validate import check_instance
from tooluse.demo import ArmRecording, Demonstration, unit_rows
from tooluse.frames import FloatArray, make_quaternions_continuous
from tooluse.segment import Primitive, Segment, Segmentation, runs, threshold_opening

#: Hz, cut-off of the smoothing low-pass (voluntary motion < ~3 Hz, tremor 6-12 Hz).
SMOOTH_CUTOFF = 4.0
#: designed order of the Butterworth filter (run forwards and backwards: zero phase).
SMOOTH_ORDER = 4
#: s, a correction must start within this time after the same arm's previous activation.
MERGE_GAP = 3.0
#: m, a correction's net hand displacement (start to end) must be below this.
MERGE_DISPLACEMENT = 0.05
#: m and rad: a motion's still start and end lie within these of its first / last pose.
TRIM_DISTANCE = 3e-3
TRIM_ANGLE = math.radians(2.0)
#: s, a trimmed motion shorter than this is kept whole (a primitive never vanishes).
MIN_TRIMMED_DURATION = 0.1
#: m and rad: the hand has arrived when within these of the motion's final pose.
ARRIVAL_DISTANCE = 5e-3
ARRIVAL_ANGLE = math.radians(3.0)
#: s, minimum-jerk blend from the first-arrival pose to the final pose.
BLEND_DURATION = 0.3

#: What the robust configuration's constants are (recorded in the model).
CONSTANTS: Mapping[str, float] = {
    "smooth_cutoff_hz": SMOOTH_CUTOFF,
    "smooth_order": float(SMOOTH_ORDER),
    "merge_gap_s": MERGE_GAP,
    "merge_displacement_m": MERGE_DISPLACEMENT,
    "trim_distance_m": TRIM_DISTANCE,
    "trim_angle_rad": TRIM_ANGLE,
    "min_trimmed_duration_s": MIN_TRIMMED_DURATION,
    "arrival_distance_m": ARRIVAL_DISTANCE,
    "arrival_angle_rad": ARRIVAL_ANGLE,
    "blend_duration_s": BLEND_DURATION,
}


@dataclass(frozen=True)
class SegmentCleaning:
    """What the robust configuration did to one segment."""

    label: str
    trimmed_start: float = 0.0  #: s dropped at the start (still hand)
    trimmed_end: float = 0.0  #: s dropped at the end (still hand)
    #: corrections merged into it: (duration s, net displacement m) each, gap excluded
    merged: tuple[tuple[float, float], ...] = ()
    #: s of demonstrated motion dropped after the first arrival (None: no cut)
    cut: float | None = None

    @property
    def changed(self) -> bool:
        return bool(self.trimmed_start or self.trimmed_end or self.merged
                    or self.cut is not None)

    def to_dict(self) -> dict[str, Any]:
        return {"trimmed_start_s": self.trimmed_start, "trimmed_end_s": self.trimmed_end,
                "merged": [{"duration_s": d, "displacement_m": m} for d, m in self.merged],
                "cut_s": self.cut}


@dataclass(frozen=True)
class Cleaned:
    """A demonstration as the robust configuration learns from it."""

    demo: Demonstration  #: the smoothed demonstration (signals unchanged)
    segmentation: Segmentation  #: merged, trimmed (labels as without the corrections)
    cuts: Mapping[int, int]  #: segment index -> first-arrival sample (rule 4)
    info: tuple[SegmentCleaning, ...]  #: per segment of ``segmentation``

    def piece(self, s: Segment) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(t, positions, quaternions)`` of a segment (base frame, t = 0 at its start):
        the smoothed samples, cut at the first arrival with the blend appended."""
        return segment_piece(self.demo, s, self.cuts.get(s.index))

    def duration(self, s: Segment) -> float:
        """s, the segment's replayed duration (a cut motion: up to its blend's end)."""
        if s.index not in self.cuts:
            return s.duration
        t = self.demo.times
        return float(t[self.cuts[s.index]] - t[s.start_index]) + BLEND_DURATION


# ---------------------------------------------------------------------- 1. smoothing
def lowpass(times: FloatArray, values: FloatArray) -> FloatArray:
    """Zero-phase Butterworth low-pass of ``values`` ``(N, k)`` sampled at ``times``.

    The sample rate is the recording's mean rate; a recording too short, or sampled too
    slowly (Nyquist at or below the cut-off), is returned unchanged."""
    n = len(times)
    if n < 2:
        return values
    fs = (n - 1) / float(times[-1] - times[0])
    if not math.isfinite(fs) or fs <= 2.0 * SMOOTH_CUTOFF * 1.05:
        return values
    sos = butter(SMOOTH_ORDER, SMOOTH_CUTOFF, btype="low", fs=fs, output="sos")
    pad = min(3 * (2 * len(sos) + 1), n - 1)
    if pad < 1:
        return values
    out: FloatArray = sosfiltfilt(sos, values, axis=0, padtype="odd", padlen=pad)
    return out


def smooth_demonstration(demo: Demonstration) -> Demonstration:
    """``demo`` with each arm's hand poses low-passed (rule 1); all else unchanged."""
    arms = {}
    for arm in ARMS:
        rec = demo.arms[arm]
        pos = lowpass(demo.times, rec.positions)
        q = make_quaternions_continuous(rec.quaternions)
        quat = unit_rows(np.asarray(lowpass(demo.times, q)))
        arms[arm] = ArmRecording(positions=np.ascontiguousarray(pos),
                                 quaternions=np.ascontiguousarray(quat),
                                 gripper=rec.gripper, gripper_command=rec.gripper_command,
                                 activation=rec.activation)
    return replace(demo, arms=arms)


# ---------------------------------------------------------------------- helpers
def _angles(q: FloatArray, ref: FloatArray) -> FloatArray:
    dots = np.clip(np.abs(q @ ref), 0.0, 1.0)
    out: FloatArray = 2.0 * np.arccos(dots)
    return out


def _within(rec: ArmRecording, lo: int, hi: int, ref: int, dist: float,
            angle: float) -> NDArray[np.bool_]:
    """Bool per sample ``lo..hi``: within ``dist`` and ``angle`` of sample ``ref``."""
    p = rec.positions[lo:hi + 1]
    q = rec.quaternions[lo:hi + 1]
    d = np.linalg.norm(p - rec.positions[ref], axis=1)
    a = _angles(q, rec.quaternions[ref])
    out: NDArray[np.bool_] = (d <= dist) & (a <= angle)
    return out


def _gripper_changes(demo: Demonstration, seg: Segmentation, lo: int, hi: int) -> bool:
    """Whether either arm's gripper (command or measured, thresholded) changes in lo..hi."""
    o = seg.options
    for arm in ARMS:
        rec = demo.arms[arm]
        cmd = rec.gripper_command[lo:hi + 1] > o.gripper_threshold
        meas = threshold_opening(rec.gripper[lo:hi + 1], o.gripper_threshold,
                                 o.gripper_hysteresis)
        if len(runs(cmd)) > 1 or len(runs(meas)) > 1:
            return True
    return False


def _renumber(s: Segment, index: int, primitive: int, **changes: Any) -> Segment:
    return replace(s, index=index, primitive=primitive, **changes)


# ---------------------------------------------------------------------- 2. merging
def merge_corrections(
    demo: Demonstration, seg: Segmentation
) -> tuple[Segmentation, dict[int, list[tuple[float, float]]]]:
    """Rule 2 on ``seg`` (poses of ``demo``, the smoothed one); returns the merged
    segmentation and, per merged segment's new index, the corrections it absorbed."""
    t = demo.times
    prims = list(seg.primitives)
    by_prim: dict[int, list[Segment]] = {}
    for s in seg.segments:
        by_prim.setdefault(s.primitive, []).append(s)
    kept_segments: list[list[Segment]] = []  # per kept primitive, its segments
    kept_prims: list[Primitive] = []
    merged: list[list[tuple[float, float]]] = []
    for p in prims:
        own = by_prim.get(p.index, [])
        if kept_prims and own:
            prev = kept_prims[-1]
            prev_end = kept_segments[-1][-1].end_index if kept_segments[-1] else prev.end_index
            rec = demo.arms[p.arm]
            displacement = float(np.linalg.norm(rec.positions[p.end_index]
                                                 - rec.positions[p.start_index]))
            if (prev.arm == p.arm and kept_segments[-1]
                    and t[p.start_index] - t[prev_end] <= MERGE_GAP
                    and len(own) == 1 and own[0].phase == "full"
                    and displacement < MERGE_DISPLACEMENT
                    and not _gripper_changes(demo, seg, prev_end, p.end_index)):
                last = kept_segments[-1][-1]
                kept_segments[-1][-1] = replace(last, end_index=own[0].end_index,
                                                t_end=own[0].t_end)
                kept_prims[-1] = replace(prev, end_index=p.end_index, t_end=p.t_end)
                merged[-1].append((float(t[p.end_index] - t[p.start_index]), displacement))
                continue
        kept_prims.append(p)
        kept_segments.append(list(own))
        merged.append([])
    segments: list[Segment] = []
    absorbed: dict[int, list[tuple[float, float]]] = {}
    primitives: list[Primitive] = []
    for k, (p, own, m) in enumerate(zip(kept_prims, kept_segments, merged, strict=True)):
        primitives.append(replace(p, index=k))
        for s in own:
            segments.append(_renumber(s, len(segments), k))
        if m and own:
            absorbed[len(segments) - 1] = m
    notes = list(seg.notes)
    n_merged = sum(len(m) for m in merged)
    if n_merged:
        notes.append(f"robust: {n_merged} correction activation(s) merged into the primitive "
                     "they correct")
    return replace(seg, segments=tuple(segments), primitives=tuple(primitives),
                   notes=tuple(notes)), absorbed


# ---------------------------------------------------------------------- 3. trimming
def trim_bounds(rec: ArmRecording, times: FloatArray, lo: int, hi: int) -> tuple[int, int]:
    """Rule 3: the kept samples ``(lo', hi')`` of a motion ``lo..hi``."""
    if hi - lo < 2:
        return lo, hi
    near_start = _within(rec, lo, hi, lo, TRIM_DISTANCE, TRIM_ANGLE)
    near_end = _within(rec, lo, hi, hi, TRIM_DISTANCE, TRIM_ANGLE)
    if bool(np.all(near_start)) or bool(np.all(near_end)):
        return lo, hi  # never leaves the thresholds: kept whole
    first_moved = int(np.argmax(~near_start))
    last_away = len(near_end) - 1 - int(np.argmax(~near_end[::-1]))
    a = lo + max(first_moved - 1, 0)
    b = lo + min(last_away + 1, hi - lo)
    if b - a < 1 or times[b] - times[a] < MIN_TRIMMED_DURATION:
        return lo, hi
    return a, b


# ---------------------------------------------------------------------- 4. first arrival
def first_arrival(rec: ArmRecording, lo: int, hi: int) -> int | None:
    """Rule 4: the first-arrival sample of a motion ``lo..hi`` if the hand leaves the
    arrival tolerance after it (else None)."""
    near = _within(rec, lo, hi, hi, ARRIVAL_DISTANCE, ARRIVAL_ANGLE)
    f = int(np.argmax(near))  # near[-1] is True: the final pose itself
    if f >= len(near) - 1 or bool(np.all(near[f:])):
        return None
    return lo + f


def _min_jerk(s: FloatArray) -> FloatArray:
    out: FloatArray = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
    return out


def segment_piece(demo: Demonstration, s: Segment, cut: int | None
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(t, positions, quaternions)`` of ``s`` in ``demo`` (base frame, t from 0); with a
    ``cut`` the samples after it are replaced by the minimum-jerk blend to the final pose."""
    rec = demo.arms[s.arm]
    t0 = demo.times[s.start_index]
    if cut is None:
        sl = slice(s.start_index, s.end_index + 1)
        return demo.times[sl] - t0, rec.positions[sl], rec.quaternions[sl]
    sl = slice(s.start_index, cut + 1)
    t, p, q = demo.times[sl] - t0, rec.positions[sl], rec.quaternions[sl]
    steps = np.diff(demo.times[s.start_index:s.end_index + 1])
    dt = float(np.mean(steps)) if len(steps) else BLEND_DURATION
    m = max(round(BLEND_DURATION / dt), 2)
    u = np.arange(1, m + 1) / m
    w = _min_jerk(u)
    p_end, q_end = rec.positions[s.end_index], rec.quaternions[s.end_index]
    bp = p[-1] + w[:, None] * (p_end - p[-1])
    key = Rotation.from_quat(np.stack([q[-1], q_end]))
    bq = Slerp([0.0, 1.0], key)(w).as_quat()
    bq = make_quaternions_continuous(np.vstack([q[-1:], bq]))[1:]
    bt = t[-1] + u * BLEND_DURATION
    return (np.concatenate([t, bt]), np.vstack([p, bp]), np.vstack([q, bq]))


# ---------------------------------------------------------------------- all rules
def clean(demo: Demonstration, seg: Segmentation) -> Cleaned:
    """Rules 1-4 on one demonstration and its segmentation (see the module doc)."""
    check_instance("demo", demo, Demonstration,
                   "load one with tooluse.demo.load_demonstration(path)")
    check_instance("segmentation", seg, Segmentation, "pass tooluse.segment.segment(demo)")
    smooth = smooth_demonstration(demo)
    merged, absorbed = merge_corrections(smooth, seg)
    t = smooth.times
    segments: list[Segment] = []
    cuts: dict[int, int] = {}
    info: list[SegmentCleaning] = []
    for s in merged.segments:
        rec = smooth.arms[s.arm]
        lo, hi = s.start_index, s.end_index
        if s.kind == "motion":
            lo, hi = trim_bounds(rec, t, s.start_index, s.end_index)
        new = replace(s, start_index=lo, end_index=hi, t_start=float(t[lo]),
                      t_end=float(t[hi]))
        cut = first_arrival(rec, lo, hi) if s.kind == "motion" else None
        if cut is not None:
            cuts[new.index] = cut
        segments.append(new)
        info.append(SegmentCleaning(
            label=new.label,
            trimmed_start=float(t[lo] - t[s.start_index]),
            trimmed_end=float(t[s.end_index] - t[hi]),
            merged=tuple(absorbed.get(s.index, ())),
            cut=None if cut is None else float(t[hi] - t[cut]),
        ))
    return Cleaned(demo=smooth, segmentation=replace(merged, segments=tuple(segments)),
                   cuts=cuts, info=tuple(info))


def describe(info: Sequence[SegmentCleaning],
             per_demo: Sequence[Sequence[SegmentCleaning]] = ()) -> dict[str, Any]:
    """``model.metadata["robust"]``: the constants and what was done to each segment (of
    the first demonstration; with several, ``"demonstrations"`` lists each one's)."""
    out: dict[str, Any] = {"constants": dict(CONSTANTS),
                           "segments": {c.label: c.to_dict() for c in info}}
    if per_demo:
        out["demonstrations"] = [{c.label: c.to_dict() for c in d} for d in per_demo]
    return out


__all__ = [
    "ARRIVAL_ANGLE",
    "ARRIVAL_DISTANCE",
    "BLEND_DURATION",
    "CONSTANTS",
    "MERGE_DISPLACEMENT",
    "MERGE_GAP",
    "MIN_TRIMMED_DURATION",
    "SMOOTH_CUTOFF",
    "SMOOTH_ORDER",
    "TRIM_ANGLE",
    "TRIM_DISTANCE",
    "Cleaned",
    "SegmentCleaning",
    "clean",
    "first_arrival",
    "lowpass",
    "merge_corrections",
    "segment_piece",
    "smooth_demonstration",
    "trim_bounds",
]

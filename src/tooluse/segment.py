"""Segmentation of a demonstration into manipulation primitives (paper Sec. III.C.1, Fig. 9).

Two levels:

1. **Primitives (MPs).** The activated periods of S_1, S_2 (each arm's cuff-button
   toggle) split the demonstration, in temporal order, into MPs, each with its arm.
   Samples where no arm is active are idle and ignored. The paper assumes one arm is
   active at a time: an overlap is a :class:`~tooluse.errors.SegmentationError` unless
   ``overlap="split"``, where the arm activated *later* takes over at the instant it
   becomes active (a nested activation splits the outer MP in two).
2. **Interaction phases.** On an MP's arm, each gripper change splits the MP: a press
   cycle (open -> close -> open, or close -> open -> close for the tacker) gives
   ``before`` (a motion to the button), ``during`` (a hold with the pressing gripper
   command, replayed with its demonstrated, constant duration) and ``after`` (a motion
   away). With several cycles in one MP, the motion between two presses is split at its
   slowest sample (ties: the one nearest the middle of that motion) into the ``after`` of
   one cycle and the ``before`` of the next. A single unpaired change splits the MP into
   ``before`` and ``after`` (the command switches at the boundary; no hold).

Signals of real recordings are cleaned first, all with one ``min_duration`` (default
0.1 s, measured in time, so any sample rate or jitter works):

* activation: gaps shorter than ``min_duration`` inside an active period are filled,
  then active pulses shorter than it are dropped (button bounce);
* gripper: the arm's *command* is used when its thresholded value changes anywhere in the
  demonstration, otherwise the *measured* opening, thresholded with hysteresis (closed
  below ``threshold - hysteresis``, open above ``threshold + hysteresis``, default
  0.5 +- 0.1, so fingers that stop on a button at 0.25 read as closed); runs shorter than
  ``min_duration`` are merged into their neighbours;
* gripper changes on the tool arm are ignored by default (``tool_arm_gripper="ignore"``,
  the tool stays held; the segment keeps the state held for most of it) and reported in
  :attr:`Segmentation.notes`; ``"split"`` treats them like the button arm's.

Boundaries are sample indices, shared by consecutive segments of one MP: an MP spans its
first to its last active sample; a gripper change at sample k ends ``before`` and starts
``during`` at sample k.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from tooluse import _validate
from tooluse._schema import ARMS
from tooluse.demo import Demonstration
from tooluse.errors import SegmentationError, ValidationError
from tooluse.frames import FloatArray

SegmentKind = Literal["motion", "hold"]
Phase = Literal["full", "before", "during", "after"]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class SegmentOptions:
    """How :func:`segment` cleans and splits the signals (see the module docstring)."""

    min_duration: float = 0.1  #: s; shorter activation/gripper runs are bounce
    overlap: Literal["error", "split"] = "error"
    gripper_source: Literal["auto", "command", "measured"] = "auto"
    gripper_threshold: float = 0.5  #: opening separating closed from open
    gripper_hysteresis: float = 0.1  #: half-width of the hysteresis band (measured only)
    tool_arm_gripper: Literal["ignore", "split"] = "ignore"

    def __post_init__(self) -> None:
        _validate.as_float("min_duration", self.min_duration, low=0.0,
                           high=_validate.MAX_DURATION, unit="s")
        for name, value, allowed in (
            ("overlap", self.overlap, ("error", "split")),
            ("gripper_source", self.gripper_source, ("auto", "command", "measured")),
            ("tool_arm_gripper", self.tool_arm_gripper, ("ignore", "split")),
        ):
            if not isinstance(value, str) or value not in allowed:
                raise ValidationError(
                    f"{name} must be one of {list(allowed)}, got {_validate.seen(value)}"
                )
        _validate.as_float("gripper_threshold", self.gripper_threshold)
        _validate.as_float("gripper_hysteresis", self.gripper_hysteresis)
        if not 0.0 < self.gripper_threshold < 1.0:
            raise ValidationError(
                f"gripper_threshold must lie in (0, 1), got {self.gripper_threshold!r}"
            )
        if not 0.0 <= self.gripper_hysteresis < min(
            self.gripper_threshold, 1.0 - self.gripper_threshold
        ):
            raise ValidationError(
                f"gripper_hysteresis must be >= 0 and keep threshold +- hysteresis inside "
                f"(0, 1), got {self.gripper_hysteresis!r}"
            )


@dataclass(frozen=True)
class Segment:
    """One part of a manipulation primitive: a motion, or a hold with a gripper command."""

    index: int  #: position in the temporal order of all segments
    arm: str
    kind: SegmentKind
    phase: Phase  #: "full" (MP without gripper change), "before", "during", "after"
    primitive: int  #: index of the MP it belongs to
    cycle: int  #: press cycle inside the MP (0 for "full")
    start_index: int  #: first sample (inclusive)
    end_index: int  #: last sample (inclusive)
    t_start: float  #: s, demonstration time of the first sample
    t_end: float  #: s, demonstration time of the last sample
    gripper_command: float  #: commanded opening during the segment: 0 closed, 1 open

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    @property
    def label(self) -> str:
        if self.phase == "full":
            return f"mp{self.primitive}"
        suffix = "" if self.cycle == 0 else str(self.cycle + 1)
        return f"mp{self.primitive}.{self.phase}{suffix}"

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "label": self.label}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Segment:
        d = {k: v for k, v in data.items() if k != "label"}
        return cls(**d)


@dataclass(frozen=True)
class Primitive:
    """One activated period of one arm (an MP), before gripper splitting."""

    index: int
    arm: str
    start_index: int
    end_index: int
    t_start: float
    t_end: float


@dataclass(frozen=True)
class Segmentation:
    """What :func:`segment` found, in temporal order, and what it did to get there."""

    segments: tuple[Segment, ...]
    primitives: tuple[Primitive, ...]
    gripper_source: Mapping[str, str]  #: per arm: "command" or "measured"
    initial_gripper: Mapping[str, float]  #: per arm: thresholded command at sample 0
    notes: tuple[str, ...] = ()  #: what was cleaned, ignored or split
    options: SegmentOptions = field(default_factory=SegmentOptions)

    def __len__(self) -> int:
        return len(self.segments)

    def rows(self) -> list[dict[str, Any]]:
        """One dict per segment for tables: label, arm, kind, start, end, duration, gripper."""
        return [
            {
                "label": s.label,
                "arm": s.arm,
                "kind": s.kind,
                "t_start": s.t_start,
                "t_end": s.t_end,
                "duration": s.duration,
                "gripper": "open" if s.gripper_command > 0.5 else "closed",
            }
            for s in self.segments
        ]

    def summary(self) -> str:
        """A plain-text table of the segments and the notes."""
        lines = [f"{len(self.primitives)} primitives, {len(self.segments)} segments"]
        lines.append(f"{'segment':<14}{'arm':<7}{'kind':<8}{'start s':>9}{'end s':>9}"
                     f"{'dur s':>8}  gripper")
        for r in self.rows():
            lines.append(
                f"{r['label']:<14}{r['arm']:<7}{r['kind']:<8}{r['t_start']:>9.3f}"
                f"{r['t_end']:>9.3f}{r['duration']:>8.3f}  {r['gripper']}"
            )
        lines.extend(f"note: {n}" for n in self.notes)
        return "\n".join(lines)


# ---------------------------------------------------------------------- signal cleaning
ArrayLikeBool = NDArray[np.bool_] | list[bool]


def runs(values: NDArray[Any] | list[Any]) -> list[tuple[int, int, Any]]:
    """Maximal runs of equal values: ``(first, last, value)`` with inclusive indices.

    ``value`` is a Python scalar (``bool`` for a boolean mask, ``int`` for labels).
    """
    m = np.asarray(values)
    if m.size == 0:
        return []
    edges = np.flatnonzero(m[1:] != m[:-1]) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges - 1, [m.size - 1]])
    return [(int(a), int(b), m[a].item()) for a, b in zip(starts, stops, strict=True)]


def _run_duration(times: FloatArray, first: int, last: int) -> float:
    """Time a run holds: until the next sample (the last run: one typical period more)."""
    if last + 1 < len(times):
        return float(times[last + 1] - times[first])
    period = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    return float(times[last] - times[first]) + period


def debounce_activation(
    times: FloatArray, active: ArrayLikeBool, min_duration: float
) -> tuple[BoolArray, int]:
    """Fill inactive gaps < ``min_duration`` between active runs, then drop short pulses.

    Returns the cleaned mask and how many runs were changed.
    """
    m = np.array(active, dtype=bool, copy=True)
    changed = 0
    for first, last, value in runs(m):
        inner = first > 0 and last < len(m) - 1
        if not value and inner and _run_duration(times, first, last) < min_duration:
            m[first : last + 1] = True
            changed += 1
    for first, last, value in runs(m):
        if value and _run_duration(times, first, last) < min_duration:
            m[first : last + 1] = False
            changed += 1
    return m, changed


def debounce_states(
    times: FloatArray, states: ArrayLikeBool, min_duration: float
) -> tuple[BoolArray, int]:
    """Merge runs shorter than ``min_duration`` into their neighbours (shortest first)."""
    m = np.array(states, dtype=bool, copy=True)
    changed = 0
    while True:
        rs = runs(m)
        if len(rs) <= 1:
            return m, changed
        durations = [_run_duration(times, a, b) for a, b, _ in rs]
        k = int(np.argmin(durations))
        if durations[k] >= min_duration:
            return m, changed
        a, b, v = rs[k]
        m[a : b + 1] = not v
        changed += 1


def threshold_opening(
    opening: FloatArray, threshold: float = 0.5, hysteresis: float = 0.0
) -> BoolArray:
    """``True`` where the gripper is open: above ``threshold + hysteresis`` switches to open,
    below ``threshold - hysteresis`` to closed; in the band the previous state holds."""
    g = np.asarray(opening, dtype=np.float64)
    if hysteresis <= 0:
        return np.asarray(g > threshold)
    hi, lo = threshold + hysteresis, threshold - hysteresis
    mark = np.where(g > hi, 1, np.where(g < lo, 0, -1))
    last = np.maximum.accumulate(np.where(mark >= 0, np.arange(g.size), -1))
    initial = bool(g[0] > threshold)
    return np.asarray(np.where(last >= 0, mark[np.maximum(last, 0)] == 1, initial))


# ---------------------------------------------------------------------- segmentation
def _active_arm_per_sample(
    times: FloatArray, masks: Mapping[str, BoolArray], overlap: str
) -> tuple[NDArray[np.int8], list[str]]:
    """Index into ARMS of the active arm per sample (-1 idle); resolve or reject overlaps."""
    notes: list[str] = []
    a, b = (masks[arm] for arm in ARMS)
    both = a & b
    label = np.where(a, 0, np.where(b, 1, -1)).astype(np.int8)
    if not np.any(both):
        return label, notes
    spans = [(f, l) for f, l, v in runs(both) if v]
    if overlap == "error":
        f, l = spans[0]
        raise SegmentationError(
            f"both arms are active from t={times[f]:.3f} s to t={times[l]:.3f} s "
            f"(samples {f}..{l}; {len(spans)} overlap(s) in all); the paper assumes one arm "
            "at a time: fix the activation signals (S1, S2) or pass overlap='split' to hand "
            "over to the arm activated later"
        )
    # the later activation wins: at each sample pick the arm whose active run began last
    run_start = {}
    for arm in ARMS:
        m = masks[arm]
        rising = m & ~np.concatenate([[False], m[:-1]])
        onset = np.maximum.accumulate(np.where(rising, np.arange(len(m)), -1))
        run_start[arm] = np.where(m, onset, -1)
    later = np.where(run_start[ARMS[1]] > run_start[ARMS[0]], 1, 0)
    label = np.where(both, later, label).astype(np.int8)
    for f, l in spans:
        notes.append(
            f"overlap of both arms at t={times[f]:.3f}..{times[l]:.3f} s split: the arm "
            "activated later takes over"
        )
    return label, notes


def _split_point(demo: Demonstration, arm: str, lo: int, hi: int) -> int:
    """The slowest sample strictly between ``lo`` and ``hi`` (ties: nearest the middle)."""
    if hi - lo < 2:
        return lo + (hi - lo) // 2
    pos = demo.arms[arm].positions[lo : hi + 1]
    t = demo.times[lo : hi + 1]
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)[1:-1]
    cand = np.flatnonzero(speed <= speed.min() + 1e-9 + 1e-3 * (speed.max() - speed.min()))
    mid = 0.5 * (t[0] + t[-1])
    best = cand[np.argmin(np.abs(t[1:-1][cand] - mid))]
    return int(lo + 1 + best)


def segment(
    demo: Demonstration, options: SegmentOptions | None = None, **overrides: Any
) -> Segmentation:
    """Split ``demo`` into manipulation primitives and their interaction phases.

    ``overrides`` are :class:`SegmentOptions` fields (``segment(demo, min_duration=0.05)``).
    Raises :class:`~tooluse.errors.SegmentationError` when no usable primitive remains
    or when both arms are active at once (unless ``overlap="split"``).
    """
    if not isinstance(demo, Demonstration):
        raise ValidationError(
            f"demo must be a tooluse.demo.Demonstration, got {type(demo).__name__}; load one "
            "with tooluse.demo.load_demonstration(path)"
        )
    if options is not None and not isinstance(options, SegmentOptions):
        raise ValidationError(
            f"options must be a SegmentOptions or None, got {_validate.seen(options)}"
        )
    opts = options or SegmentOptions()
    if overrides:
        try:
            opts = SegmentOptions(**{**asdict(opts), **overrides})
        except TypeError as exc:
            raise ValidationError(
                f"unknown segmentation option in {sorted(overrides)}; the options are "
                f"{sorted(asdict(opts))}"
            ) from exc
    times = demo.times
    notes: list[str] = []

    masks: dict[str, BoolArray] = {}
    for arm in ARMS:
        mask, changed = debounce_activation(times, demo.arms[arm].activation, opts.min_duration)
        if changed:
            notes.append(f"{arm} activation: {changed} bounce(s) shorter than "
                         f"{opts.min_duration:g} s removed")
        masks[arm] = mask
    if not any(m.any() for m in masks.values()):
        raise SegmentationError(
            "no activation period lasts at least min_duration="
            f"{opts.min_duration:g} s on either arm (S1, S2); check the activation signals "
            "or lower min_duration"
        )
    label, overlap_notes = _active_arm_per_sample(times, masks, opts.overlap)
    notes.extend(overlap_notes)
    idle = label < 0
    if np.any(idle):
        idle_time = sum(_run_duration(times, f, l) for f, l, v in runs(idle) if v)
        notes.append(f"{idle_time:.3f} s with no arm active ignored (idle)")

    # gripper states per arm (True = open)
    states: dict[str, BoolArray] = {}
    sources: dict[str, str] = {}
    for arm in ARMS:
        rec = demo.arms[arm]
        cmd_open = np.asarray(rec.gripper_command > opts.gripper_threshold)
        use_command = opts.gripper_source == "command" or (
            opts.gripper_source == "auto" and bool(np.any(cmd_open != cmd_open[0]))
        )
        if use_command:
            raw = cmd_open
            sources[arm] = "command"
        else:
            raw = threshold_opening(rec.gripper, opts.gripper_threshold, opts.gripper_hysteresis)
            sources[arm] = "measured"
        st, changed = debounce_states(times, raw, opts.min_duration)
        if changed:
            notes.append(f"{arm} gripper ({sources[arm]}): {changed} bounce(s) shorter than "
                         f"{opts.min_duration:g} s removed")
        states[arm] = st

    segments: list[Segment] = []
    primitives: list[Primitive] = []
    for first, last, value in runs(label):
        if value < 0:
            continue
        arm = ARMS[int(value)]
        if last == first:
            notes.append(f"{arm} active for a single sample at t={times[first]:.3f} s: skipped")
            continue
        mp = len(primitives)
        primitives.append(Primitive(mp, arm, first, last, float(times[first]),
                                    float(times[last])))
        st = states[arm]
        window = st[first : last + 1]
        changes = [first + int(k) + 1 for k in np.flatnonzero(window[1:] != window[:-1])]
        if changes and arm == demo.tool_arm and opts.tool_arm_gripper == "ignore":
            notes.append(
                f"mp{mp} ({arm}, the tool arm): {len(changes)} gripper change(s) ignored; "
                "pass tool_arm_gripper='split' to segment them"
            )
            changes = []

        def add(kind: SegmentKind, phase: Phase, cycle: int, lo: int, hi: int,
                grip: bool, mp: int = mp, arm: str = arm) -> None:
            segments.append(Segment(
                index=len(segments), arm=arm, kind=kind, phase=phase, primitive=mp,
                cycle=cycle, start_index=lo, end_index=hi, t_start=float(times[lo]),
                t_end=float(times[hi]), gripper_command=1.0 if grip else 0.0,
            ))

        if not changes:
            majority = bool(np.mean(window) >= 0.5)
            add("motion", "full", 0, first, last, majority)
            continue
        lo = first
        cycle = 0
        k = 0
        while k < len(changes):
            press = changes[k]
            add("motion", "before", cycle, lo, press, bool(st[press - 1]))
            if k + 1 == len(changes):  # an unpaired change: before / after, no hold
                lo = press
                k += 1
                notes.append(
                    f"mp{mp} ({arm}): one gripper change at t={times[press]:.3f} s without "
                    "its return: split into before/after with no hold"
                )
                break
            release = changes[k + 1]
            add("hold", "during", cycle, press, release, bool(st[press]))
            k += 2
            if k < len(changes):  # another press follows: split the motion in between
                split = _split_point(demo, arm, release, changes[k])
                add("motion", "after", cycle, release, split, bool(st[release]))
                lo = split
                cycle += 1
            else:
                lo = release
        add("motion", "after", cycle, lo, last, bool(st[lo]))
    if not segments:
        raise SegmentationError(
            "no manipulation primitive found: every activation period is a single sample; "
            "check the activation signals"
        )
    dropped = [s for s in segments if s.kind == "motion" and s.end_index == s.start_index]
    if dropped:
        notes.append(f"{len(dropped)} empty motion(s) dropped: " +
                     ", ".join(s.label for s in dropped))
        kept = [s for s in segments if s not in dropped]
        segments = [Segment(**{**asdict(s), "index": i}) for i, s in enumerate(kept)]
    initial = {arm: 1.0 if states[arm][0] else 0.0 for arm in ARMS}
    return Segmentation(
        segments=tuple(segments),
        primitives=tuple(primitives),
        gripper_source=sources,
        initial_gripper=initial,
        notes=tuple(notes),
        options=opts,
    )


__all__ = [
    "Phase",
    "Primitive",
    "Segment",
    "SegmentKind",
    "SegmentOptions",
    "Segmentation",
    "debounce_activation",
    "debounce_states",
    "runs",
    "segment",
    "threshold_opening",
]

"""The tool-use model (paper Sec. III.C): one pose DMP per motion segment, in temporal order.

``ToolUse_X := {M(i, T'_i)_tau, S_i}``: the segmentation (:mod:`tooluse.segment`) gives
the temporal order of the arms' primitives and their gripper commands; each motion
segment gets a :class:`~tooluse.dmp.PoseDMP` learned in the frame where its goal is
expressed (:mod:`tooluse.model.frames`); each ``during`` part is a hold of constant,
demonstrated duration. Learning is in :mod:`tooluse.model.learn`, replay in
:mod:`tooluse.model.replay` (retreats by :mod:`tooluse.model.return_rule`), files in
:mod:`tooluse.model.io`; this class holds the learned attributes and delegates.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from tooluse._schema import ARMS, check_arm, check_tool, other_arm
from tooluse._validate import as_float, check_instance, check_mapping, seen
from tooluse.demo import Demonstration, check_not_failed
from tooluse.errors import ModelError, ValidationError
from tooluse.frames import Pose
from tooluse.model import io as _io
from tooluse.model import learn as _learn
from tooluse.model import multi as _multi
from tooluse.model import replay as _replay
from tooluse.model.frames import FRAMES, follows_tool
from tooluse.model.methods import check_method
from tooluse.model.return_rule import ReleaseWeight, check_release_clearance
from tooluse.model.segments import LearnedSegment
from tooluse.plan import Plan
from tooluse.segment import Segmentation, SegmentOptions


def _spec_record(demo: Demonstration) -> dict[str, Any] | None:
    """The tool spec record a demonstration carries (``metadata["tool_spec"]``), checked
    to be the plain record the teachers write, or None."""
    meta = demo.metadata if isinstance(demo.metadata, Mapping) else {}
    rec = meta.get("tool_spec")
    if not isinstance(rec, Mapping):
        return None
    name, digest = rec.get("name"), rec.get("digest")
    if name != demo.tool or not isinstance(digest, str) or len(digest) != 64:
        return None
    doc = rec.get("document")
    source = rec.get("source")
    return {"name": name, "digest": digest,
            "source": source[:300] if isinstance(source, str) else "",
            "document": dict(doc) if isinstance(doc, Mapping) else None}


@dataclass(frozen=True)
class ToolUseModel:
    """A learned tool use: segments in temporal order with their frames, DMPs and holds."""

    tool: str
    tool_arm: str
    method: str  #: the method it was learned for; "dmp" models can also replay baselines
    segments: tuple[LearnedSegment, ...]
    action_point: Pose  #: P of the demonstration
    start_poses: Mapping[str, Pose]  #: each arm's pose where its first segment starts
    initial_gripper: Mapping[str, float]  #: each arm's gripper command at the start
    dmp_params: Mapping[str, Any] = field(default_factory=dict)
    segmentation: Mapping[str, Any] = field(default_factory=dict)  #: options and notes
    source: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)
    #: m, the return rule's one parameter; None for a model without the rule's data
    #: (read from a schema-1 file): it replays with ``return_rule="base"`` only
    release_clearance: float | None = None
    #: several demonstrations: one entry per demonstration (``source``, ``duration``,
    #: ``samples``, ``action_point`` as a Pose dict); empty for a model of one
    demonstrations: tuple[Mapping[str, Any], ...] = ()
    _weights: dict[int, ReleaseWeight] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        check_tool("model tool", self.tool, ModelError)
        check_arm("tool_arm", self.tool_arm)
        check_method(self.method)
        if isinstance(self.segments, str | bytes | Mapping) or not isinstance(
            self.segments, Sequence
        ):
            raise ModelError(f"segments must be a sequence of LearnedSegment, got "
                             f"{seen(self.segments)}")
        if not self.segments:
            raise ModelError("a model needs at least one segment; the demonstration had none")
        previous = -1
        for i, s in enumerate(self.segments):
            check_instance("a model's segment", s, LearnedSegment)
            if isinstance(s.index, bool) or not isinstance(s.index, int) or s.index <= previous:
                raise ModelError(
                    f"segments[{i}] ({s.label}) has index {seen(s.index)} after {previous}; "
                    "segment indices increase along the model (re-learn or repair the file)"
                )
            previous = s.index
        check_instance("action_point", self.action_point, Pose)
        for name in ("start_poses", "initial_gripper"):
            value = check_mapping(name, getattr(self, name))
            for a in ARMS:
                if a not in value:
                    raise ModelError(f"{name} lacks the arm {a!r}; give both arms")
            if name == "start_poses":
                for a in ARMS:
                    check_instance(f"start_poses[{a!r}]", value[a], Pose)
            else:
                for a in ARMS:
                    as_float(f"initial_gripper[{a!r}]", value[a], low=0.0, high=1.0)
        for s in self.segments:
            if not isinstance(s.frame, str) or s.frame not in FRAMES:
                raise ModelError(
                    f"segment {s.label} has frame {seen(s.frame)}; use one of {FRAMES}"
                )
            if self.method == "dmp" and s.kind == "motion" and s.dmp is None:
                raise ModelError(f"segment {s.label} of a 'dmp' model has no DMP")
        if self.release_clearance is not None:
            object.__setattr__(self, "release_clearance",
                               check_release_clearance(self.release_clearance))
        elif any(s.follow is not None for s in self.segments):
            raise ModelError(
                "segments carry follow-tool data but the model has no release_clearance; "
                "pass release_clearance (m) or re-learn the model"
            )
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "demonstrations", tuple(dict(d) for d in self.demonstrations))
        object.__setattr__(self, "start_poses", {a: self.start_poses[a] for a in ARMS})
        object.__setattr__(self, "initial_gripper",
                           {a: float(self.initial_gripper[a]) for a in ARMS})

    @property
    def button_arm(self) -> str:
        return other_arm(self.tool_arm)

    @property
    def n_demos(self) -> int:
        """How many demonstrations the model was learned from."""
        return max(1, len(self.demonstrations))

    @property
    def demo_action_points(self) -> tuple[Pose, ...]:
        """The action points of the demonstrations (several demonstrations only)."""
        return tuple(Pose.from_dict(d["action_point"]) for d in self.demonstrations)

    @property
    def duration(self) -> float:
        """Duration of a replay at ``duration_scale=1`` (idle time left out)."""
        return float(sum(s.duration for s in self.segments))

    @property
    def can_follow_tool(self) -> bool:
        """Whether the model has the data of ``return_rule="follow-tool"``: a release
        clearance, and the action-frame DMP of every retreat not in the action frame."""
        return self.release_clearance is not None and all(
            s.follow is not None for s in self.segments
            if self.method == "dmp" and follows_tool(s.kind, s.phase, s.frame)
        )

    @property
    def default_return_rule(self) -> str:
        """``"follow-tool"`` when the model has its data, else ``"base"``."""
        return "follow-tool" if self.can_follow_tool else "base"

    @property
    def has_joint_reference(self) -> bool:
        """Whether segments carry demonstrated joints (plans then have a joint reference)."""
        return any(s.joints is not None for s in self.segments)

    def _release_weight(self, index: int) -> ReleaseWeight:
        """The (cached) blend weight of segment ``index``'s return."""
        cache = self._weights
        if index not in cache:
            follow = next(s.follow for s in self.segments if s.index == index)
            assert follow is not None and self.release_clearance is not None
            cache[index] = ReleaseWeight(follow.distance, self.release_clearance)
        return cache[index]

    # ------------------------------------------------------------------ learning
    @classmethod
    def learn(
        cls,
        demo: Demonstration | Sequence[Demonstration],
        *,
        method: str = "dmp",
        segmentation: Segmentation | Sequence[Segmentation] | None = None,
        segment_options: SegmentOptions | None = None,
        frames: Mapping[str | int, str] | None = None,
        return_tolerance: tuple[float, float] = _learn.DEFAULT_RETURN_TOLERANCE,
        n_basis: int | Literal["auto"] = "auto",
        fit_tolerance: tuple[float, float] = _learn.DEFAULT_FIT_TOLERANCE,
        basis: str = "fourier",
        K: float = 625.0,
        alpha: float = 12.0,
        release_clearance: float | None = None,
        robust: bool = False,
        allow_failed: bool = False,
    ) -> ToolUseModel:
        """Learn a model from one demonstration, or from several.

        Args:
            demo: the demonstration, or a sequence of them (same tool and tool arm, same
                primitives): then every motion's frame is chosen from the data, its DMP is
                fitted to all of them jointly, and plans report a confidence figure
                (:mod:`tooluse.model.multi`). A sequence of one is the same as one
                demonstration: bit for bit today's model.
            method: ``"dmp"`` (the paper's model) or a Sequential-MPs baseline
                (``"sequential-cartesian"``, ``"sequential-joint"``: no DMPs are fitted).
            segmentation: a ready segmentation (else :func:`tooluse.segment.segment` with
                ``segment_options``); one per demonstration for several.
            frames: per-segment frame overrides by label (``"mp1.after"``) or index:
                ``"action"``, ``"base"`` or ``"start"``.
            return_tolerance: (m, rad) within which a goal counts as the arm's start pose.
            n_basis: basis functions per DMP, or ``"auto"`` (default): for each segment the
                smallest of :data:`AUTO_N_BASIS` whose rollout reproduces the demonstrated
                segment within ``fit_tolerance`` (max position error m, max angle rad); the
                largest is used when none does. Long segments with several stops need more
                terms than short single strokes.
            basis, K, alpha: the pose DMPs' other hyperparameters.
            release_clearance: m, how far the hand withdraws from where it left the button
                before a return stops following the tool (``return_rule="follow-tool"``);
                None: ``demo.metadata["release_clearance"]`` if the demonstration has it,
                else :data:`~tooluse.model.return_rule.DEFAULT_RELEASE_CLEARANCE` (0.06).
            robust: the ``robust`` learning configuration (:mod:`tooluse.model.robust`):
                the hand poses smoothed, correction activations merged into the primitive
                they correct, still starts and ends trimmed, an overshoot after the first
                arrival replaced by a blend to the final pose, and (several demonstrations)
                a far-off rule frame given up for the best of tied ones. For the DMPs and
                the baselines alike; False (default): today's model, bit for bit.
            allow_failed: learn from a failed demonstration (one whose teacher's run the
                monitor judged a failure, or marked failed by ``sim teach --keep-failed``;
                :func:`tooluse.demo.demonstration_failure`) all the same; False (default):
                such a demonstration is a DemonstrationError.

        The model's ``metadata["tool_spec"]`` is the tool spec the (first) demonstration
        was taught with (``name``, ``digest``, ``source``, ``document``), when it records
        one (the simulated teachers do).
        """
        if not isinstance(robust, bool):
            raise ValidationError(f"robust must be True or False, got {seen(robust)}")
        if not isinstance(allow_failed, bool):
            raise ValidationError(f"allow_failed must be True or False, got {seen(allow_failed)}")
        model = cls._learn(demo, method=method, segmentation=segmentation,
                           segment_options=segment_options, frames=frames,
                           return_tolerance=return_tolerance, n_basis=n_basis,
                           fit_tolerance=fit_tolerance, basis=basis, K=K, alpha=alpha,
                           release_clearance=release_clearance, robust=robust,
                           allow_failed=allow_failed)
        first = demo if isinstance(demo, Demonstration) else demo[0]
        record = _spec_record(first)
        if record is not None and "tool_spec" not in model.metadata:
            object.__setattr__(model, "metadata", {**model.metadata, "tool_spec": record})
        return model

    @classmethod
    def _learn(
        cls,
        demo: Demonstration | Sequence[Demonstration],
        *,
        method: str,
        segmentation: Segmentation | Sequence[Segmentation] | None,
        segment_options: SegmentOptions | None,
        frames: Mapping[str | int, str] | None,
        return_tolerance: tuple[float, float],
        n_basis: int | Literal["auto"],
        fit_tolerance: tuple[float, float],
        basis: str,
        K: float,
        alpha: float,
        release_clearance: float | None,
        robust: bool,
        allow_failed: bool,
    ) -> ToolUseModel:
        if isinstance(demo, Demonstration) and not allow_failed:
            check_not_failed(demo, f"the demonstration {demo.source!r}" if demo.source
                             else "the demonstration")
        if not isinstance(demo, Demonstration):
            # a sequence: every demonstration and segmentation checked before any work
            demos, segs = _multi.check_inputs(demo, segmentation)
            if not allow_failed:
                for i, d in enumerate(demos):
                    check_not_failed(d, f"demonstration {i}" + (f" ({d.source!r})"
                                                                if d.source else ""))
            if len(demos) > 1:
                return _multi.learn_many(
                    cls, demos, method=method, segmentation=segs,
                    segment_options=segment_options, frames=frames,
                    return_tolerance=return_tolerance, n_basis=n_basis,
                    fit_tolerance=fit_tolerance, basis=basis, K=K, alpha=alpha,
                    release_clearance=release_clearance, robust=robust,
                )
            demo, segmentation = demos[0], None if segs is None else segs[0]
        if segmentation is not None and not isinstance(segmentation, Segmentation):
            raise ValidationError("segmentation must be a Segmentation (one demonstration) "
                                  f"or None, got {type(segmentation).__name__}")
        return _learn.learn_model(
            cls, demo, method=method, segmentation=segmentation,
            segment_options=segment_options, frames=frames, return_tolerance=return_tolerance,
            n_basis=n_basis, fit_tolerance=fit_tolerance, basis=basis, K=K, alpha=alpha,
            release_clearance=release_clearance, robust=robust,
        )

    # ------------------------------------------------------------------ replay
    def goal_for(self, index: int, action_point: Pose, start_poses: Mapping[str, Pose]) -> Pose:
        """The base-frame goal of segment ``index`` for ``action_point`` and ``start_poses``
        (a ``"tool"`` segment: relative to the other arm's goal before it, or its start)."""
        if isinstance(index, bool) or not isinstance(index, int) or not (
            0 <= index < len(self.segments)
        ):
            raise ValidationError(f"index must be a segment index in [0, {len(self.segments)}), "
                                  f"got {seen(index)}")
        check_instance("action_point", action_point, Pose)
        check_mapping("start_poses", start_poses)
        s = self.segments[index]
        if s.frame == "start":
            if s.start_offset is None:
                return start_poses[s.arm]
            return Pose(*_replay.start_goal(s, start_poses))
        if s.frame == "base":
            return s.goal
        tool_pose = None
        if s.frame == "tool":
            other = other_arm(s.arm)
            prev = [j for j, x in enumerate(self.segments[:index]) if x.arm == other]
            f = self.goal_for(prev[-1], action_point, start_poses) if prev else \
                start_poses[other]
            tool_pose = (f.position, f.quaternion)
        return Pose(*_replay.goal_arrays(s, action_point.position, action_point.quaternion,
                                         start_poses, tool_pose))

    def plan(
        self,
        action_point: Pose,
        start_poses: Mapping[str, Pose] | None = None,
        duration_scale: float = 1.0,
        *,
        dt: float = _replay.DEFAULT_DT,
        method: str | None = None,
        return_rule: str | None = None,
    ) -> Plan:
        """Plan both arms for a new action point P' (see :mod:`tooluse.model.replay`).

        Args:
            action_point: P' in the base frame.
            start_poses: the arms' current poses (default: the demonstrated start poses);
                a mapping may give only one arm.
            duration_scale: multiplies every motion's duration (holds keep theirs).
            dt: largest time step (s); each segment is sampled uniformly with
                ``ceil(duration / dt)`` steps so its duration is exact.
            method: replay method (default: the model's); a ``"dmp"`` model can also
                replay the Sequential-MPs baselines with the same goals and timing.
            return_rule: how retreats after an interaction are replayed
                (:mod:`tooluse.model.return_rule`): ``"follow-tool"`` (the default when the
                model has its data) or ``"base"`` (the base-frame DMP alone; the default of
                models read from schema-1 files). Baselines keep start and goal only and
                always replay ``"base"``. Recorded in ``plan.metadata["return_rule"]``.
        """
        plan = _replay.plan_model(self, action_point, start_poses, duration_scale, dt, method,
                                  return_rule)
        if self.demonstrations:
            from tooluse.model.confidence import plan_confidence

            plan.metadata["confidence"] = plan_confidence(  # type: ignore[index]
                self.segments, action_point, self.demo_action_points)
        return plan

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict with ``kind``, ``schema_version``, roles, segments and DMP weights."""
        return _io.model_to_dict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "model") -> ToolUseModel:
        return _io.model_from_dict(cls, data, source)

    def to_json(self) -> str:
        return _io.model_to_json(self)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model as JSON (atomically) and return the path."""
        return _io.save_model(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ToolUseModel:
        return _io.load_model_file(cls, path)

    def summary(self) -> str:
        lines = [
            f"model: {self.tool}, tool arm {self.tool_arm}, button arm {self.button_arm}, "
            f"method {self.method}, {len(self.segments)} segments, {self.duration:.2f} s",
            f"{'segment':<14}{'arm':<7}{'kind':<8}{'dur s':>7}  {'gripper':<8}{'frame':<7}why",
        ]
        for s in self.segments:
            lines.append(
                f"{s.label:<14}{s.arm:<7}{s.kind:<8}{s.duration:>7.3f}  "
                f"{'open' if s.gripper_command > 0.5 else 'closed':<8}{s.frame:<7}{s.frame_reason}"
            )
        follow = [s.label for s in self.segments if s.follow is not None]
        if self.release_clearance is None:
            lines.append("return rule: base (no follow-tool data: re-learn to get it)")
        elif follow:
            lines.append(f"return rule: follow-tool for {', '.join(follow)} (release clearance "
                         f"{self.release_clearance * 1000:.0f} mm)")
        if self.has_joint_reference:
            lines.append("joint reference: demonstrated joints on every segment")
        if self.demonstrations:
            lines.append(f"learned from {len(self.demonstrations)} demonstrations; frames "
                         "chosen by the data (see each segment's frame_choice)")
        return "\n".join(lines)


def learn(demo: Demonstration | Sequence[Demonstration], **options: Any) -> ToolUseModel:
    """Shorthand for :meth:`ToolUseModel.learn`."""
    return ToolUseModel.learn(demo, **options)


def load_model(path: str | os.PathLike[str]) -> ToolUseModel:
    return ToolUseModel.load(path)


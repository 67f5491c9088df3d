"""Model files: JSON with ``kind``, ``schema_version``, roles, segments and DMP weights.

Schema 2 adds the model's ``release_clearance`` and, per segment, ``follow``
(the return rule's action-frame DMP and distance profile) and ``joints`` (the demonstrated
joints on the phase grid). Schema 1 files still load: they have neither, so they replay
with ``return_rule="base"`` and plans without a joint reference.

Schema 3 (written now) is additive: the model's ``demonstrations`` (one entry per
demonstration of a model learned from several; empty for one) and, per segment,
``start_offset``, ``frame_choice`` and ``variation`` (None for a model of one
demonstration), and the frame ``"tool"``. Schema 1 and 2 files load as before.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tooluse._atomic import atomic_write_text
from tooluse._fields import Fields, loads
from tooluse._paths import input_path
from tooluse._schema import ARMS, check_schema
from tooluse._validate import MAX_DT, MAX_DURATION, MAX_N_BASIS, seen
from tooluse.errors import FileFormatError
from tooluse.frames import Pose
from tooluse.model.frames import FRAMES
from tooluse.model.methods import METHODS
from tooluse.model.segments import LearnedSegment
from tooluse.plan import JOINT_SUFFIXES

if TYPE_CHECKING:
    from tooluse.model.core import ToolUseModel

MODEL_SCHEMA_VERSION = 3
#: The model schema versions this tooluse reads.
READABLE_MODEL_SCHEMA_VERSIONS: tuple[int, ...] = (1, 2, 3)


def model_to_dict(model: ToolUseModel) -> dict[str, Any]:
    """JSON-able dict of the current schema (:data:`MODEL_SCHEMA_VERSION`)."""
    return {
        "kind": "model",
        "schema_version": MODEL_SCHEMA_VERSION,
        "tool": model.tool,
        "tool_arm": model.tool_arm,
        "button_arm": model.button_arm,
        "method": model.method,
        "action_point": model.action_point.to_dict(),
        "start_poses": {a: model.start_poses[a].to_dict() for a in ARMS},
        "initial_gripper": dict(model.initial_gripper),
        "dmp_params": dict(model.dmp_params),
        "segmentation": dict(model.segmentation),
        "source": model.source,
        "metadata": dict(model.metadata),
        "release_clearance": model.release_clearance,
        "demonstrations": [dict(d) for d in model.demonstrations],
        "segments": [s.to_dict() for s in model.segments],
    }


_FIX = "re-learn the model (or restore the file)"
#: Most segments a model file may hold (a tool use has a handful).
MAX_MODEL_SEGMENTS = 1000
#: Most phase-grid samples of a segment's joints or distance profile.
MAX_GRID_SAMPLES = 100_000


def _check_dmp_part(f: Fields, path: str, d: object, kind: str) -> None:
    """A serialised PositionDMP/OrientationDMP: params, and learned arrays that fit them."""
    m = f.mapping(path, d)
    f.integer(f"{path}.schema_version", f.get(path, m, "schema_version"))
    f.string(f"{path}.kind", f.get(path, m, "kind"), (kind,))
    params = f.mapping(f"{path}.params", f.get(path, m, "params"))
    n = f.integer(f"{path}.params.n_basis", f.get(f"{path}.params", params, "n_basis"),
                  low=1, high=MAX_N_BASIS)
    f.string(f"{path}.params.basis", f.get(f"{path}.params", params, "basis"))
    for key in ("K", "D", "alpha", "alpha_goal"):
        f.number(f"{path}.params.{key}", f.get(f"{path}.params", params, key), low=0.0,
                 low_open=True)
    learned = f.get(path, m, "learned", None)
    if learned is None:
        return
    lp = f"{path}.learned"
    ld = f.mapping(lp, learned)
    f.array(f"{lp}.weights", f.get(lp, ld, "weights"), (n, 3), max_abs=None)
    for key in ("start", "goal", "start_velocity", "goal_velocity"):
        f.array(f"{lp}.{key}", f.get(lp, ld, key), (3,))
    f.number(f"{lp}.duration", f.get(lp, ld, "duration"), low=0.0, low_open=True,
             high=MAX_DURATION, unit="s")
    f.number(f"{lp}.dt", f.get(lp, ld, "dt"), low=0.0, low_open=True, high=MAX_DT, unit="s")
    if kind == "OrientationDMP":
        for key in ("start_quaternion_xyzw", "goal_quaternion_xyzw"):
            f.quaternion(f"{lp}.{key}", f.get(lp, ld, key))


def _check_pose_dmp(f: Fields, path: str, d: object) -> None:
    m = f.mapping(path, d)
    f.string(f"{path}.kind", f.get(path, m, "kind"), ("PoseDMP",))
    _check_dmp_part(f, f"{path}.position", f.get(path, m, "position"), "PositionDMP")
    _check_dmp_part(f, f"{path}.orientation", f.get(path, m, "orientation"), "OrientationDMP")


def _check_segment(f: Fields, path: str, d: object) -> Mapping[str, Any]:
    m = f.mapping(path, d)
    f.integer(f"{path}.index", f.get(path, m, "index"), low=0)
    f.string(f"{path}.label", f.get(path, m, "label"))
    f.string(f"{path}.arm", f.get(path, m, "arm"), ARMS)
    kind = f.string(f"{path}.kind", f.get(path, m, "kind"), ("motion", "hold"))
    f.string(f"{path}.phase", f.get(path, m, "phase"))
    f.integer(f"{path}.primitive", f.get(path, m, "primitive"), low=0)
    f.number(f"{path}.duration", f.get(path, m, "duration"), low=0.0,
             low_open=kind == "motion", high=MAX_DURATION, unit="s")
    f.number(f"{path}.gripper_command", f.get(path, m, "gripper_command"), low=0.0, high=1.0)
    f.string(f"{path}.frame", f.get(path, m, "frame"), FRAMES)
    f.string(f"{path}.frame_reason", f.get(path, m, "frame_reason"))
    f.pose(f"{path}.start", f.get(path, m, "start"))
    f.pose(f"{path}.goal", f.get(path, m, "goal"))
    t0 = f.number(f"{path}.demo_t_start", f.get(path, m, "demo_t_start"))
    t1 = f.number(f"{path}.demo_t_end", f.get(path, m, "demo_t_end"))
    if t1 < t0:
        f.fail(f"{path}.demo_t_end", f"is {t1!r}, before demo_t_start {t0!r}")
    dmp = f.get(path, m, "dmp")
    if dmp is not None:
        _check_pose_dmp(f, f"{path}.dmp", dmp)
    follow = f.get(path, m, "follow", None)
    if follow is not None:
        fp = f"{path}.follow"
        fd = f.mapping(fp, follow)
        f.pose(f"{fp}.start", f.get(fp, fd, "start"))
        f.pose(f"{fp}.goal", f.get(fp, fd, "goal"))
        dist = f.get(fp, fd, "distance")
        f.sequence(f"{fp}.distance", dist, min_len=2, max_len=MAX_GRID_SAMPLES)
        f.array(f"{fp}.distance", dist, (None,))
        _check_pose_dmp(f, f"{fp}.dmp", f.get(fp, fd, "dmp"))
    joints = f.get(path, m, "joints", None)
    if joints is not None:
        f.sequence(f"{path}.joints", joints, min_len=1, max_len=MAX_GRID_SAMPLES)
        f.array(f"{path}.joints", joints, (None, len(JOINT_SUFFIXES)))
    return m


def check_model_dict(data: object, source: str = "model") -> Mapping[str, Any]:
    """Check every field of a decoded model file (types, shapes, finiteness, ranges) and
    return it; a bad field raises :class:`FileFormatError` naming its path
    (``segments[2].dmp.position.learned.weights``)."""
    f = Fields(source, _FIX)
    if not isinstance(data, Mapping):
        raise FileFormatError(
            f"{source} does not hold a JSON object (got {seen(data)}); pass a model file"
        )
    check_schema("model", dict(data), READABLE_MODEL_SCHEMA_VERSIONS, source)
    f.tool("tool", f.get("", data, "tool"))
    tool_arm = f.string("tool_arm", f.get("", data, "tool_arm"), ARMS)
    button = f.get("", data, "button_arm", None)
    if button is not None and f.string("button_arm", button, ARMS) == tool_arm:
        f.fail("button_arm", f"is {button!r}, the same arm as tool_arm")
    f.string("method", f.get("", data, "method"), METHODS)
    f.pose("action_point", f.get("", data, "action_point"))
    starts = f.mapping("start_poses", f.get("", data, "start_poses"))
    grippers = f.mapping("initial_gripper", f.get("", data, "initial_gripper"))
    for arm in ARMS:
        f.pose(f"start_poses.{arm}", f.get("start_poses", starts, arm))
        f.number(f"initial_gripper.{arm}", f.get("initial_gripper", grippers, arm), low=0.0,
                 high=1.0)
    for key in ("dmp_params", "segmentation", "metadata"):
        f.mapping(key, f.get("", data, key, {}))
    f.string("source", f.get("", data, "source", ""))
    clearance = f.get("", data, "release_clearance", None)
    if clearance is not None:
        f.number("release_clearance", clearance, low=0.0, low_open=True, high=1.0, unit="m")
    segments = f.sequence("segments", f.get("", data, "segments"), min_len=1,
                          max_len=MAX_MODEL_SEGMENTS)
    for i, seg in enumerate(segments):
        _check_segment(f, f"segments[{i}]", seg)
    return data


def model_from_dict(
    cls: type[ToolUseModel], data: Mapping[str, Any], source: str = "model"
) -> ToolUseModel:
    check_model_dict(data, source)
    f = Fields(source, _FIX)
    version = data["schema_version"]
    try:
        segments = tuple(
            f.wrap(f"segments[{i}]", partial(LearnedSegment.from_dict, s))
            for i, s in enumerate(data["segments"])
        )
        if version == 1 and any(s.follow is not None or s.joints is not None for s in segments):
            raise FileFormatError(
                f"{source} is schema_version 1 but has schema-2 segment fields (follow, "
                "joints); set its schema_version to 2 or re-learn the model"
            )
        if version < 3 and any(
            s.frame == "tool" or s.start_offset is not None or s.frame_choice is not None
            or s.variation is not None for s in segments
        ):
            raise FileFormatError(
                f"{source} is schema_version {version} but has schema-3 segment fields "
                "(frame 'tool', start_offset, frame_choice, variation); set its "
                "schema_version to 3 or re-learn the model"
            )
        clearance = data.get("release_clearance") if version >= 2 else None
        demos = data.get("demonstrations", []) if version >= 3 else []
        return cls(
            tool=data["tool"],
            tool_arm=data["tool_arm"],
            method=data["method"],
            segments=segments,
            action_point=Pose.from_dict(data["action_point"]),
            start_poses={a: Pose.from_dict(data["start_poses"][a]) for a in ARMS},
            initial_gripper={a: float(data["initial_gripper"][a]) for a in ARMS},
            dmp_params=data.get("dmp_params", {}),
            segmentation=data.get("segmentation", {}),
            source=data.get("source", ""),
            metadata=data.get("metadata", {}),
            release_clearance=None if clearance is None else float(clearance),
            demonstrations=tuple(_demo_entry(d, source) for d in demos),
        )
    except FileFormatError:
        raise
    except KeyError as exc:
        raise FileFormatError(f"{source} lacks the field {exc}; re-learn the model") from exc
    except (TypeError, ValueError) as exc:  # ValidationError too; ModelError passes as is
        reason = " ".join(str(exc).split())
        raise FileFormatError(f"{source} is not a valid model ({reason}); re-learn the model") \
            from exc


def _demo_entry(d: Any, source: str) -> dict[str, Any]:
    if not isinstance(d, Mapping) or "action_point" not in d:
        raise FileFormatError(f"{source}: every 'demonstrations' entry needs an action_point; "
                              "re-learn the model")
    Pose.from_dict(d["action_point"])
    return dict(d)


def model_to_json(model: ToolUseModel) -> str:
    return json.dumps(model_to_dict(model), indent=1)


def save_model(model: ToolUseModel, path: str | os.PathLike[str]) -> Path:
    """Write the model as JSON (atomically) and return the path."""
    atomic_write_text(path, model.to_json())
    return Path(path)


def load_model_file(cls: type[ToolUseModel], path: str | os.PathLike[str]) -> ToolUseModel:
    p = input_path(path, "model file")
    if p.is_dir():
        raise FileFormatError(f"model file {str(p)!r} is a folder; pass a model .json file")
    if not p.is_file():
        raise FileFormatError(f"model file {str(p)!r} does not exist")
    data = loads(p.read_bytes(), f"model file {str(p)!r}",
                 "is it a model file (from `tooluse learn`), and not truncated or corrupt?")
    return cls.from_dict(data, source=repr(str(p)))

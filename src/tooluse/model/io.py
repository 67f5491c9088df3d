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
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tooluse._atomic import atomic_write_text
from tooluse._schema import ARMS, check_schema
from tooluse.errors import FileFormatError
from tooluse.frames import Pose
from tooluse.model.segments import LearnedSegment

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


def model_from_dict(
    cls: type[ToolUseModel], data: Mapping[str, Any], source: str = "model"
) -> ToolUseModel:
    if not isinstance(data, Mapping):
        raise FileFormatError(f"{source} does not hold a JSON object; pass a model file")
    check_schema("model", dict(data), READABLE_MODEL_SCHEMA_VERSIONS, source)
    version = data["schema_version"]
    try:
        segments = tuple(LearnedSegment.from_dict(s) for s in data["segments"])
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
    except KeyError as exc:
        raise FileFormatError(f"{source} lacks the field {exc}; re-learn the model") from exc
    except (TypeError, ValueError) as exc:
        raise FileFormatError(f"{source} has a malformed field ({exc}); re-learn the model") \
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
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(f"model file {str(p)!r} does not exist")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(
            f"{str(p)!r} is not a JSON model file ({exc}); is it truncated or corrupt?"
        ) from exc
    return cls.from_dict(data, source=repr(str(p)))
